"""The shared drawn walk cycles' in-betweens drawn magnified, scored against the real frames
(issue 29's quality check for the drawing method at scale).

Usage (from the repository's root, after `cargo build --release`):
    /work/venv/bin/python tools/scaled_cycles.py --bin BEFORE --bin AFTER [--scale 4]

For every triplet (i, i+2) -> i+1 of each cycle, each binary renders the middle frame of a
one-actor scene holding the two poses at `--scale` (`BIN render scene.toml --phase 0.5`),
the frame is box-filtered back down by the scale (in premultiplied colour), and scored
against the real frame i+1 with the quality tools' `metrics.py`: IoU of alpha >= 128, and
PSNR (dB) of premultiplied RGBA over the aligned frames. Prints per cycle and binary the
means over its triplets, and each later binary's change against the first.
"""

import argparse
import glob
import os
import shutil
import subprocess
import sys
import tempfile

import numpy as np
from PIL import Image

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
QUALITY = "/work/shared/tools/quality"
DATA = os.path.join(ROOT, "..", "shared", "data")
sys.path.insert(0, os.path.join(ROOT, "tools"))
from drawn_cycles import CYCLES  # noqa: E402


def scene(folder, a, b, scale):
    """A scene file in `folder` drawing poses `a` and `b` at `scale` on a canvas that fits."""
    sizes = [Image.open(p).size for p in (a, b)]
    w, h = max(s[0] for s in sizes) * scale, max(s[1] for s in sizes) * scale
    for k, p in enumerate((a, b)):
        shutil.copy(p, os.path.join(folder, f"pose{k}.png"))
    path = os.path.join(folder, "scene.toml")
    with open(path, "w") as f:
        f.write(f'[scene]\nsize = [{w}, {h}]\nfps = 30\n\n[[actor]]\nname = "walker"\n'
                f'poses = ["pose0.png", "pose1.png"]\nat = [0, 0]\nscale = {scale}\n')
    return path


def downsampled(path, scale):
    """The PNG at `path` box-filtered down by `scale`, premultiplied RGBA as floats."""
    im = np.asarray(Image.open(path).convert("RGBA"), dtype=np.float64)
    alpha = im[..., 3:4] / 255.0
    pre = np.concatenate([im[..., :3] * alpha, im[..., 3:4]], axis=2)
    h, w = pre.shape[0] // scale, pre.shape[1] // scale
    pre = pre[: h * scale, : w * scale].reshape(h, scale, w, scale, 4).mean(axis=(1, 3))
    a = pre[..., 3:4]
    straight = np.where(a > 0, pre[..., :3] * 255.0 / np.maximum(a, 1e-9), 0.0)
    return np.concatenate([straight, a], axis=2)


def psnr(pred, gt):
    """PSNR (dB) of premultiplied RGBA of two aligned frames."""
    pre = lambda f: np.concatenate([f[..., :3] * f[..., 3:4] / 255.0, f[..., 3:4]], axis=2)
    mse = np.mean((pre(pred) - pre(gt)) ** 2)
    return float("inf") if mse == 0 else 10 * np.log10(255.0 ** 2 / mse)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--bin", action="append", required=True, help="binaries to score")
    parser.add_argument("--scale", type=int, default=4)
    args = parser.parse_args()
    sys.path.insert(0, QUALITY)
    import metrics

    print(f"cycle               binary                              IoU     PSNR dB   (scale {args.scale})")
    with tempfile.TemporaryDirectory() as tmp:
        for name, folder, pattern in CYCLES:
            files = sorted(glob.glob(os.path.join(DATA, folder, pattern)))
            if len(files) < 3:
                sys.exit(f"scaled_cycles.py: {folder}/{pattern}: fewer than 3 frames")
            per = [[] for _ in args.bin]
            for i in range(len(files) - 2):
                truth = metrics.load(files[i + 1])
                path = scene(tmp, files[i], files[i + 2], args.scale)
                for k, binary in enumerate(args.bin):
                    out = os.path.join(tmp, f"o{k}.png")
                    subprocess.run([binary, "render", path, "--phase", "0.5", "-o", out], check=True,
                                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                    pred, gt = metrics.align([downsampled(out, args.scale), truth])
                    iou, _, _ = metrics.metrics(pred, gt)
                    per[k].append((iou, psnr(pred, gt)))
            first = np.array(per[0]).mean(axis=0)
            for k, binary in enumerate(args.bin):
                s = np.array(per[k]).mean(axis=0)
                change = "" if k == 0 else f"   change {s[0] - first[0]:+.4f} IoU, {s[1] - first[1]:+.3f} dB"
                print(f"{name:19s} {binary:34s} {s[0]:.4f}  {s[1]:7.3f}{change}", flush=True)


if __name__ == "__main__":
    main()
