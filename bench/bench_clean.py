"""Cleaning speed: a 10-minute, 60 fps take (the body joints) through the offline preset.

    python bench/bench_clean.py [--minutes 10]

Target (issue 12): at most 2 seconds on the project's 2-core machine (5.3 s before the
threaded windowed median and FK, 3.3 s after: docs/speed.md). Prints Butterworth alone
as a reference measured in the same run.
"""

from __future__ import annotations

import argparse
import time

from armocap import ConvertOptions, sample_take, take_to_motion
from armocap.clean import smooth
from armocap.clean.pipeline import clean_take


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--minutes", type=float, default=10.0)
    args = ap.parse_args()
    take = sample_take(seconds=args.minutes * 60.0)
    t0 = time.perf_counter()
    out = clean_take(take, convert=ConvertOptions(joints="body"))
    t_clean = time.perf_counter() - t0
    motion = take_to_motion(take, ConvertOptions.as_captured("body"))
    t0 = time.perf_counter()
    smooth.butterworth(motion)
    t_bw = time.perf_counter() - t0
    print(f"{out.n_frames} frames x {out.skeleton.n_joints} joints")
    print(f"offline clean (convert included): {t_clean:.2f} s   target <= 2 s   {'ok' if t_clean <= 2 else 'MISSED'}")
    print(f"Butterworth alone: {t_bw:.2f} s   (clean / Butterworth: {t_clean / t_bw:.1f}x)")


if __name__ == "__main__":
    main()
