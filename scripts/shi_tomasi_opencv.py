#!/usr/bin/env python3
"""Makes the Shi-Tomasi fixtures of tests/shi_tomasi.rs: draws a few test images and writes
OpenCV's goodFeaturesToTrack corners for each, so the Rust detector can be checked against it.

Usage (from the repository root):
    python3 -m venv .venv && .venv/bin/pip install opencv-python-headless numpy
    .venv/bin/python scripts/shi_tomasi_opencv.py [tests/fixtures/shi_tomasi]

Writes into the folder:
    <name>.png        the image (8-bit grey, or RGB for the arm, whose links are segmented by
                      exact colour as listed in arm_links.ron)
    <name>.csv        OpenCV's corners, strongest first: header `link,x,y` (link = -1 for grey
                      images, else the link index)
    params.csv        name,max_corners,quality_level,min_distance,block_size per image
    VERSION           the OpenCV and numpy versions used
Deterministic: fixed seeds, no antialiasing.
"""
import math
import os
import sys

import cv2
import numpy as np

OUT = sys.argv[1] if len(sys.argv) > 1 else "tests/fixtures/shi_tomasi"

LINKS = [("link1", (230, 60, 40)), ("link2", (40, 200, 60)), ("link3", (60, 90, 230))]


def polygons():
    img = np.zeros((120, 160), np.uint8)
    cv2.fillPoly(img, [np.array([[10, 10], [60, 15], [45, 60], [15, 50]], np.int32)], 255)
    cv2.fillPoly(img, [np.array([[80, 20], [140, 30], [110, 90]], np.int32)], 255)
    cv2.rectangle(img, (20, 75), (70, 105), 255, -1)
    cv2.fillPoly(img, [np.array([[100, 100], [125, 95], [150, 110], [130, 115], [105, 112]], np.int32)], 255)
    return img


def grey_shapes():
    img = np.full((100, 100), 40, np.uint8)
    cv2.rectangle(img, (10, 10), (45, 40), 200, -1)
    cv2.rectangle(img, (30, 25), (60, 70), 120, -1)
    cv2.fillPoly(img, [np.array([[65, 15], [95, 20], [80, 55]], np.int32)], 250)
    cv2.circle(img, (75, 80), 12, 90, -1)
    cv2.line(img, (5, 90), (50, 60), 230, 2)
    return img


def noisy_blocks():
    rng = np.random.default_rng(5)
    small = rng.integers(0, 256, (12, 12), dtype=np.uint8)
    img = cv2.resize(small, (96, 96), interpolation=cv2.INTER_NEAREST)
    return img


def arm(theta, size=100):
    """A planar 3-link arm, base at the centre, links as filled rotated rectangles."""
    img = np.zeros((size, size, 3), np.uint8)
    x, y = size / 2.0, size / 2.0
    lengths, widths = [28, 22, 16], [8, 6, 4]
    a = 0.0
    for (name, col), L, W, t in zip(LINKS, lengths, widths, theta):
        a += t
        ex, ey = x + L * math.cos(a), y - L * math.sin(a)
        nx, ny = -math.sin(a) * W / 2, -math.cos(a) * W / 2
        pts = np.array([[x + nx, y + ny], [ex + nx, ey + ny], [ex - nx, ey - ny], [x - nx, y - ny]])
        cv2.fillPoly(img, [np.round(pts).astype(np.int32)], col[::-1])  # OpenCV is BGR
        x, y = ex, ey
    return img


def corners(grey, p):
    c = cv2.goodFeaturesToTrack(grey, p[0], p[1], p[2], blockSize=p[3], useHarrisDetector=False)
    return [] if c is None else [(float(q[0][0]), float(q[0][1])) for q in c]


def main():
    os.makedirs(OUT, exist_ok=True)
    cases = [
        ("polygons", polygons(), (0, 0.01, 3.0, 3)),
        ("polygons_b5", polygons(), (20, 0.05, 6.0, 5)),
        ("grey_shapes", grey_shapes(), (0, 0.01, 3.0, 3)),
        ("noisy_blocks", noisy_blocks(), (100, 0.02, 4.0, 3)),
        ("arm_a", arm([0.3, 0.9, -1.2]), (0, 0.01, 3.0, 3)),
        ("arm_b", arm([2.2, -0.7, 1.9]), (0, 0.01, 3.0, 3)),
    ]
    with open(os.path.join(OUT, "params.csv"), "w") as f:
        f.write("name,max_corners,quality_level,min_distance,block_size\n")
        for name, _, p in cases:
            f.write(f"{name},{p[0]},{p[1]},{p[2]},{p[3]}\n")
    for name, img, p in cases:
        rows = []
        if img.ndim == 2:
            cv2.imwrite(os.path.join(OUT, name + ".png"), img)
            rows = [(-1, x, y) for x, y in corners(img, p)]
        else:
            cv2.imwrite(os.path.join(OUT, name + ".png"), img)
            rgb = img[:, :, ::-1]
            for li, (_, col) in enumerate(LINKS):
                m = np.all(rgb == np.array(col, np.uint8), axis=2).astype(np.uint8) * 255
                rows += [(li, x, y) for x, y in corners(m, p)]
        with open(os.path.join(OUT, name + ".csv"), "w") as f:
            f.write("link,x,y\n")
            for li, x, y in rows:
                f.write(f"{li},{x:g},{y:g}\n")
        print(f"{name}: {len(rows)} corners")
    with open(os.path.join(OUT, "arm_links.ron"), "w") as f:
        f.write("[" + ", ".join(f'(name: "{n}", color: ({c[0]}, {c[1]}, {c[2]}))' for n, c in LINKS) + "]\n")
    with open(os.path.join(OUT, "VERSION"), "w") as f:
        f.write(f"opencv {cv2.__version__}\nnumpy {np.__version__}\n")


if __name__ == "__main__":
    main()
