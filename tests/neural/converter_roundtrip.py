#!/usr/bin/env python3
"""Round trip of tools/convert_ndf_checkpoint.py: safetensors state dict -> original-style .pth (nested under
'model_state_dict', 'module.' prefix) -> converter -> safetensors; every tensor must come back bit-identical,
with the same shape, in forward order. Also checks that a checkpoint missing a parameter is refused.
Usage: converter_roundtrip.py SOURCE_DIR WORK_DIR"""
import json, os, struct, subprocess, sys

src, work = sys.argv[1], sys.argv[2]
os.makedirs(work, exist_ok=True)
tool = os.path.join(src, "tools", "convert_ndf_checkpoint.py")
ref = os.path.join(src, "tests", "data", "ndf", "small_dense", "weights.safetensors")
pth, out = os.path.join(work, "roundtrip.pth"), os.path.join(work, "roundtrip.safetensors")
py = sys.executable

def load(path):
    b = open(path, "rb").read()
    n = struct.unpack("<Q", b[:8])[0]
    assert (8 + n) % 8 == 0, "header not padded to 8 bytes"
    h = json.loads(b[8:8 + n])
    d = b[8 + n:]
    return {k: (v["dtype"], v["shape"], d[v["data_offsets"][0]:v["data_offsets"][1]]) for k, v in h.items()
            if k != "__metadata__"}

subprocess.run([py, tool, "--make-test-checkpoint", ref, pth], check=True)
subprocess.run([py, tool, pth, out], check=True)
a, b = load(ref), load(out)
assert sorted(a) == sorted(b), f"names differ: {set(a) ^ set(b)}"
for k in a:
    assert a[k] == b[k], f"tensor {k} differs"
print(f"converter round trip: {len(a)} tensors bit-identical")

import torch
state = torch.load(pth, map_location="cpu")
del state["model_state_dict"]["module.decoder.block2.fc_0.bias"]
bad = os.path.join(work, "missing.pth")
torch.save(state, bad)
r = subprocess.run([py, tool, bad, os.path.join(work, "missing.safetensors")], capture_output=True, text=True)
assert r.returncode != 0 and "decoder.block2.fc_0.bias" in r.stderr, r.stderr
print("converter refuses a checkpoint with a missing parameter:", r.stderr.strip())
