#!/usr/bin/env python3
"""Trains our own NDF occupancy network (VNNOccNet, pointnet encoder) on the procedural mug data of
world/tools/make_ndf_dataset, on CPU with one thread, and writes it as safetensors with the original parameter names.

    # end to end, every parameter (the shipped data/models/ndf_mug_e2e.safetensors; resumable, see docs/neural.md)
    nice -n 19 /usr/bin/python3 tools/train_ndf.py train-e2e --train train.safetensors --test test.safetensors \
        --out data/models/ndf_mug_e2e.safetensors --checkpoint e2e.ckpt --resume [--max-minutes 60]
    # the encoder trunk frozen at its seeded init, only the head trained (data/models/ndf_mug_small.safetensors)
    nice -n 19 /usr/bin/python3 tools/train_ndf.py train  --train train.safetensors --test test.safetensors \
        --out data/models/ndf_mug_small.safetensors [--latent 32 --steps 4000 --batch 16 --seed 0]
    /usr/bin/python3 tools/train_ndf.py check-oracle tests/data/ndf/small_dense   # this model == the oracle's
    /usr/bin/python3 tools/train_ndf.py evaluate --model M.safetensors --test test.safetensors

The network is the one of ../shared/reference/ndf-oracle/*/MANIFEST.md, written here from that description
(VN layers on [B, C, 3, N] tensors; encoder hidden width C, 128 in the original; decoder hidden = latent = Z; input
scaling 10), so that nodtamp's C++ NdfField reads the result unchanged. Preprocessing as at inference: cloud AND
queries minus the cloud mean. Loss: binary cross-entropy on the occupancy (the descriptor is a by-product, as in the
original). Dependencies: torch and numpy only (safetensors read/written by hand); Debian's python3-torch wants an
optimised BLAS (libopenblas0) and, for train-e2e, libjemalloc2 (docs/neural.md says why).
"""
import argparse
import json
import os
import struct
import sys
import time

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

EPS = 1e-6
SLOPE = 0.2
K = 20
SCALE = 10.0

# ------------------------------------------------------------------------------------------- safetensors

_DT = {"F32": np.float32, "F64": np.float64, "U8": np.uint8, "I64": np.int64, "I32": np.int32}


def read_safetensors(path):
    with open(path, "rb") as f:
        data = f.read()
    n = struct.unpack("<Q", data[:8])[0]
    header = json.loads(data[8:8 + n])
    meta = header.pop("__metadata__", {})
    base = 8 + n
    out = {}
    for name, info in header.items():
        b, e = info["data_offsets"]
        out[name] = np.frombuffer(data[base + b:base + e], dtype=_DT[info["dtype"]]).reshape(info["shape"]).copy()
    return out, meta


def write_safetensors(path, tensors, metadata):
    header, blobs, offset = {}, [], 0
    for name, arr in tensors:
        arr = np.ascontiguousarray(arr, dtype=np.float32)
        raw = arr.tobytes()
        header[name] = {"dtype": "F32", "shape": list(arr.shape), "data_offsets": [offset, offset + len(raw)]}
        blobs.append(raw)
        offset += len(raw)
    header["__metadata__"] = {k: str(v) for k, v in metadata.items()}
    h = json.dumps(header, separators=(",", ":")).encode()
    h += b" " * ((8 - len(h) % 8) % 8)
    with open(path, "wb") as f:
        f.write(struct.pack("<Q", len(h)))
        f.write(h)
        for raw in blobs:
            f.write(raw)

# ------------------------------------------------------------------------------------------- the network


class VNLinear(nn.Module):
    def __init__(self, cin, cout):
        super().__init__()
        self.map_to_feat = nn.Linear(cin, cout, bias=False)

    def forward(self, x):  # [B, C, 3, ...]
        return vn_linear(self.map_to_feat.weight, x)


def vn_linear(w, x):
    """[O, C] applied to the channels of x [B, C, 3, ...]: one matrix product over the flattened trailing axes (an
    einsum over the same axes was 3x slower here)."""
    shape = x.shape
    return torch.matmul(w, x.reshape(shape[0], shape[1], -1)).view(shape[0], w.shape[0], *shape[2:])


def vn_leaky(x, d):
    """alpha x + (1 - alpha)(m x + (1 - m)(x - <x, d>/(<d, d> + eps) d)), m = [<x, d> >= 0] (no gradient),
    computed as x - (1 - alpha)(1 - m) <x, d>/(<d, d> + eps) d: the same function with two full-size products
    instead of six (the kNN-edge tensors of conv_pos are what an encoder step spends its time on)."""
    dot = (x * d).sum(2, keepdim=True)
    dd = (d * d).sum(2, keepdim=True)
    return x - ((dot < 0).float() * ((1 - SLOPE) * dot / (dd + EPS))) * d


class VNLeakyReLU(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.map_to_dir = nn.Linear(c, c, bias=False)

    def forward(self, x):
        return vn_leaky(x, vn_linear(self.map_to_dir.weight, x))


class VNLinearLeakyReLU(nn.Module):
    def __init__(self, cin, cout):
        super().__init__()
        self.map_to_feat = nn.Linear(cin, cout, bias=False)
        self.map_to_dir = nn.Linear(cin, cout, bias=False)

    def forward(self, x):
        return vn_leaky(vn_linear(self.map_to_feat.weight, x), vn_linear(self.map_to_dir.weight, x))


class VNResnetBlockFC(nn.Module):
    def __init__(self, cin, cout, h):
        super().__init__()
        self.actvn_0 = VNLeakyReLU(cin)
        self.fc_0 = VNLinear(cin, h)
        self.actvn_1 = VNLeakyReLU(h)
        self.fc_1 = VNLinear(h, cout)
        self.shortcut = VNLinear(cin, cout)
        nn.init.zeros_(self.fc_1.map_to_feat.weight)  # the original init

    def forward(self, x):
        return self.shortcut(x) + self.fc_1(self.actvn_1(self.fc_0(self.actvn_0(x))))


class Encoder(nn.Module):
    def __init__(self, z, hidden=128):  # the original's conv_pos width is 128 = hidden; nodtamp reads C from it
        super().__init__()
        self.conv_pos = VNLinearLeakyReLU(3, hidden)
        self.fc_pos = VNLinear(hidden, 2 * hidden)
        for b in range(5):
            setattr(self, f"block_{b}", VNResnetBlockFC(2 * hidden, hidden, hidden))
        self.actvn_c = VNLeakyReLU(hidden)
        self.fc_c = VNLinear(hidden, z)

    def forward(self, x):  # x [B, N, 3], already scaled
        return self.head(self.trunk(x))

    def head(self, pooled):  # [B, 128, 3] -> latent [B, Z, 3]
        return self.fc_c(self.actvn_c(pooled))

    def trunk(self, x):  # x [B, N, 3] scaled -> block_4 output pooled over points [B, 128, 3]
        b, n, _ = x.shape
        with torch.no_grad():
            inner = x @ x.transpose(1, 2)
            sq = (x * x).sum(-1)
            score = -sq[:, :, None] + 2 * inner - sq[:, None, :]
            idx = score.topk(K, dim=-1).indices  # [B, N, K], self included
        nb = torch.gather(x[:, None].expand(b, n, n, 3), 2, idx[..., None].expand(b, n, K, 3))  # [B, N, K, 3]
        ctr = x[:, :, None, :].expand(b, n, K, 3)
        feat = torch.stack([nb - ctr, ctr, torch.cross(nb, ctr, dim=-1)], 1)  # [B, 3, N, K, 3]
        feat = feat.permute(0, 1, 4, 2, 3)  # [B, 3ch, 3xyz, N, K]
        net = self.conv_pos(feat).mean(-1)  # [B, 128, 3, N]
        net = self.block_0(self.fc_pos(net))
        for k in range(1, 5):
            pooled = net.mean(-1, keepdim=True).expand_as(net)
            net = getattr(self, f"block_{k}")(torch.cat([net, pooled], 1))
        return net.mean(-1)


class ResnetBlockFC(nn.Module):
    def __init__(self, h):
        super().__init__()
        self.fc_0 = nn.Linear(h, h)
        self.fc_1 = nn.Linear(h, h)
        nn.init.zeros_(self.fc_1.weight)  # the original init

    def forward(self, x):
        return x + self.fc_1(F.relu(self.fc_0(F.relu(x))))


class Decoder(nn.Module):
    def __init__(self, z):
        super().__init__()
        self.z_in = VNLinear(z, z)
        self.fc_in = nn.Linear(1 + 2 * z, z)
        for b in range(5):
            setattr(self, f"block{b}", ResnetBlockFC(z))
        self.fc_out = nn.Linear(z, 1)

    def forward(self, p, z):  # p [B, Q, 3] scaled, z [B, Z, 3] -> logits [B, Q]
        zdir = self.z_in(z)
        self_dot = (z * zdir).sum(-1)  # [B, Z]
        a0 = torch.cat([(p * p).sum(-1, keepdim=True), p @ z.transpose(1, 2),
                        self_dot[:, None, :].expand(-1, p.shape[1], -1)], -1)
        net = self.fc_in(a0)
        for b in range(5):
            net = getattr(self, f"block{b}")(net)
        return self.fc_out(F.leaky_relu(net, 0.2)).squeeze(-1)


class VNNOccNet(nn.Module):
    def __init__(self, z, hidden=128):
        super().__init__()
        self.encoder = Encoder(z, hidden)
        self.decoder = Decoder(z)

    def forward(self, cloud, queries):  # centred, unscaled
        return self.decoder(SCALE * queries, self.encoder(SCALE * cloud))


def centred(points, queries):
    c = points.mean(1, keepdim=True)
    return points - c, queries - c


def load_model(path):
    tensors, meta = read_safetensors(path)
    z = tensors["encoder.fc_c.map_to_feat.weight"].shape[0]
    model = VNNOccNet(z, tensors["encoder.conv_pos.map_to_feat.weight"].shape[0])
    state = model.state_dict()
    missing = set(state) - set(tensors)
    if missing:
        sys.exit(f"{path}: missing {sorted(missing)}")
    model.load_state_dict({k: torch.from_numpy(tensors[k].astype(np.float32)) for k in state})
    return model, meta


def save_model(model, path, metadata):
    write_safetensors(path, [(k, v.detach().numpy()) for k, v in model.state_dict().items()], metadata)

# ------------------------------------------------------------------------------------------- commands


def check_oracle(args):
    """This model with the oracle's weights reproduces the oracle's latent and occupancy."""
    torch.set_num_threads(1)
    model, _ = load_model(f"{args.dir}/weights.safetensors")
    io, _ = read_safetensors(f"{args.dir}/io.safetensors")
    pts = torch.from_numpy(io["points"]).float()[None]
    qs = torch.from_numpy(io["queries"]).float()[None]
    with torch.no_grad():
        lat = model.encoder(SCALE * pts)
        occ = torch.sigmoid(model.decoder(SCALE * qs, lat))[0].numpy()
        occ_probe = torch.sigmoid(model.decoder(SCALE * qs, torch.from_numpy(io["z_probe"]).float()[None]))[0].numpy()
    rel = lambda a, b: float(np.abs(a - b).max() / np.abs(b).max())
    errs = {"latent": rel(lat[0].numpy(), io["latent"]), "occupancy": rel(occ, io["occupancy"]),
            "occupancy_zprobe": rel(occ_probe, io["occupancy_zprobe"])}
    print(json.dumps(errs))
    if max(errs.values()) > 1e-4:
        sys.exit("train_ndf.py: the PyTorch model does not reproduce the oracle")


def load_data(path):
    t, _ = read_safetensors(path)
    return (torch.from_numpy(t["points"]).float(), torch.from_numpy(t["queries"]).float(),
            torch.from_numpy(t["occupancy"].astype(np.float32)))


def metrics(model, data, batch=8):
    pts, qs, occ = data
    tp = fp = fn = correct = total = 0
    with torch.no_grad():
        for i in range(0, pts.shape[0], batch):
            p, q = centred(pts[i:i + batch], qs[i:i + batch])
            pred = (model(p, q) > 0).float()
            y = occ[i:i + batch]
            correct += float((pred == y).sum())
            total += y.numel()
            tp += float((pred * y).sum())
            fp += float((pred * (1 - y)).sum())
            fn += float(((1 - pred) * y).sum())
    return {"accuracy": correct / total, "iou": tp / max(tp + fp + fn, 1.0)}


def random_rotations(n, gen):
    q = torch.randn(n, 4, generator=gen)
    q = q / q.norm(dim=1, keepdim=True)
    w, x, y, z = q.unbind(1)
    return torch.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
                        2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
                        2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], 1).view(n, 3, 3)


def pooled_features(model, pts, batch=4):
    """The frozen encoder trunk's block_4 output pooled over points, [S, 128, 3], for centred clouds."""
    out = []
    with torch.no_grad():
        for i in range(0, pts.shape[0], batch):
            p = pts[i:i + batch]
            out.append(model.encoder.trunk(SCALE * (p - p.mean(1, keepdim=True))))
    return torch.cat(out)


def train(args):
    """Frozen-trunk training: the encoder up to block_4 keeps its seeded (original) init; actvn_c, fc_c, z_in and
    the decoder are trained on the trunk's pooled features, precomputed once per shape (train-e2e trains them all).
    The trunk is positively homogeneous in block_4's weights, so block_4 is rescaled to make its pooled output
    O(1) (the seeded init gives ~1e-3, which fc_c would have to undo with huge weights)."""
    torch.set_num_threads(1)
    torch.manual_seed(args.seed)
    gen = torch.Generator().manual_seed(args.seed)
    model = VNNOccNet(args.latent)
    pts, qs, occ = load_data(args.train)
    tpts, tqs, tocc = load_data(args.test)
    t0 = time.time()
    if args.features_cache:
        try:
            feats = torch.load(args.features_cache)
        except FileNotFoundError:
            feats = pooled_features(model, pts)
            torch.save(feats, args.features_cache)
    else:
        feats = pooled_features(model, pts)
    gain = scale_block4(model, feats)
    feats = feats * gain
    print(f"trunk features of {pts.shape[0]} shapes in {time.time() - t0:.0f}s (gain {gain:.3g})", flush=True)
    head = [p for n, p in model.named_parameters() if n.startswith(("encoder.actvn_c", "encoder.fc_c", "decoder."))]
    for n, p in model.named_parameters():
        p.requires_grad_(n.startswith(("encoder.actvn_c", "encoder.fc_c", "decoder.")))
    opt = torch.optim.Adam(head, lr=args.lr)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, args.steps)
    centres = pts.mean(1, keepdim=True)
    s_count = pts.shape[0]
    t1 = time.time()
    for step in range(1, args.steps + 1):
        idx = torch.randint(0, s_count, (args.batch,), generator=gen)
        qi = torch.randint(0, qs.shape[1], (args.queries,), generator=gen)
        R = random_rotations(args.batch, gen)  # exact equivariance: rotate features and queries together
        f = feats[idx] @ R.transpose(1, 2)
        q = (qs[idx][:, qi] - centres[idx]) @ R.transpose(1, 2)
        logits = model.decoder(SCALE * q, model.encoder.head(f))
        loss = F.binary_cross_entropy_with_logits(logits, occ[idx][:, qi])
        opt.zero_grad()
        loss.backward()
        opt.step()
        sched.step()
        if step % args.log_every == 0 or step == args.steps:
            elapsed = time.time() - t1
            left = elapsed / step * (args.steps - step)
            print(f"step {step}/{args.steps} ({100.0 * step / args.steps:.0f}%) loss {loss.item():.4f} "
                  f"{elapsed:.0f}s elapsed, about {left:.0f}s left", flush=True)
    m = metrics(model, (tpts, tqs, tocc))
    print("held-out", json.dumps(m), flush=True)
    save_model(model, args.out, {"source": "tools/train_ndf.py", "latent_dim": args.latent, "steps": args.steps,
                                 "batch": args.batch, "queries": args.queries, "lr": args.lr, "seed": args.seed,
                                 "train": args.train, "test": args.test, "encoder_trunk": "frozen seeded init",
                                 "heldout_accuracy": f"{m['accuracy']:.4f}", "heldout_iou": f"{m['iou']:.4f}",
                                 "train_seconds": f"{time.time() - t0:.0f}"})


def load_clouds(path):
    """points [S, P, 3], seen [S] (distinct points per cloud: the first `seen` columns; P when not stored),
    queries [S, Q, 3], occupancy [S, Q]."""
    t, _ = read_safetensors(path)
    pts = torch.from_numpy(t["points"]).float()
    seen = torch.from_numpy(t["seen"].astype(np.int64)) if "seen" in t else torch.full((pts.shape[0],), pts.shape[1])
    return pts, seen, torch.from_numpy(t["queries"]).float(), torch.from_numpy(t["occupancy"].astype(np.float32))


def draw_clouds(pts, seen, idx, n, gen):
    """n points of each cloud idx: a random subset of its seen points, drawn with repetition when it saw fewer."""
    out = []
    for i in idx.tolist():
        k = int(seen[i])
        pick = torch.randperm(k, generator=gen)[:n] if k >= n else torch.randint(0, k, (n,), generator=gen)
        out.append(pts[i, pick])
    return torch.stack(out)


def rescale_trunk(model, pts, shapes=16):
    """block_4 scaled so that the pooled trunk output is O(1) at init: the trunk is positively homogeneous in
    block_4's weights, so this only changes where training starts (the seeded init pools to ~1e-3)."""
    return scale_block4(model, pooled_features(model, pts[:shapes], batch=4))


def scale_block4(model, feats):
    """Scales block_4's output maps by 1 / (mean norm of the pooled trunk features `feats`) and returns that gain."""
    gain = 1.0 / float(feats.norm(dim=2).mean())
    with torch.no_grad():
        model.encoder.block_4.shortcut.map_to_feat.weight.mul_(gain)
        model.encoder.block_4.fc_1.map_to_feat.weight.mul_(gain)
    return gain


def train_end_to_end(args):
    """Every parameter trained, encoder included: batches of --batch shapes, each cloud a random subset of
    --points-min..--points-max of its seen points (the planner's clouds hold ~140 points with one camera, ~550 with
    four), --queries of its labelled queries, BCE on the occupancy, Adam with a cosine schedule over --steps.
    A checkpoint (model, optimizer, schedule, random state) is written every --checkpoint-every steps and when
    --max-minutes runs out; --resume continues from it with the same results as an uninterrupted run."""
    torch.set_num_threads(1)
    torch.manual_seed(args.seed)
    gen = torch.Generator().manual_seed(args.seed)
    pts, seen, qs, occ = load_clouds(args.train)
    test = load_data(args.test)
    model = VNNOccNet(args.latent, args.encoder_hidden)
    if args.init:
        initial, _ = load_model(args.init)
        widths = (initial.encoder.fc_c.map_to_feat.weight.shape[0], initial.encoder.conv_pos.map_to_feat.weight.shape[0])
        if widths != (args.latent, args.encoder_hidden):
            sys.exit(f"train_ndf.py: --init {args.init} has latent {widths[0]} and encoder width {widths[1]}; "
                     f"pass --latent {widths[0]} --encoder-hidden {widths[1]}")
        model.load_state_dict(initial.state_dict())
        print(f"weights from {args.init}", flush=True)
    head = ("encoder.actvn_c", "encoder.fc_c", "decoder.")
    trained = [p for n, p in model.named_parameters() if args.train_trunk or n.startswith(head)]
    opt = torch.optim.Adam(trained, lr=args.lr)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, args.steps)
    start, spent = 0, 0.0
    if args.resume:
        try:
            ck = torch.load(args.checkpoint)
        except FileNotFoundError:
            ck = None
        if ck is not None:
            if ck["settings"] != settings_of(args):
                sys.exit(f"train_ndf.py: checkpoint {args.checkpoint} was written with other settings: "
                         f"{ck['settings']}")
            model.load_state_dict(ck["model"])
            opt.load_state_dict(ck["optimizer"])
            sched.load_state_dict(ck["schedule"])
            gen.set_state(ck["generator"])
            torch.set_rng_state(ck["torch_rng"])
            start, spent = ck["step"], ck["seconds"]
            print(f"resumed at step {start} ({spent:.0f}s of training so far)", flush=True)
    if start == 0 and args.rescale_trunk and not args.init:
        print(f"trunk rescaled at init (gain {rescale_trunk(model, pts):.3g})", flush=True)

    def save_checkpoint(step, seconds):
        torch.save({"model": model.state_dict(), "optimizer": opt.state_dict(), "schedule": sched.state_dict(),
                    "generator": gen.get_state(), "torch_rng": torch.get_rng_state(), "step": step,
                    "seconds": seconds, "settings": settings_of(args)}, args.checkpoint + ".tmp")
        os.replace(args.checkpoint + ".tmp", args.checkpoint)

    t0 = time.time()
    smoothed = None
    step = start
    for step in range(start + 1, args.steps + 1):
        idx = torch.randint(0, pts.shape[0], (args.batch,), generator=gen)
        n = int(torch.randint(args.points_min, args.points_max + 1, (1,), generator=gen))
        qi = torch.randint(0, qs.shape[1], (args.queries,), generator=gen)
        cloud = draw_clouds(pts, seen, idx, n, gen)
        centre = cloud.mean(1, keepdim=True)
        logits = model(cloud - centre, qs[idx][:, qi] - centre)
        loss = F.binary_cross_entropy_with_logits(logits, occ[idx][:, qi])
        opt.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), args.clip)
        opt.step()
        sched.step()
        smoothed = loss.item() if smoothed is None else 0.98 * smoothed + 0.02 * loss.item()
        elapsed = spent + time.time() - t0
        if step % args.log_every == 0 or step == args.steps:
            rate = (time.time() - t0) / (step - start)
            print(f"step {step}/{args.steps} ({100.0 * step / args.steps:.1f}%) loss {smoothed:.4f} lr "
                  f"{sched.get_last_lr()[0]:.2e} {elapsed:.0f}s trained, about {rate * (args.steps - step):.0f}s left",
                  flush=True)
        if step % args.eval_every == 0:
            m = metrics(model, tuple(t[:args.eval_shapes] for t in test))
            print(f"step {step}: held-out ({args.eval_shapes} shapes) {json.dumps(m)}", flush=True)
        if step % args.checkpoint_every == 0:
            save_checkpoint(step, elapsed)
        if args.max_minutes > 0 and time.time() - t0 > 60.0 * args.max_minutes and step < args.steps:
            save_checkpoint(step, elapsed)
            print(f"stopped at step {step} after --max-minutes {args.max_minutes}: resume with --resume", flush=True)
            return
    save_checkpoint(step, spent + time.time() - t0)
    m = metrics(model, test)
    print("held-out", json.dumps(m), flush=True)
    save_model(model, args.out, {"source": "tools/train_ndf.py train-e2e", "latent_dim": args.latent,
                                 "encoder_hidden": args.encoder_hidden, "steps": args.steps, "batch": args.batch,
                                 "cloud_points": f"{args.points_min}..{args.points_max}", "queries": args.queries,
                                 "lr": args.lr, "seed": args.seed, "train": args.train, "test": args.test,
                                 "encoder_trunk": "trained end to end", "init": args.init or f"random (seed {args.seed})",
                                 "heldout_accuracy": f"{m['accuracy']:.4f}", "heldout_iou": f"{m['iou']:.4f}",
                                 "train_seconds": f"{spent + time.time() - t0:.0f}"})


def settings_of(args):
    """What a checkpoint must agree on to be resumed (not the time limit or the logging)."""
    return {k: getattr(args, k) for k in ("train", "latent", "encoder_hidden", "steps", "batch", "queries",
                                          "points_min", "points_max", "lr", "clip", "rescale_trunk", "train_trunk", "seed", "init")}


def evaluate(args):
    torch.set_num_threads(1)
    model, _ = load_model(args.model)
    print(json.dumps(metrics(model, load_data(args.test))))


JEMALLOC = "/usr/lib/x86_64-linux-gnu/libjemalloc.so.2"


def reexec_with_retained_memory():
    """An end-to-end step allocates kNN-edge tensors of ~60 MB, above glibc's largest mmap threshold (32 MB), so each
    is mapped and unmapped once per use; the page faults took 3x the arithmetic's time here (0.42 s against 1.35 s
    a step, 2 cores, Debian's torch 1.13). jemalloc told to keep its pages (Debian's libjemalloc2) avoids them; the
    script restarts itself under it when it is installed and not already loaded."""
    if os.path.exists(JEMALLOC) and JEMALLOC not in os.environ.get("LD_PRELOAD", ""):
        env = dict(os.environ, LD_PRELOAD=JEMALLOC, MALLOC_CONF="dirty_decay_ms:-1,muzzy_decay_ms:-1,retain:true")
        os.execve(sys.executable, [sys.executable] + sys.argv, env)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("check-oracle")
    c.add_argument("dir")
    t = sub.add_parser("train")
    t.add_argument("--train", required=True)
    t.add_argument("--test", required=True)
    t.add_argument("--out", required=True)
    t.add_argument("--latent", type=int, default=32)
    t.add_argument("--steps", type=int, default=4000)
    t.add_argument("--batch", type=int, default=16)
    t.add_argument("--queries", type=int, default=500)
    t.add_argument("--lr", type=float, default=3e-3)
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--log-every", type=int, default=50)
    t.add_argument("--features-cache", help="file for the frozen trunk's features of --train (reused if present)")
    t2 = sub.add_parser("train-e2e", help="every parameter trained, encoder included (resumable)")
    t2.add_argument("--train", required=True)
    t2.add_argument("--test", required=True)
    t2.add_argument("--out", required=True)
    t2.add_argument("--checkpoint", required=True, help="written every --checkpoint-every steps")
    t2.add_argument("--resume", action="store_true", help="continue from --checkpoint when it exists")
    t2.add_argument("--latent", type=int, default=64)
    t2.add_argument("--encoder-hidden", type=int, default=64)
    t2.add_argument("--steps", type=int, default=10000)
    t2.add_argument("--batch", type=int, default=8)
    t2.add_argument("--queries", type=int, default=500)
    t2.add_argument("--points-min", type=int, default=150)
    t2.add_argument("--points-max", type=int, default=500)
    t2.add_argument("--lr", type=float, default=1e-3)
    t2.add_argument("--clip", type=float, default=1.0)
    t2.add_argument("--train-trunk", type=int, default=1, help="0: only the head (actvn_c, fc_c, decoder) trains")
    t2.add_argument("--rescale-trunk", type=int, default=1, help="1: block_4 scaled at init so the trunk pools to O(1)")
    t2.add_argument("--seed", type=int, default=0)
    t2.add_argument("--init", default="", help="start from this model's weights (a new optimizer and schedule)")
    t2.add_argument("--log-every", type=int, default=50)
    t2.add_argument("--eval-every", type=int, default=1000)
    t2.add_argument("--eval-shapes", type=int, default=20)
    t2.add_argument("--checkpoint-every", type=int, default=250)
    t2.add_argument("--max-minutes", type=float, default=0.0, help="stop (resumable) after this much wall time")
    e = sub.add_parser("evaluate")
    e.add_argument("--model", required=True)
    e.add_argument("--test", required=True)
    args = ap.parse_args()
    if args.cmd == "train-e2e":
        reexec_with_retained_memory()
    {"check-oracle": check_oracle, "train": train, "train-e2e": train_end_to_end, "evaluate": evaluate}[args.cmd](args)


if __name__ == "__main__":
    main()
