"""How far the joints ARKit freezes are from the truth, which the yardstick cannot see.

    python bench/leaf_angles.py [--seeds 1] [--clips PATTERN]

The yardstick (bench/accuracy.py) scores the 30 body joints' positions and the solved
joints' angles; a head, hand or foot turning about its own joint moves none of those. This
prints, per clip, the mean angle between the raw capture and the truth of the head's turn
relative to the chest (spine_7), each hand's relative to its forearm and each foot's
relative to its shin (both sides averaged): what a frozen extremity costs, and what a
stage that moves it (issue 27) can win back.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
from lab_clips import lab_clips

from armocap import ConvertOptions, read_bvh, take_to_motion
from armocap.arkit import SIDES
from armocap.lab.reference import retarget_reference
from armocap.lab.simulate import simulate
from armocap.transforms import quat_angle, quat_inverse, quat_multiply

LEAVES = {
    "head / chest": [("head_joint", "spine_7_joint")],
    "hand / forearm": [(f"{s}_hand_joint", f"{s}_forearm_joint") for s in SIDES],
    "foot / shin": [(f"{s}_foot_joint", f"{s}_leg_joint") for s in SIDES],
}


def leaf_errors_deg(truth, capture) -> dict[str, float]:
    """Mean angle (degrees) between capture and truth of each LEAVES turn, over frames."""
    t = take_to_motion(truth, ConvertOptions.as_captured())
    c = take_to_motion(capture, ConvertOptions.as_captured())
    n = min(t.n_frames, c.n_frames)
    qt, qc = t.world()[0][:n], c.world()[0][:n]
    ix = t.skeleton.names.index

    def rel(q, leaf, base):
        return quat_multiply(quat_inverse(q[:, ix(base)]), q[:, ix(leaf)])

    return {
        group: float(np.mean([np.degrees(quat_angle(rel(qt, a, b), rel(qc, a, b))).mean() for a, b in pairs]))
        for group, pairs in LEAVES.items()
    }


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=1)
    ap.add_argument("--clips", default="*.bvh")
    args = ap.parse_args()
    clips = lab_clips(args.clips)
    if clips is None:
        return 2  # measured nothing (lab_clips said where it looked)
    print(f"{'clip':<45}" + "".join(f"{g:>16}" for g in LEAVES))
    rows = []
    for clip in clips:
        truth = retarget_reference(read_bvh(clip)).truth
        per_seed = [leaf_errors_deg(truth, simulate(truth, seed=s)[0]) for s in range(1, args.seeds + 1)]
        row = [np.mean([e[g] for e in per_seed]) for g in LEAVES]
        rows.append(row)
        print(f"{clip.name:<45}" + "".join(f"{v:>16.1f}" for v in row))
    print(f"{'mean (degrees, raw capture vs truth)':<45}" + "".join(f"{v:>16.1f}" for v in np.mean(rows, axis=0)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
