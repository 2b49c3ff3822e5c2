#!/usr/bin/env python3
"""OpenCV's float-map bilinear remap on the frame `benches/warp.rs` warps, one thread.

The peer figure for `warp_over_1080p_swirl` (issue 29): the same 1920 x 1080 opaque RGBA
picture (r = x ^ y, g = 3x, b = 5y), resampled through the inverse of the same swirl about
the centre plus drift, with `cv2.remap` (CV_32FC1 maps, INTER_LINEAR, one thread). Prints
the median CPU time per call over `--runs` calls (after a warm-up) and the wall median.

    /work/venv/bin/python tools/remap_opencv.py [--runs 60]
"""

import argparse
import statistics
import time

import cv2
import numpy as np

W, H = 1920, 1080


def picture():
    y, x = np.mgrid[0:H, 0:W].astype(np.uint32)
    rgba = np.empty((H, W, 4), np.uint8)
    rgba[..., 0] = (x ^ y).astype(np.uint8)
    rgba[..., 1] = (x * 3).astype(np.uint8)
    rgba[..., 2] = (y * 5).astype(np.uint8)
    rgba[..., 3] = 255
    return rgba


def inverse_swirl_maps():
    """For every output pixel centre, the source position the swirl moved there from (the
    swirl's angle depends on the radius only, so the inverse rotates back by it)."""
    y, x = np.mgrid[0:H, 0:W].astype(np.float64)
    cx, cy = W / 2.0, H / 2.0
    dx, dy = x + 0.5 - 3.5 - cx, y + 0.5 + 2.25 - cy
    angle = -0.6 * np.exp(-(dx * dx + dy * dy) / (500.0 * 500.0))
    c, s = np.cos(angle), np.sin(angle)
    map_x = (cx + c * dx - s * dy - 0.5).astype(np.float32)
    map_y = (cy + s * dx + c * dy - 0.5).astype(np.float32)
    return map_x, map_y


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=60)
    args = parser.parse_args()
    cv2.setNumThreads(1)
    src = picture()
    map_x, map_y = inverse_swirl_maps()
    out = np.empty_like(src)
    for _ in range(5):
        cv2.remap(src, map_x, map_y, cv2.INTER_LINEAR, dst=out, borderMode=cv2.BORDER_CONSTANT)
    cpu, wall = [], []
    for _ in range(args.runs):
        c0, w0 = time.process_time(), time.perf_counter()
        cv2.remap(src, map_x, map_y, cv2.INTER_LINEAR, dst=out, borderMode=cv2.BORDER_CONSTANT)
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - w0)
    print(
        f"cv2.remap 1920x1080 RGBA, float maps, 1 thread (OpenCV {cv2.__version__}): "
        f"CPU median {statistics.median(cpu) * 1e3:.2f} ms, "
        f"wall median {statistics.median(wall) * 1e3:.2f} ms over {args.runs} runs"
    )


if __name__ == "__main__":
    main()
