"""BVH speed: armocap against upc-pymotion and bvhio, measured in the same run.

    python bench/bench_bvh.py [--minutes 10] [--skip-peers]

Converts a synthetic 60 fps, 91-joint take (the sample motion, made longer) to a
Motion and to BVH, then reads and writes that BVH file with armocap and with the
peers that are installed (pip install 'armocap[bench]'). Prints throughput and
ratios; times are the best of a few runs.

"BVH read" is parsing into a Motion, as the peers' loaders do (they keep Euler
angles); armocap makes the quaternions on first use, which the second read line
includes. The machine is shared: expect 10-20 % noise between runs.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

import armocap
from armocap import ConvertOptions, read_bvh, sample_take, take_to_motion, write_bvh

TARGET_MB_S = 100.0
TARGET_FPS = 20000.0


def best_of(fn, repeat):
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--skip-peers", action="store_true")
    args = ap.parse_args()

    print(f"armocap {armocap.__version__}: building a {args.minutes:g}-minute 60 fps take on 91 joints ...")
    take = sample_take(seconds=args.minutes * 60.0)
    tmp = tempfile.mkdtemp(prefix="armocap-bench-")
    path = os.path.join(tmp, "take.bvh")
    options = ConvertOptions(joints="all")

    t_conv = best_of(lambda: take_to_motion(take, options), args.repeat)
    motion = take_to_motion(take, options)
    t_write = best_of(lambda: write_bvh(motion, path), args.repeat)
    size_mb = os.path.getsize(path) / 1e6
    t_read = best_of(lambda: read_bvh(path), args.repeat)
    # a BVH's quaternions are made on first use; this is the read with them made
    t_read_q = best_of(lambda: read_bvh(path).rotations, args.repeat)
    fps_conv = take.n_frames / t_conv
    fps_end = take.n_frames / (t_conv + t_write)
    print(f"\nfile: {size_mb:.1f} MB, {motion.n_frames} frames x {motion.skeleton.n_joints} joints\n")
    print(f"{'what':<34}{'armocap':>12}{'target':>10}")
    print(f"{'take -> Motion (frames/s)':<34}{fps_conv:>12,.0f}{TARGET_FPS:>10,.0f}  {'ok' if fps_conv >= TARGET_FPS else 'MISSED'}")
    print(f"{'take -> BVH file (frames/s)':<34}{fps_end:>12,.0f}{TARGET_FPS:>10,.0f}  {'ok' if fps_end >= TARGET_FPS else 'MISSED'}")
    print(f"{'BVH write (MB/s)':<34}{size_mb / t_write:>12.1f}{TARGET_MB_S:>10.0f}  {'ok' if size_mb / t_write >= TARGET_MB_S else 'MISSED'}")
    print(f"{'BVH read (MB/s)':<34}{size_mb / t_read:>12.1f}{TARGET_MB_S:>10.0f}  {'ok' if size_mb / t_read >= TARGET_MB_S else 'MISSED'}")
    print(f"{'BVH read + quaternions (MB/s)':<34}{size_mb / t_read_q:>12.1f}{'':>10}  (scipy's from_euler: ~1 us a rotation here)")

    if args.skip_peers:
        return
    print(f"\n{'peer':<34}{'read MB/s':>12}{'write MB/s':>12}{'armocap read x':>16}{'write x':>10}")
    ours_r, ours_w = size_mb / t_read, size_mb / t_write
    try:
        from pymotion.io.bvh import BVH

        def pm_load():
            b = BVH()
            b.load(path)
            return b

        loaded = pm_load()
        out = os.path.join(tmp, "pymotion.bvh")
        r = size_mb / best_of(pm_load, args.repeat)
        w = size_mb / best_of(lambda: loaded.save(out), args.repeat)
        print(f"{'upc-pymotion':<34}{r:>12.1f}{w:>12.1f}{ours_r / r:>16.1f}{ours_w / w:>10.1f}")
    except ImportError:
        print("upc-pymotion: not installed (pip install upc-pymotion)")
    try:
        import bvhio

        container = bvhio.readAsBvh(path)
        out = os.path.join(tmp, "bvhio.bvh")
        r = size_mb / best_of(lambda: bvhio.readAsBvh(path), 1)
        w = size_mb / best_of(lambda: bvhio.writeBvh(out, container), 1)
        print(f"{'bvhio':<34}{r:>12.1f}{w:>12.1f}{ours_r / r:>16.1f}{ours_w / w:>10.1f}")
    except ImportError:
        print("bvhio: not installed (pip install bvhio)")


if __name__ == "__main__":
    main()
