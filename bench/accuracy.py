"""The yardstick: raw ARKit-like captures and filters against ground truth.

    python bench/accuracy.py [--seeds 3] [--clips PATTERN] [--azimuths 0,90] [--preset live [--delay-frames N]]
                             [--jobs N | --scheduler tcp://HOST:8786 | --scheduler local]

For every clip in ../shared/mocap (CMU, Bandai Namco): retarget it onto ARKit's
skeleton (the truth), simulate ARKit-like captures with a few seeds, convert, and
evaluate against the truth: the raw capture, the seed report's centred moving
average, a zero-phase Butterworth low-pass at 6 Hz and a One Euro filter (each on
rotations, not Euler channels), and armocap's cleaner. Prints one table of means over
clips, seeds and azimuths. The captures fan out over the batch engine (armocap.lab.
yardstick.score per capture): all cores by default, or a Dask cluster.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from lab_clips import lab_clips

from armocap.batch.engines import default_jobs, fan_out
from armocap.lab.yardstick import METHODS, METRICS, TRIPOD, Task, score

COLUMNS = list(zip(("MPJPE mm", "PA-MPJPE mm", "MPJAE deg", "limbs deg", "jitter x truth", "foot skate mm"), METRICS))


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--clips", default="*.bvh")
    ap.add_argument(
        "--azimuths",
        default="0",
        help="where the phone stands, degrees from the performer's first facing (comma-separated)",
    )
    ap.add_argument(
        "--preset",
        choices=["offline", "live"],
        default="offline",
        help="the cleaner measured: offline (whole take) or live (frame by frame, as served)",
    )
    ap.add_argument("--delay-frames", type=int, default=0, help="with --preset live: frames of look-ahead")
    ap.add_argument("--handheld", action="store_true", help="the phone in the hand (its pose per frame in the take)")
    ap.add_argument(
        "--tripod-too",
        action="store_true",
        help="also score armocap clean with the phone assumed at the session's origin",
    )
    ap.add_argument("--jobs", type=int, default=None, help="processes [default: the cores]")
    ap.add_argument("--scheduler", default=None, help="a Dask scheduler address, or 'local' (see docs/batch.md)")
    args = ap.parse_args()
    clips = lab_clips(args.clips)
    if clips is None:
        return 2
    azimuths = [float(a) for a in args.azimuths.split(",")]
    tasks = [
        Task(str(clip), seed, az, args.preset, args.delay_frames, handheld=args.handheld, tripod_too=args.tripod_too)
        for clip in clips
        for az in azimuths
        for seed in range(1, args.seeds + 1)
    ]
    tasks += [
        Task(str(clip), 0, az, args.preset, args.delay_frames, flawless=True, handheld=args.handheld)
        for clip in clips
        for az in azimuths
    ]
    results = [None] * len(tasks)
    t0 = time.perf_counter()
    for i, result, error in fan_out(score, tasks, args.jobs, args.scheduler):
        if error:
            print(f"  {Path(tasks[i].clip).name} seed {tasks[i].seed}: {error}", file=sys.stderr)
            return 1
        results[i] = result
        print(
            f"  {Path(tasks[i].clip).name} seed {tasks[i].seed} azimuth {tasks[i].azimuth_deg:g}: done", file=sys.stderr
        )
    table = {
        name: [r["metrics"][name] for r in results if "metrics" in r]
        for name in METHODS + ((TRIPOD,) if args.tripod_too else ())
    }
    hits = np.sum([r["hits"] for r in results if "hits" in r], axis=0)
    harm = [r["harm_mm"] for r in results if "harm_mm" in r]
    print(
        f"\n{len(clips)} clips x {args.seeds} seeds x {len(azimuths)} azimuths, {time.perf_counter() - t0:.0f} s"
        f" ({args.scheduler or f'{args.jobs or default_jobs()} processes'})\n"
    )
    print(f"{'method':<30}" + "".join(f"{c:>15}" for c, _ in COLUMNS))
    means = {}
    for name, rows in table.items():
        means[name] = np.mean(rows, axis=0)
        print(f"{name:<30}" + "".join(f"{v:>15.1f}" for v in means[name]))
    tp, fp, fn = hits
    recall, precision = tp / max(tp + fn, 1), tp / max(tp + fp, 1)
    print(f"\nglitch frames found (armocap detect): recall {recall:.3f}, precision {precision:.3f}")
    if args.preset == "live":
        c, raw = means["armocap clean"], means["raw capture"]
        cut, jitter = (0.40, 1.5) if args.delay_frames >= 4 else (0.25, 3.0)
        print(f"\nacceptance (issue: live link, --delay-frames {args.delay_frames})")
        for label, value, ok in (
            (f"MPJPE >= {cut:.0%} below raw", 1 - c[0] / raw[0], 1 - c[0] / raw[0] >= cut),
            (f"jitter <= {jitter} x the truth's", c[4], c[4] <= jitter),
        ):
            print(f"  {'ok    ' if ok else 'MISSED'} {label}: {value:.3f}")
        print(f"  no harm: clean(flawless capture) MPJPE {float(np.mean(harm)):.1f} mm")
    elif "armocap clean" in means:
        c, raw = means["armocap clean"], means["raw capture"]
        best = min(means[k][0] for k in ("moving average (5)", "Butterworth 6 Hz", "One Euro"))
        checks = [
            ("MPJPE >= 40% below raw", 1 - c[0] / raw[0], 0.40),
            ("MPJPE >= 20% below the best filter", 1 - c[0] / best, 0.20),
            ("jitter <= 1.5 x the truth's", c[4], 1.5),
            ("foot skate >= 50% below raw", 1 - c[5] / raw[5], 0.50),
            ("glitch recall >= 0.9", recall, 0.9),
            ("glitch precision >= 0.8", precision, 0.8),
            ("no harm: clean(flawless capture) MPJPE < 5 mm", float(np.mean(harm)), 5.0),
        ]
        print("\nacceptance (issue: robust cleaning)")
        for label, value, target in checks:
            upper = "<=" in label or "<" in label.split(":")[-1]
            ok = value <= target if upper else value >= target
            shown = (
                f"{value:.1%}" if target < 1 and "recall" not in label and "precision" not in label else f"{value:.3f}"
            )
            print(f"  {'ok    ' if ok else 'MISSED'} {label}: {shown}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
