"""zxing-cpp's own DataMatrix samples, errand beside zxing-cpp in one run: which of each set's
text samples each reads with its exact text (PNG, JPEG and WebP), and the time each takes to
read an already decoded picture.

    python3 -m venv /tmp/peers && /tmp/peers/bin/pip install zxing-cpp pillow
    cargo build --release
    /tmp/peers/bin/python benches/peers/dm_zxing_cpp.py target/release/errand [DATA_DIR]

DATA_DIR defaults to ../shared/data/datamatrix/zxing-cpp (sets datamatrix-1, -4 and -5; each
`NAME.<picture>` beside `NAME.txt`). errand reads each picture with `errand barcodes` (any
picture: light codes on dark too, as zxing-cpp does) and says how long its reading took
(decoding the file excluded); zxing-cpp reads with `read_barcodes` (DataMatrix, its defaults:
try_rotate, try_downscale, try_invert, text mode Plain so that GS1 and control characters come
as the symbol holds them, as the .txt files do).
"""

import glob
import json
import os
import re
import statistics
import subprocess
import sys
import time
from importlib.metadata import version

import zxingcpp
from PIL import Image

PICTURES = (".png", ".jpg", ".jpeg", ".gif", ".webp")


def errand_reads(errand, path):
    """The texts errand reads (from `--json`, exact) and how long its reading took (the
    summary line of a plain run)."""
    p = subprocess.run([errand, "barcodes", "--json", path], capture_output=True)
    texts = [c["text"] for c in json.loads(p.stdout)["codes"]] if p.returncode == 0 else []
    q = subprocess.run([errand, "barcodes", path], capture_output=True)
    m = re.search(r"in ([0-9.]+) ms", q.stderr.decode("utf-8", "replace"))
    return texts, float(m.group(1)) if m else float("nan")


def main():
    errand = sys.argv[1] if len(sys.argv) > 1 else "target/release/errand"
    root = sys.argv[2] if len(sys.argv) > 2 else "../shared/data/datamatrix/zxing-cpp"
    print(f"zxing-cpp {version('zxing-cpp')}; errand {errand}")
    print(f"{'set':14} {'samples':>7} {'zxing-cpp':>9} {'errand':>6}  {'zxing ms':>8} {'errand ms':>9}")
    differ = []
    for d in sorted(glob.glob(os.path.join(root, "datamatrix-*"))):
        set_name = os.path.basename(d)
        n = zx = er = 0
        zx_ms, er_ms = [], []
        for f in sorted(glob.glob(os.path.join(d, "*"))):
            base, ext = os.path.splitext(f)
            if ext.lower() not in PICTURES or not os.path.exists(base + ".txt"):
                continue
            want = open(base + ".txt", encoding="utf-8", errors="replace").read()
            n += 1
            img = Image.open(f)
            img.load()
            t0 = time.perf_counter()
            found = zxingcpp.read_barcodes(
                img, formats=zxingcpp.BarcodeFormat.DataMatrix, text_mode=zxingcpp.TextMode.Plain
            )
            zx_ms.append((time.perf_counter() - t0) * 1000)
            z_ok = any(r.text == want for r in found)
            texts, ms = errand_reads(errand, f)
            er_ms.append(ms)
            e_ok = want in texts
            zx += z_ok
            er += e_ok
            if z_ok != e_ok:
                differ.append(f"{set_name}/{os.path.basename(f)}: zxing-cpp {'reads' if z_ok else 'misses'}, errand {'reads' if e_ok else 'misses'}")
        print(
            f"{set_name:14} {n:7} {zx:9} {er:6}  {statistics.median(zx_ms):8.2f} {statistics.median(er_ms):9.2f}"
        )
    for line in differ:
        print("  " + line)


if __name__ == "__main__":
    main()
