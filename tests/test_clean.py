"""Cleaning, stage by stage on constructed cases with known answers, and the pipeline."""

import copy

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from armocap import ArmocapError, ConvertOptions, arkit, sample_take, take_to_motion
from armocap.clean.depth import resolve_depth
from armocap.clean.detect import detect
from armocap.clean.feet import lock_feet
from armocap.clean.fill import fill_positions, fill_rotations
from armocap.clean.live import LiveCleaner
from armocap.clean.pipeline import CleanOptions, clean, clean_take
from armocap.clean.smooth import butterworth, moving_average, one_euro
from armocap.lab.evaluate import evaluate
from armocap.motion import Motion
from armocap.transforms import quat_angle

ONLY_FILL = CleanOptions(smooth=False, feet=False)


@pytest.fixture(scope="module")
def motion():
    take = sample_take(seconds=4.0)
    take.times = np.arange(take.n_frames) / take.fps
    take.tracked[:] = True
    return take_to_motion(take, ConvertOptions.as_captured("body"))


def _with_rotations(m, q, tr=None):
    return Motion(m.skeleton, m.fps, q, m.translations if tr is None else tr, m.position_channels)


def test_single_frame_spike_is_removed_and_neighbours_untouched(motion):
    q = motion.rotations.copy()
    j = motion.skeleton.names.index("left_forearm_joint")
    f = 100
    spike = Rotation.from_rotvec([0.0, 0.0, np.radians(60)])
    q[f, j] = (spike * Rotation.from_quat(q[f, j])).as_quat()
    out = clean(_with_rotations(motion, q), options=ONLY_FILL)
    assert np.degrees(quat_angle(out.rotations[f, j], motion.rotations[f, j])) < 1.0
    others = np.ones(motion.n_frames, bool)
    others[f] = False
    assert np.array_equal(out.rotations[others], q[others])


def test_gap_is_filled_on_the_great_circle():
    a = Rotation.from_euler("xyz", [10, 20, 30], degrees=True).as_quat()
    b = Rotation.from_euler("xyz", [60, -40, 90], degrees=True).as_quat()
    q = np.tile(a, (12, 1, 1))
    q[6:] = b
    bad = np.zeros((12, 1), bool)
    bad[3:6] = True  # frames 3, 4, 5 lost between a (2) and b (6)
    out, held = fill_rotations(q, bad, max_gap=10)
    total = quat_angle(a, b)
    for f in (3, 4, 5):
        assert quat_angle(a, out[f, 0]) + quat_angle(out[f, 0], b) == pytest.approx(total, abs=1e-9)
        assert quat_angle(a, out[f, 0]) == pytest.approx(total * (f - 2) / 4, abs=1e-9)
    assert not held.any()
    # longer than max_gap: held at the last good value, and reported
    out, held = fill_rotations(q, bad, max_gap=2)
    assert held[3:6, 0].all() and np.allclose(out[3:6, 0], a)


def test_root_gap_cubic():
    t = np.arange(20.0)
    x = np.stack([t**2 * 0.01, t * 0.0, t**3 * 0.001], axis=1)  # a cubic: the spline is exact
    bad = np.zeros(20, bool)
    bad[8:12] = True
    noisy = x.copy()
    noisy[bad] = 99.0
    out, held = fill_positions(noisy, bad, max_gap=10)
    assert np.abs(out - x).max() < 1e-9 and not held.any()


def test_detect_finds_a_flipped_heading(motion):
    q = motion.rotations.copy()
    turn = Rotation.from_euler("y", 90, degrees=True)
    q[50:56, 0] = (turn * Rotation.from_quat(q[50:56, 0])).as_quat()
    det = detect(_with_rotations(motion, q))
    found = det.glitch[:, 0]
    assert found[50:56].all()
    assert found.sum() <= 8


def _unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _mirror(d, v):
    """(F, 3) unit directions d reflected in depth about the unit rays v: d - 2 (d.v) v."""
    return d - 2 * np.sum(d * v, axis=-1, keepdims=True) * v


def _turned(motion, q, rows, j, frm, to):
    """q with joint j's subtree turned in the world on ``rows``, by the shortest rotation
    taking the unit directions ``frm`` (R, 3) to ``to`` (R, 3)."""
    from armocap.skeleton import forward_kinematics

    parents = motion.skeleton.parents
    world_q, _ = forward_kinematics(parents, q[rows], motion.translations[rows])
    delta = np.concatenate([np.cross(frm, to), 1 + np.sum(frm * to, axis=-1, keepdims=True)], axis=-1)
    delta /= np.linalg.norm(delta, axis=-1, keepdims=True)
    gp = Rotation.from_quat(world_q[:, parents[j]])
    q = q.copy()
    q[rows, j] = (gp.inv() * Rotation.from_quat(delta) * gp * Rotation.from_quat(q[rows, j])).as_quat()
    return q


def _reflected_forearm(motion, distance=2.0):
    """The motion's left forearm reflected in depth on frames 60-80, seen from a camera
    ``distance`` metres from the elbow along the forearm (and 0.3 m aside): (q, camera,
    rows, joint)."""
    from armocap.skeleton import forward_kinematics

    names = motion.skeleton.names
    j = names.index("left_forearm_joint")
    hand = names.index("left_hand_joint")
    _, pos = forward_kinematics(motion.skeleton.parents, motion.rotations, motion.translations)
    rows = slice(60, 80)
    d = _unit(pos[rows, hand] - pos[rows, j])
    side = np.cross(d[10], [0.0, 1.0, 0.0])
    camera = pos[70, j] + distance * d[10] + 0.3 * _unit(side)  # the forearm points near the camera
    v = _unit(pos[rows, j] - camera)
    return _turned(motion, motion.rotations, rows, j, d, _mirror(d, v)), camera, rows, j


def test_depth_reflection_is_undone(motion):
    """A forearm reflected along the camera ray for 20 frames comes back."""
    q, camera, rows, j = _reflected_forearm(motion)
    fixed, mask = resolve_depth(_with_rotations(motion, q), camera)
    assert mask[rows, j].all()
    assert np.degrees(quat_angle(fixed.rotations[:, j], motion.rotations[:, j])).max() < 0.5


def _live_depth(motion, q, cameras):
    """LiveDepth over the frames, the camera (F, 3) per frame: (q out (F, J, 4), the test)."""
    from armocap.clean.live import LiveParams
    from armocap.clean.live_depth import LiveDepth

    test = LiveDepth(motion.skeleton, LiveParams())
    return np.array([test.step(q[f], motion.translations[f, 0], cameras[f]) for f in range(len(q))]), test


@pytest.mark.parametrize("distance", [2.0, 0.6])
def test_live_depth_reflection_is_undone_frame_by_frame(motion, distance):
    """The live cleaner's depth test takes the reflected forearm back on each of its 20
    frames, causally, and touches nothing else - also with the performer nearer the
    phone than MIN_CAMERA_DISTANCE_M there, the phone having faced them from afar at
    the start (the per-frame distance rule missed such frames; docs/cleaning.md)."""
    from armocap.clean.depth import MIN_CAMERA_DISTANCE_M

    q, camera, rows, j = _reflected_forearm(motion, distance)
    cameras = np.tile(camera, (len(q), 1))
    cameras[0] = motion.translations[0, 0] + [0.0, 0.0, 3.0]  # where the phone stood at the start
    root_to_phone = np.linalg.norm(motion.translations[rows, 0] - camera, axis=-1)
    assert (root_to_phone < MIN_CAMERA_DISTANCE_M).all() == (distance < 1.0)
    out, test = _live_depth(motion, q, cameras)
    assert test.reflected == 20
    assert np.degrees(quat_angle(out[:, j], motion.rotations[:, j])).max() < 0.5
    others = np.arange(q.shape[1]) != j
    np.testing.assert_array_equal(out[:, others], q[:, others])


def test_live_depth_needs_the_phone_in_front(motion):
    """A take whose performer stands at the phone's place when the test first sees a
    camera (studio mocap at the world's origin) gets no reflection, however its limbs
    point."""
    q, camera, rows, j = _reflected_forearm(motion)
    cameras = np.tile(camera, (len(q), 1))
    cameras[0] = motion.translations[0, 0]
    out, test = _live_depth(motion, q, cameras)
    assert test.reflected == 0 and test.facing is False
    np.testing.assert_array_equal(out, q)


def test_live_depth_priors_by_hand(motion):
    """The live depth test's anatomical costs, by hand. The elbow's hinge is fitted to
    bends arriving off the ray (forearm bent forwards 30-90 degrees from an upper arm
    hanging down): a forearm bent 60 degrees forwards costs nothing, one bent 40
    degrees backwards costs depth_hinge_weight x (40 - 15 the margin) degrees. The
    upper arm having pointed down, pointing up costs depth_direction_weight times the
    difference of the two -log(density + floor), the densities exp(kappa (cos - 1))."""
    from armocap.clean.depth import ATYPICAL_FLOOR, ATYPICAL_SD, HINGE_MARGIN
    from armocap.clean.live import LiveParams
    from armocap.clean.live_depth import LiveDepth

    names = motion.skeleton.names
    p = LiveParams()
    test = LiveDepth(motion.skeleton, p)
    fore, arm = names.index("left_forearm_joint"), names.index("left_arm_joint")
    down = np.array([0.0, -1.0, 0.0])
    for theta in np.radians(np.linspace(30, 90, 50)):
        test.hinges[fore].add(np.cross(down, [0.0, -np.cos(theta), np.sin(theta)]))
    for _ in range(40):
        test.directions[arm].add(down)
    same = np.eye(3)  # the parent's frame is the world's: the upper arm runs down to the elbow

    def cost(j, d):  # no step from the frame before: the priors alone
        return test._cost(j, down if j == fore else None, same, np.asarray(d), np.asarray(d))

    forwards = [0.0, -np.cos(np.radians(60)), np.sin(np.radians(60))]
    backwards = [0.0, -np.cos(np.radians(40)), -np.sin(np.radians(40))]
    assert cost(fore, forwards) == pytest.approx(0.0, abs=1e-12)
    assert cost(fore, backwards) == pytest.approx(p.depth_hinge_weight * (np.radians(40) - HINGE_MARGIN))
    kappa = 1.0 / ATYPICAL_SD**2
    expected = np.log(1.0 + ATYPICAL_FLOOR) - np.log(np.exp(-2.0 * kappa) + ATYPICAL_FLOOR)
    assert cost(arm, -down) - cost(arm, down) == pytest.approx(p.depth_direction_weight * expected)
    assert cost(arm, down) == pytest.approx(-p.depth_direction_weight * np.log(1.0 + ATYPICAL_FLOOR))


def test_hinge_cost_of_a_backwards_elbow():
    """The depth stage's anatomical cost, by hand: the elbow's hinge is fitted to the
    trusted frames (forearm bent forwards 30-90 degrees from an upper arm hanging
    down); a forearm bent 60 degrees forwards costs nothing, one bent 40 degrees
    backwards costs 40 - 15 (the margin) = 25 degrees."""
    from armocap.clean.depth import HINGE_MARGIN, _hyperextension

    n = 60
    theta = np.radians(np.r_[np.linspace(30, 90, 50), np.full(10, 60.0)])
    fore = np.stack([np.zeros(n), -np.cos(theta), np.sin(theta)], axis=-1)
    back = fore.copy()
    back[50:] = [0.0, -np.cos(np.radians(40)), -np.sin(np.radians(40))]
    hyps = np.stack([fore, back], axis=1)
    hyps[55:] = hyps[55:, ::-1]  # the backwards one as either hypothesis
    upper = np.tile([0.0, -1.0, 0.0], (n, 1))
    parent = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
    cost = _hyperextension(upper, parent, hyps, np.arange(n) < 50)
    assert np.allclose(cost[:50], 0.0)
    bad = np.radians(40.0) - HINGE_MARGIN
    assert np.allclose(cost[50:55], [0.0, bad]) and np.allclose(cost[55:], [bad, 0.0])


def test_atypical_pose_cost():
    """The depth stage's pose prior, by hand: trusted frames show the bone pointing down
    in its parent's frame; a hypothesis pointing down costs nothing, one pointing up
    costs ATYPICAL_WEIGHT times the difference of the two -log(density + floor), the
    densities being exp(kappa (cos - 1)): 1 and exp(-2 kappa)."""
    from armocap.clean.depth import ATYPICAL_FLOOR, ATYPICAL_SD, ATYPICAL_WEIGHT, _atypical

    n = 40
    down, up = np.array([0.0, -1.0, 0.0]), np.array([0.0, 1.0, 0.0])
    hyps = np.stack([np.tile(down, (n, 1)), np.tile(up, (n, 1))], axis=1)
    hyps[30:] = hyps[30:, ::-1]
    # the parent turned 90 degrees about z on every frame: the prior lives in its frame
    parent = np.tile(Rotation.from_rotvec([0.0, 0.0, np.pi / 2]).as_quat(), (n, 1))
    world = np.stack([Rotation.from_quat(parent).apply(hyps[:, k]) for k in range(2)], axis=1)
    cost = _atypical(parent, world, np.arange(n) < 20, np.ones(n, bool))
    expected = ATYPICAL_WEIGHT * (np.log(1.0 + ATYPICAL_FLOOR) - np.log(np.exp(-2.0 / ATYPICAL_SD**2) + ATYPICAL_FLOOR))
    assert np.allclose(cost[:30], [0.0, expected]) and np.allclose(cost[30:], [expected, 0.0])


def test_rotation_noise_estimate_and_adapted_cutoffs(motion):
    """White rotation noise of 2 degrees per axis on a real motion is measured as 2
    degrees (the motion itself hardly registers), and the cleaner smooths a noisier
    capture harder and a clean one more lightly."""
    from armocap.clean.smooth import residual_noise_deg, tangent_residual

    def rotation_noise_deg(q, fps):
        return residual_noise_deg(tangent_residual(q, fps)[1])

    rng = np.random.default_rng(3)
    noise = Rotation.from_rotvec(np.radians(2.0) * rng.normal(size=(motion.rotations[..., 0].size, 3)))
    noisy = (Rotation.from_quat(motion.rotations.reshape(-1, 4)) * noise).as_quat()
    noisy = noisy.reshape(motion.rotations.shape)
    moving = np.degrees(2 * np.arccos(np.clip(np.abs(motion.rotations[:, :, 3]), 0, 1))).max(axis=0) > 5
    assert np.all(rotation_noise_deg(motion.rotations, motion.fps)[moving] < 0.5)
    assert np.allclose(rotation_noise_deg(noisy, motion.fps), 2.0, rtol=0.15)
    calm = clean(motion, options=CleanOptions(detect=False, feet=False)).info["cleaning"]["cutoffs_hz"]
    rough = clean(_with_rotations(motion, noisy), options=CleanOptions(detect=False, feet=False))
    rough = rough.info["cleaning"]["cutoffs_hz"]
    arm = "left_forearm_joint"
    assert rough[arm] < calm[arm]


def test_planted_foot_stays_within_a_millimetre():
    take = sample_take(seconds=2.0)
    take.times = np.arange(take.n_frames) / take.fps
    m = take_to_motion(take, ConvertOptions.as_captured("body"))
    names = m.skeleton.names
    # stand still, then let the planted left foot slide 3 cm while the hips sway smoothly
    q = np.repeat(m.rotations[:1], m.n_frames, axis=0)
    tr = np.repeat(m.translations[:1], m.n_frames, axis=0)
    t = np.arange(m.n_frames) / m.fps
    tr[:, 0, 0] += 0.03 * np.sin(2 * np.pi * 0.5 * t)
    # and the shin rocks 5 degrees: an ankle ARKit freezes would turn the foot with it
    knee = names.index("left_leg_joint")
    rock = Rotation.from_rotvec(np.radians(5.0) * np.sin(2 * np.pi * 0.5 * t)[:, None] * [1.0, 0.0, 0.0])
    q[:, knee] = (Rotation.from_quat(q[:, knee]) * rock).as_quat()
    still = _with_rotations(m, q, tr)
    out, report = lock_feet(still)
    assert report["contact_frames"]["left"] > 0.9 * m.n_frames
    for joint in ("left_foot_joint", "left_toes_joint"):  # the whole foot stays planted
        pos = out.positions()[:, names.index(joint)]
        assert np.abs(pos - np.median(pos, axis=0)).max() < 0.001, joint


def test_clean_input_is_not_harmed(motion):
    out = clean(motion)
    assert evaluate(out, motion).values["mpjpe_mm"] < 5.0


def test_depth_stage_needs_the_phone_in_front(motion):
    """ARKit's world has the phone at the origin, metres from the performer; a motion
    whose performer stands at the origin (studio mocap, a converted BVH) gets no depth
    reflections however its limbs point, and the report says why."""
    at_origin = motion.translations.copy()
    at_origin[:, 0] -= np.median(at_origin[:, 0], axis=0)
    m = Motion(
        motion.skeleton,
        motion.fps,
        motion.rotations,
        at_origin,
        motion.position_channels,
        motion.rotation_order,
        dict(motion.info),
    )
    out = clean(m, camera=np.zeros(3))
    assert "skipped" in str(out.info["cleaning"]["depth_reflected"])
    far = clean(motion, camera=np.median(motion.translations[:, 0], axis=0) + [0.0, 0.0, 3.0])
    assert isinstance(far.info["cleaning"]["depth_reflected"], int)


def test_live_cleaner_gates_a_spike_causally(motion):
    cleaner = LiveCleaner(motion.fps, motion.skeleton)
    j = 5
    outs = []
    for f in range(motion.n_frames):
        q = motion.rotations[f].copy()
        if f == 40:
            q[j] = (Rotation.from_rotvec([1.2, 0, 0]) * Rotation.from_quat(q[j])).as_quat()
        outs.append(cleaner.step(q, motion.translations[f, 0])[0])
    outs = np.array(outs)
    assert np.degrees(quat_angle(outs[40, j], motion.rotations[40, j])) < 10.0
    assert cleaner.gated >= 1


def test_presets_and_switches(motion):
    assert clean(motion, options=CleanOptions(preset="none")) is motion
    live = clean(motion, options=CleanOptions(preset="live"))
    assert live.info["cleaning"]["preset"] == "live"
    with pytest.raises(ArmocapError, match="preset"):
        clean(motion, options=CleanOptions(preset="bogus"))


def test_baseline_filters_keep_shapes(motion):
    for f in (moving_average(motion), butterworth(motion), one_euro(motion)):
        assert f.rotations.shape == motion.rotations.shape
        assert np.allclose(np.linalg.norm(f.rotations, axis=-1), 1.0)


def test_clean_take_applies_root_and_floor():
    take = sample_take(seconds=3.0)
    out = clean_take(take, convert=ConvertOptions(root="start", floor="auto", joints="body"))
    assert out.translations[0, 0, [0, 2]] == pytest.approx([0, 0], abs=1e-6)
    feet = [out.skeleton.names.index(n) for n in ("left_toes_joint", "right_toes_joint")]
    assert abs(np.percentile(out.positions()[:, feet, 1], 5)) < 0.03


def test_zero_phase_filters_never_leave_subnormal_numbers():
    """A signal that falls to exactly zero (the feet's IK corrections between contacts)
    left the IIR filter's state decaying through subnormal numbers, which this CPU
    computes some 10x slower (lock_feet's smoothing took 0.26 s instead of 0.03 s on
    a 10-minute take). The filtered signal holds none, and keeps its values."""
    from armocap.clean.smooth import smooth_positions_zero_phase, smooth_tangent

    x = np.zeros((6000, 2, 3))
    x[1000:1100] = 1e-3
    x[4000:4050, 1] = -2e-3
    tiny = np.finfo(float).tiny
    y = smooth_positions_zero_phase(x, 60.0, 3.0)
    assert not ((y != 0) & (np.abs(y) < tiny)).any()
    assert abs(y[1050, 0, 0] - 1e-3) < 2e-4 and np.abs(y[:500]).max() < 1e-12  # still the low-pass
    base = np.broadcast_to([0.0, 0.0, 0.0, 1.0], (6000, 2, 4))
    q = smooth_tangent(base, x, 60.0, 3.0)
    assert not ((q != 0) & (np.abs(q) < tiny)).any()


@pytest.mark.parametrize("delay", [0, 4])
def test_live_filter_turns_a_joint_by_its_taps_convolution(motion, delay):
    """A joint turning about one axis by small angles, the rest still, over 900 frames
    (the filters' memory of 40 + delay frames over twenty times), with lost frames and
    a gated spike inside: the joint's output angle is numpy's convolution of its
    angles with its filter group's taps (a lost or gated frame repeating the one
    before), delay frames late; still joints come out as they went in."""
    from armocap.clean import wiener
    from armocap.clean.live import LiveParams

    p = LiveParams(delay_frames=delay)
    names = motion.skeleton.names
    j = names.index("left_forearm_joint")
    n = 900
    rng = np.random.default_rng(3)
    theta = np.cumsum(rng.normal(size=n)) * 0.002  # rad: a slow wander
    theta += 0.004 * rng.normal(size=n)  # and noise
    lost = np.zeros(n, bool)
    lost[[300, 301, 302, 650]] = True
    axis = np.array([0.0, 0.0, 1.0])
    still = motion.rotations[0]
    spike = 500
    cleaner = LiveCleaner(motion.fps, motion.skeleton, p)
    outs = []
    for f in range(n):
        q = still.copy()
        turn = theta[f] + (1.0 if f == spike else 0.0)  # 57 degrees in a frame: gated
        q[j] = (Rotation.from_rotvec(turn * axis) * Rotation.from_quat(still[j])).as_quat()
        out = cleaner.step(q, motion.translations[0, 0], bool(lost[f]))
        if out is not None:
            outs.append(out[0])
    outs += [o for o, _ in cleaner.flush()]
    assert len(outs) == n and cleaner.gated >= 1
    outs = np.array(outs)
    kept = theta.copy()
    for f in range(1, n):
        if lost[f] or f == spike:
            kept[f] = kept[f - 1]
    taps = wiener.group_taps(
        arkit.filter_group(names[j]), motion.fps, p.past_frames, delay, p.steadiness[arkit.filter_group(names[j])]
    )
    padded = np.r_[np.full(len(taps), kept[0]), kept, np.full(delay, kept[-1])]
    want = np.convolve(padded, taps)[len(taps) + delay : len(taps) + delay + n]
    got = (Rotation.from_quat(outs[:, j]) * Rotation.from_quat(still[j]).inv()).as_rotvec()
    np.testing.assert_allclose(got[:, :2], 0.0, atol=1e-12)
    np.testing.assert_allclose(got[:, 2], want, atol=2e-6)  # the blend of quaternions, to second order
    others = [k for k in range(len(names)) if k != j]
    assert np.degrees(quat_angle(outs[:, others], still[others])).max() < 1e-6


def test_live_gate_lets_a_joint_go_after_joint_max_glitch_s_and_the_root_after_max_glitch_s(motion):
    """A joint that steps 60 degrees and stays there is held for joint_max_glitch_s
    (2 frames at 60 fps) and then followed: the new pose was real. The root's rotation,
    stepping 20 degrees (a body turned at once is ARKit's glitch far more often than
    a performer's move), is held for max_glitch_s."""
    from armocap.clean.live import LiveParams

    p = LiveParams()
    j = motion.skeleton.names.index("left_forearm_joint")
    q = motion.rotations.copy()
    q[40:, j] = (Rotation.from_rotvec([np.radians(60), 0, 0]) * Rotation.from_quat(q[40:, j])).as_quat()
    q[40:, 0] = (Rotation.from_rotvec([0, np.radians(20), 0]) * Rotation.from_quat(q[40:, 0])).as_quat()
    cleaner = LiveCleaner(motion.fps, motion.skeleton, p)
    for f in range(motion.n_frames):
        cleaner.step(q[f], motion.translations[f, 0])
        if f == 39:
            assert not cleaner.glitch.any()
        if 40 <= f < 40 + round(p.joint_max_glitch_s * motion.fps):
            assert cleaner.glitch[j]
        if f == 40 + round(p.joint_max_glitch_s * motion.fps):
            assert not cleaner.glitch[j]
        if 40 <= f < 40 + round(p.max_glitch_s * motion.fps):
            assert cleaner.glitch[0]
    assert not cleaner.glitch[0]


def test_live_depth_arm_prior_keeps_the_last_directions_and_no_damaged_one(motion):
    """The arm prior's ring of PRIOR_SAMPLES directions, fed ten times as many: only
    the newest count (the arm pointed up long ago, down lately: down is the likely
    pose); and a damaged frame (a NaN bone) is not learnt - it would leave every cost
    NaN, and the test unable to decide, until the ring had turned over."""
    from armocap.clean.depth import ATYPICAL_FLOOR, ATYPICAL_SD
    from armocap.clean.live import LiveParams
    from armocap.clean.live_depth import PRIOR_SAMPLES, LiveDepth

    test = LiveDepth(motion.skeleton, LiveParams())
    arm = motion.skeleton.names.index("left_arm_joint")
    down, up = np.array([0.0, -1.0, 0.0]), np.array([0.0, 1.0, 0.0])
    same = np.eye(3)
    for k in range(10 * PRIOR_SAMPLES):
        test._learn(arm, None, same, up if k < 9 * PRIOR_SAMPLES else down)
    test._learn(arm, None, same, np.full(3, np.nan))
    w = LiveParams().depth_direction_weight
    kappa = 1.0 / ATYPICAL_SD**2
    assert test._cost(arm, None, same, down, down) == pytest.approx(-w * np.log(1.0 + ATYPICAL_FLOOR))
    assert test._cost(arm, None, same, up, up) == pytest.approx(-w * np.log(np.exp(-2.0 * kappa) + ATYPICAL_FLOOR))


def test_live_preset_on_a_file_keeps_its_frames_on_the_cameras_clock():
    # a recorder that stamps a frame with another frame's time (tyrax-mocap's headless
    # path, ../shared/live/FACTS.md) leaves the poses on the camera's 60 Hz clock and the
    # stamps off it by up to a millisecond: the file must come out as with exact stamps
    # (resampling by the stamps moved the limbs up to 0.29 degrees here and raised the lab's jerk 1.4 times)
    exact = sample_take(seconds=4.0)
    exact.times = np.arange(exact.n_frames) / exact.fps
    stamped = copy.deepcopy(exact)
    stamped.times = exact.times + np.random.default_rng(3).uniform(-0.001, 0.001, exact.n_frames)
    stamped.times[0] = 0.0
    a = clean_take(exact, CleanOptions(preset="live"))
    b = clean_take(stamped, CleanOptions(preset="live"))
    assert a.n_frames == b.n_frames
    assert np.degrees(quat_angle(a.rotations, b.rotations)).max() < 0.1
    assert np.abs(a.translations - b.translations).max() < 3e-5  # 0.11 mm before


def test_camera_clock_follows_drops_drift_and_stalls():
    from armocap.resample import camera_clock

    rng = np.random.default_rng(5)
    fps, n = 60.0, 3000
    true = np.arange(n) / 59.94  # a camera a little slower than its nominal rate
    keep = np.ones(n, bool)
    keep[[100, 101, 102, 1500]] = False  # dropped frames
    true = true[keep]
    true[2000:] += 0.2  # a stall: the clock restarts after it
    stamps = true + rng.uniform(-0.001, 0.001, len(true))
    stamps[0] = true[0]
    out = camera_clock(stamps, fps)
    assert np.all(np.diff(out) > 0)
    err = out - true
    for part in (slice(50, 1990), slice(2050, None)):
        assert np.abs(err[part]).max() < 0.6e-3  # the drift tracked within its lag (1.7e-5 s / 0.05)
        assert (stamps - true)[part].std() > 4 * err[part].std()  # the stamps' scatter mostly gone
    # a frame stamped with the time of the frame before, or of the frame after (another
    # frame's time, as tyrax-mocap's headless path can give), keeps its own slot; the
    # second shifted every later frame a slot late
    for wrong in (1.0, 3.0):
        t = np.array([0.0, 1.0, wrong, 3.0, 4.0, 5.0]) / 60
        assert np.allclose(camera_clock(t, fps) * 60, np.arange(6)), wrong


def test_live_depth_takes_a_whole_arm_back(motion):
    """A whole arm along the camera's ray, both bones reflected in depth as ARKit (and the
    lab's simulator) gives it - the upper arm's subtree turned onto the reflection of
    its true direction, then the forearm onto the reflection of its own about the ray
    to the true elbow - comes back bone for bone. The forearm's hypothesis is its
    captured direction reflected: reflecting its direction after the upper arm's
    correction (as the test did) left the wrist 245 mm off."""
    from armocap.skeleton import forward_kinematics

    names, parents = motion.skeleton.names, motion.skeleton.parents
    arm, fore, hand = (names.index(f"left_{b}_joint") for b in ("arm", "forearm", "hand"))
    _, pos = forward_kinematics(parents, motion.rotations, motion.translations)
    rows = slice(60, 80)
    d_arm = _unit(pos[rows, fore] - pos[rows, arm])
    d_fore = _unit(pos[rows, hand] - pos[rows, fore])
    side = np.cross(d_arm[10], [0.0, 1.0, 0.0])
    camera = pos[70, arm] + 2.0 * d_arm[10] + 0.3 * _unit(side)
    v_arm, v_fore = _unit(pos[rows, arm] - camera), _unit(pos[rows, fore] - camera)
    near = 0.6  # both bones well inside the test's cone (LiveParams.depth_cos = 0.5)
    assert (np.abs(np.sum(d_arm * v_arm, -1)) > near).all() and (np.abs(np.sum(d_fore * v_fore, -1)) > near).all()

    q = _turned(motion, motion.rotations, rows, arm, d_arm, _mirror(d_arm, v_arm))
    _, p = forward_kinematics(parents, q[rows], motion.translations[rows])
    q = _turned(motion, q, rows, fore, _unit(p[:, hand] - p[:, fore]), _mirror(d_fore, v_fore))
    _, p = forward_kinematics(parents, q[rows], motion.translations[rows])
    for j, tip, d in ((arm, fore, d_arm), (fore, hand, d_fore)):  # each bone far from its true direction
        assert np.sum(_unit(p[:, tip] - p[:, j]) * d, axis=-1).max() < 0.5
    cameras = np.tile(camera, (len(q), 1))
    out, test = _live_depth(motion, q, cameras)
    assert np.degrees(quat_angle(out[:, arm], motion.rotations[:, arm])).max() < 0.5
    # the elbow and the wrist where they were, within a centimetre: on a frame where the
    # arm's correction happens to carry the forearm within a degree or two of its truth,
    # the prior on reflecting keeps it there (a bone's reflection says nothing of its
    # twist: the forearm's is left up to 5 degrees off)
    _, p = forward_kinematics(parents, out, motion.translations)
    assert np.linalg.norm(p[:, [fore, hand]] - pos[:, [fore, hand]], axis=-1).max() < 0.01
    others = ~np.isin(np.arange(q.shape[1]), [arm, fore])
    np.testing.assert_array_equal(out[:, others], q[:, others])
