"""Ankles and toes from the floor and the leg: a foot in contact ends flat on the floor,
heel strike pitches the toes up and toe-off down, limits hold, live agrees."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from armocap import ConvertOptions, sample_take, take_to_motion
from armocap.clean.feet import FeetParams, fit_floor, foot_contacts, rest_ankle_height
from armocap.extremities.evidence import SOURCE_ARKIT, SOURCE_FLOOR, SOURCE_LEG
from armocap.extremities.feet import ANKLE_LIMITS_DEG, LiveFeet, is_frozen, solve_feet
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


def standing(seconds: float = 2.0, hip_yaw_deg: float = 30.0, hip_deg: float = 15.0, knee_deg: float = -35.0) -> Motion:
    """A hand-made contact: ARKit's body skeleton standing still for ``seconds``, each
    thigh turned ``hip_yaw_deg`` about +Y (out to its side) and swung ``hip_deg`` forward
    about +X, each knee bent ``knee_deg``; the feet rigid to the shins (ARKit's frozen
    ankles), so far from flat."""
    base = take_to_motion(sample_take(seconds=0.5), ConvertOptions.as_captured("body"))
    sk = base.skeleton
    n = int(seconds * FPS)
    q = np.zeros((n, sk.n_joints, 4))
    q[..., 3] = 1.0
    tr = np.broadcast_to(sk.offsets, (n, sk.n_joints, 3)).copy()
    tr[:, 0] = [0.0, 1.0, 0.0]
    for side, sign in (("left", 1.0), ("right", -1.0)):
        up, knee = sk.index(f"{side}_upLeg_joint"), sk.index(f"{side}_leg_joint")
        q[:, up] = Rotation.from_euler("YX", [sign * hip_yaw_deg, -hip_deg], degrees=True).as_quat()
        q[:, knee] = Rotation.from_euler("X", -knee_deg, degrees=True).as_quat()
    return Motion(sk, FPS, q, tr)


def _tilted(m: Motion, turn: Rotation) -> Motion:
    """``m`` with its whole world turned by ``turn`` (about the origin)."""
    q, tr = m.rotations.copy(), m.translations.copy()
    q[:, 0] = (turn * Rotation.from_quat(q[:, 0])).as_quat()
    tr[:, 0] = turn.apply(tr[:, 0])
    return m.replace(q, tr)


@pytest.mark.parametrize("slope_deg", [0.0, 12.0])
def test_a_planted_foot_lies_flat_on_a_known_floor(slope_deg):
    """On a level floor and on a sloped one (the whole world turned by 12 deg about +Z
    and 4.8 about +X, its normal given): the sole's normal (the foot's +Y) within 1 deg of the floor's normal, the
    toes flat on it too, on every frame of the contact; ARKit's rigid feet were 20+ deg
    off. Solved as level, the sloped floor's feet are off by the slope."""
    turn = Rotation.from_euler("ZX", [slope_deg, 0.4 * slope_deg], degrees=True)
    normal = turn.apply([0.0, 1.0, 0.0])
    rigid = _tilted(standing(), turn)
    for given in (normal, None):
        if given is None and slope_deg == 0:
            continue
        m = rigid.replace(rigid.rotations.copy())
        report = solve_feet(m, normal=given)
        wq, _ = m.world()
        for side in ("left", "right"):
            assert (report[side] == SOURCE_FLOOR).all()
            for j in ("foot", "toes"):
                up = Rotation.from_quat(wq[:, m.skeleton.index(f"{side}_{j}_joint")]).apply([0.0, 1.0, 0.0])
                off = np.degrees(np.arccos(np.clip(up @ normal, -1, 1)))
                if given is None:  # solved level (and within the ankle's limits): not on the slope
                    assert off.min() > 5.0, (side, j)
                else:
                    assert off.max() < 1.0, (side, j, off.max())
    before = Rotation.from_quat(rigid.world()[0][:, rigid.skeleton.index("left_foot_joint")]).apply([0.0, 1.0, 0.0])
    assert np.degrees(np.arccos(np.clip(before @ normal, -1, 1))).min() > 15


@pytest.mark.parametrize("hip_yaw_deg", [-20.0, 0.0, 35.0])
def test_a_planted_foots_heading_follows_the_leg(hip_yaw_deg):
    """The flat foot points where the shin heads (its world YXZ yaw, scipy's): the leg
    turned out by 35 deg or in by 20 turns the planted foot with it, within 1e-6 deg."""
    m = standing(hip_yaw_deg=hip_yaw_deg)
    shin_wq, _ = m.world()
    solve_feet(m)
    wq, _ = m.world()
    for side in ("left", "right"):
        shin = Rotation.from_quat(shin_wq[:, m.skeleton.index(f"{side}_leg_joint")]).as_euler("YXZ", degrees=True)
        foot = Rotation.from_quat(wq[:, m.skeleton.index(f"{side}_foot_joint")]).as_euler("YXZ", degrees=True)
        assert np.abs(foot[:, 0] - shin[:, 0]).max() < 1e-6
        assert np.abs(foot[:, 1:]).max() < 1e-6  # flat: no pitch, no roll
        assert abs(shin[0, 0]) >= 0.5 * abs(hip_yaw_deg)  # the leg is turned


def test_between_contacts_the_foot_is_the_swing_model_faded_in_and_out(walk):
    """Away from contacts the foot is ARKit's rigid foot turned down by
    SWING_PLANTAR_GAIN of the shin's lean behind (computed here with scipy from the
    shin's vector); within blend_frames of a contact the SLERP of that and the flat
    foot by the ramp 1 - k / (blend_frames + 1), k frames out."""
    from scipy.spatial.transform import Slerp

    from armocap.clean.feet import _blend
    from armocap.extremities.feet import SWING_PLANTAR_GAIN

    m = walk.replace(walk.rotations.copy())
    wq, pos = walk.world()
    report = solve_feet(m)
    names = m.skeleton.names
    p = FeetParams()
    for side in ("left", "right"):
        knee, ankle = names.index(f"{side}_leg_joint"), names.index(f"{side}_foot_joint")
        contact = report[side] == SOURCE_FLOOR
        w = _blend(contact, p.blend_frames)
        leg = Rotation.from_quat(wq[:, knee])
        rigid = leg * Rotation.from_quat(walk.rotations[:, ankle])
        psi = rigid.as_euler("YXZ")[:, 0]
        shin = pos[:, ankle] - pos[:, knee]
        lean = np.arctan2(shin[:, 0] * np.sin(psi) + shin[:, 2] * np.cos(psi), -shin[:, 1])
        swing = rigid * Rotation.from_euler("X", SWING_PLANTAR_GAIN * np.maximum(-lean, 0)[:, None])
        got = Rotation.from_quat(m.rotations[:, ankle])
        pitch = np.degrees(got.as_euler("YXZ")[:, 1])
        free = (pitch > ANKLE_LIMITS_DEG["pitch"][0] + 0.1) & (pitch < ANKLE_LIMITS_DEG["pitch"][1] - 0.1)
        away = (w == 0) & free
        assert away.sum() > 0.2 * m.n_frames
        err = np.degrees((got[away].inv() * (leg[away].inv() * swing[away])).magnitude())
        assert err.max() < 1e-6
        ramp = (w > 0) & (w < 1) & free
        assert ramp.sum() >= 4 * p.blend_frames
        flat = Rotation.from_euler("Y", psi[:, None])
        want = [Slerp([0, 1], Rotation.concatenate([swing[k], flat[k]]))(w[k]) for k in np.flatnonzero(ramp)]
        # (in the ramp the heel may be up: only frames where the flat target is flat, ankle at its planted height)
        err = np.degrees((got[ramp].inv() * (leg[ramp].inv() * Rotation.concatenate(want))).magnitude())
        assert np.median(err) < 1e-6


def test_live_equals_offline_on_a_standing_contact():
    """Standing still, every frame a contact: once the live contact has opened and ramped
    in (min_contact_s + blend_frames), live and offline give the same rotations."""
    m = standing(seconds=2.0)
    off = m.replace(m.rotations.copy())
    solve_feet(off)
    live = m.replace(m.rotations.copy())
    feet = LiveFeet(m.skeleton.names, m.skeleton.rest_positions(), m.fps)
    wq, pos = m.world()
    for f in range(m.n_frames):
        feet.step(live.rotations[f], wq[f], pos[f])
    p = FeetParams()
    start = int(p.min_contact_s * FPS) + p.blend_frames + 1
    joints = [m.skeleton.index(f"{s}_{j}_joint") for s in ("left", "right") for j in ("foot", "toes")]
    assert np.abs(live.rotations[start:, joints] - off.rotations[start:, joints]).max() < 1e-12
    assert not np.allclose(live.rotations[:, joints], m.rotations[:, joints])


def test_feet_that_move_are_left_as_they_are():
    """No harm: a side whose captured ankle moves (a source that measured it, a flawless
    capture) is not solved, offline or live, to the bit; the frozen side still is."""
    m = standing()
    ankle = m.skeleton.index("left_foot_joint")
    t = np.arange(m.n_frames) / FPS
    m.rotations[:, ankle] = Rotation.from_euler("X", 10 * np.sin(t)[:, None], degrees=True).as_quat()
    before = m.rotations.copy()
    report = solve_feet(m)
    assert report["moving"] == ["left"] and (report["left"] == SOURCE_ARKIT).all()
    left = [ankle, m.skeleton.index("left_toes_joint")]
    assert np.array_equal(m.rotations[:, left], before[:, left])
    right = m.skeleton.index("right_foot_joint")
    assert not np.allclose(m.rotations[:, right], before[:, right])
    live = m.replace(before.copy())
    feet = LiveFeet(m.skeleton.names, m.skeleton.rest_positions(), m.fps)
    wq, pos = live.world()
    codes = [feet.step(live.rotations[f], wq[f], pos[f])["left"] for f in range(m.n_frames)]
    assert np.array_equal(live.rotations[:, left], before[:, left]) and set(codes) == {SOURCE_ARKIT}
    assert not np.allclose(live.rotations[:, right], before[:, right])
    # ARKit's float32 transforms made local again stay frozen
    assert is_frozen(np.round(before[:, m.skeleton.index("right_foot_joint")] + 1e-7, 6))


def test_a_jittery_capture_keeps_its_contacts_and_stays_flat():
    """Regression (the lab's captures): ARKit's ankle jitters by centimetres a frame and
    now and then a leg is thrown down. On a standing take with the root shaken by 2 cm
    white noise and dropped 12 cm for 4 frames each second, the contact holds on nearly
    every frame away from the drops and the feet stay flat there. Before, the raw speed test
    missed the shaken frames and the floor, fitted to the lowest ankles, lay under the
    drops: every contact pivoted on the toes."""
    m = standing(seconds=4.0)
    rng = np.random.default_rng(3)
    m.translations[:, 0] += rng.normal(0.0, 0.02, (m.n_frames, 3))
    drops = (np.arange(m.n_frames) % int(FPS)) < 4
    m.translations[drops, 0, 1] -= 0.12
    report = solve_feet(m)
    wq, _ = m.world()
    calm = ~np.convolve(drops, np.ones(2 * 7 + 1), "same").astype(bool)  # away from the drops
    for side in ("left", "right"):
        assert (report[side] == SOURCE_FLOOR)[calm].mean() > 0.95
        up = Rotation.from_quat(wq[:, m.skeleton.index(f"{side}_foot_joint")]).apply([0.0, 1.0, 0.0])
        tilt = np.degrees(np.arccos(np.clip(up[:, 1], -1, 1)))
        assert np.median(tilt[calm]) < 1.0


def test_a_rising_heel_pivots_the_foot_on_its_ball_and_bends_the_toes():
    """A contact whose ankle rises slowly by 4 cm (the heel lifting before toe-off, the
    floor fitted under the standing part): the foot pitches down about the ball just so
    far that the toes joint stays the heel's dead band above the floor (the angle found
    here by root-finding on the rest geometry), and the toes stay flat, bent at the ball
    by the same angle."""
    from scipy.optimize import brentq

    from armocap.extremities.feet import HEEL_DEAD_BAND_M

    m = standing(seconds=3.0, hip_yaw_deg=0.0, hip_deg=0.0, knee_deg=0.0)
    rise = np.clip((np.arange(m.n_frames) / FPS - 2.0) / 0.8, 0.0, 1.0) * 0.04  # 5 cm/s at most
    m.translations[:, 0, 1] += rise
    report = solve_feet(m)
    wq, pos = m.world()
    names = m.skeleton.names
    rest = m.skeleton.rest_positions()
    ankle, toe = names.index("left_foot_joint"), names.index("left_toes_joint")
    ball = rest[toe] - rest[ankle]
    planted = rest_ankle_height(rest, ankle, toe)
    t = np.arange(m.n_frames) / FPS
    kinks = (np.abs(t - 2.0) < 0.07) | (np.abs(t - 2.8) < 0.07)  # where the solver's 0.1 s average bends the ramp
    up = (report["left"] == SOURCE_FLOOR) & (rise > HEEL_DEAD_BAND_M + 0.01) & ~kinks
    assert up.sum() > 10
    foot = Rotation.from_quat(wq[up, ankle])
    pitch = foot.as_euler("YXZ")[:, 1]
    height = pos[up, ankle, 1] - report["floor_m"]

    def toes_above_band(angle: float, h: float) -> float:
        return h + Rotation.from_euler("X", angle).apply(ball)[1] - HEEL_DEAD_BAND_M

    for k in range(len(pitch)):
        want = brentq(toes_above_band, 0.0, np.pi / 2, args=(height[k],))
        assert abs(pitch[k] - want) < np.radians(0.2), (k, np.degrees(pitch[k]), np.degrees(want))
    assert np.degrees(pitch).max() > 10  # a real pivot
    assert np.abs(pos[up, toe, 1] - report["floor_m"] - HEEL_DEAD_BAND_M).max() < 0.002
    toes_fwd = Rotation.from_quat(wq[up, toe]).apply([0.0, 0.0, 1.0])
    assert np.abs(toes_fwd[:, 1]).max() < 0.01  # flat
    bend = Rotation.from_quat(m.rotations[up, toe]).as_euler("YXZ")[:, 1]
    assert np.allclose(bend, -pitch, atol=np.radians(0.6))
    assert abs(planted - (rest[ankle, 1] - rest[toe, 1])) < 1e-12
