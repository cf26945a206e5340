"""DataMatrix codes as cameras see them, errand beside zxing-cpp: one-pixel modules, perspective,
mirrored, inverted, low contrast, four codes touching in a 2x2 block, codes touching the
picture's edge (no quiet zone on that side) and codes one module past it, each at 0/90/180/270
degrees, with sensor noise; and what each reader makes of them (exact text, false reads).

    python3 -m venv /tmp/peers && /tmp/peers/bin/pip install zxing-cpp pillow numpy
    cargo build --release
    /tmp/peers/bin/python benches/peers/dm_hard.py target/release/errand OUT_DIR

The pictures are made here from codes zxing-cpp encodes (so the encoder is neither reader's own),
written as PNG into OUT_DIR with the texts each holds; errand reads them with `errand barcodes
--json`, zxing-cpp with `read_barcodes` (DataMatrix only, its defaults: try_rotate,
try_downscale, try_invert).
"""

import json
import random
import subprocess
import sys
from pathlib import Path

import numpy as np
import zxingcpp
from PIL import Image, ImageFilter


class Rng:
    """One seeded source for the texts (`randrange`) and the noise (`normal`)."""

    def __init__(self, seed):
        self.py = random.Random(seed)
        self.np = np.random.default_rng(seed)

    def randrange(self, n):
        return self.py.randrange(n)

    def normal(self, mu, sigma, shape):
        return self.np.normal(mu, sigma, shape)


def code(text, module):
    img = zxingcpp.create_barcode(text, zxingcpp.BarcodeFormat.DataMatrix).to_image(
        scale=1, add_quiet_zones=True
    )
    a = np.array(img, dtype=np.uint8)
    return Image.fromarray(a).resize(
        (a.shape[1] * module, a.shape[0] * module), Image.NEAREST
    )


def on_canvas(tile, size=(480, 360), at=None, grey=200):
    c = Image.new("L", size, grey)
    x, y = at or ((size[0] - tile.width) // 2, (size[1] - tile.height) // 2)
    c.paste(tile, (x, y))
    return c


def noisy(img, rng, sigma=3.0, blur=0.6):
    if blur > 0:
        img = img.filter(ImageFilter.GaussianBlur(blur))
    a = np.asarray(img, dtype=np.float32)
    a = a + rng.normal(0.0, sigma, a.shape)
    return Image.fromarray(np.clip(a + 0.5, 0, 255).astype(np.uint8))


def perspective(img, k):
    # The top edge shrunk by k on each side: a code seen from below at a slant.
    w, h = img.size
    src = [(0, 0), (w, 0), (w, h), (0, h)]
    dst = [(k * w, 0), (w - k * w, 0), (w, h), (0, h)]
    coeffs = find_coeffs(dst, src)
    return img.transform((w, h), Image.PERSPECTIVE, coeffs, Image.BILINEAR, fillcolor=200)


def find_coeffs(pa, pb):
    m = []
    for p1, p2 in zip(pa, pb):
        m.append([p1[0], p1[1], 1, 0, 0, 0, -p2[0] * p1[0], -p2[0] * p1[1]])
        m.append([0, 0, 0, p1[0], p1[1], 1, -p2[1] * p1[0], -p2[1] * p1[1]])
    a = np.array(m, dtype=np.float64)
    b = np.array(pb, dtype=np.float64).reshape(8)
    return np.linalg.solve(a, b).tolist()


def cases(rng):
    """(name, image, texts) for every kind, before rotation."""
    out = []
    for i in range(6):
        t = f"ONEPX-{i:02d}-{rng.randrange(10**6):06d}"
        out.append(("one-pixel modules", noisy(on_canvas(code(t, 1)), rng, 2.0, 0.0), [t]))
    for i in range(6):
        t = f"1.5PX-{i:02d}-{rng.randrange(10**6):06d}"
        c = code(t, 3)
        c = c.resize((c.width // 2, c.height // 2), Image.BILINEAR)
        out.append(("1.5-pixel modules", noisy(on_canvas(c), rng, 2.0, 0.0), [t]))
    for i, k in enumerate([0.15, 0.2, 0.25, 0.3, 0.35, 0.4]):
        t = f"PERSP-{i:02d}-{rng.randrange(10**6):06d}"
        c = on_canvas(code(t, 6), size=(360, 360))
        out.append(("perspective", noisy(perspective(c, k), rng), [t]))
    for i in range(6):
        t = f"MIRROR-{i:02d}-{rng.randrange(10**6):06d}"
        c = on_canvas(code(t, 4)).transpose(Image.FLIP_LEFT_RIGHT)
        out.append(("mirrored", noisy(c, rng), [t]))
    for i in range(6):
        t = f"INVERT-{i:02d}-{rng.randrange(10**6):06d}"
        c = Image.eval(on_canvas(code(t, 4), grey=255), lambda v: 255 - v)
        out.append(("inverted", noisy(c, rng), [t]))
    for i in range(6):
        t = f"LOW-{i:02d}-{rng.randrange(10**6):06d}"
        c = Image.eval(on_canvas(code(t, 4), grey=255), lambda v: 110 + v * 40 // 255)
        out.append(("low contrast", noisy(c, rng, 2.0), [t]))
    for i in range(6):
        texts = [f"BLOCK{i}-{j}-{rng.randrange(10**4):04d}" for j in range(4)]
        tiles = [code(t, 4) for t in texts]
        # Each code's own quiet zone is its only border: they touch, side by side and above.
        w = max(t.width for t in tiles)
        h = max(t.height for t in tiles)
        block = Image.new("L", (2 * w, 2 * h), 255)
        for j, tile in enumerate(tiles):
            block.paste(tile, ((j % 2) * w, (j // 2) * h))
        out.append(("2x2 block", noisy(on_canvas(block, grey=255), rng), texts))
    for outside, kind in ((0, "touching the edge"), (1, "1 module outside")):
        for i in range(6):
            t = f"EDGE{outside}-{i:02d}-{rng.randrange(10**6):06d}"
            out.append((kind, noisy(at_edge(code(t, 4), i % 4, outside * 4), rng, 2.0), [t]))
    return out


def at_edge(tile, side, past, size=(400, 300)):
    """`tile` on a canvas with its symbol (not its quiet zone) `past` pixels beyond edge `side`
    (0 left, 1 top, 2 right, 3 bottom)."""
    a = np.asarray(tile)
    ys, xs = np.where(a < 128)
    w, h = size
    at = [
        (-xs.min() - past, (h - tile.height) // 2),
        ((w - tile.width) // 2, -ys.min() - past),
        (w - 1 - xs.max() + past, (h - tile.height) // 2),
        ((w - tile.width) // 2, h - 1 - ys.max() + past),
    ][side]
    c = Image.new("L", size, 200)
    c.paste(tile, at)
    return c


def main():
    errand, out = sys.argv[1], Path(sys.argv[2])
    out.mkdir(parents=True, exist_ok=True)
    rng = Rng(19)
    table = {}
    files = []
    for n, (kind, img, texts) in enumerate(cases(rng)):
        for rot in (0, 90, 180, 270):
            p = out / f"{n:03d}_{rot}.png"
            img.rotate(rot, expand=True).save(p)
            files.append((kind, rot, p, texts))
    for kind, rot, p, texts in files:
        row = table.setdefault(kind, {"codes": 0, "errand": 0, "zxing": 0, "errand_false": 0, "zxing_false": 0, "pictures": 0})
        row["codes"] += len(texts)
        row["pictures"] += 1
        r = subprocess.run([errand, "barcodes", str(p), "--json"], capture_output=True, text=True)
        got = [c["text"] for c in json.loads(r.stdout)["codes"]] if r.returncode == 0 else []
        row["errand"] += sum(t in got for t in texts)
        row["errand_false"] += sum(g not in texts for g in got)
        a = np.asarray(Image.open(p).convert("L"))
        z = zxingcpp.read_barcodes(a, formats=zxingcpp.BarcodeFormat.DataMatrix)
        zt = [b.text for b in z]
        row["zxing"] += sum(t in zt for t in texts)
        row["zxing_false"] += sum(g not in texts for g in zt)
    print(f"{'kind':<20} {'codes':>5} {'errand':>7} {'zxing-cpp':>9} {'false e/z':>9}")
    tot = [0, 0, 0]
    for kind, row in table.items():
        print(f"{kind:<20} {row['codes']:>5} {row['errand']:>7} {row['zxing']:>9} {row['errand_false']:>4}/{row['zxing_false']}")
        tot[0] += row["codes"]
        tot[1] += row["errand"]
        tot[2] += row["zxing"]
    print(f"{'all':<20} {tot[0]:>5} {tot[1]:>7} {tot[2]:>9}")


if __name__ == "__main__":
    main()
