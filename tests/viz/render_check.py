#!/usr/bin/env python3
"""Renders the sample plan page in headless Chromium and checks the screenshot (standard library only).

  render_check.py CHROMIUM WRITE_SAMPLE_PAGE WORKDIR

Passes when the page draws: more than 1% of the pixels differ from the white background and each path colour
(motion blue, skill green) shows up. As a negative control, a copy of the page whose script throws before its
first frame must come out blank (the page stays hidden until the script has drawn), so a JavaScript error in the
renderer fails this check.
"""
import os
import struct
import subprocess
import sys
import zlib


def decode_png(path):
    """(width, height, rows of (r, g, b) tuples) of an 8-bit, non-interlaced RGB or RGBA PNG."""
    with open(path, "rb") as f:
        data = f.read()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError(f"{path}: not a PNG file")
    pos, idat, header = 8, b"", None
    while pos < len(data):
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + length]
        pos += 12 + length
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat += body
        elif kind == b"IEND":
            break
    width, height, depth, colour, _, _, interlace = header
    if depth != 8 or colour not in (2, 6) or interlace != 0:
        raise ValueError(f"{path}: unsupported PNG (depth {depth}, colour type {colour}, interlace {interlace})")
    bpp = 3 if colour == 2 else 4
    raw = zlib.decompress(idat)
    stride = width * bpp
    rows, prev = [], bytearray(stride)
    for y in range(height):
        filt = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b = prev[i]
            c = prev[i - bpp] if i >= bpp else 0
            if filt == 1:
                line[i] = (line[i] + a) & 255
            elif filt == 2:
                line[i] = (line[i] + b) & 255
            elif filt == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif filt == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
            elif filt != 0:
                raise ValueError(f"{path}: bad filter {filt}")
        rows.append([tuple(line[x * bpp:x * bpp + 3]) for x in range(width)])
        prev = line
    return width, height, rows


def screenshot(chromium, page, png, profile):
    if os.path.exists(png):
        os.remove(png)
    cmd = [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars", "--no-first-run",
           "--user-data-dir=" + profile, "--window-size=800,600", "--screenshot=" + png, "file://" + page]
    # Chromium is not built with our sanitizers; keep the ASan build's options away from it.
    env = {k: v for k, v in os.environ.items() if not k.endswith("SAN_OPTIONS")}
    subprocess.run(cmd, check=False, timeout=90, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    if not os.path.exists(png):
        raise RuntimeError("chromium wrote no screenshot: " + " ".join(cmd))
    return decode_png(png)


def measure(rows):
    total = non_white = 0
    near = {"motion #1f77b4": (0x1F, 0x77, 0xB4), "skill #2ca02c": (0x2C, 0xA0, 0x2C)}
    hits = dict.fromkeys(near, 0)
    for row in rows:
        for px in row:
            total += 1
            if max(abs(px[0] - 255), abs(px[1] - 255), abs(px[2] - 255)) > 8:
                non_white += 1
                for name, ref in near.items():
                    if max(abs(px[0] - ref[0]), abs(px[1] - ref[1]), abs(px[2] - ref[2])) <= 40:
                        hits[name] += 1
    return non_white / total, hits


def main():
    chromium, writer, work = sys.argv[1:4]
    os.makedirs(work, exist_ok=True)
    failures = []
    for broken in (False, True):
        tag = "broken" if broken else "page"
        page = os.path.abspath(os.path.join(work, f"sample_{tag}.html"))
        subprocess.run([writer, page] + (["--break-script"] if broken else []), check=True, timeout=60)
        width, height, rows = screenshot(chromium, page, os.path.join(work, f"sample_{tag}.png"),
                                         os.path.join(work, f"profile_{tag}"))
        fraction, hits = measure(rows)
        print(f"{tag}: {width}x{height}, {100 * fraction:.2f}% non-background pixels, path colour pixels {hits}")
        if not broken:
            if fraction <= 0.01:
                failures.append(f"the page rendered {100 * fraction:.2f}% non-background pixels (need > 1%)")
            for name, n in hits.items():
                if n < 20:
                    failures.append(f"the {name} path is missing from the screenshot ({n} pixels)")
        elif fraction > 0.001:
            failures.append(f"a page whose script throws still showed {100 * fraction:.2f}% non-background pixels: "
                            "the check could not detect a JavaScript error")
    for f in failures:
        print("FAIL:", f)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
