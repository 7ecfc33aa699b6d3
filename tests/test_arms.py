"""The arms corrected from the hands the camera saw (extremities.arms, hands' arms=True):
the geometry against its definitions (bone lengths, swing-twist, ray and sphere), and
the whole solver on synthetic scenes with known answers - an arm displaced by a known
error, an arm mirrored in depth - from exact points; missing evidence holds then fades;
no observations change nothing; the live form against the offline one."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from armocap import sample_take
from armocap.convert import ConvertOptions, take_to_motion
from armocap.extremities import evidence
from armocap.extremities.arms import ArmOptions, mirror, ray_sphere, split_twist, two_bone, wrist_depth
from armocap.extremities.hands import HandOptions, LiveHands, solve_hands
from armocap.transforms import quat_angle
from hand_scenes import FPS, front_camera, joint, observe, step_live

SIDES = ("left", "right")
EXACT_ARMS = HandOptions(arms=True, arm=ArmOptions(smooth_s=0.0))


@pytest.fixture(scope="module")
def captured():
    take = sample_take(seconds=2.0, fps=FPS)
    motion = take_to_motion(take, ConvertOptions.as_captured("all"))
    return take, motion


def test_two_bone_keeps_the_lengths_and_the_swivel():
    rng = np.random.default_rng(1)
    for _ in range(50):
        s, pole = rng.normal(size=3), rng.normal(size=3)
        upper, lower = rng.uniform(0.2, 0.35, 2)
        w = s + rng.normal(size=3) * 0.1 + 0.3 * (pole - s) / np.linalg.norm(pole - s)
        w = s + (w - s) * min(1.0, 0.9 * (upper + lower) / np.linalg.norm(w - s))
        e = two_bone(s, pole, w, upper, lower)
        assert abs(np.linalg.norm(e - s) - upper) < 1e-9 and abs(np.linalg.norm(w - e) - lower) < 1e-9
        # the elbow lies in the plane of shoulder, wrist and pole, on the pole's side of the line
        n = np.cross(w - s, pole - s)
        assert abs((e - s) @ n) < 1e-9 * np.linalg.norm(n)
        axis = (w - s) / np.linalg.norm(w - s)
        assert ((e - s) - axis * ((e - s) @ axis)) @ ((pole - s) - axis * ((pole - s) @ axis)) > 0


def test_split_twist_moves_the_twist_to_the_forearm():
    rng = np.random.default_rng(2)
    axis = np.array([1.0, 0.0, 0.0])
    for limit in (0.0, np.radians(10.0)):
        for _ in range(20):
            fore = Rotation.random(random_state=rng)
            hand = Rotation.random(random_state=rng)
            f2, h2 = split_twist(fore.as_matrix(), hand.as_matrix(), axis, limit)
            assert np.allclose(f2 @ h2, fore.as_matrix() @ hand.as_matrix(), atol=1e-12)  # the hand stays put
            # the twist by its definition: the quaternion's vector part on the axis (q = swing twist)
            q = Rotation.from_matrix(h2).as_quat()
            twist = 2 * np.arctan2(q[:3] @ axis, q[3]) if q[3] >= 0 else 2 * np.arctan2(-(q[:3] @ axis), -q[3])
            assert abs(twist) <= limit + 1e-9
            turn = Rotation.from_matrix(fore.as_matrix().T @ f2).as_rotvec()  # about the forearm's own axis
            assert np.allclose(np.cross(turn, axis), 0.0, atol=1e-9)


def test_ray_and_sphere():
    hits = ray_sphere(np.zeros(3), np.array([0.0, 0.0, -1.0]), np.array([0.1, 0.0, -2.0]), 0.5)
    assert hits is not None
    for t in hits:  # both on the sphere, by its equation
        assert abs(np.linalg.norm(np.array([0.0, 0.0, -t]) - [0.1, 0.0, -2.0]) - 0.5) < 1e-12
    assert ray_sphere(np.zeros(3), np.array([1.0, 0.0, 0.0]), np.array([0.0, 2.0, 0.0]), 0.5) is None


def test_wrist_depth_picks_the_mirror_image_by_the_palm():
    cam = np.zeros(3)
    s = np.array([0.2, 0.0, -3.0])
    ray_s = s / np.linalg.norm(s)
    arm = (ray_s * -0.5) + np.array([0.0, 0.1, 0.0])  # the arm reaching toward the phone
    true_w, arkit_w = s + arm, s + mirror(arm, ray_s)
    ray = true_w / np.linalg.norm(true_w)
    depth = float(np.linalg.norm(true_w))
    d, mirrored, ambiguous = wrist_depth(cam, ray, s, arkit_w, 0.6, depth, 1e-9, ArmOptions())
    assert mirrored and not ambiguous and abs(d - depth) < 1e-6
    # a palm too noisy to tell the two apart: ARKit's reading stays
    d, mirrored, ambiguous = wrist_depth(cam, ray, s, arkit_w, 0.6, depth, 0.5, ArmOptions())
    assert ambiguous and not mirrored
    assert abs(d - float(np.linalg.norm(arkit_w))) < abs(d - depth)


def _world_turned(motion, rot, frames, j, delta):
    """rot with joint ``j``'s world rotation turned by ``delta`` (Rotation, world) on
    ``frames``, its children kept (their local rotations unchanged)."""
    wq, _ = motion.replace(rotations=rot).world()
    p = motion.skeleton.parents[j]
    parent = Rotation.from_quat(wq[frames, p])
    out = rot.copy()
    out[frames, j] = (parent.inv() * delta * Rotation.from_quat(wq[frames, j])).as_quat()
    return out


def _arm_truth(motion, frames, rng):
    """The captured motion with each arm off by a known error in the plane of its bones
    (ARKit's elbow swivel right, the shoulder turned, the elbow bent more or less), the
    forearm twisted, and the hand at a swing-only pose (no twist about the forearm)."""
    rot = motion.rotations.copy()
    wq, wp = motion.world()
    for side in SIDES:
        a, f, h = (joint(motion, f"{side}_{n}_joint") for n in ("arm", "forearm", "hand"))
        n = np.cross(wp[frames, f] - wp[frames, a], wp[frames, h] - wp[frames, f])
        n /= np.linalg.norm(n, axis=-1, keepdims=True)
        rot = _world_turned(motion, rot, frames, a, Rotation.from_rotvec(n * np.radians(rng.uniform(10, 25))))
        # about n = upper x lower a positive turn bends the elbow more (never past straight), and
        # the arm turned the same way keeps ARKit's elbow on the true one's side of the shoulder-wrist line
        bend = Rotation.from_rotvec(n * np.radians(rng.uniform(10, 35, len(frames)))[:, None])
        axis = motion.skeleton.offsets[h] / np.linalg.norm(motion.skeleton.offsets[h])
        twist = Rotation.from_rotvec(np.radians(rng.uniform(-60, 60, len(frames)))[:, None] * axis)
        rot = _world_turned(motion, rot, frames, f, bend)
        rot[frames, f] = (Rotation.from_quat(rot[frames, f]) * twist).as_quat()
        # a swing: about an axis across the forearm's (its quaternion's vector part has no twist)
        across = np.cross(axis, rng.normal(size=(len(frames), 3)))
        across /= np.linalg.norm(across, axis=-1, keepdims=True)
        rot[frames, h] = Rotation.from_rotvec(across * np.radians(rng.uniform(5, 30, len(frames)))[:, None]).as_quat()
    return rot


def _frames_world(motion, rot, frames):
    return motion.replace(rotations=rot).world()


def test_an_arm_displaced_comes_back_from_exact_points(captured):
    take, motion = captured
    frames = np.arange(5, 55, 6)  # 5 Hz: no prior carries over
    truth = _arm_truth(motion, frames, np.random.default_rng(3))
    observe(take, motion, truth, frames, [front_camera(motion, f) for f in frames])
    sol = solve_hands(motion, take, EXACT_ARMS)
    got = sol.apply(motion)
    t_q, t_p = _frames_world(motion, truth, frames)
    g_q, g_p = _frames_world(motion, got.rotations, frames)
    c_p = motion.world()[1]
    for side in SIDES:
        h, f, e = (joint(motion, f"{side}_{n}_joint") for n in ("hand", "forearm", "forearm"))
        assert np.linalg.norm(c_p[frames, h] - t_p[frames, h], axis=-1).min() > 0.03  # ARKit was off
        assert np.linalg.norm(g_p[frames, h] - t_p[frames, h], axis=-1).max() < 0.003  # metres
        assert np.linalg.norm(g_p[frames, e] - t_p[frames, e], axis=-1).max() < 0.003
        for name in ("arm", "forearm", "hand"):  # the local rotations, the bench's measure among them
            j = joint(motion, f"{side}_{name}_joint")
            err = np.degrees(
                (Rotation.from_quat(got.rotations[frames, j]).inv() * Rotation.from_quat(truth[frames, j])).magnitude()
            )
            assert err.max() < 1.0, (side, name, err)
        assert (sol.source[f"{side} arm"][frames] == evidence.SOURCE_CAMERA).all()
    assert sol.stats["left arm"]["accepted"] == len(frames)
    # without the arm correction the local wrist carries ARKit's forearm error
    plain = solve_hands(motion, take).apply(motion)
    j = joint(motion, "left_hand_joint")
    err = np.degrees(
        (Rotation.from_quat(plain.rotations[frames, j]).inv() * Rotation.from_quat(truth[frames, j])).magnitude()
    )
    assert err.max() > 5.0


def test_an_arm_mirrored_in_depth_comes_back(captured):
    """ARKit's arm pointing toward the phone read as pointing away (both bones mirrored
    about the camera's ray to the shoulder): the palm's size in the image picks the mirror
    image, the elbow follows."""
    take, motion = captured
    frames = np.arange(5, 55, 6)
    cams = [front_camera(motion, f) for f in frames]
    wq, wp = motion.world()
    truth = motion.rotations.copy()
    arkit = motion.rotations.copy()
    side = "left"
    a, f, h = (joint(motion, f"{side}_{n}_joint") for n in ("arm", "forearm", "hand"))
    for i, fr in enumerate(frames):
        s = wp[fr, a]
        v = s - cams[i][:3, 3]
        v /= np.linalg.norm(v)
        # the truth: the upper arm 40 degrees off the ray toward the phone, the forearm further
        side_dir = np.cross(v, [0.0, 1.0, 0.0])
        side_dir /= np.linalg.norm(side_dir)
        up_dir = -v * np.cos(np.radians(40)) + side_dir * np.sin(np.radians(40)) * (1 if side == "left" else -1)
        fo_dir = -v * np.cos(np.radians(15)) + np.array([0.0, 1.0, 0.0]) * np.sin(np.radians(15))
        for rot, sign in ((truth, 1.0), (arkit, -1.0)):
            d_up = up_dir if sign > 0 else mirror(up_dir, v)
            d_fo = fo_dir if sign > 0 else mirror(fo_dir, v)
            cur_q, cur_p = motion.replace(rotations=rot).world()
            cur = cur_p[fr, f] - cur_p[fr, a]
            delta = Rotation.align_vectors([d_up], [cur])[0]
            rot[:] = _world_turned(motion, rot, np.array([fr]), a, delta)
            cur_q, cur_p = motion.replace(rotations=rot).world()
            cur = cur_p[fr, h] - cur_p[fr, f]
            rot[:] = _world_turned(motion, rot, np.array([fr]), f, Rotation.align_vectors([d_fo], [cur])[0])
    observe(take, motion, truth, frames, cams)
    arkit_motion = motion.replace(rotations=arkit)
    sol = solve_hands(arkit_motion, take, EXACT_ARMS)
    got = sol.apply(arkit_motion)
    t_p = motion.replace(rotations=truth).world()[1]
    g_p = got.world()[1]
    c_p = arkit_motion.world()[1]
    assert np.linalg.norm(c_p[frames, h] - t_p[frames, h], axis=-1).min() > 0.2  # ARKit's wrist far off
    assert np.linalg.norm(g_p[frames, h] - t_p[frames, h], axis=-1).max() < 0.003
    assert np.linalg.norm(g_p[frames, f] - t_p[frames, f], axis=-1).max() < 0.01  # the mirrored elbow
    assert sol.stats["left arm"]["mirrored"] == len(frames)


def test_missing_evidence_holds_the_correction_then_fades(captured):
    take, motion = captured
    frames = np.array([6, 10, 14])
    truth = _arm_truth(motion, frames, np.random.default_rng(4))
    observe(take, motion, truth, frames, [front_camera(motion, f) for f in frames])
    options = HandOptions(arms=True, arm=ArmOptions(smooth_s=0.0), hold_s=0.2, fade_s=0.2)
    sol = solve_hands(motion, take, options)
    got = sol.apply(motion)
    src = sol.source["left arm"]
    hold, fade = 6, 6  # frames at 30 fps
    last = frames[-1]
    assert (src[last + 1 : last + 1 + hold] == evidence.SOURCE_HELD).all()
    assert (src[last + 1 + hold : last + 1 + hold + fade] == evidence.SOURCE_FADING).all()
    assert (src[last + 1 + hold + fade :] == evidence.SOURCE_ARKIT).all()
    j = joint(motion, "left_forearm_joint")
    cap = Rotation.from_quat(motion.rotations[:, j])
    fix = cap[last].inv() * Rotation.from_quat(got.rotations[last, j])
    assert fix.magnitude() > np.radians(5)
    for k in range(last + 1, last + 1 + hold):  # the correction held on ARKit's moving forearm
        assert (cap[k].inv() * Rotation.from_quat(got.rotations[k, j]) * fix.inv()).magnitude() < 1e-9
    fading = [
        (cap[k].inv() * Rotation.from_quat(got.rotations[k, j])).magnitude()
        for k in range(last + hold, last + 2 + hold + fade)
    ]
    assert np.all(np.diff(fading) < 0)  # shrinking to ARKit's
    tail = np.arange(last + 1 + hold + fade, motion.n_frames)
    assert np.array_equal(got.rotations[tail], motion.rotations[tail])


def test_no_observations_change_nothing_with_the_arms(captured):
    take, motion = captured
    take.vision = None
    sol = solve_hands(motion, take, EXACT_ARMS)
    assert np.array_equal(sol.apply(motion).rotations, motion.rotations)
    assert all((s == evidence.SOURCE_ARKIT).all() for s in sol.source.values())


def test_live_equals_offline_without_look_ahead_with_the_arms(captured):
    take, motion = captured
    frames = np.arange(3, 57, 2)
    frames = frames[(frames < 20) | (frames > 45)]  # a gap: held, then fading
    truth = _arm_truth(motion, frames, np.random.default_rng(5))
    obs = observe(take, motion, truth, frames, [front_camera(motion, f) for f in frames], noise_px=1.0)
    # offline without its look-ahead: no bridges, no smoothing over images or of ARKit's arm,
    # nor of the fingers' filter (smoothed back over the images)
    options = HandOptions(
        arms=True,
        arm=ArmOptions(smooth_s=0.0, images_s_per_rms=0.0),
        bridge_s=0.0,
        finger_bridge_s=0.0,
        smooth_fingers=False,
    )
    offline = solve_hands(motion, take, options)
    live = LiveHands(motion.skeleton, motion.fps, take, options, t0=float(take.times[0]))
    got = step_live(live, take, motion, obs)
    assert live.names == offline.names
    assert any(n == "left_forearm_joint" for n in live.names)
    # the same rotations (a quaternion's sign aside: offline makes each joint's continuous)
    assert np.degrees(quat_angle(got, offline.rotations)).max() < 1e-4


def test_live_keeps_its_own_copy_of_the_pose(captured):
    """serve's pipeline writes each step's result into the pose array it passed
    (LiveExtremities.step): the live hands' history of poses must not see that."""
    take, motion = captured
    frames = np.arange(3, 57, 2)
    truth = _arm_truth(motion, frames, np.random.default_rng(6))
    obs = observe(take, motion, truth, frames, [front_camera(motion, f) for f in frames], noise_px=1.0, lag_frames=2)
    options = HandOptions(arms=True)
    t0 = float(take.times[0])
    fresh = step_live(LiveHands(motion.skeleton, motion.fps, take, options, t0=t0), take, motion, obs)
    live = LiveHands(motion.skeleton, motion.fps, take, options, t0=t0)
    reused = []
    for k in range(motion.n_frames):
        q = motion.rotations[k].copy()
        q[live.joints] = live.step(
            t0 + k / FPS, q, motion.translations[k, 0], obs.rows(slice(k, k + 1)) if obs.present[k] else None
        )
        reused.append(q[live.joints])
    assert np.array_equal(np.stack(reused), fresh)


def test_noisy_images_are_averaged_exact_ones_not():
    from armocap.extremities.hands import smooth_over_images

    t = np.arange(6) / 15.0
    q = Rotation.from_rotvec(np.column_stack([np.zeros(6), np.zeros(6), np.radians([0, 10, 0, 10, 0, 10])])).as_quat()
    q = q[:, None]
    ok = np.ones((6, 1), bool)
    assert np.array_equal(smooth_over_images(t, q, ok, np.zeros((6, 1))), q)
    out = smooth_over_images(t, q, ok, np.full((6, 1), 0.1))
    z = np.degrees(Rotation.from_quat(out[:, 0]).as_rotvec()[:, 2])
    assert np.all(np.abs(z[1:-1] - 5.0) < 2.0)  # the zig-zag averaged toward its mean
    ok[2] = False  # a rejected fit counts for nothing and stays as it was
    out = smooth_over_images(t, q, ok, np.full((6, 1), 0.1))
    assert np.array_equal(out[2], q[2])


def test_live_averages_noisy_images_causally(captured):
    """Live, a noisy image moves the arm's correction only part of the way from the last
    one (offline's averaging over images, causally): the forearm jumps less between
    images than with each image's own solution, and never ahead of time."""
    take, motion = captured
    frames = np.arange(3, 57, 2)
    truth = _arm_truth(motion, frames, np.random.default_rng(7))
    obs = observe(take, motion, truth, frames, [front_camera(motion, f) for f in frames], noise_px=3.0, seed=3)
    t0 = float(take.times[0])
    got = {}
    for per_rms in (0.0, 2.0):
        options = HandOptions(arms=True, arm=ArmOptions(images_s_per_rms=per_rms))
        live = LiveHands(motion.skeleton, motion.fps, take, options, t0=t0)
        out = step_live(live, take, motion, obs)
        got[per_rms] = out[:, live.names.index("left_forearm_joint")]
    steps = {k: np.degrees(quat_angle(v[frames[1:]], v[frames[:-1]])) for k, v in got.items()}
    assert np.median(steps[2.0]) < 0.8 * np.median(steps[0.0])
    assert np.array_equal(got[0.0][: frames[0] + 1], got[2.0][: frames[0] + 1])  # the first image: nothing to average
