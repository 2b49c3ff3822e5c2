"""The five shared drawn walk cycles: our in-between against RIFE and ffmpeg mci, in one run.

Usage (from the repository's root, after `cargo build --release`):
    /work/venv/bin/python tools/drawn_cycles.py [--bin BIN ...] [--peers rife,mci]
        [--strips DIR] [--only NAME]

For every triplet (i, i+2) -> i+1 of each cycle, each binary renders the middle frame with
`BIN render A B --phase 0.5` (its defaults), the peers come from the quality tools'
`flowpeer.py` (RIFE on the CPU through onnxruntime, ffmpeg's minterpolate), and every method
is scored by the quality tools' `metrics.py` (IoU of alpha >= 128, symmetric Chamfer px
between silhouette boundaries, ghost share) against the real frame i+1. Prints one line per
cycle and method, means over its triplets, with the real frames' own ghost, so two builds
(say main's binary and this tree's) and the peers are measured side by side. `--strips DIR`
also writes, per triplet, A | ours at 0.25, 0.5, 0.75 | B | the real middle | RIFE, and
the difference of ours at 0.5 against the real middle (red: we draw where the real frame
is empty, blue: we miss what it has), to look at.
"""

import argparse
import glob
import os
import subprocess
import sys
import tempfile

import numpy as np
from PIL import Image

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
QUALITY = "/work/shared/tools/quality"
DATA = os.path.join(ROOT, "..", "shared", "data")

# (name, folder under the shared data, file glob), as tests/phase_continuity.rs names them.
CYCLES = [
    ("robot", "registry/toon/robot", "robot_walk?.png"),
    ("zombie", "registry/toon/zombie", "zombie_walk?.png"),
    ("female_adventurer", "registry/toon/female_adventurer", "femaleAdventurer_walk?.png"),
    ("male_adventurer", "registry/toon/male_adventurer", "maleAdventurer_walk?.png"),
    ("alien", "public/alien", "p1_walk??.png"),
]


def ours(binary, a, b, phase, out):
    subprocess.run(
        [binary, "render", a, b, "--phase", str(phase), "-o", out],
        check=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    return np.asarray(Image.open(out).convert("RGBA"), dtype=np.float64)


def scores(metrics, frame, truth):
    pred, gt = metrics.align([frame, truth])
    iou, chamfer, _ = metrics.metrics(pred, gt)
    return iou, chamfer, metrics.ghost(pred)


def side_by_side(frames):
    frames = [np.asarray(f, dtype=np.float64) for f in frames]
    h = max(f.shape[0] for f in frames)
    row = []
    for f in frames:
        c = np.zeros((h, f.shape[1], 4))
        c[h - f.shape[0]:] = f
        a = c[..., 3:4] / 255.0
        row.append(c[..., :3] + (1 - a) * 48)  # premultiplied over dark grey
    return np.concatenate(row, axis=1).clip(0, 255).astype(np.uint8)


def difference(metrics, frame, truth):
    pred, gt = metrics.align([frame, truth])
    pm, gm = pred[..., 3] >= 128, gt[..., 3] >= 128
    out = np.zeros(pm.shape + (3,), np.uint8)
    out[pm & gm] = (160, 160, 160)
    out[pm & ~gm] = (230, 40, 40)
    out[~pm & gm] = (40, 90, 230)
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--bin", action="append", help="binaries to score (default: this tree's release build)")
    parser.add_argument("--peers", default="rife,mci", help="comma-separated: rife, mci (or empty)")
    parser.add_argument("--strips", help="folder for strips to look at")
    parser.add_argument("--only", help="score one cycle")
    args = parser.parse_args()
    binaries = args.bin or [os.path.join(ROOT, "target", "release", "inbetween")]
    peers = [p for p in args.peers.split(",") if p]
    sys.path.insert(0, QUALITY)
    import flowpeer
    import metrics

    net = None
    if "rife" in peers:
        from rife_ifnet import Rife

        net = Rife()
    if args.strips:
        os.makedirs(args.strips, exist_ok=True)
    methods = [os.path.relpath(os.path.abspath(b), ROOT) if os.path.abspath(b).startswith(ROOT) else b
               for b in binaries] + peers
    print("cycle               method                               IoU   Chamfer  ghost   (real ghost)")
    with tempfile.TemporaryDirectory() as tmp:
        for name, folder, pattern in CYCLES:
            if args.only and args.only != name:
                continue
            files = sorted(glob.glob(os.path.join(DATA, folder, pattern)))
            if len(files) < 3:
                sys.exit(f"drawn_cycles.py: {folder}/{pattern}: fewer than 3 frames (is ../shared/data there?)")
            per = {m: [] for m in methods}
            truth_ghost = []
            for i in range(len(files) - 2):
                a, m, b = files[i], files[i + 1], files[i + 2]
                truth = metrics.load(m)
                truth_ghost.append(metrics.ghost(truth))
                frames = {}
                for k, binary in enumerate(binaries):
                    frames[methods[k]] = ours(binary, a, b, 0.5, os.path.join(tmp, f"o{k}.png"))
                A, B = flowpeer.same_size(flowpeer.rgba(a), flowpeer.rgba(b))
                if "rife" in peers:
                    frames["rife"] = flowpeer.rife_mid(A, B, net).astype(np.float64)
                if "mci" in peers:
                    frames["mci"] = flowpeer.mci_mid(A, B).astype(np.float64)
                for method, frame in frames.items():
                    per[method].append(scores(metrics, frame, truth))
                if args.strips:
                    quarter = [ours(binaries[-1], a, b, s, os.path.join(tmp, "q.png")) for s in (0.25, 0.75)]
                    row = [metrics.load(a), quarter[0], frames[methods[len(binaries) - 1]], quarter[1],
                           metrics.load(b), truth] + ([frames["rife"]] if "rife" in frames else [])
                    stem = f"{name}-{i:02d}"
                    Image.fromarray(side_by_side(row)).save(os.path.join(args.strips, stem + "-strip.png"))
                    diff = difference(metrics, frames[methods[len(binaries) - 1]], truth)
                    Image.fromarray(diff).save(os.path.join(args.strips, stem + "-diff.png"))
            for method in methods:
                s = np.array(per[method])
                print(f"{name:19s} {method:34s} {s[:, 0].mean():.4f}  {s[:, 1].mean():.3f}   {s[:, 2].mean():.3f}"
                      f"   ({np.mean(truth_ghost):.3f})", flush=True)


if __name__ == "__main__":
    main()
