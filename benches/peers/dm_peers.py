#!/usr/bin/env python3
"""DataMatrix reading by zxing-cpp on the scenes `cargo bench --bench vision` generates: recall of
the codes nothing covers (from each scene's ground truth) and time per image, to set beside
errand's own figures from the same run.

The peer is installed in a venv, never as a project dependency:
    python3 -m venv /tmp/peers && /tmp/peers/bin/pip install zxing-cpp pillow
    /tmp/peers/bin/python benches/peers/dm_peers.py target/vision-bench/scenes
Time is zxing-cpp's read_barcodes on an already decoded grey image (PNG decoding excluded, as
in errand's figure).
"""
import glob
import json
import os
import statistics
import sys
import time
from importlib.metadata import version

import numpy as np
import zxingcpp
from PIL import Image


def centre(q):
    return (sum(p[0] for p in q) / 4.0, sum(p[1] for p in q) / 4.0)


def main():
    d = sys.argv[1] if len(sys.argv) > 1 else "target/vision-bench/scenes"
    files = sorted(glob.glob(os.path.join(d, "scene_*.json")))
    if not files:
        sys.exit(f"no scenes in {d}: run `cargo bench --bench vision` first")
    visible = hit = total = 0
    times = []
    for f in files:
        doc = json.load(open(f))
        img = np.array(Image.open(os.path.join(d, doc["image"])).convert("L"))
        t0 = time.perf_counter()
        res = zxingcpp.read_barcodes(img, formats=zxingcpp.BarcodeFormat.DataMatrix, try_rotate=True, try_downscale=True)
        times.append((time.perf_counter() - t0) * 1000.0)
        total += len(res)
        found = []
        for r in res:
            p = r.position
            found.append(centre([(p.top_left.x, p.top_left.y), (p.top_right.x, p.top_right.y),
                                 (p.bottom_right.x, p.bottom_right.y), (p.bottom_left.x, p.bottom_left.y)]))
        for ti in doc["truth"]["instruments"]:
            if not ti["code_visible"]:
                continue
            visible += 1
            c = centre(ti["code"])
            if any(abs(x - c[0]) < 20 and abs(y - c[1]) < 20 for x, y in found):
                hit += 1
    print(f"zxing-cpp {version('zxing-cpp')} on {len(files)} scenes: recall {100.0 * hit / max(visible, 1):.2f}% "
          f"({hit} of {visible} visible codes), {total} codes in all, median {statistics.median(times):.1f} ms per image")
    # zxing's blackbox sets at four rotations, as the Rust bench reads them.
    root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "../../../shared/data/datamatrix/zxing-java")
    for s in ["datamatrix-1", "datamatrix-2", "datamatrix-3"]:
        imgs = sorted(p for p in glob.glob(os.path.join(root, s, "*"))
                      if p.rsplit(".", 1)[-1] in ("png", "jpg", "gif") and os.path.exists(p.rsplit(".", 1)[0] + ".txt"))
        ok = [0, 0, 0, 0]
        for p in imgs:
            text = open(p.rsplit(".", 1)[0] + ".txt", encoding="utf-8", errors="replace").read()
            img = Image.open(p).convert("L")
            for r in range(4):
                res = zxingcpp.read_barcodes(np.array(img.rotate(-90 * r, expand=True)), formats=zxingcpp.BarcodeFormat.DataMatrix)
                if any(x.text == text for x in res):
                    ok[r] += 1
        print(f"  zxing-cpp {s}: {ok} of {len(imgs)}")


if __name__ == "__main__":
    main()
