"""The yardstick: raw ARKit-like captures and filters against ground truth.

    python bench/accuracy.py [--seeds 3] [--clips PATTERN] [--azimuth DEG] [--preset live [--delay-frames N]]

For every clip in ../shared/mocap (CMU, Bandai Namco): retarget it onto ARKit's
skeleton (the truth), simulate ARKit-like captures with a few seeds, convert, and
evaluate against the truth: the raw capture, the seed report's centred moving
average, a zero-phase Butterworth low-pass at 6 Hz and a One Euro filter (each on
rotations, not Euler channels), and armocap's cleaner when it is there. Prints one
table of means over clips and seeds.
"""

from __future__ import annotations

import argparse
import fnmatch
import os
import sys
import time
from pathlib import Path

import numpy as np

from armocap import ConvertOptions, read_bvh, take_to_motion
from armocap.clean import smooth
from armocap.clean.detect import detect
from armocap.lab.evaluate import evaluate
from armocap.lab.reference import retarget_reference
from armocap.lab.simulate import FLAWLESS, SimParams, simulate

SHARED = Path(os.environ.get("ARMOCAP_SHARED", Path(__file__).resolve().parents[1].parent / "shared"))
COLUMNS = [("MPJPE mm", "mpjpe_mm"), ("PA-MPJPE mm", "pa_mpjpe_mm"), ("MPJAE deg", "mpjae_deg"),
           ("limbs deg", "mpjae_limbs_deg"), ("jitter x truth", "jitter_ratio"), ("foot skate mm", "foot_skate_mm")]


def methods(preset: str = "offline", delay_frames: int = 0):
    out = {
        "raw capture": lambda m, cap: m,
        "moving average (5)": lambda m, cap: smooth.moving_average(m, 5),
        "Butterworth 6 Hz": lambda m, cap: smooth.butterworth(m, 6.0),
        "One Euro": lambda m, cap: smooth.one_euro(m),
    }
    from armocap.clean.pipeline import CleanOptions, clean_take

    options = CleanOptions(preset=preset, delay_frames=delay_frames)
    out["armocap clean"] = lambda m, cap: clean_take(cap, options)
    return out


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--clips", default="*.bvh")
    ap.add_argument("--azimuth", type=float, default=0.0,
                    help="where the phone stands, degrees from the performer's first facing")
    ap.add_argument("--preset", choices=["offline", "live"], default="offline",
                    help="the cleaner measured: offline (whole take) or live (frame by frame, as served)")
    ap.add_argument("--delay-frames", type=int, default=0, help="with --preset live: frames of look-ahead")
    args = ap.parse_args()
    folder = SHARED / "mocap"
    if not folder.is_dir():
        print(f"skipped: shared mocap folder not found at {folder}")
        return 0
    clips = [p for p in sorted(folder.glob("*.bvh")) if fnmatch.fnmatch(p.name, args.clips) and "bvhio" not in p.name]
    table = {name: [] for name in methods(args.preset, args.delay_frames)}
    hits = np.zeros(3, int)  # detected glitch frames: true positives, false positives, misses
    harm = []
    t0 = time.perf_counter()
    for clip in clips:
        truth = retarget_reference(read_bvh(clip)).truth
        if "armocap clean" in table:  # no harm: the truth as a flawless ARKit capture gives it
            flawless, _ = simulate(truth, SimParams(**FLAWLESS, camera_azimuth_deg=args.azimuth), seed=1)
            harm.append(evaluate(methods(args.preset, args.delay_frames)["armocap clean"](None, flawless),
                                 truth).values["mpjpe_mm"])
        for seed in range(1, args.seeds + 1):
            capture, labels = simulate(truth, SimParams(camera_azimuth_deg=args.azimuth), seed=seed)
            raw = take_to_motion(capture, ConvertOptions(root="world", floor="none", joints="all"))
            for name, method in methods(args.preset, args.delay_frames).items():
                v = evaluate(method(raw, capture), truth).values
                v["jitter_ratio"] = v["jitter"] / max(v["jitter_reference"], 1e-9)
                table[name].append([v[k] for _, k in COLUMNS])
            found = detect(raw, lost=_lost(capture, raw), camera=np.zeros(3)).glitch_frames()
            n = min(len(found), len(labels.glitch_frames()))
            want = labels.glitch_frames()[:n]
            found = found[:n]
            hits += [(found & want).sum(), (found & ~want).sum(), (~found & want).sum()]
        print(f"  {clip.name}: done", file=sys.stderr)
    print(f"\n{len(clips)} clips x {args.seeds} seeds, {time.perf_counter() - t0:.0f} s\n")
    print(f"{'method':<22}" + "".join(f"{c:>15}" for c, _ in COLUMNS))
    means = {}
    for name, rows in table.items():
        means[name] = np.mean(rows, axis=0)
        print(f"{name:<22}" + "".join(f"{v:>15.1f}" for v in means[name]))
    tp, fp, fn = hits
    recall, precision = tp / max(tp + fn, 1), tp / max(tp + fp, 1)
    print(f"\nglitch frames found (armocap detect): recall {recall:.3f}, precision {precision:.3f}")
    if args.preset == "live":
        c, raw = means["armocap clean"], means["raw capture"]
        cut, jitter = (0.40, 1.5) if args.delay_frames >= 4 else (0.25, 3.0)
        print(f"\nacceptance (issue: live link, --delay-frames {args.delay_frames})")
        for label, value, target, ok in (
                (f"MPJPE >= {cut:.0%} below raw", 1 - c[0] / raw[0], cut, 1 - c[0] / raw[0] >= cut),
                (f"jitter <= {jitter} x the truth's", c[4], jitter, c[4] <= jitter)):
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
            shown = f"{value:.1%}" if target < 1 and "recall" not in label and "precision" not in label else f"{value:.3f}"
            print(f"  {'ok    ' if ok else 'MISSED'} {label}: {shown}")
    return 0


def _lost(capture, motion) -> np.ndarray:
    grid = capture.times[0] + np.arange(motion.n_frames) / motion.fps
    idx = np.clip(np.searchsorted(capture.times, grid), 0, capture.n_frames - 1)
    return ~capture.tracked[idx]


if __name__ == "__main__":
    sys.exit(main())
