"""OpenCV's HoughCircles on the pictures `cargo bench --bench circles` wrote, scored as errand is.

    python3 -m venv /tmp/peers && /tmp/peers/bin/pip install opencv-python-headless numpy
    /tmp/peers/bin/python benches/peers/circles_peers.py target/circles-bench [--alt] [--repeat=K]

For each size, OpenCV's parameters (HOUGH_GRADIENT: Canny's high threshold `param1`, the
accumulator threshold `param2`, a 5x5 Gaussian blur first or not; HOUGH_GRADIENT_ALT: `param2`
the circle quality) are tuned for the best F1 on the first 6 pictures, then every picture is
scored with them: a detection is a ring's when its centre is within 1.5 px and its radius within
max(2 px, 8 %) of the ring's outer or inner radius; rings with under 60 % of their edge in view
are not required. OpenCV's pixel centres are at integers, errand's at +0.5: shifted. The radius
range is bounded as for errand; minDist is errand's min_distance (6 px).
"""

import glob
import json
import math
import os
import sys
import time

import cv2
import numpy as np

cv2.setNumThreads(os.cpu_count() or 1)

# Each picture's time is the best of this many runs (`--repeat K`), as the errand bench does.
REPEAT = next((int(a.split("=")[1]) for a in sys.argv if a.startswith("--repeat=")), 5)


def load(d):
    out = []
    for png in sorted(glob.glob(os.path.join(d, "*.png"))):
        truth = json.load(open(png[:-4] + ".json"))
        img = cv2.imread(png, cv2.IMREAD_GRAYSCALE)
        out.append((img, truth))
    return out


def score(found, truth):
    rings = truth["rings"]
    used = [False] * len(rings)
    need = sum(1 for t in rings if t["visible"] >= 0.6)
    found_n = correct = 0
    errs = []

    def fits(r, t):
        return t > 0 and abs(r - t) <= max(2.0, 0.08 * t)

    for (x, y, r) in found:
        best = None
        for i, t in enumerate(rings):
            d = math.hypot(x - t["x"], y - t["y"])
            if used[i] or d > 1.5 or not (fits(r, t["r"]) or fits(r, t["inner_r"])):
                continue
            if best is None or d < best[0]:
                best = (d, i)
        if best:
            used[best[1]] = True
            correct += 1
            if rings[best[1]]["visible"] >= 0.6:
                found_n += 1
            errs.append(best[0])
    return need, found_n, len(found), correct, errs


def run(img, method, p1, p2, blur, min_r, max_r):
    if blur:
        img = cv2.GaussianBlur(img, (5, 5), 1.0)
    c = cv2.HoughCircles(img, method, dp=1 if method == cv2.HOUGH_GRADIENT else 1.5,
                         minDist=6, param1=p1, param2=p2,
                         minRadius=int(math.floor(min_r)), maxRadius=int(math.ceil(max_r)))
    if c is None:
        return []
    return [(float(x) + 0.5, float(y) + 0.5, float(r)) for x, y, r in c[0]]


def evaluate(pics, method, p1, p2, blur, min_r, max_r, repeat=1):
    tot = [0, 0, 0, 0]
    errs, times = [], []
    for img, truth in pics:
        best = math.inf
        for _ in range(repeat):
            t0 = time.perf_counter()
            found = run(img, method, p1, p2, blur, min_r, max_r)
            best = min(best, (time.perf_counter() - t0) * 1e3)
        times.append(best)
        need, f, n, c, e = score(found, truth)
        tot[0] += need
        tot[1] += f
        tot[2] += n
        tot[3] += c
        errs += e
    recall = tot[1] / max(1, tot[0])
    precision = tot[3] / tot[2] if tot[2] else 1.0
    return recall, precision, tot, errs, times


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    root = args[0] if args else "target/circles-bench"
    for name in sorted(os.listdir(root), reverse=True):
        pics = load(os.path.join(root, name))
        if not pics:
            continue
        scene = pics[0][1]["scene"]
        min_r, max_r = scene["min_r"], scene["max_r"]
        methods = [
            ("HOUGH_GRADIENT", cv2.HOUGH_GRADIENT,
             [(p1, p2, b) for p1 in (100, 150) for p2 in (15, 20, 30) for b in (False, True)]),
            ("HOUGH_GRADIENT_ALT", cv2.HOUGH_GRADIENT_ALT,
             [(p1, p2, b) for p1 in (150, 300) for p2 in (0.6, 0.8) for b in (False, True)]),
        ]
        if "--alt" not in sys.argv:
            methods = methods[:1]
        for label, method, grid in methods:
            best = None
            for p1, p2, b in grid:
                r, p, _, _, _ = evaluate(pics[:6], method, p1, p2, b, min_r, max_r)
                f1 = 2 * r * p / (r + p) if r + p > 0 else 0
                if best is None or f1 > best[0]:
                    best = (f1, p1, p2, b)
            _, p1, p2, b = best
            evaluate(pics[:2], method, p1, p2, b, min_r, max_r)  # warm up
            r, p, tot, errs, times = evaluate(pics, method, p1, p2, b, min_r, max_r, repeat=REPEAT)
            errs.sort()
            times.sort()
            print(
                f"OpenCV {cv2.__version__} {label} {name} (r {min_r}-{max_r}, {len(pics)} pictures, {tot[0]} rings; "
                f"param1={p1} param2={p2} blur={b}): recall {100 * r:.1f} % ({tot[1]}/{tot[0]}), "
                f"precision {100 * p:.1f} % ({tot[3]}/{tot[2]}), centre error median "
                f"{errs[len(errs) // 2] if errs else float('nan'):.2f} px, time (best of {REPEAT}) median {times[len(times) // 2]:.1f} ms "
                f"p90 {times[len(times) * 9 // 10]:.1f} ms"
            )


if __name__ == "__main__":
    main()
