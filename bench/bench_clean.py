"""Cleaning speed: a 10-minute, 60 fps take (the body joints) through the offline preset.

    python bench/bench_clean.py [--minutes 10]

Target (issue 12): at most 2 seconds on the project's 2-core machine (figures and their
history: docs/speed.md). Prints the first clean in the process (which loads numba's
compiled kernels from their cache, or compiles them on the first run ever), a second
one, and Butterworth alone as a reference measured in the same run. Imports, numba's
and scipy's, happen before the clock starts.
"""

from __future__ import annotations

import argparse
import time

from armocap import ConvertOptions, sample_take, take_to_motion
from armocap.compiled import COMPILED
from armocap.clean import smooth
from armocap.clean.pipeline import clean_take


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--minutes", type=float, default=10.0)
    args = ap.parse_args()
    if COMPILED:  # imported before the clock starts, as scipy is by the imports above
        import numba  # noqa: F401
    take = sample_take(seconds=args.minutes * 60.0)
    t0 = time.perf_counter()
    out = clean_take(take, convert=ConvertOptions(joints="body"))
    t_first = time.perf_counter() - t0
    t0 = time.perf_counter()
    clean_take(take, convert=ConvertOptions(joints="body"))
    t_clean = time.perf_counter() - t0
    motion = take_to_motion(take, ConvertOptions.as_captured("body"))
    t0 = time.perf_counter()
    smooth.butterworth(motion)
    t_bw = time.perf_counter() - t0
    print(f"{out.n_frames} frames x {out.skeleton.n_joints} joints")
    print(f"offline clean (convert included), first in the process: {t_first:.2f} s (loads the compiled kernels)")
    print(f"offline clean (convert included): {t_clean:.2f} s   target <= 2 s   {'ok' if t_clean <= 2 else 'MISSED'}")
    print(f"Butterworth alone: {t_bw:.2f} s   (clean / Butterworth: {t_clean / t_bw:.1f}x)")


if __name__ == "__main__":
    main()
