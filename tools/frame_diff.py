#!/usr/bin/env python3
"""Per-channel differences between two exports of the same frames (issue 29's quality check).

    inbetween export --seconds 2 --size 3840x2160 -o before/   (one build)
    inbetween export --seconds 2 --size 3840x2160 -o after/    (the other)
    /work/venv/bin/python tools/frame_diff.py before/ after/

Prints, over every frame both folders hold (same names), the largest per-channel
difference (RGBA, 0..255), the mean over all channels of all frames, how many pixels
differ at all, and the frame with the largest difference.
"""

import sys
from pathlib import Path

import numpy as np
from PIL import Image


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    a_dir, b_dir = Path(sys.argv[1]), Path(sys.argv[2])
    names = sorted(p.name for p in a_dir.glob("*.png") if (b_dir / p.name).exists())
    if not names:
        sys.exit(f"no frames in common between {a_dir} and {b_dir}")
    largest, worst, total, channels, differing = 0, names[0], 0.0, 0, 0
    for name in names:
        a = np.asarray(Image.open(a_dir / name).convert("RGBA"), dtype=np.int16)
        b = np.asarray(Image.open(b_dir / name).convert("RGBA"), dtype=np.int16)
        if a.shape != b.shape:
            sys.exit(f"{name}: sizes differ ({a.shape} vs {b.shape})")
        d = np.abs(a - b)
        if d.max() > largest:
            largest, worst = int(d.max()), name
        total += float(d.sum())
        channels += d.size
        differing += int((d.max(axis=2) > 0).sum())
    print(
        f"{len(names)} frames: largest per-channel difference {largest} (in {worst}), "
        f"mean {total / channels:.5f}, {differing} pixels differ"
    )


if __name__ == "__main__":
    main()
