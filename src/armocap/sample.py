"""The built-in sample take: synthetic, made by this code, not captured.

Eight seconds at about 60 Hz on ARKit's 91-joint skeleton with an approximate
neutral T-pose (arkit.approximate_neutral_local): a walk in place with swinging
arms, both arms raised overhead and lowered, and a half turn. Like a real take it
has jittered time stamps, a short loss of tracking and joints ARKit never moves.
"""

from __future__ import annotations

import numpy as np

from . import arkit
from .choices import ARKIT_FPS
from .euler import euler_to_quats
from .synth import take_from_rotations
from .take import Take


def _smooth_step(t: np.ndarray, t0: float, t1: float) -> np.ndarray:
    x = np.clip((t - t0) / (t1 - t0), 0.0, 1.0)
    return x * x * (3 - 2 * x)


def sample_take(seconds: float = 8.0, fps: float = ARKIT_FPS, seed: int = 7) -> Take:
    """The sample take (see module doc). Deterministic for a given seed."""
    rng = np.random.default_rng(seed)
    names = arkit.joint_names()
    parents = arkit.joint_parents()
    neutral_local = arkit.approximate_neutral_local()
    n = int(round(seconds * fps))
    times = np.arange(n) / fps + rng.uniform(-0.002, 0.002, n)
    times[0] = 0.0
    t = times
    j = {name: k for k, name in enumerate(names)}
    euler = np.zeros((n, len(names), 3))  # intrinsic XYZ degrees, BVH space

    walk = 1.0 - _smooth_step(t, 2.6, 3.2)  # walking for the first three seconds
    phase = 2 * np.pi * 0.9 * t
    swing = np.sin(phase) * walk
    for side, sign in (("left", 1.0), ("right", -1.0)):
        s = sign * swing
        euler[:, j[f"{side}_upLeg_joint"], 0] = -30.0 * np.maximum(s, 0) + 8.0 * np.minimum(s, 0) * -1
        euler[:, j[f"{side}_leg_joint"], 0] = 55.0 * np.maximum(s, 0) * walk
        euler[:, j[f"{side}_arm_joint"], 0] = 25.0 * s
    raise_ = _smooth_step(t, 3.0, 4.0) - _smooth_step(t, 4.6, 5.6)
    lowered = -70.0 * (1 - raise_) + 75.0 * raise_  # arms down at the sides -> overhead
    euler[:, j["left_arm_joint"], 2] = lowered
    euler[:, j["right_arm_joint"], 2] = -lowered
    for side in ("left", "right"):
        euler[:, j[f"{side}_forearm_joint"], 1] = (15.0 + 10.0 * swing) * (1 if side == "left" else -1)
    for k in range(1, 8):
        euler[:, j[f"spine_{k}_joint"], 1] = 1.5 * np.sin(phase) * walk
        euler[:, j[f"spine_{k}_joint"], 0] = 1.0 * raise_
    for k in range(1, 5):
        euler[:, j[f"neck_{k}_joint"], 1] = -2.0 * np.sin(phase) * walk
    rotations = euler_to_quats(euler, "XYZ")

    # The anchor carries the heading: a half turn between 5.5 s and 8 s.
    heading = 180.0 * _smooth_step(t, 5.5, 7.8)
    sway = 2.0 * np.sin(phase) * walk
    rotations[:, 0] = euler_to_quats(np.stack([heading, sway, np.zeros(n)], 1), "YZX")  # heading, then sway
    # The phone sits 2.5 m in front of the performer, 1.2 m above the floor.
    hip_height = 0.955 + 0.02 * np.abs(np.sin(phase)) * walk - 0.01 * (1 - walk)
    root = np.stack([0.3 + 0.05 * np.sin(0.5 * t), hip_height - 1.2, -2.5 + 0.03 * np.sin(0.3 * t)], axis=1)

    take = take_from_rotations(names, parents, neutral_local, rotations, root, times, fps)
    take.source = {"app": "armocap sample", "synthetic": True, "seed": seed}
    lost = (t > 6.0) & (t < 6.25)  # the body is lost for a quarter second; ARKit keeps stale data
    take.tracked[lost] = False
    stale = np.flatnonzero(lost)
    if len(stale):
        take.anchors[stale] = take.anchors[stale[0] - 1]
        take.transforms[stale] = take.transforms[stale[0] - 1]
    return take
