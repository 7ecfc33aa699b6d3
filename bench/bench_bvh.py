"""BVH speed: armocap against upc-pymotion and bvhio, measured in the same run.

    python bench/bench_bvh.py [--minutes 10] [--skip-peers]

Converts a synthetic 60 fps, 91-joint take (the sample motion, made longer) to a
Motion and to BVH, then reads and writes that BVH file with armocap and with the
peers that are installed (pip install 'armocap[bench]'). Prints throughput and
ratios; times are the best of a few runs.

"BVH read" is parsing into a Motion, as the peers' loaders do (they keep Euler
angles); "read + rotations" also makes the quaternions every conversion needs.

Targets (issue 12) are ratios to upc-pymotion measured in this run, because the
machine's speed varies from day to day (pymotion read 27 MB/s and wrote 28 MB/s when
the targets were set; 300 MB/s read with rotations was >= 11x, 400 MB/s read 15x,
150 MB/s write 5.3x, and 40,000 frames/s take -> BVH 3.5x pymotion writing the same
file). Without pymotion the absolute figures are printed against the absolute targets.
The machine is shared: expect 10-20 % noise between runs.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

import armocap
from armocap import ConvertOptions, read_bvh, sample_take, take_to_motion, write_bvh

# (what, absolute target, target as a multiple of upc-pymotion's figure in this run)
TARGETS = {
    "read_q": (300.0, 11.0),  # MB/s, BVH read into a Motion with rotations made
    "read": (400.0, 15.0),  # MB/s, Euler channels kept
    "write": (150.0, 5.3),  # MB/s
    "take_bvh": (40000.0, 3.5),  # frames/s, take -> BVH file; ratio to pymotion writing the file
}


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
    ours = {"read_q": size_mb / t_read_q, "read": size_mb / t_read, "write": size_mb / t_write, "take_bvh": fps_end}
    print(f"\nfile: {size_mb:.1f} MB, {motion.n_frames} frames x {motion.skeleton.n_joints} joints\n")
    print(f"take -> Motion: {fps_conv:,.0f} frames/s")

    peers = {}
    if not args.skip_peers:
        try:
            from pymotion.io.bvh import BVH

            def pm_load():
                b = BVH()
                b.load(path)
                return b

            loaded = pm_load()
            out = os.path.join(tmp, "pymotion.bvh")
            t_pm_w = best_of(lambda: loaded.save(out), args.repeat)
            peers["upc-pymotion"] = (
                size_mb / best_of(pm_load, args.repeat),
                size_mb / t_pm_w,
                motion.n_frames / t_pm_w,
            )
        except ImportError:
            print("upc-pymotion: not installed (pip install upc-pymotion)")
        try:
            import bvhio

            container = bvhio.readAsBvh(path)
            out = os.path.join(tmp, "bvhio.bvh")
            t_io_w = best_of(lambda: bvhio.writeBvh(out, container), 1)
            peers["bvhio"] = (
                size_mb / best_of(lambda: bvhio.readAsBvh(path), 1),
                size_mb / t_io_w,
                motion.n_frames / t_io_w,
            )
        except ImportError:
            print("bvhio: not installed (pip install bvhio)")

    pm = peers.get("upc-pymotion")
    base = {"read_q": pm[0], "read": pm[0], "write": pm[1], "take_bvh": pm[2]} if pm else None
    labels = {
        "read_q": "BVH read + rotations (MB/s)",
        "read": "BVH read, Euler kept (MB/s)",
        "write": "BVH write (MB/s)",
        "take_bvh": "take -> BVH file (frames/s)",
    }
    print(f"\n{'what':<32}{'armocap':>10}{'x pymotion':>12}{'target':>10}")
    for key, label in labels.items():
        absolute, ratio = TARGETS[key]
        if base:
            x = ours[key] / base[key]
            print(
                f"{label:<32}{ours[key]:>10,.1f}{x:>12.1f}{'>= ' + format(ratio, 'g') + 'x':>10}  "
                f"{'ok' if x >= ratio else 'MISSED'}"
            )
        else:
            print(
                f"{label:<32}{ours[key]:>10,.1f}{'-':>12}{absolute:>10,.0f}  "
                f"{'ok' if ours[key] >= absolute else 'MISSED'}"
            )
    if peers:
        print(f"\n{'peer':<20}{'read MB/s':>12}{'write MB/s':>12}{'armocap read x':>16}{'write x':>10}")
        for name, (r, w, _) in peers.items():
            print(f"{name:<20}{r:>12.1f}{w:>12.1f}{ours['read'] / r:>16.1f}{ours['write'] / w:>10.1f}")


if __name__ == "__main__":
    main()
