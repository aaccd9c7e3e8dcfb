#!/usr/bin/env python3
"""Convert an original Neural Descriptor Fields checkpoint (PyTorch state dict of ndf_robot's VNNOccNet with the
pointnet encoder) into the safetensors file that nodtamp::descriptor::neural::NdfField::load reads.

    python3 tools/convert_ndf_checkpoint.py multi_category_weights.pth ndf_mug.safetensors

The state dict may be the file's top level or nested under 'model_state_dict', 'state_dict' or 'model'; a
'module.' prefix (DataParallel) is stripped. Exactly the 55 parameters of the architecture are written, as F32,
in forward order, with their original names; a missing parameter, a non-floating tensor or a shape that does
not fit the widths read from the file is an error. Keys outside 'encoder.'/'decoder.' (optimizer state, epoch
counters) are ignored and listed.

Also:  --make-test-checkpoint IN.safetensors OUT.pth  writes a .pth (nested under 'model_state_dict', with a
'module.' prefix and an extra key) from a safetensors state dict: the round-trip test of this converter.
"""
import argparse
import json
import struct
import sys

import torch

ENCODER_BLOCKS = 5
DECODER_BLOCKS = 5


def parameter_names():
    names = ["encoder.conv_pos.map_to_feat.weight", "encoder.conv_pos.map_to_dir.weight",
             "encoder.fc_pos.map_to_feat.weight"]
    for b in range(ENCODER_BLOCKS):
        for n in ("actvn_0.map_to_dir.weight", "fc_0.map_to_feat.weight", "actvn_1.map_to_dir.weight",
                  "fc_1.map_to_feat.weight", "shortcut.map_to_feat.weight"):
            names.append(f"encoder.block_{b}.{n}")
    names += ["encoder.actvn_c.map_to_dir.weight", "encoder.fc_c.map_to_feat.weight",
              "decoder.z_in.map_to_feat.weight", "decoder.fc_in.weight", "decoder.fc_in.bias"]
    for b in range(DECODER_BLOCKS):
        for n in ("fc_0.weight", "fc_0.bias", "fc_1.weight", "fc_1.bias"):
            names.append(f"decoder.block{b}.{n}")
    return names + ["decoder.fc_out.weight", "decoder.fc_out.bias"]


def expected_shapes(c, z, h):
    shapes = {"encoder.conv_pos.map_to_feat.weight": [c, 3], "encoder.conv_pos.map_to_dir.weight": [c, 3],
              "encoder.fc_pos.map_to_feat.weight": [2 * c, c]}
    for b in range(ENCODER_BLOCKS):
        p = f"encoder.block_{b}."
        shapes.update({p + "actvn_0.map_to_dir.weight": [2 * c, 2 * c], p + "fc_0.map_to_feat.weight": [c, 2 * c],
                       p + "actvn_1.map_to_dir.weight": [c, c], p + "fc_1.map_to_feat.weight": [c, c],
                       p + "shortcut.map_to_feat.weight": [c, 2 * c]})
    shapes.update({"encoder.actvn_c.map_to_dir.weight": [c, c], "encoder.fc_c.map_to_feat.weight": [z, c],
                   "decoder.z_in.map_to_feat.weight": [z, z], "decoder.fc_in.weight": [h, 1 + 2 * z],
                   "decoder.fc_in.bias": [h]})
    for b in range(DECODER_BLOCKS):
        p = f"decoder.block{b}."
        shapes.update({p + "fc_0.weight": [h, h], p + "fc_0.bias": [h], p + "fc_1.weight": [h, h],
                       p + "fc_1.bias": [h]})
    shapes.update({"decoder.fc_out.weight": [1, h], "decoder.fc_out.bias": [1]})
    return shapes


def extract_state_dict(obj):
    for key in ("model_state_dict", "state_dict", "model"):
        if isinstance(obj, dict) and key in obj and isinstance(obj[key], dict):
            obj = obj[key]
            break
    if not isinstance(obj, dict):
        raise SystemExit("error: the checkpoint holds no state dict (a dict of tensors)")
    out = {}
    for key, value in obj.items():
        name = key[len("module."):] if key.startswith("module.") else key
        out[name] = value
    return out


def write_safetensors(path, tensors, metadata):
    """tensors: list of (name, float32 contiguous tensor). Header padded with spaces to 8 bytes."""
    header = {"__metadata__": metadata} if metadata else {}
    offset = 0
    blobs = []
    for name, t in tensors:
        data = t.numpy().astype("<f4", copy=False).tobytes()
        header[name] = {"dtype": "F32", "shape": list(t.shape), "data_offsets": [offset, offset + len(data)]}
        offset += len(data)
        blobs.append(data)
    text = json.dumps(header, separators=(",", ":")).encode("utf-8")
    text += b" " * ((8 - (8 + len(text)) % 8) % 8)
    with open(path, "wb") as f:
        f.write(struct.pack("<Q", len(text)))
        f.write(text)
        for blob in blobs:
            f.write(blob)


def read_safetensors(path):
    with open(path, "rb") as f:
        raw = f.read()
    n = struct.unpack("<Q", raw[:8])[0]
    header = json.loads(raw[8:8 + n])
    data = raw[8 + n:]
    out = {}
    for name, entry in header.items():
        if name == "__metadata__":
            continue
        if entry["dtype"] != "F32":
            raise SystemExit(f"error: {name}: only F32 is supported here, found {entry['dtype']}")
        b, e = entry["data_offsets"]
        out[name] = torch.frombuffer(bytearray(data[b:e]), dtype=torch.float32).reshape(entry["shape"]).clone()
    return out


def convert(src, dst):
    try:
        obj = torch.load(src, map_location="cpu", weights_only=True)
    except TypeError:  # torch without weights_only
        obj = torch.load(src, map_location="cpu")
    state = extract_state_dict(obj)
    names = parameter_names()
    missing = [n for n in names if n not in state]
    if missing:
        raise SystemExit(f"error: {src}: missing parameters (not an NDF pointnet VNNOccNet?): {missing[:5]}"
                         + (" ..." if len(missing) > 5 else ""))
    ignored = [k for k in state if k not in set(names)]
    unexpected = [k for k in ignored if k.startswith(("encoder.", "decoder."))]
    if unexpected:
        raise SystemExit(f"error: {src}: unexpected network parameters {unexpected[:5]} "
                         "(a dgcnn encoder or another decoder? only model_type='pointnet' is supported)")
    c = state["encoder.conv_pos.map_to_feat.weight"].shape[0]
    z = state["encoder.fc_c.map_to_feat.weight"].shape[0]
    h = state["decoder.fc_in.weight"].shape[0]
    shapes = expected_shapes(c, z, h)
    tensors = []
    for n in names:
        t = state[n]
        if not torch.is_tensor(t) or not t.is_floating_point():
            raise SystemExit(f"error: {n} is not a floating-point tensor")
        if list(t.shape) != shapes[n]:
            raise SystemExit(f"error: {n} has shape {list(t.shape)}, expected {shapes[n]} "
                             f"(widths C={c}, Z={z}, H={h})")
        tensors.append((n, t.detach().to(torch.float32).contiguous()))
    write_safetensors(dst, tensors, {"source": str(src), "converted_by": "tools/convert_ndf_checkpoint.py",
                                     "widths": f"C={c} Z={z} H={h}"})
    if ignored:
        print(f"ignored non-network keys: {ignored}", file=sys.stderr)
    print(f"wrote {dst}: {len(tensors)} tensors, encoder hidden {c}, latent {z}, decoder hidden {h}, "
          f"descriptor dim {1 + 2 * z + 6 * h}")


def make_test_checkpoint(src, dst):
    tensors = read_safetensors(src)
    state = {"module." + k: v for k, v in tensors.items()}
    torch.save({"model_state_dict": state, "epoch": 7}, dst)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("input")
    parser.add_argument("output")
    parser.add_argument("--make-test-checkpoint", action="store_true",
                        help="input is a safetensors state dict, output a .pth for the round-trip test")
    args = parser.parse_args()
    if args.make_test_checkpoint:
        make_test_checkpoint(args.input, args.output)
    else:
        convert(args.input, args.output)


if __name__ == "__main__":
    main()
