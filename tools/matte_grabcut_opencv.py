"""OpenCV's grabCut on the composites tests/matte_accuracy.rs writes, for the side-by-side column.

Usage:
    MATTE_ACCURACY_CASES=DIR cargo test --release --test matte_accuracy -- --nocapture
    python tools/matte_grabcut_opencv.py DIR [ITERATIONS]

Runs cv2.grabCut (GC_INIT_WITH_RECT, its defaults, 5 iterations unless given) on every
composite in DIR/cases.tsv with the same rectangle, scores the silhouette (definite or
probable foreground) against the true alpha >= 128 by IoU, and prints one line per composite
(index, photo, cut-out, IoU) to DIR/opencv.tsv and the mean per photo to stdout.
"""

import sys
from collections import defaultdict

import cv2
import numpy as np


def main():
    folder = sys.argv[1]
    iterations = int(sys.argv[2]) if len(sys.argv) > 2 else 5
    per_photo = defaultdict(list)
    lines = []
    with open(f"{folder}/cases.tsv") as f:
        rows = [line.rstrip("\n").split("\t") for line in f if line.strip()]
    for index, photo, name, x, y, w, h in rows:
        i = int(index)
        picture = cv2.imread(f"{folder}/{i:03}.png", cv2.IMREAD_COLOR)
        truth = cv2.imread(f"{folder}/{i:03}_alpha.png", cv2.IMREAD_GRAYSCALE) >= 128
        mask = np.zeros(picture.shape[:2], np.uint8)
        bgd = np.zeros((1, 65), np.float64)
        fgd = np.zeros((1, 65), np.float64)
        rect = (int(x), int(y), int(w), int(h))
        cv2.grabCut(picture, mask, rect, bgd, fgd, iterations, cv2.GC_INIT_WITH_RECT)
        fg = (mask == cv2.GC_FGD) | (mask == cv2.GC_PR_FGD)
        union = np.count_nonzero(fg | truth)
        iou = np.count_nonzero(fg & truth) / union if union else 1.0
        per_photo[photo].append(iou)
        lines.append(f"{i}\t{photo}\t{name}\t{iou:.4f}\n")
    with open(f"{folder}/opencv.tsv", "w") as f:
        f.writelines(lines)
    print("| photo | composites | OpenCV grabCut mean IoU |")
    print("|---|---|---|")
    for photo in sorted(per_photo):
        v = per_photo[photo]
        print(f"| {photo} | {len(v)} | {np.mean(v):.4f} |")
    print(f"photo mean {np.mean([np.mean(v) for v in per_photo.values()]):.4f}")


if __name__ == "__main__":
    main()
