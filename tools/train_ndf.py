#!/usr/bin/env python3
"""Trains our own NDF occupancy network (VNNOccNet, pointnet encoder) on the procedural mug data of
world/tools/make_ndf_dataset, on CPU with one thread, and writes it as safetensors with the original parameter names.

    nice -n 19 /usr/bin/python3 tools/train_ndf.py train  --train train.safetensors --test test.safetensors \
        --out data/models/ndf_mug_small.safetensors [--latent 32 --steps 4000 --batch 16 --seed 0]
    /usr/bin/python3 tools/train_ndf.py check-oracle tests/data/ndf/small_dense   # this model == the oracle's
    /usr/bin/python3 tools/train_ndf.py evaluate --model M.safetensors --test test.safetensors

The network is the one of ../shared/reference/ndf-oracle/*/MANIFEST.md, written here from that description
(VN layers on [B, C, 3, N] tensors; encoder hidden width 128; decoder hidden = latent = Z; input scaling 10), so
that nodtamp's C++ NdfField reads the result unchanged. Preprocessing as at inference: cloud AND queries minus the
cloud mean. Loss: binary cross-entropy on the occupancy (the descriptor is a by-product, as in the original).
Dependencies: torch and numpy only (safetensors read/written by hand).
"""
import argparse
import json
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
        return torch.einsum("oc,bc...->bo...", self.map_to_feat.weight, x)


def vn_leaky(x, d):
    """alpha x + (1 - alpha)(m x + (1 - m)(x - <x, d>/(<d, d> + eps) d)), m = [<x, d> >= 0] (no gradient)."""
    dot = (x * d).sum(2, keepdim=True)
    mask = (dot >= 0).float()
    dd = (d * d).sum(2, keepdim=True)
    return SLOPE * x + (1 - SLOPE) * (mask * x + (1 - mask) * (x - (dot / (dd + EPS)) * d))


class VNLeakyReLU(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.map_to_dir = nn.Linear(c, c, bias=False)

    def forward(self, x):
        return vn_leaky(x, torch.einsum("oc,bc...->bo...", self.map_to_dir.weight, x))


class VNLinearLeakyReLU(nn.Module):
    def __init__(self, cin, cout):
        super().__init__()
        self.map_to_feat = nn.Linear(cin, cout, bias=False)
        self.map_to_dir = nn.Linear(cin, cout, bias=False)

    def forward(self, x):
        p = torch.einsum("oc,bc...->bo...", self.map_to_feat.weight, x)
        d = torch.einsum("oc,bc...->bo...", self.map_to_dir.weight, x)
        return vn_leaky(p, d)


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
    def __init__(self, z, hidden=128):
        super().__init__()
        self.conv_pos = VNLinearLeakyReLU(3, 128)
        self.fc_pos = VNLinear(128, 2 * hidden)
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
    def __init__(self, z):
        super().__init__()
        self.encoder = Encoder(z)
        self.decoder = Decoder(z)

    def forward(self, cloud, queries):  # centred, unscaled
        return self.decoder(SCALE * queries, self.encoder(SCALE * cloud))


def centred(points, queries):
    c = points.mean(1, keepdim=True)
    return points - c, queries - c


def load_model(path):
    tensors, meta = read_safetensors(path)
    z = tensors["encoder.fc_c.map_to_feat.weight"].shape[0]
    model = VNNOccNet(z)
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
    the decoder are trained on the trunk's pooled features, precomputed once per shape. End-to-end training costs
    ~3 s per shape and step on this machine (the 128-channel VN layer on every kNN edge), a frozen trunk ~0 s.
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
    gain = 1.0 / float(feats.norm(dim=2).mean())
    with torch.no_grad():
        model.encoder.block_4.shortcut.map_to_feat.weight.mul_(gain)
        model.encoder.block_4.fc_1.map_to_feat.weight.mul_(gain)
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


def evaluate(args):
    torch.set_num_threads(1)
    model, _ = load_model(args.model)
    print(json.dumps(metrics(model, load_data(args.test))))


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
    e = sub.add_parser("evaluate")
    e.add_argument("--model", required=True)
    e.add_argument("--test", required=True)
    args = ap.parse_args()
    {"check-oracle": check_oracle, "train": train, "evaluate": evaluate}[args.cmd](args)


if __name__ == "__main__":
    main()
