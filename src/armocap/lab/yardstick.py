"""The yardstick's unit of work: one simulated capture of one clip (a seed, a phone
azimuth), scored for every method against the truth. ``bench/accuracy.py`` fans these
out over the batch engines (cores or a Dask cluster) and averages them.

Each task is a plain value and ``score`` a module-level function, so a Dask worker
that has armocap installed and sees the clip's path can run it.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np

METHODS = ("raw capture", "moving average (5)", "Butterworth 6 Hz", "One Euro", "armocap clean")
TRIPOD = "armocap clean, tripod assumed"  # the same cleaning without the camera's pose per frame
METRICS = ("mpjpe_mm", "pa_mpjpe_mm", "mpjae_deg", "mpjae_limbs_deg", "jitter_ratio", "foot_skate_mm")


@dataclass(frozen=True)
class Task:
    """One capture: the clip (a BVH path), the simulator's seed, where the phone stands
    (degrees from the performer's first facing), the cleaner measured (``offline`` or
    ``live`` with ``delay_frames``), whether it is the flawless capture that checks
    cleaning does no harm (seed ignored), whether the phone is hand-held, and whether to
    score the cleaning with the phone assumed at the session's origin too (TRIPOD)."""

    clip: str
    seed: int
    azimuth_deg: float = 0.0
    preset: str = "offline"
    delay_frames: int = 0
    flawless: bool = False
    handheld: bool = False
    tripod_too: bool = False  # also score TRIPOD


@lru_cache(maxsize=8)
def _truth(clip: str):
    from ..io.bvh import read_bvh
    from .reference import retarget_reference

    return retarget_reference(read_bvh(clip)).truth


def _method(name: str, raw, capture, task: Task):
    from ..clean import smooth
    from ..clean.pipeline import CleanOptions, clean_take

    if name == "raw capture":
        return raw
    if name == "moving average (5)":
        return smooth.moving_average(raw, 5)
    if name == "Butterworth 6 Hz":
        return smooth.butterworth(raw, 6.0)
    if name == "One Euro":
        return smooth.one_euro(raw)
    if name == TRIPOD:
        capture = replace(capture, camera=None)
    return clean_take(capture, CleanOptions(preset=task.preset, delay_frames=task.delay_frames))


def score(task: Task) -> dict:
    """``{"metrics": {method: [value per METRICS]}, "hits": [tp, fp, fn]}`` (detected
    glitch frames against the simulator's labels), or for a flawless task
    ``{"harm_mm": MPJPE of armocap clean on it}``."""
    from ..clean.detect import detect
    from ..convert import ConvertOptions, take_to_motion
    from ..take import lost_on_grid
    from .evaluate import evaluate
    from .simulate import FLAWLESS, SimParams, simulate

    truth = _truth(task.clip)
    if task.flawless:
        capture, _ = simulate(
            truth, SimParams(**FLAWLESS, camera_azimuth_deg=task.azimuth_deg, handheld=task.handheld), seed=1
        )
        return {"harm_mm": evaluate(_method("armocap clean", None, capture, task), truth).values["mpjpe_mm"]}
    capture, labels = simulate(
        truth, SimParams(camera_azimuth_deg=task.azimuth_deg, handheld=task.handheld), seed=task.seed
    )
    raw = take_to_motion(capture, ConvertOptions.as_captured())
    metrics = {}
    for name in METHODS + ((TRIPOD,) if task.tripod_too else ()):
        v = evaluate(_method(name, raw, capture, task), truth).values
        v["jitter_ratio"] = v["jitter"] / max(v["jitter_reference"], 1e-9)
        metrics[name] = [float(v[k]) for k in METRICS]
    found = detect(raw, lost=lost_on_grid(capture, raw.fps, raw.n_frames), camera=np.zeros(3)).glitch_frames()
    want = labels.glitch_frames()
    n = min(len(found), len(want))
    found, want = found[:n], want[:n]
    return {
        "metrics": metrics,
        "hits": [int((found & want).sum()), int((found & ~want).sum()), int((~found & want).sum())],
    }


@dataclass(frozen=True)
class FailureTask:
    """One capture with one failure alone (simulate.FAILURES key, ``"none"`` or
    ``"all"``), scored for the raw capture, the live cleaner without and with
    ``delay_frames`` of look-ahead, and the offline cleaner: where each cleaner's error
    comes from (``bench/live_breakdown.py``)."""

    clip: str
    kind: str
    seed: int = 1
    delay_frames: int = 4


BREAKDOWN = ("raw capture", "live, no look-ahead", "live, delayed", "offline clean")


def score_failure(task: FailureTask) -> dict:
    """``{method: (MPJPE mm, jitter x the truth's)}`` for the BREAKDOWN methods."""
    from ..clean.pipeline import CleanOptions, clean_take
    from ..convert import ConvertOptions, take_to_motion
    from .evaluate import evaluate
    from .simulate import SimParams, only, simulate

    truth = _truth(task.clip)
    capture, _ = simulate(truth, SimParams() if task.kind == "all" else only(task.kind), seed=task.seed)
    motions = (
        take_to_motion(capture, ConvertOptions.as_captured()),
        clean_take(capture, CleanOptions(preset="live")),
        clean_take(capture, CleanOptions(preset="live", delay_frames=task.delay_frames)),
        clean_take(capture),
    )
    out = {}
    for name, motion in zip(BREAKDOWN, motions):
        v = evaluate(motion, truth).values
        out[name] = (float(v["mpjpe_mm"]), float(v["jitter"] / max(v["jitter_reference"], 1e-9)))
    return out
