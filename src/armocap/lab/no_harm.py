"""Does cleaning harm a good capture? One clip's figures for ``bench/no_harm.py``.

Three kinds of input per clip (a BVH of studio mocap):
- ``studio``: the file itself, cleaned directly (no camera: the depth test is off);
  the file is its own truth;
- ``flawless``: its retargeted reference (the truth) through the simulator with every
  failure off (simulate.FLAWLESS), a perfect ARKit-like capture with the phone 3 m away;
- ``lab``: the yardstick's captures (every failure, seeds 1..n), where cleaning must
  not take a joint further from the truth than the raw capture was, and the live
  preset must not end worse than raw.

Every figure compares motions frame by frame on the same skeleton: MPJPE (mm,
root-relative, as lab.evaluate), foot skate (mm a frame, contacts judged on the
truth), flagged frames (the offline detector's glitch frames, the live cleaner's
gated or depth-reflected frames) and each solved joint's local rotation's geodesic
angle to the truth's (degrees).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import arkit
from ..motion import Motion
from ..transforms import quat_angle

# the targets (issues 29 and 30: cleaning does no harm)
OFFLINE_MPJPE_MM = 2.0  # |clean - raw| MPJPE change, studio and flawless input
LIVE_MPJPE_MM = 3.0
FLAGGED_FRACTION = 0.01  # of the frames of a good capture
SKATE_TOLERANCE_MM = 0.05  # foot skate "not raised": at most this above raw (rounding)
FURTHER_DEG = 10.0  # offline, lab captures: a joint no further from the truth than raw by more
LIVE_OFF_DEG = 20.0  # live, flawless: a joint off the truth by more than this ...
LIVE_OFF_FRAMES = 3  # ... for no more than this many frames running
LIVE_WORSE_MM = 0.0  # live, lab captures: MPJPE no more than raw's plus this
LIVE_DELAY = 4  # the delayed live preset measured besides the causal one


@dataclass(frozen=True)
class Task:
    """One clip: the BVH path and the lab seeds scored (1..seeds; 0: no lab captures)."""

    clip: str
    seeds: int = 1


def _angles(motion: Motion, truth: Motion) -> tuple[np.ndarray, list[str]]:
    """(F, S) degrees: each solved joint's local rotation's geodesic angle to the truth's
    (joints matched by name, the root left out), and the joints' names."""
    names = [n for n in truth.skeleton.names if n in motion.skeleton.names]
    if set(arkit.SOLVED_JOINTS) <= set(names):
        names = [n for n in names if n in arkit.SOLVED_JOINTS]
    names = names[1:]  # the root's rotation carries the world's heading (where the phone stood)
    ti = [truth.skeleton.names.index(n) for n in names]
    mi = [motion.skeleton.names.index(n) for n in names]
    n = min(motion.n_frames, truth.n_frames)
    return np.degrees(quat_angle(motion.rotations[:n, mi], truth.rotations[:n, ti])), names


def longest_run(mask: np.ndarray) -> np.ndarray:
    """(J,) the longest run of True down axis 0 of an (F, J) mask, per column."""
    best = np.zeros(mask.shape[1], int)
    run = np.zeros(mask.shape[1], int)
    for row in mask:
        run = np.where(row, run + 1, 0)
        best = np.maximum(best, run)
    return best


def _figures(cleaned: Motion, raw: Motion, truth: Motion, flagged: int) -> dict:
    from .evaluate import evaluate

    c, r = evaluate(cleaned, truth).values, evaluate(raw, truth).values
    return {
        "mpjpe_change_mm": c["mpjpe_mm"] - r["mpjpe_mm"],
        "flagged_fraction": flagged / max(cleaned.n_frames, 1),
        "skate_mm": c["foot_skate_mm"],
        "skate_raw_mm": r["foot_skate_mm"],
    }


def _flagged(motion: Motion) -> int:
    info = motion.info.get("cleaning", {})
    return int(info.get("glitch_frames", info.get("flagged_frames", 0)))


def score(task: Task) -> dict:
    """``{"studio": {preset: figures}, "flawless": {...}, "lab": [{seed, ...}]}`` for one
    clip; presets ``offline``, ``live`` and ``live, delay 4``. See the module doc."""
    from ..clean.pipeline import CleanOptions, clean, clean_take
    from ..convert import ConvertOptions, take_to_motion
    from ..io.bvh import read_bvh
    from .reference import retarget_reference
    from .simulate import FLAWLESS, SimParams, simulate

    studio = read_bvh(task.clip)
    out: dict = {"frames": studio.n_frames, "studio": {}, "flawless": {}, "lab": []}
    delayed = f"live, delay {LIVE_DELAY}"
    for name, motion in (
        ("offline", clean(studio)),
        ("live", clean(studio, options=CleanOptions(preset="live"))),
        (delayed, clean(studio, options=CleanOptions(preset="live", delay_frames=LIVE_DELAY))),
    ):
        out["studio"][name] = _figures(motion, studio, studio, _flagged(motion))
    if studio.n_frames < 10:  # too short to retarget and simulate (a two-frame example file)
        return out
    truth_take = retarget_reference(studio).truth
    truth = take_to_motion(truth_take, ConvertOptions.as_captured())
    capture, _ = simulate(truth_take, SimParams(**FLAWLESS), seed=1)
    raw = take_to_motion(capture, ConvertOptions.as_captured())
    raw_angle, _ = _angles(raw, truth)
    for name, options in (
        ("offline", CleanOptions()),
        ("live", CleanOptions(preset="live")),
        (delayed, CleanOptions(preset="live", delay_frames=LIVE_DELAY)),
    ):
        motion = clean_take(capture, options)
        figures = _figures(motion, raw, truth, _flagged(motion))
        angle, names = _angles(motion, truth)
        n = min(len(angle), len(raw_angle))
        figures["further_deg"] = float((angle[:n] - raw_angle[:n]).max())
        runs = longest_run(angle > LIVE_OFF_DEG)
        figures["off_run_frames"] = int(runs.max())
        figures["off_run_joint"] = names[int(runs.argmax())]
        out["flawless"][name] = figures
    for seed in range(1, task.seeds + 1):
        capture, _ = simulate(truth_take, SimParams(), seed=seed)
        raw = take_to_motion(capture, ConvertOptions.as_captured())
        raw_angle, _ = _angles(raw, truth)
        row: dict = {"seed": seed, "raw_mpjpe_mm": _mpjpe(raw, truth)}
        for name, options in (
            ("offline", CleanOptions()),
            ("live", CleanOptions(preset="live")),
            (delayed, CleanOptions(preset="live", delay_frames=LIVE_DELAY)),
        ):
            motion = clean_take(capture, options)
            row[name] = {"mpjpe_mm": _mpjpe(motion, truth)}
            if name == "offline":
                angle, names = _angles(motion, truth)
                n = min(len(angle), len(raw_angle))
                further = angle[:n] - raw_angle[:n]
                f, j = np.unravel_index(int(further.argmax()), further.shape)
                row[name].update(
                    further_deg=float(further[f, j]),
                    at_s=float(f / truth.fps),
                    joint=names[j],
                    truth_to_raw_deg=float(raw_angle[f, j]),
                    truth_to_clean_deg=float(angle[f, j]),
                )
        out["lab"].append(row)
    return out


def _mpjpe(motion: Motion, truth: Motion) -> float:
    from .evaluate import evaluate

    return float(evaluate(motion, truth).values["mpjpe_mm"])


def checks(result: dict) -> list[tuple[str, str, float, float, bool]]:
    """(where, figure, value, target, met) for one clip's ``score``."""
    rows = []
    for kind in ("studio", "flawless"):
        for name, f in result[kind].items():
            limit = OFFLINE_MPJPE_MM if name == "offline" else LIVE_MPJPE_MM
            where = f"{kind} {name}"
            rows.append(
                (where, "|MPJPE change| mm", abs(f["mpjpe_change_mm"]), limit, abs(f["mpjpe_change_mm"]) <= limit)
            )
            rows.append(
                (
                    where,
                    "flagged %",
                    100 * f["flagged_fraction"],
                    100 * FLAGGED_FRACTION,
                    f["flagged_fraction"] <= FLAGGED_FRACTION,
                )
            )
            rows.append(
                (
                    where,
                    "foot skate - raw mm",
                    f["skate_mm"] - f["skate_raw_mm"],
                    SKATE_TOLERANCE_MM,
                    f["skate_mm"] - f["skate_raw_mm"] <= SKATE_TOLERANCE_MM,
                )
            )
            if kind == "flawless" and name == "offline":
                rows.append(
                    (where, "deg further than raw", f["further_deg"], FURTHER_DEG, f["further_deg"] <= FURTHER_DEG)
                )
            if kind == "flawless" and name != "offline":
                rows.append(
                    (
                        where,
                        f"frames > {LIVE_OFF_DEG:g} deg off",
                        f["off_run_frames"],
                        LIVE_OFF_FRAMES,
                        f["off_run_frames"] <= LIVE_OFF_FRAMES,
                    )
                )
    for row in result["lab"]:
        where = f"lab seed {row['seed']}"
        further = row["offline"]["further_deg"]
        rows.append((f"{where} offline", "deg further than raw", further, FURTHER_DEG, further <= FURTHER_DEG))
        for name in ("live", f"live, delay {LIVE_DELAY}"):
            worse = row[name]["mpjpe_mm"] - row["raw_mpjpe_mm"]
            rows.append((f"{where} {name}", "MPJPE - raw mm", worse, LIVE_WORSE_MM, worse <= LIVE_WORSE_MM))
    return rows
