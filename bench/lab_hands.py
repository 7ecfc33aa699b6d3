"""A first look at the hand solver on the lab's simulated captures (not the yardstick).

    python bench/lab_hands.py bandai2_wave-both-hands_normal_001.bvh [--exact]

The clip (../shared/mocap) retargeted to ARKit (lab.reference), simulated (lab.simulate,
tripod and hand-held; ``--exact``: every observation failure off, lab.observe.EXACT),
the capture converted as captured and its hands solved. Printed per wrist: the angle of
the hand's world rotation to the truth's, frozen and solved (median, p90), the capture's
forearm's own world error (what the limits relative to ARKit's forearm then fight), and
the fit counts. Printed, never asserted.
"""

from __future__ import annotations

import argparse
import os

import numpy as np

from armocap.convert import ConvertOptions, take_to_motion
from armocap.extremities.hands import solve_hands
from armocap.io.bvh import read_bvh
from armocap.lab.evaluate import _align_world
from armocap.lab.observe import EXACT
from armocap.lab.reference import retarget_reference
from armocap.lab.simulate import SimParams, simulate
from armocap.transforms import quat_angle


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("clip")
    ap.add_argument("--exact", action="store_true")
    args = ap.parse_args()
    shared = os.environ.get("ARMOCAP_SHARED", "/work/shared")
    truth = retarget_reference(read_bvh(os.path.join(shared, "mocap", args.clip))).truth
    true_q, true_p = take_to_motion(truth, ConvertOptions.as_captured("all")).world()
    for handheld in (False, True):
        params = SimParams(handheld=handheld, **(EXACT if args.exact else {}))
        capture, _ = simulate(truth, params, seed=1)
        motion = take_to_motion(capture, ConvertOptions.as_captured("all"))
        # the simulator puts the truth in the phone's world: turned back as the lab's
        # evaluation does (one yaw from the roots' headings; lab.evaluate)
        n = min(motion.n_frames, len(true_p))
        cap_q, cap_p = motion.world()
        turned, _ = _align_world(true_q[:n], true_p[:n], cap_q[:n], cap_p[:n])
        true_world = turned
        solution = solve_hands(motion, capture)
        frozen, solved = motion.world()[0], solution.apply(motion).world()[0]
        names = motion.skeleton.names
        for side in ("left", "right"):
            j, fa = names.index(f"{side}_hand_joint"), names.index(f"{side}_forearm_joint")
            e0 = np.degrees(quat_angle(frozen[:n, j], true_world[:n, j]))
            e = np.degrees(quat_angle(solved[:n, j], true_world[:n, j]))
            ef = np.degrees(quat_angle(frozen[:n, fa], true_world[:n, fa]))
            print(
                f"{args.clip} {'hand-held' if handheld else 'tripod'} {side} wrist (world): frozen median "
                f"{np.median(e0):.1f} p90 {np.percentile(e0, 90):.1f}; solved median {np.median(e):.1f} p90 "
                f"{np.percentile(e, 90):.1f}; forearm median {np.median(ef):.1f}; {solution.stats[f'{side} wrist']}"
            )


if __name__ == "__main__":
    main()
