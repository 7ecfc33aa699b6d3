"""Where the cleaners' error comes from: every failure of the simulator alone.

    python bench/live_breakdown.py [--seeds 1] [--clips PATTERN] [--delay-frames 4] [--kinds bias,jitter,...]

For every clip in ../shared/mocap and every failure kind of armocap.lab.simulate.FAILURES
by itself (at its default strength, the others off), then with none and with all of
them: MPJPE and jitter (x the truth's) of the raw capture, the live cleaner with no
look-ahead and with --delay-frames, and the offline cleaner. The "none" row is what each
cleaner does to a flawless capture (the live filters' lag). Fans out over the cores.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from lab_clips import lab_clips

from armocap.batch.engines import fan_out
from armocap.lab.simulate import FAILURES
from armocap.lab.yardstick import BREAKDOWN, FailureTask, score_failure


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=1)
    ap.add_argument("--clips", default="*.bvh")
    ap.add_argument("--delay-frames", type=int, default=4)
    ap.add_argument("--kinds", default=",".join(["none", *FAILURES, "all"]))
    ap.add_argument("--jobs", type=int, default=None)
    args = ap.parse_args()
    clips = lab_clips(args.clips)
    if clips is None:
        return 2
    kinds = args.kinds.split(",")
    seeds = range(1, args.seeds + 1)
    tasks = [FailureTask(str(c), k, s, args.delay_frames) for k in kinds for c in clips for s in seeds]
    results: list = [None] * len(tasks)
    for i, result, error in fan_out(score_failure, tasks, args.jobs):
        if error:
            print(f"  {Path(tasks[i].clip).name} {tasks[i].kind}: {error}", file=sys.stderr)
            return 1
        results[i] = result
    names = [n.replace("delayed", f"delay {args.delay_frames}") for n in BREAKDOWN]
    print(f"{len(clips)} clips x {args.seeds} seeds; MPJPE mm / jitter x the truth's\n")
    print(f"{'failure alone':<14}" + "".join(f"{n:>22}" for n in names))
    for kind in kinds:
        rows = [r for t, r in zip(tasks, results) if t.kind == kind]
        cells = [np.mean([r[m] for r in rows], axis=0) for m in BREAKDOWN]
        print(f"{kind:<14}" + "".join(f"{f'{a:.1f} / {b:.1f}':>22}" for a, b in cells))
    return 0


if __name__ == "__main__":
    sys.exit(main())
