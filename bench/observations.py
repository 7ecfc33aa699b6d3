"""What the simulated phone's camera sees: the Vision-like observations' statistics.

    python bench/observations.py [--clips PATTERN] [--seed 1] [--portrait]

For every clip in ../shared/mocap: retarget it (the truth), simulate a capture on a
tripod and hand-held with the default observation model, and print per capture the
analysis rate and mean delay, the share of hands found, missed (in view), hidden behind
the torso and outside the image, and the share of images with a face found or turned
away (armocap.lab.observe; docs/accuracy-lab.md). One process, a few seconds a clip.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
from lab_clips import lab_clips

from armocap import read_bvh
from armocap.lab.reference import retarget_reference
from armocap.lab.simulate import SimParams, simulate


def stats(truth, handheld: bool, portrait: bool, seed: int) -> dict:
    """One capture's observation statistics (shares of the analysed images)."""
    cap, labels = simulate(truth, SimParams(handheld=handheld, portrait=portrait), seed=seed)
    rows = np.flatnonzero(cap.vision.present)
    j = {n: k for k, n in enumerate(labels.joints)}
    hands = [j["left_hand_joint"], j["right_hand_joint"]]
    share = {k: labels.masks[f"vision_{k}"][rows][:, hands].mean() for k in ("missed", "occluded", "outside")}
    return {
        "rate": len(rows) / cap.duration,
        "delay_ms": 1000 * labels.vision["delay_s"][rows].mean(),
        "found": (labels.vision["hand_slot"][rows] >= 0).mean(),
        **share,
        "face": cap.vision.face_present()[rows].mean(),
        "away": labels.masks["vision_away"][rows, j["head_joint"]].mean(),
    }


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--clips", default="*.bvh")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--portrait", action="store_true")
    args = ap.parse_args()
    clips = lab_clips(args.clips)
    if clips is None:
        return 0
    head = f"{'clip':40s} {'phone':9s} {'Hz':>5s} {'delay ms':>8s} {'hands found':>11s} {'missed':>6s}"
    print(head + f" {'occluded':>8s} {'outside':>7s} {'face':>5s} {'away':>5s}")
    for clip in clips:
        truth = retarget_reference(read_bvh(clip)).truth
        for handheld in (False, True):
            s = stats(truth, handheld, args.portrait, args.seed)
            print(
                f"{clip.stem:40s} {'hand-held' if handheld else 'tripod':9s} {s['rate']:5.1f} {s['delay_ms']:8.0f}"
                f" {s['found']:11.2f} {s['missed']:6.2f} {s['occluded']:8.2f} {s['outside']:7.2f}"
                f" {s['face']:5.2f} {s['away']:5.2f}"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
