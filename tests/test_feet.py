"""Ankles and toes from the floor and the leg: a foot in contact ends flat on the floor,
heel strike pitches the toes up and toe-off down, limits hold, live agrees."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from armocap import ConvertOptions, sample_take, take_to_motion
from armocap.clean.feet import FeetParams, fit_floor, foot_contacts, rest_ankle_height
from armocap.extremities.evidence import SOURCE_FLOOR, SOURCE_LEG
from armocap.extremities.feet import ANKLE_LIMITS_DEG, LiveFeet, solve_feet
from armocap.intervals import true_runs
from armocap.motion import Motion

FPS = 60.0


def _angle(v):
    """(N, 3) -> (N,) the angle of a sagittal vector from straight down, positive forward."""
    return np.arctan2(v[:, 2], -v[:, 1])


def synthetic_walk(seconds: float = 4.0, speed: float = 1.2) -> Motion:
    """A walk along +Z on ARKit's body skeleton: each ankle planted for 60 % of a 1 s
    cycle at its planted height over a floor at y = 0, swung 1.2 m ahead in the rest;
    hips and knees by two-bone IK in the sagittal plane, the feet rigid to the shins
    (ARKit's frozen ankles)."""
    base = take_to_motion(sample_take(seconds=0.5), ConvertOptions.as_captured("body"))
    sk = base.skeleton
    n = int(seconds * FPS)
    t = np.arange(n) / FPS
    q = np.zeros((n, sk.n_joints, 4))
    q[..., 3] = 1.0
    tr = np.broadcast_to(sk.offsets, (n, sk.n_joints, 3)).copy()
    rest = sk.rest_positions()
    names = sk.names
    planted = rest_ankle_height(rest, names.index("left_foot_joint"), names.index("left_toes_joint"))
    toe_drop = rest[names.index("left_foot_joint"), 1] - rest[names.index("left_toes_joint"), 1]
    hip_h = 0.78 + planted
    root = np.stack([np.zeros(n), np.full(n, hip_h - rest[names.index("left_upLeg_joint"), 1]), speed * t], 1)
    tr[:, 0] = root
    stance, cycle, half_stride = 0.6, 1.0, speed * 0.6 / 2
    for side, shift in (("left", 0.0), ("right", 0.5)):
        up, knee, ankle = (names.index(f"{side}_{j}_joint") for j in ("upLeg", "leg", "foot"))
        thigh, shin = sk.offsets[knee], sk.offsets[ankle]
        l1, l2 = np.linalg.norm(thigh[1:]), np.linalg.norm(shin[1:])
        phase = ((t + shift) % cycle) / cycle
        k = np.floor((t + shift) / cycle)
        land = speed * (k * cycle - shift) + half_stride  # where this cycle's stance ankle lands
        s = np.clip((phase - stance) / (1 - stance), 0, 1)
        az = np.where(phase < stance, land, land + (speed * cycle) * s)
        ay = planted + np.where(phase < stance, 0.0, 0.08 * np.sin(np.pi * s))
        hip = root + rest[up] - rest[0]
        d = np.stack([np.zeros(n), ay - hip[:, 1], az - hip[:, 2]], 1)
        dist = np.minimum(np.linalg.norm(d, axis=1), 0.999 * (l1 + l2))
        a_d = _angle(d)
        a1 = a_d + np.arccos(np.clip((l1**2 + dist**2 - l2**2) / (2 * l1 * dist), -1, 1))
        a2 = a_d - np.arccos(np.clip((l2**2 + dist**2 - l1**2) / (2 * l2 * dist), -1, 1))
        th_hip = _angle(thigh[None])[0] - a1  # a turn about +X by th moves a vector's angle by -th
        th_knee = _angle(shin[None])[0] - a2 - th_hip
        q[:, up] = Rotation.from_euler("X", th_hip[:, None]).as_quat()
        q[:, knee] = Rotation.from_euler("X", th_knee[:, None]).as_quat()
    assert toe_drop > 0
    return Motion(sk, FPS, q, tr)


@pytest.fixture(scope="module")
def walk():
    return synthetic_walk()


def _foot_pitch_deg(motion: Motion, side: str) -> np.ndarray:
    """(F,) the foot's pitch over the horizontal, degrees, toes up positive."""
    wq, _ = motion.world()
    f = Rotation.from_quat(wq[:, motion.skeleton.index(f"{side}_foot_joint")]).apply([0.0, 0.0, 1.0])
    return np.degrees(np.arctan2(f[:, 1], np.hypot(f[:, 0], f[:, 2])))


def _contacts(motion: Motion, side: str) -> np.ndarray:
    """The contacts as the cleaning feet stage finds them (its own functions)."""
    pos = motion.positions()
    names = motion.skeleton.names
    a, t = names.index(f"{side}_foot_joint"), names.index(f"{side}_toes_joint")
    floor = fit_floor(pos[:, [names.index("left_toes_joint"), names.index("right_toes_joint")]])
    planted = rest_ankle_height(motion.skeleton.rest_positions(), a, t)
    return foot_contacts(pos[:, a], pos[:, t], motion.fps, floor, planted, FeetParams())


def test_the_walk_is_a_walk(walk):
    """The fixture itself: ARKit's rigid foot pitches with the shin (toes up at heel
    strike, down at toe-off), and each foot has contacts."""
    for side in ("left", "right"):
        c = _contacts(walk, side)
        runs = true_runs(c)
        assert len(runs) >= 3
        pitch = _foot_pitch_deg(walk, side)
        a, b = runs[1]
        assert pitch[a] > 10 and pitch[b - 1] < -10


@pytest.mark.parametrize("side", ["left", "right"])
def test_a_foot_in_contact_ends_flat_on_the_floor(walk, side):
    m = walk.replace(walk.rotations.copy())
    before = _foot_pitch_deg(m, side)
    report = solve_feet(m)
    contact = report[side] == SOURCE_FLOOR
    assert contact.sum() > 0.4 * m.n_frames
    pitch = _foot_pitch_deg(m, side)
    pos = m.positions()
    names = m.skeleton.names
    # heel down (the ankle at its planted height): flat; heel rising: pivoting on the ball
    planted = rest_ankle_height(
        m.skeleton.rest_positions(), names.index(f"{side}_foot_joint"), names.index(f"{side}_toes_joint")
    )
    heel_down = contact & (pos[:, names.index(f"{side}_foot_joint"), 1] - report["floor_m"] < planted + 0.005)
    assert heel_down.sum() > 0.8 * contact.sum()
    # flat where the ankle can bend that far: a shin leaning back more than the
    # dorsiflexion limit keeps the foot at the limit (the heel would lift)
    reach = before > ANKLE_LIMITS_DEG["pitch"][0] + 0.5
    assert (heel_down & reach).sum() > 0.6 * contact.sum()
    assert np.abs(pitch[heel_down & reach]).max() < 0.5
    at_limit = heel_down & ~reach
    ankle_pitch = np.degrees(
        Rotation.from_quat(m.rotations[at_limit, names.index(f"{side}_foot_joint")]).as_euler("YXZ")[:, 1]
    )
    assert np.allclose(ankle_pitch, ANKLE_LIMITS_DEG["pitch"][0], atol=0.6)
    assert (pitch[contact & ~heel_down] <= 1e-9).all()
    assert np.abs(before[contact]).max() > 15  # ARKit's was far from flat
    toes = end = names.index(f"{side}_toes_joint")
    assert np.abs(pos[contact & reach, toes, 1] - report["floor_m"]).max() < 0.005
    # the toes flat too: their +Z level
    wq, _ = m.world()
    fz = Rotation.from_quat(wq[heel_down & reach, end]).apply([0.0, 0.0, 1.0])
    assert np.abs(fz[:, 1]).max() < 0.01
    assert set(np.unique(report[side])) <= {SOURCE_FLOOR, SOURCE_LEG}


@pytest.mark.parametrize("side", ["left", "right"])
def test_heel_strike_and_toe_off_pitch_signs(walk, side):
    """Entering a contact (heel strike) the toes are up; leaving it (toe-off) down, and
    pushed further down than ARKit's rigid foot."""
    m = walk.replace(walk.rotations.copy())
    rigid = _foot_pitch_deg(walk, side)
    report = solve_feet(m)
    pitch = _foot_pitch_deg(m, side)
    runs = true_runs(report[side] == SOURCE_FLOOR)
    checked = 0
    for a, b in runs:
        if a < 10 or b > m.n_frames - 10:
            continue
        before, after = pitch[a - 3 : a], pitch[b + 3 : b + 8]
        assert (before > 2).all(), before
        assert (after < -3).all(), after
        assert (after < rigid[b + 3 : b + 8]).all()
        checked += 1
    assert checked >= 2


def test_ankle_limits_hold(walk):
    m = walk.replace(walk.rotations.copy())
    solve_feet(m)
    for side in ("left", "right"):
        k = m.skeleton.index(f"{side}_foot_joint")
        yaw, pitch, roll = np.degrees(Rotation.from_quat(m.rotations[:, k]).as_euler("YXZ")).T
        lo, hi = ANKLE_LIMITS_DEG["pitch"]
        assert pitch.min() >= lo - 1e-6 and pitch.max() <= hi + 1e-6
        assert np.abs(yaw).max() <= ANKLE_LIMITS_DEG["yaw"][1] + 1e-6


def test_only_feet_change(walk):
    m = walk.replace(walk.rotations.copy())
    solve_feet(m)
    feet = [m.skeleton.index(f"{s}_{j}_joint") for s in ("left", "right") for j in ("foot", "toes")]
    others = np.setdiff1d(np.arange(m.skeleton.n_joints), feet)
    assert np.array_equal(m.rotations[:, others], walk.rotations[:, others])
    assert not np.allclose(m.rotations[:, feet], walk.rotations[:, feet])


def test_live_feet_agree_with_offline_in_contact():
    """Frame by frame, causally: flat in the middle of the contacts the offline solve
    finds (live, a contact starts once its test has held min_contact_s on ankles
    averaged over the last smooth_frames, then ramps in over blend_frames: 6 + 3 + 5
    frames late at 60 Hz, against the offline test's centred average)."""
    walk = synthetic_walk(8.0)
    m = walk.replace(walk.rotations.copy())
    report = solve_feet(walk.replace(walk.rotations.copy()))
    live = LiveFeet(m.skeleton.names, m.skeleton.rest_positions(), m.fps)
    wq, pos = walk.world()
    q = m.rotations
    for f in range(m.n_frames):
        live.step(q[f], wq[f], pos[f])
    pitch = _foot_pitch_deg(m, "left")
    inner = np.zeros(m.n_frames, bool)
    for a, b in true_runs(report["left"] == SOURCE_FLOOR):
        inner[a + 16 : b - 3] = True
    inner &= _foot_pitch_deg(walk, "left") > ANKLE_LIMITS_DEG["pitch"][0] + 0.5  # the ankle can bend that far
    assert inner.sum() > 30
    assert np.abs(pitch[inner]).max() < 1.0
