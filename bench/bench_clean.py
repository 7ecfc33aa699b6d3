"""Cleaning speed: a 10-minute, 60 fps take (the body joints) through the offline preset.

    python bench/bench_clean.py [--minutes 10] [--against REV [--rounds 4]]

Target (issue 12): at most 2 seconds on the project's 2-core machine (figures and their
history: docs/speed.md). Prints the first clean in the process (which loads numba's
compiled kernels from their cache, or compiles them on the first run ever), the fastest
of three more, and Butterworth alone as a reference measured in the same run. Imports, numba's
and scipy's, happen before the clock starts.

The machine's speed differs from session to session and wanders within one, so
``--against REV`` measures this checkout beside armocap at git revision REV (a temporary
``git worktree``), alternating child processes round by round, each the fastest of three
cleans, and prints the ratio: a figure measured on another day carries over as
``figure x ratio``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
# one child's measurement: the fastest of three cleans in one process
CHILD = """
import time
from armocap import ConvertOptions, sample_take
from armocap.clean.pipeline import clean_take
take = sample_take(seconds={seconds})
best = float("inf")
for _ in range(3):
    t0 = time.perf_counter()
    clean_take(take, convert=ConvertOptions(joints="body"))
    best = min(best, time.perf_counter() - t0)
print(best)
"""


def against(rev: str, minutes: float, rounds: int) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        tree = Path(tmp) / "tree"
        subprocess.run(["git", "-C", str(REPO), "worktree", "add", "-q", "--detach", str(tree), rev], check=True)
        try:
            runs = []
            for k in range(rounds):
                pair = []
                for src in (tree / "src", REPO / "src"):
                    env = {**os.environ, "PYTHONPATH": str(src)}
                    code = CHILD.format(seconds=minutes * 60.0)
                    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
                    if out.returncode:
                        raise SystemExit(f"the clean at {src} failed: {out.stderr.strip().splitlines()[-1:]}")
                    pair.append(float(out.stdout.split()[-1]))
                runs.append(pair)
                ratio = pair[1] / pair[0]
                print(f"round {k + 1}: {rev} {pair[0]:.2f} s, this checkout {pair[1]:.2f} s, ratio {ratio:.2f}")
        finally:
            subprocess.run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(tree)], check=False)
    ratios = [b / a for a, b in runs]
    print(f"this checkout / {rev}: mean ratio {sum(ratios) / len(ratios):.2f} over {rounds} rounds")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--against", metavar="REV", help="also measure armocap at this git revision, alternately")
    ap.add_argument("--rounds", type=int, default=4)
    args = ap.parse_args()
    if args.against:
        against(args.against, args.minutes, args.rounds)
        return
    from armocap import ConvertOptions, sample_take, take_to_motion
    from armocap.clean import smooth
    from armocap.clean.pipeline import clean_take
    from armocap.compiled import COMPILED

    if COMPILED:  # imported before the clock starts, as scipy is by the imports above
        import numba  # noqa: F401
    take = sample_take(seconds=args.minutes * 60.0)
    t0 = time.perf_counter()
    out = clean_take(take, convert=ConvertOptions(joints="body"))
    t_first = time.perf_counter() - t0
    t_clean = float("inf")
    for _ in range(3):  # the fastest of three: the machine's speed wanders within a minute
        t0 = time.perf_counter()
        clean_take(take, convert=ConvertOptions(joints="body"))
        t_clean = min(t_clean, time.perf_counter() - t0)
    motion = take_to_motion(take, ConvertOptions.as_captured("body"))
    t0 = time.perf_counter()
    smooth.butterworth(motion)
    t_bw = time.perf_counter() - t0
    print(f"{out.n_frames} frames x {out.skeleton.n_joints} joints")
    print(f"offline clean (convert included), first in the process: {t_first:.2f} s (loads the compiled kernels)")
    print(
        f"offline clean (convert included), the fastest of three more: {t_clean:.2f} s   target <= 2 s   "
        f"{'ok' if t_clean <= 2 else 'MISSED'}"
    )
    print(f"Butterworth alone: {t_bw:.2f} s   (clean / Butterworth: {t_clean / t_bw:.1f}x)")


if __name__ == "__main__":
    main()
