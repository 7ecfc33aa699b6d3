"""The wrist and finger solver (extremities.hands) on synthetic Vision observations.

The observations are made independently of the solver (hand_scenes): a posed hand
(the motion with known local rotations at the hand and finger joints), forward
kinematics (Motion.world), vision.project through a camera aimed by look_at,
vision.from_sensor into the oriented image. The solver sees only the captured motion
and those points.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from armocap import sample_take
from armocap.convert import ConvertOptions, take_to_motion
from armocap.extremities import evidence
from armocap.extremities.evidence import BRIDGE_S
from armocap.extremities.hands import HandOptions, LiveHands, hand_models, solve_hands
from armocap.transforms import quat_angle
from armocap.vision import HAND_POINTS, TYRAX_HAND_POINTS, VisionObservations, arkit_hand_joints, project
from hand_scenes import (
    FINGER_CURLS,
    FPS,
    SIZE,
    WRIST_POSES,
    K,
    curled,
    front_camera,
    joint,
    look_at,
    observe,
    posed,
    quats,
    step_live,
    wrist_error,
)


@pytest.fixture(scope="module")
def captured():
    take = sample_take(seconds=2.0, fps=FPS)
    motion = take_to_motion(take, ConvertOptions.as_captured("all"))
    return take, motion


def test_template_scale_is_the_performers(captured):
    take, motion = captured
    models = hand_models(motion.skeleton, take)
    assert [m.side for m in models] == ["left", "right"]
    assert all(abs(m.scale - 1.0) < 1e-6 for m in models)  # ARKit scaled hand and forearm alike


@pytest.mark.parametrize("orientation", [1, 6])
def test_wrist_comes_back_within_a_degree(captured, orientation):
    take, motion = captured
    frames = np.arange(5, 5 + 6 * len(WRIST_POSES), 6)  # 5 Hz: no prior carries over
    left = quats(WRIST_POSES)
    right = quats(np.array(WRIST_POSES)[::-1] * [1, -1, -1])  # the mirror pose, another order
    truth = posed(motion, frames, {"left": left, "right": right})
    cams = [front_camera(motion, f) for f in frames]
    observe(take, motion, truth, frames, cams, orientation=orientation)
    sol = solve_hands(motion, take)
    for side in ("left", "right"):
        err = wrist_error(sol, motion, truth, frames, side)
        assert err.max() < 1.0, (side, err)
        assert (sol.source[f"{side} wrist"][frames] == evidence.SOURCE_CAMERA).all()
    assert sol.stats["left wrist"] == {"accepted": len(frames), "rejected": 0, "no evidence": 0}


def test_wrist_at_the_image_edge(captured):
    take, motion = captured
    frames = np.array([8, 20])
    truth = posed(motion, frames, {"left": quats(WRIST_POSES[:2]), "right": quats(WRIST_POSES[2:4])})
    # aimed 0.9 m to the performer's right: the left hand lies near the image's edge
    cams = [front_camera(motion, f, aim_shift=(-0.85, 0.0, 0.0)) for f in frames]
    obs = observe(take, motion, truth, frames, cams)
    wrist_x = obs.hands[frames, 0, 0, 0]
    assert (wrist_x > 0.9).all()  # the left hand near the right edge (it faces the camera)
    sol = solve_hands(motion, take)
    assert wrist_error(sol, motion, truth, frames, "left").max() < 1.0


def test_error_grows_gracefully_with_noise(captured):
    take, motion = captured
    frames = np.arange(2, 58, 4)
    rng = np.random.default_rng(3)
    left = Rotation.from_euler("xyz", rng.uniform([-60, -15, -45], [60, 15, 45], (len(frames), 3)), degrees=True)
    truth = posed(motion, frames, {"left": left.as_quat()})
    cams = [front_camera(motion, f) for f in frames]
    medians = []
    for noise in (0.0, 1.0, 3.0):
        observe(take, motion, truth, frames, cams, noise_px=noise, seed=int(noise))
        sol = solve_hands(motion, take)
        medians.append(np.median(wrist_error(sol, motion, truth, frames, "left")))
    assert medians[0] < 0.5
    assert medians[0] < medians[1] < medians[2] < 15.0, medians
    assert medians[1] < 6.0, medians


def test_hands_go_by_arkit_wrists_not_image_order(captured):
    take, motion = captured
    frames = np.array([6, 18])
    truth = posed(motion, frames, {"left": quats(WRIST_POSES[:2]), "right": quats(WRIST_POSES[3:5])})
    cams = [front_camera(motion, f) for f in frames]
    for orientation, swap in ((1, True), (2, False), (7, True)):  # slots swapped, chirality lying, mirrored images
        observe(take, motion, truth, frames, cams, orientation=orientation, swap=swap)
        sol = solve_hands(motion, take)
        for side in ("left", "right"):
            assert wrist_error(sol, motion, truth, frames, side).max() < 1.0, (orientation, swap, side)


def test_crossed_hands_are_assigned_right(captured):
    """The arms crossed: the performer's left hand on the image's left."""
    take, motion = captured
    f = 12
    rot = motion.rotations.copy()
    for side, sign in (("left", 1.0), ("right", -1.0)):
        # the shoulder swings the arm forward and across (about the vertical; +Z is forward)
        rot[f, joint(motion, f"{side}_arm_joint")] = Rotation.from_euler("y", -sign * 150.0, degrees=True).as_quat()
    crossed = motion.replace(rotations=rot)
    p = crossed.world()[1][f]
    cam = look_at(p[joint(motion, "spine_7_joint")] + [0.0, 0.2, 2.2], p[joint(motion, "spine_7_joint")])
    l_img = project(p[joint(motion, "left_hand_joint")], cam, K, SIZE)[0]
    r_img = project(p[joint(motion, "right_hand_joint")], cam, K, SIZE)[0]
    assert l_img[0] < r_img[0]  # crossed: the left hand on the image's left
    truth = posed(crossed, np.array([f]), {"left": quats(WRIST_POSES[0]), "right": quats(WRIST_POSES[2])})
    observe(take, crossed, truth, [f], [cam], swap=True)  # image order: the right hand first
    sol = solve_hands(crossed, take)
    for side in ("left", "right"):
        assert wrist_error(sol, crossed, truth, [f], side).max() < 1.0, side


def test_palm_or_back_by_the_starts_and_the_prior(captured):
    take, motion = captured
    # a palm turned up (twist 100 degrees): only a start near it finds it from rest
    frames = np.array([10])
    truth = posed(motion, frames, {"left": quats([100.0, 0.0, 10.0])})
    observe(take, motion, truth, frames, [front_camera(motion, 10)])
    assert wrist_error(solve_hands(motion, take), motion, truth, frames, "left").max() < 1.0
    # the palm's four coplanar points only (no thumb to tell), a hand turned 80 degrees
    # about its bone, 5 m away: each image has a mirror solution that fits about as well, and
    # noise makes some images prefer it; the prior keeps the hand on its branch
    frames = np.arange(0, 60, 2)
    n = len(frames)
    eul = np.stack([np.full(n, 80.0), np.linspace(-10, 10, n), np.linspace(30, 40, n)], 1)
    truth = posed(motion, frames, {"left": quats(eul)})
    cams = [front_camera(motion, f, offset=(0.0, 0.5, 5.0)) for f in frames]
    palm = ("wrist", "indexMCP", "middleMCP", "ringMCP", "littleMCP")
    observe(take, motion, truth, frames, cams, noise_px=0.5, seed=5, points=palm)
    with_prior = wrist_error(solve_hands(motion, take), motion, truth, frames, "left")
    no_prior = HandOptions(prior_weight=0.0, rest_weight=0.0, fit_weight=0.0)
    free = wrist_error(solve_hands(motion, take, no_prior), motion, truth, frames, "left")
    assert with_prior.max() < 20.0, with_prior
    assert free.max() > 40.0  # without the prior an image flips: the test can tell


def test_a_wrong_observation_is_rejected_and_the_pose_held(captured):
    take, motion = captured
    frames = np.array([10, 12])
    truth = posed(motion, frames, {"left": quats(WRIST_POSES[:2])})
    obs = observe(take, motion, truth, frames, [front_camera(motion, f) for f in frames])
    # the second image's left hand: its points scattered (a detection of something else)
    rng = np.random.default_rng(1)
    hand = obs.hands[12, 0]
    obs.hands[12, 0, 1:] = hand[0] + rng.uniform(-0.05, 0.05, (20, 2))
    sol = solve_hands(motion, take)
    assert sol.stats["left wrist"] == {"accepted": 1, "rejected": 1, "no evidence": 0}
    c = list(sol.joints).index(joint(motion, "left_hand_joint"))
    assert sol.source["left wrist"][12] == evidence.SOURCE_HELD
    assert np.allclose(sol.rotations[12, c], sol.rotations[10, c])  # held, not the wrong fit
    # and alone (nothing to hold): the captured pose
    obs.present[10] = False
    sol = solve_hands(motion, take)
    assert sol.source["left wrist"][12] == evidence.SOURCE_ARKIT
    assert np.allclose(sol.rotations[12, c], motion.rotations[12, joint(motion, "left_hand_joint")])


def test_garbage_rows_never_crash(captured):
    take, motion = captured
    rng = np.random.default_rng(11)
    obs = VisionObservations.empty(take.n_frames)
    n = take.n_frames
    obs.present[:] = rng.random(n) < 0.8
    obs.time = np.where(rng.random(n) < 0.1, np.nan, take.times + rng.normal(0, 0.5, n))
    obs.image_size[:] = np.where(rng.random((n, 1)) < 0.1, [0.0, -5.0], SIZE)
    obs.orientation[:] = rng.integers(0, 10, n)
    obs.hands[:] = rng.choice([np.nan, np.inf, -3.0, 0.5, 2.0], obs.hands.shape) * rng.random(obs.hands.shape)
    obs.hand_confidence[:] = rng.uniform(-0.5, 1.5, obs.hand_confidence.shape)
    obs.camera[:] = np.where(rng.random((n, 1, 1)) < 0.5, np.eye(4), np.nan)
    obs.camera[::7, :3, 3] = np.inf
    obs.intrinsics[:] = np.where(rng.random((n, 1, 1)) < 0.5, K, 0.0)
    take.vision = obs
    sol = solve_hands(motion, take)
    assert np.isfinite(sol.rotations).all()
    assert np.allclose(np.linalg.norm(sol.rotations, axis=-1), 1.0)
    live = LiveHands(motion.skeleton, motion.fps, take, t0=float(take.times[0]))
    for k in range(n):
        out = live.step(
            float(take.times[0] + k / FPS), motion.rotations[k], motion.translations[k, 0], obs.rows(slice(k, k + 1))
        )
        assert np.isfinite(out).all()


def test_finger_curls_come_back(captured):
    take, motion = captured
    f = 14
    fingers = {**curled(motion, "left", FINGER_CURLS), **curled(motion, "right", FINGER_CURLS)}
    truth = posed(motion, np.array([f]), {"left": quats(WRIST_POSES[0]), "right": quats([-30.0, 0.0, 30.0])}, fingers)
    observe(take, motion, truth, [f], [front_camera(motion, f, offset=(0.3, 0.6, 1.2))])
    sol = solve_hands(motion, take)
    for name in fingers:
        c = list(sol.joints).index(joint(motion, name))
        err = np.degrees(quat_angle(sol.rotations[f, c], truth[f, joint(motion, name)]))
        assert err < 2.0, (name, err)  # exact points: the couplings and limits cost under 2 degrees
    assert sol.stats["left fingers"]["accepted"] == 1


def test_tyrax_five_points_move_the_wrist_only(captured):
    take, motion = captured
    frames = np.array([6, 16, 26])
    truth = posed(motion, frames, {"left": quats(WRIST_POSES[:3]), "right": quats(WRIST_POSES[2:5])})
    observe(take, motion, truth, frames, [front_camera(motion, f) for f in frames], points=TYRAX_HAND_POINTS)
    sol = solve_hands(motion, take)
    for side in ("left", "right"):
        assert wrist_error(sol, motion, truth, frames, side).max() < 1.0
        assert (sol.source[f"{side} fingers"] == evidence.SOURCE_ARKIT).all()
        assert sol.stats[f"{side} fingers"] == {"accepted": 0, "rejected": 0, "no evidence": len(frames)}
    fingers = [list(sol.joints).index(j) for j in sol.joints if "hand_joint" not in motion.skeleton.names[j]]
    assert np.array_equal(sol.rotations[:, fingers], motion.rotations[:, sol.joints[fingers]])


def test_no_observations_change_nothing(captured):
    take, motion = captured
    take.vision = None
    sol = solve_hands(motion, take)
    assert np.array_equal(sol.apply(motion).rotations, motion.rotations)
    assert all((s == evidence.SOURCE_ARKIT).all() for s in sol.source.values())


def test_live_equals_offline_without_look_ahead(captured):
    take, motion = captured
    frames = np.arange(3, 57, 2)  # 15 Hz analysis at 30 fps, a gap for holding and fading
    frames = frames[(frames < 20) | (frames > 45)]
    rng = np.random.default_rng(2)
    eul = np.cumsum(rng.normal(0, 4, (len(frames), 3)), axis=0)
    fingers = {k: np.repeat(v, len(frames), 0) for k, v in curled(motion, "left", FINGER_CURLS).items()}
    truth = posed(motion, frames, {"left": quats(eul), "right": quats(-eul)}, fingers)
    obs = observe(take, motion, truth, frames, [front_camera(motion, f) for f in frames], noise_px=1.0)
    # (offline's fingers smoothed back over the images need look-ahead too: off here)
    options = HandOptions(bridge_s=0.0, finger_bridge_s=0.0, smooth_fingers=False)
    offline = solve_hands(motion, take, options)
    live = LiveHands(motion.skeleton, motion.fps, take, options, t0=float(take.times[0]))
    got = step_live(live, take, motion, obs)
    assert live.names == offline.names
    # equal to the fit's step tolerance: the two paths' forward kinematics differ in the last bit
    assert np.allclose(got, offline.rotations, atol=1e-6)
    # with bridges, offline differs only between two images (it interpolates, live holds)
    bridged = solve_hands(motion, take, HandOptions(smooth_fingers=False, finger_bridge_s=BRIDGE_S))
    differ = ~np.isclose(got, bridged.rotations, atol=1e-6).all(axis=(1, 2))
    assert differ.any() and not differ[frames].any()


def test_the_fit_is_scipys_least_squares_minimum(captured):
    """The compiled LM against scipy.optimize.least_squares on a residual written here
    from the definitions: FK of the posed motion, vision.project, points relative to
    the wrist, over the hand's image length; Cauchy loss per point, no prior."""
    take, motion = captured
    f = 20
    truth = posed(motion, np.array([f]), {"left": quats(WRIST_POSES[1])})
    cam = front_camera(motion, f)
    observe(
        take,
        motion,
        truth,
        [f],
        [cam],
        noise_px=4.0,
        seed=9,
        points=("wrist",) + tuple(p for p in HAND_POINTS if p.endswith("MCP") or p == "thumbCMC"),
    )
    obs = take.vision
    wrist_obs = obs.hands[f, 0, 0].copy()
    # the base on the observed wrist's ray: put the wrist point back where ARKit has it
    hand_j = joint(motion, "left_hand_joint")
    world = motion.world()[1][f]
    obs.hands[f, 0, 0] = project(world[hand_j], cam, K, SIZE)[0]
    obs.hand_confidence[f, 0] = np.where(np.isfinite(obs.hands[f, 0, :, 0]), 1.0, 0.0)
    model = hand_models(motion.skeleton, take)[0]
    options = HandOptions(prior_weight=0.0, rest_weight=0.0, fit_weight=0.0, depth_weight=0.0)
    sol = solve_hands(motion, take, options)
    mine = sol.wrist_angles["left"][0]
    del wrist_obs

    palm = [i for i, p in enumerate(HAND_POINTS) if p.endswith("MCP") or p == "thumbCMC"]
    idx = [joint(motion, n) for n in np.array(arkit_hand_joints("left"))[palm]]
    seen = obs.hands[f, 0, palm]
    depth = project(world[hand_j], cam, K, SIZE)[1]
    size_px = K[0, 0] * model.length / depth

    def residual(x):  # three angles, then the log of the hand's size (about its wrist: its depth, in the image)
        rot = motion.rotations.copy()
        rot[f, hand_j] = Rotation.from_rotvec(model.basis @ x[:3]).as_quat()
        p = motion.replace(rotations=rot).world()[1][f]
        p = p[hand_j] + np.exp(x[3]) * (p - p[hand_j])
        img = project(p[idx], cam, K, SIZE)[0] - project(p[hand_j], cam, K, SIZE)[0]
        diff = (img - (seen - obs.hands[f, 0, 0])) * SIZE * [1.0, -1.0]  # pixels, v down
        return np.linalg.norm(diff, axis=1) / size_px

    lim = options.max_log_depth
    fits = []
    for start in np.radians([[0, 0, 0], [90, 0, 0], [-90, 0, 0], [0, 0, 60], [0, 0, -60]]):  # the solver's starts
        fits.append(
            least_squares(
                residual,
                np.append(start, 0.0),
                bounds=(np.append(model.lo, -lim), np.append(model.hi, lim)),
                loss="cauchy",
                f_scale=options.cauchy,
                xtol=1e-12,
                ftol=1e-12,
                gtol=1e-12,
            )
        )
    ref = min(fits, key=lambda r: r.cost)
    assert np.degrees(np.abs(mine - ref.x[:3])).max() < 0.05, (np.degrees(mine), np.degrees(ref.x))
    assert np.degrees(quat_angle(Rotation.from_rotvec(model.basis @ ref.x[:3]).as_quat(), truth[f, hand_j])) > 0.05


def test_arkit_off_in_depth_and_aside(captured):
    """ARKit's body 0.15 m farther from the phone and 5 cm aside (its depth wobbles): the
    wrist point's ray places the hand, its depth is fitted, the rotation comes back."""
    take, motion = captured
    frames = np.array([8, 22, 36])
    truth = posed(motion, frames, {"left": quats(WRIST_POSES[:3]), "right": quats(WRIST_POSES[2:])})
    cams = [front_camera(motion, f) for f in frames]
    observe(take, motion, truth, frames, cams)
    moved = motion.translations.copy()
    moved[:, 0] += [0.05, 0.0, -0.15]  # the phone looks along -Z (front_camera stands at +Z)
    off = motion.replace(translations=moved)
    for side in ("left", "right"):
        assert wrist_error(solve_hands(off, take), off, truth, frames, side).max() < 1.0, side
    fixed = HandOptions(max_log_depth=0.0)  # at ARKit's depth the hand is tilted to fit
    assert wrist_error(solve_hands(off, take, fixed), off, truth, frames, "left").max() > 2.0


OPEN = {f: (5.0, 5.0, 3.0) for f in ("Index", "Mid", "Ring", "Pinky")}
FIST = {f: (80.0, 90.0, 60.0) for f in ("Index", "Mid", "Ring", "Pinky")}


def _step_scene(take, motion, noise_px, seed=3):
    """The left hand open, then a fist from frame 30 on (a step), seen at 15 Hz through
    the front camera with ``noise_px`` of pixel noise per axis: (frames, truth rotations,
    the finger joints, the step's first image)."""
    frames = np.arange(2, 59, 2)
    step = frames >= 30
    fingers = {}
    for pose, rows in ((OPEN, ~step), (FIST, step)):
        for name, q in curled(motion, "left", pose, thumb=(0.0, 0.0, 0.0)).items():
            fingers.setdefault(name, np.zeros((len(frames), 4)))[rows] = q
    truth = posed(
        motion, frames, {"left": quats(np.zeros((len(frames), 3))), "right": quats(np.zeros((len(frames), 3)))}, fingers
    )
    observe(take, motion, truth, frames, [front_camera(motion, f) for f in frames], noise_px=noise_px, seed=seed)
    names = [n for n in fingers if "Thumb" not in n]
    return frames, truth, names, int(np.argmax(step))


def _finger_error(rotations, columns, truth, frames, motion, names) -> np.ndarray:
    """(len(frames),) degrees: the mean over the finger joints of the angle to the truth."""
    js = [joint(motion, n) for n in names]
    cs = [columns.index(j) for j in js]
    return np.degrees(quat_angle(rotations[frames][:, cs], truth[frames][:, js])).mean(axis=1)


def _live(take, motion, options=None):
    live = LiveHands(motion.skeleton, motion.fps, take, options, t0=float(take.times[0]))
    obs = take.vision
    return np.stack([
        live.step(float(take.times[0] + k / FPS), motion.rotations[k], motion.translations[k, 0],
                  obs.rows(slice(k, k + 1)) if obs.present[k] else None)
        for k in range(motion.n_frames)
    ]), live  # fmt: skip


def test_the_finger_filter_follows_a_step_and_quiets_the_noise(captured):
    """Vision's noise on a hand this size (palm ~55 px: docs/accuracy-lab.md's model, a
    tenth of it in quadrature with 4 px, ~7 px) against the same fits without the filter
    (no prior from the last image): offline (smoothed back) and live (causal) are each
    closer to the truth, and neither lags the step by more than measured: offline
    smooths across it (the images either side of the step are 16 and 26 degrees off,
    every other under 10), live is one image late (the step's image is gated as an
    outlier, fingers.GATE_SD, and widens the state: the next one is taken; 51 then 12
    degrees, seed 3), so 67 ms at 15 Hz."""
    take, motion = captured
    frames, truth, names, at = _step_scene(take, motion, noise_px=7.0)
    sol = solve_hands(motion, take)
    cols = list(sol.joints)
    offline = _finger_error(sol.rotations, cols, truth, frames, motion, names)
    got, live = _live(take, motion)
    live_err = _finger_error(got, cols, truth, frames, motion, names)
    # the same images one at a time, nothing carried over (each its own take)
    single = np.zeros(len(frames))
    obs = take.vision
    for i, f in enumerate(frames):
        take.vision = obs.rows(np.arange(obs.n_frames))
        take.vision.present[:] = False
        take.vision.present[f] = True
        one = solve_hands(motion, take)
        single[i] = _finger_error(one.rotations, cols, truth, frames[i : i + 1], motion, names)[0]
    take.vision = obs
    print("per image, degrees: single", single.round(1), "\noffline", offline.round(1), "\nlive", live_err.round(1))
    assert np.median(offline) < 0.6 * np.median(single)
    assert np.median(live_err) < 0.8 * np.median(single)
    assert np.median(live_err) < 1.5 * np.median(offline)
    away = np.r_[: at - 1, at + 1 : len(frames)]
    assert offline[away].max() < 20.0 and offline[[at - 1, at]].max() < 35.0
    assert live_err[at + 1 :].max() < 20.0 and live_err[:at].max() < 20.0


def test_a_hand_seen_with_low_confidence_holds_its_fingers(captured):
    """After the fist is seen, images whose points Vision is unsure of (confidence below
    HandOptions.min_confidence) show the hand open: the fingers hold the fist (held, then
    fading to the captured pose), never the unsure points."""
    take, motion = captured
    frames, truth, names, at = _step_scene(take, motion, noise_px=0.0)
    obs = take.vision
    early = frames[frames < 30]
    late = frames[frames >= 30]
    # the fist seen first, then the open hand with low confidence
    order = np.r_[late[:4], early[4:]]  # images at frames 30-36 (fist), then 10-28 (open)
    sol0 = solve_hands(motion, take)
    rows = obs.rows(np.arange(obs.n_frames))
    rows.present[:] = False
    rows.present[order] = True
    unsure = early[4:]
    rows.hand_confidence[unsure] = 0.1
    # the unsure images come after the fist's: move the fist to the take's start
    fist = rows.rows(late[:4])
    for k, f in enumerate(early[:4]):
        for a in ("hands", "hand_confidence", "chirality", "camera", "intrinsics", "image_size", "orientation"):
            getattr(rows, a)[f] = getattr(fist, a)[k]
    rows.present[late[:4]] = False
    rows.present[early[:4]] = True
    take.vision = rows
    sol = solve_hands(motion, take)
    take.vision = obs
    cols = list(sol.joints)
    js = [cols.index(joint(motion, n)) for n in names]
    fist_q = truth[late[0]][[joint(motion, n) for n in names]]
    err = np.degrees(quat_angle(sol.rotations[:, js], fist_q[None])).mean(axis=1)
    assert err[early[:4]].max() < 3.0  # the fist, seen
    hold = int(round(HandOptions().hold_s * FPS))
    held = np.arange(early[3] + 1, early[3] + hold + 1)
    assert (sol.source["left fingers"][held] == evidence.SOURCE_HELD).all()
    assert err[held].max() < 3.0  # held, not the unsure open hand
    assert sol.stats["left fingers"]["no evidence"] >= len(unsure)
    assert sol0.stats["left fingers"]["accepted"] == len(frames)  # the same images, sure: taken


def test_no_prior_reach_means_no_finger_filter(captured):
    """HandOptions.prior_s bounds the fingers' filter too (a bench fits every image on its
    own with prior_s=0): two images a frame apart with different curls, each solved as
    if alone."""
    take, motion = captured
    frames = np.array([10, 11])
    fingers = {}
    for k, pose in enumerate((OPEN, FIST)):
        for name, q in curled(motion, "left", pose, thumb=(0.0, 0.0, 0.0)).items():
            fingers.setdefault(name, np.zeros((2, 4)))[k] = q
    truth = posed(motion, frames, {"left": quats(np.zeros((2, 3)))}, fingers)
    obs = observe(take, motion, truth, frames, [front_camera(motion, f) for f in frames], noise_px=5.0, seed=9)
    both = solve_hands(motion, take, HandOptions(prior_s=0.0))
    obs.present[10] = False
    alone = solve_hands(motion, take, HandOptions(prior_s=0.0))
    cols = [list(both.joints).index(joint(motion, n)) for n in fingers if "Thumb" not in n]
    assert np.allclose(both.rotations[11, cols], alone.rotations[11, cols], atol=1e-9)
    obs.present[10] = True
    linked = solve_hands(motion, take)  # within the default reach the first image is the second's prior
    assert not np.allclose(linked.rotations[11, cols], alone.rotations[11, cols], atol=1e-6)


def test_fingers_without_the_wrist_keep_the_captured_wrist(captured):
    """ "auto" writes the fingers and not the wrist (extremities.AUTO_SOLVERS): the hand is
    still fitted (its frame carries the fingers), the fingers come back as with the
    wrist, and the wrist joint keeps the captured rotation bit for bit, offline and live."""
    from armocap.extremities import hand_options

    take, motion = captured
    f = 14
    fingers = {**curled(motion, "left", FINGER_CURLS), **curled(motion, "right", FINGER_CURLS)}
    truth = posed(motion, np.array([f]), {"left": quats(WRIST_POSES[0]), "right": quats([-30.0, 0.0, 30.0])}, fingers)
    obs = observe(take, motion, truth, [f], [front_camera(motion, f, offset=(0.3, 0.6, 1.2))])
    options = hand_options(frozenset({"fingers"}))
    assert not options.wrists and not options.arms
    sol = solve_hands(motion, take, options)
    moved = sol.apply(motion)
    for side in ("left", "right"):
        w = joint(motion, f"{side}_hand_joint")
        assert np.array_equal(moved.rotations[:, w], motion.rotations[:, w])
        assert (sol.source[f"{side} wrist"] == evidence.SOURCE_ARKIT).all()
        assert (sol.source[f"{side} fingers"] != evidence.SOURCE_ARKIT).any()
    for name in fingers:
        err = np.degrees(quat_angle(moved.rotations[f, joint(motion, name)], truth[f, joint(motion, name)]))
        assert err < 2.0, (name, err)
    live = LiveHands(motion.skeleton, motion.fps, take, options, t0=float(take.times[0]))
    got = step_live(live, take, motion, obs)
    for side in ("left", "right"):
        c = live.names.index(f"{side}_hand_joint")
        assert np.array_equal(got[:, c], motion.rotations[:, joint(motion, f"{side}_hand_joint")])


def test_five_points_with_the_wrist_not_written_change_nothing_live(captured):
    """Regression: with the wrist not written ("auto") and five points (no finger solved),
    a live fit has no joint to write; it once indexed with an empty float array and raised."""
    from armocap.extremities import hand_options

    take, motion = captured
    frames = np.array([6, 16, 26])
    truth = posed(motion, frames, {"left": quats(WRIST_POSES[:3]), "right": quats(WRIST_POSES[2:5])})
    obs = observe(take, motion, truth, frames, [front_camera(motion, f) for f in frames], points=TYRAX_HAND_POINTS)
    options = hand_options(frozenset({"fingers"}))
    live = LiveHands(motion.skeleton, motion.fps, take, options, t0=float(take.times[0]))
    got = step_live(live, take, motion, obs)
    assert np.array_equal(got, motion.rotations[:, live.joints])
    sol = solve_hands(motion, take, options)
    assert np.array_equal(sol.apply(motion).rotations, motion.rotations)


def test_fingers_the_capture_measured_are_left_alone(captured):
    """No harm to a source that moves its fingers (ARKit never does): a finger joint that
    moves in the capture keeps its captured rotation, offline and live; frozen ones are solved."""
    from armocap.extremities import ExtremityOptions, solve_extremities
    from armocap.extremities.live import LiveExtremities

    take, motion = captured
    f = 14
    fingers = {**curled(motion, "left", FINGER_CURLS), **curled(motion, "right", FINGER_CURLS)}
    truth = posed(motion, np.array([f]), {"left": quats(WRIST_POSES[0]), "right": quats([-30.0, 0.0, 30.0])}, fingers)
    obs = observe(take, motion, truth, [f], [front_camera(motion, f, offset=(0.3, 0.6, 1.2))])
    moving = motion.replace(motion.rotations.copy())
    j = joint(motion, "left_handIndex_1_joint")
    turn = Rotation.from_euler("x", np.linspace(0.0, 20.0, motion.n_frames)[:, None], degrees=True)
    moving.rotations[:, j] = (Rotation.from_quat(motion.rotations[:, j]) * turn).as_quat()
    out = solve_extremities(moving, take, ExtremityOptions())
    assert np.array_equal(out.rotations[:, j], moving.rotations[:, j])
    assert out.info["extremities"]["report"]["measured"] == ["left_handIndex_1_joint"]
    k = joint(motion, "left_handIndex_2_joint")  # frozen: solved
    assert not np.array_equal(out.rotations[f, k], moving.rotations[f, k])
    live = LiveExtremities(motion.skeleton, motion.fps, "on")
    got = []
    for n in range(motion.n_frames):
        if obs.present[n]:
            live.observe(obs.rows(slice(n, n + 1)), take.camera[n] if take.camera is not None else None)
        got.append(live.step(float(take.times[n]), moving.rotations[n], moving.translations[n, 0])[0])
    assert np.array_equal(np.array(got)[:, j], moving.rotations[:, j])
