"""The head and neck solver: a face at a known head rotation comes back, a back-turned
face gives no update, limits clamp, the residual is shared over the neck."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from armocap import ConvertOptions, sample_take, take_to_motion
from armocap.extremities.evidence import SOURCE_ARKIT, SOURCE_CAMERA, SOURCE_HELD, grid_index
from armocap.extremities.head import (
    HEAD_LIMITS_DEG,
    LIVE_EXTRAPOLATE_S,
    NECK_CHAIN,
    NECK_WEIGHTS,
    solve_head,
    solve_head_rows,
)
from armocap.skeleton import forward_kinematics
from face_obs import face_observations, moving_cameras


@pytest.fixture(scope="module")
def base():
    take = sample_take(seconds=2.0)
    motion = take_to_motion(take, ConvertOptions.as_captured("all"))
    return take, motion


def _truth(motion, frames, relative):
    """(N, 3, 3) head world rotations: spine_7's at ``frames`` times ``relative``."""
    wq, _ = motion.world()
    s7 = motion.skeleton.index("spine_7_joint")
    return Rotation.from_quat(wq[frames, s7]).as_matrix() @ relative


def _head_world(motion, frames):
    wq, _ = forward_kinematics(motion.skeleton.parents, motion.rotations, motion.translations)
    return Rotation.from_quat(wq[frames, motion.skeleton.index("head_joint")]).as_matrix()


def _angle_deg(a, b):
    return np.degrees(Rotation.from_matrix(np.swapaxes(a, -1, -2) @ b).magnitude())


RELATIVES = [
    ("yaw 35", (35.0, 0.0, 0.0)),
    ("pitch down 30", (0.0, 30.0, 0.0)),
    ("look up left tilt", (-40.0, -25.0, 15.0)),
    ("yaw -60 roll -20", (-60.0, 10.0, -20.0)),
]


def _steady(motion, times, relative, rate_dps=10.0, t_start=None):
    """(N, 3, 3) a head turning steadily in the world at ``times`` (N,) s: spine_7's
    rotation at the first frame times ``relative``, then turning about the head's own
    up axis at ``rate_dps`` degrees a second from ``t_start`` (default the first time):
    the face's track fits such a turn exactly."""
    wq, _ = motion.world()
    s7 = Rotation.from_quat(wq[0, motion.skeleton.index("spine_7_joint")]).as_matrix()
    t0 = times[0] if t_start is None else t_start
    turn = Rotation.from_euler("Y", rate_dps * (np.asarray(times) - t0)[:, None], degrees=True).as_matrix()
    return s7 @ relative @ turn


@pytest.mark.parametrize("camera", ["tripod", "moved", "own"])
@pytest.mark.parametrize("orientation", [1, 6, 2])
@pytest.mark.parametrize("label,ypr", RELATIVES, ids=[r[0] for r in RELATIVES])
def test_known_head_rotation_comes_back(base, camera, orientation, label, ypr):
    """Faces every 3 frames of a head at a known world rotation (turning steadily): the
    solved head is there on every frame from the first image to the last, those
    between the images included."""
    take, motion0 = base
    take = _copy_take(take)
    motion = motion0.replace(motion0.rotations.copy())
    rows = np.arange(10, take.n_frames - 10, 3)
    relative = Rotation.from_euler("YXZ", ypr, degrees=True).as_matrix()
    want = _steady(motion, take.times[rows], relative)
    if camera == "tripod":
        cams = np.tile(np.eye(4), (len(rows), 1, 1))
    else:
        cams = moving_cameras(take.n_frames)[rows]
    if camera == "moved":  # the take's frames carry the phone's pose
        take.camera = moving_cameras(take.n_frames)
    obs = face_observations(take.n_frames, rows, take.times[rows], want, cams, orientation, own_camera=camera == "own")
    src, report = solve_head(motion, take, obs)
    assert report["solved"] == len(rows) and report["rejected"] == 0
    frames = grid_index(take.times[rows], take.times[0], motion.fps, motion.n_frames)
    every = np.arange(frames[0], frames[-1] + 1)
    expect = _steady(motion, take.times[0] + every / motion.fps, relative, t_start=take.times[rows[0]])
    err = _angle_deg(_head_world(motion, every), expect)
    assert err.max() < 1.0, err.max()
    assert (src[every] == SOURCE_CAMERA).all()


@pytest.mark.parametrize("orientation", [1, 6, 2])
@pytest.mark.parametrize("label,ypr", RELATIVES, ids=[r[0] for r in RELATIVES])
def test_each_face_alone_gives_its_head(base, orientation, label, ypr):
    """One observation on its own (the per-image solve, no track): the head relative to
    spine_7 at the image's time is the relative rotation the face was made from, seen
    by a hand-held camera, to rounding."""
    take, motion = base
    rows = np.arange(5, take.n_frames - 5, 7)
    wq, pos = motion.world()
    s7 = motion.skeleton.index("spine_7_joint")
    chain = [motion.skeleton.index(j) for j in NECK_CHAIN]
    relative = Rotation.from_euler("YXZ", ypr, degrees=True).as_matrix()
    want = _truth(motion, rows, relative)
    cams = moving_cameras(take.n_frames)[rows]
    obs = face_observations(take.n_frames, rows, take.times[rows], want, cams, orientation)
    solved = solve_head_rows(
        wq[rows, s7],
        motion.rotations[rows][:, chain],
        pos[rows, chain[-1]],
        cams,
        obs.face_angles[rows],
        obs.orientation[rows],
        obs.face_confidence[rows],
    )
    assert solved.ok.all()
    product = Rotation.identity(len(rows))
    for k in range(len(chain)):
        product = product * Rotation.from_quat(solved.q[:, k])
    assert _angle_deg(product.as_matrix(), np.broadcast_to(relative, want.shape)).max() < 1e-6


def _copy_take(take):
    import copy

    return copy.copy(take)


def test_lagging_observation_lands_on_its_own_time(base):
    """Images analysed at t but carried by a frame 5 frames later, of a head turning at
    60 degrees a second: the head is at each image's rotation on the image's own frame
    (landing on the carrying frame would put it 5 degrees off)."""
    take, motion0 = base
    motion = motion0.replace(motion0.rotations.copy())
    image_rows = np.arange(20, 62, 6)
    carry = image_rows + 5
    frames = grid_index(take.times[image_rows], take.times[0], motion.fps, motion.n_frames)
    want = _steady(motion, take.times[image_rows], Rotation.from_euler("Y", -20, degrees=True).as_matrix(), 60.0)
    obs = face_observations(take.n_frames, carry, take.times[image_rows], want, np.tile(np.eye(4), (len(carry), 1, 1)))
    solve_head(motion, take, obs)
    assert _angle_deg(_head_world(motion, frames), want).max() < 1.0


def test_back_turned_face_gives_no_head_update():
    """The sample's half turn (5.5-7.8 s) ends with the performer's back to the phone:
    no face is seen there, and a face that claims to look at the phone then (another
    person's, or ARKit's body turned front to back) is rejected; the head keeps the
    captured pose on those frames."""
    take = sample_take(seconds=8.0)
    motion = take_to_motion(take, ConvertOptions.as_captured("all"))
    captured = motion.rotations.copy()
    chain = [motion.skeleton.index(j) for j in NECK_CHAIN]
    back = np.flatnonzero(take.times > 7.85)
    frames = grid_index(take.times[back], take.times[0], motion.fps, motion.n_frames)
    # a frontal face, as if looking straight into the phone (which sits behind the performer)
    obs = face_observations(
        take.n_frames,
        back,
        take.times[back],
        np.tile(np.eye(3), (len(back), 1, 1)),
        np.tile(np.eye(4), (len(back), 1, 1)),
    )
    src, report = solve_head(motion, take, obs)
    assert report["rejected"] == len(back) and report["solved"] == 0
    assert (src == SOURCE_ARKIT).all()
    assert np.array_equal(motion.rotations[:, chain], captured[:, chain])
    # and no face at all (what Vision gives for a back): no update either
    obs.face_angles[:] = np.nan
    obs.face_box[:] = np.nan
    obs.face_confidence[:] = 0
    src, report = solve_head(motion, take, obs)
    assert report["observed"] == 0 and (src == SOURCE_ARKIT).all()
    assert len(frames)


def test_face_seen_from_behind_is_rejected(base):
    """The phone behind the performer's head, the head within its limits: a face that
    claims to be seen from there (Vision finds none from behind) looks away from the
    camera and is rejected, whatever its angles say; the head keeps the captured pose."""
    take, motion0 = base
    motion = motion0.replace(motion0.rotations.copy())
    captured = motion.rotations.copy()
    rows = np.arange(10, 110, 5)
    frames = grid_index(take.times[rows], take.times[0], motion.fps, motion.n_frames)
    want = _truth(motion, frames, Rotation.from_euler("Y", 20, degrees=True).as_matrix())
    head = motion.positions()[frames, motion.skeleton.index("head_joint")]
    cams = np.tile(np.eye(4), (len(rows), 1, 1))
    cams[:, :3, :3] = want @ Rotation.from_euler("Y", 180, degrees=True).as_matrix()  # looking at the back of the head
    cams[:, :3, 3] = head - 2.0 * want[:, :, 2]
    obs = face_observations(take.n_frames, rows, take.times[rows], want, cams, own_camera=True)
    src, report = solve_head(motion, take, obs)
    assert report["rejected"] == len(rows) and report["solved"] == 0
    assert (src == SOURCE_ARKIT).all()
    assert np.array_equal(motion.rotations, captured)


@pytest.mark.parametrize(
    "ypr,limited",
    [
        ((100.0, 0.0, 0.0), (HEAD_LIMITS_DEG["yaw"][1], 0.0, 0.0)),
        ((-95.0, 0.0, 0.0), (HEAD_LIMITS_DEG["yaw"][0], 0.0, 0.0)),
        ((0.0, 85.0, 0.0), (0.0, HEAD_LIMITS_DEG["pitch"][1], 0.0)),
        ((0.0, -75.0, 0.0), (0.0, HEAD_LIMITS_DEG["pitch"][0], 0.0)),
        ((0.0, 0.0, 60.0), (0.0, 0.0, HEAD_LIMITS_DEG["roll"][1])),
    ],
)
def test_limits_clamp(base, ypr, limited):
    take, motion0 = base
    motion = motion0.replace(motion0.rotations.copy())
    # images far enough apart (0.5 s: beyond the track's reach) that each stands alone
    rows = np.arange(10, 120, 30)
    frames = grid_index(take.times[rows], take.times[0], motion.fps, motion.n_frames)
    want = _truth(motion, frames, Rotation.from_euler("YXZ", ypr, degrees=True).as_matrix())
    # the phone where the turned face looks (a face beyond the limits is seen from there)
    head = motion.positions()[frames, motion.skeleton.index("head_joint")]
    cams = np.tile(np.eye(4), (len(rows), 1, 1))
    cams[:, :3, :3], cams[:, :3, 3] = want, head + 2.0 * want[:, :, 2]
    obs = face_observations(take.n_frames, rows, take.times[rows], want, cams, own_camera=True)
    src, report = solve_head(motion, take, obs)
    assert report["clamped"] == len(rows)
    expect = _truth(motion, frames, Rotation.from_euler("YXZ", limited, degrees=True).as_matrix())
    assert _angle_deg(_head_world(motion, frames), expect).max() < 1e-6


def test_residual_is_shared_over_the_neck(base):
    """The head's turn is split over neck_1..4 and the head by NECK_WEIGHTS: each
    joint turns by its share of the residual (the sample's captured neck moves a
    little; at its rest frames each share is exact)."""
    take, motion0 = base
    motion = motion0.replace(motion0.rotations.copy())
    chain = [motion.skeleton.index(j) for j in NECK_CHAIN]
    motion.rotations[:, chain] = [0.0, 0.0, 0.0, 1.0]
    before = motion.rotations.copy()
    rows = np.array([30])
    frames = grid_index(take.times[rows], take.times[0], motion.fps, motion.n_frames)
    want = _truth(motion, frames, Rotation.from_euler("Y", 50, degrees=True).as_matrix())
    obs = face_observations(take.n_frames, rows, take.times[rows], want, np.eye(4)[None])
    solve_head(motion, take, obs)
    turned = Rotation.from_quat(motion.rotations[frames[0], chain]).magnitude()
    assert np.allclose(np.degrees(turned), 50 * np.array(NECK_WEIGHTS), atol=1e-6)
    others = np.setdiff1d(np.arange(motion.skeleton.n_joints), chain)
    assert np.array_equal(motion.rotations[:, others], before[:, others])


def test_clamp_yxz_agrees_with_scipy():
    """The compiled clamp against scipy's intrinsic YXZ angles, clipped and recomposed."""
    from armocap.extremities.evidence import clamp_yxz

    rng = np.random.default_rng(5)
    angles = rng.uniform(-1.4, 1.4, (500, 3))
    q = Rotation.from_euler("YXZ", angles).as_quat()
    lim = np.radians([[-80.0, 80.0], [-60.0, 70.0], [-45.0, 45.0]])
    out, beyond = clamp_yxz(q, lim)
    clipped = np.clip(angles, lim[:, 0], lim[:, 1])
    want = Rotation.from_euler("YXZ", clipped)
    assert np.degrees((want.inv() * Rotation.from_quat(out)).magnitude()).max() < 1e-6
    assert np.allclose(beyond, np.abs(angles - clipped).max(axis=1))


def test_noisy_faces_are_averaged_offline(base):
    """Faces whose angles jitter by 5 degrees an angle (Vision's order, docs/accuracy-lab.md)
    around a still head: the offline solve averages neighbouring images, so its median
    error is well below that of each image solved alone."""
    take, motion0 = base
    motion = motion0.replace(motion0.rotations.copy())
    rows = np.arange(4, take.n_frames - 4, 4)
    frames = grid_index(take.times[rows], take.times[0], motion.fps, motion.n_frames)
    want = _truth(motion, frames, Rotation.from_euler("YXZ", (30.0, 10.0, 0.0), degrees=True).as_matrix())
    cams = np.tile(np.eye(4), (len(rows), 1, 1))
    obs = face_observations(take.n_frames, rows, take.times[rows], want, cams)
    obs.face_angles[rows] += np.random.default_rng(2).normal(0, np.radians(5.0), (len(rows), 3))
    solve_head(motion, take, obs)
    smoothed = _angle_deg(_head_world(motion, frames), want)
    wq, pos = motion0.world()
    chain = [motion0.skeleton.index(j) for j in NECK_CHAIN]
    alone = solve_head_rows(
        wq[frames, motion0.skeleton.index("spine_7_joint")],
        motion0.rotations[frames][:, chain],
        pos[frames, chain[-1]],
        cams,
        obs.face_angles[rows],
        obs.orientation[rows],
        obs.face_confidence[rows],
    )
    m1 = motion0.replace(motion0.rotations.copy())
    m1.rotations[frames[:, None], chain] = alone.q
    single = _angle_deg(_head_world(m1, frames), want)
    assert np.median(smoothed) < 0.75 * np.median(single), (np.median(smoothed), np.median(single))


def test_between_images_the_head_follows_the_face_not_the_torso_jitter(base):
    """ARKit's torso jitters by several degrees from frame to frame; faces every 4
    frames of a head held still in the world: every frame between two images keeps the
    head where the faces put it (interpolating the chain's local rotations would carry
    the torso's jitter into it)."""
    take, motion0 = base
    motion = motion0.replace(motion0.rotations.copy())
    s1 = motion.skeleton.index("spine_1_joint")
    jitter = Rotation.from_rotvec(np.random.default_rng(4).normal(0, np.radians(4.0), (motion.n_frames, 3)))
    motion.rotations[:, s1] = (Rotation.from_quat(motion.rotations[:, s1]) * jitter).as_quat()
    rows = np.arange(8, take.n_frames - 8, 4)
    want = _steady(motion, take.times[rows], Rotation.from_euler("Y", 25, degrees=True).as_matrix(), 0.0)
    obs = face_observations(take.n_frames, rows, take.times[rows], want, np.tile(np.eye(4), (len(rows), 1, 1)))
    solve_head(motion, take, obs)
    frames = grid_index(take.times[rows], take.times[0], motion.fps, motion.n_frames)
    every = np.arange(frames[0], frames[-1] + 1)
    assert _angle_deg(_head_world(motion, every), np.broadcast_to(want[0], (len(every), 3, 3))).max() < 1.0


def _live_heads(take, obs):
    """The live pipeline (serve's path, no cleaning, root in ARKit's world) on ``take``
    with ``obs``: (F, 3, 3) head world rotations and (F,) head source codes."""
    from armocap.clean.live_preset import run_live
    from armocap.extremities import ExtremityOptions

    take = _copy_take(take)
    take.vision = obs
    live = run_live(take, None, ConvertOptions.as_captured("all"), extremities=ExtremityOptions("auto"))
    return _head_world(live, np.arange(live.n_frames)), live.info["extremities"]["source"]["head"], live


def test_live_follows_a_steady_turn_without_lag(base):
    """Live: images at 15 Hz carried one cycle (4 frames) later, of a head turning
    steadily at 15 degrees a second: once the filter has the rate (2 s), every frame
    shows the head within 1 degree of the truth at the newest image's time - the
    filter itself does not lag the turn (a filter without the rate, or a mean of the
    last faces, would lag it by degrees); frames between faces are the camera's."""
    take = sample_take(seconds=5.0)
    motion = take_to_motion(take, ConvertOptions.as_captured("all"))
    image_rows = np.arange(4, take.n_frames - 8, 4)
    start = Rotation.from_euler("Y", -45, degrees=True).as_matrix()  # turning from -45 to +45 degrees
    want_at = lambda t: _steady(motion, t, start, 15.0, t_start=0.0)  # noqa: E731
    obs = face_observations(
        take.n_frames,
        image_rows + 4,
        take.times[image_rows],
        want_at(take.times[image_rows]),
        np.tile(np.eye(4), (len(image_rows), 1, 1)),
    )
    heads, src, _ = _live_heads(take, obs)
    late = np.arange(int(2.0 * motion.fps), image_rows[-1] + 4)
    newest = image_rows[np.searchsorted(image_rows + 4, late, "right") - 1]  # the newest image each frame has
    expect = want_at(take.times[newest] + LIVE_EXTRAPOLATE_S)
    err = _angle_deg(heads[late], expect)
    assert (src[late] == SOURCE_CAMERA).all()
    assert err.max() < 1.0, err.max()


def test_live_and_offline_agree_on_the_same_frames(base):
    """The same noisy faces (5 degrees an angle) offline and live: both put the head
    near the truth, the live median within 1.5x of the offline's."""
    take = sample_take(seconds=5.0)
    motion = take_to_motion(take, ConvertOptions.as_captured("all"))
    rows = np.arange(4, take.n_frames - 4, 4)
    truth = _steady(motion, take.times, np.eye(3), 15.0, t_start=0.0)
    obs = face_observations(take.n_frames, rows, take.times[rows], truth[rows], np.tile(np.eye(4), (len(rows), 1, 1)))
    obs.face_angles[rows] += np.random.default_rng(8).normal(0, np.radians(5.0), (len(rows), 3))
    live_heads, _, _ = _live_heads(take, obs)
    offline = motion.replace(motion.rotations.copy())
    solve_head(offline, take, obs)
    span = np.arange(rows[0] + 60, rows[-1])
    off_err = np.median(_angle_deg(_head_world(offline, span), truth[span]))
    live_err = np.median(_angle_deg(live_heads[span], truth[span]))
    single = np.median(np.linalg.norm(np.radians(5.0) * np.random.default_rng(8).normal(size=(4000, 3)), axis=1))
    assert off_err < 0.6 * np.degrees(single), (off_err, np.degrees(single))
    assert live_err < 1.5 * off_err, (live_err, off_err)


def test_live_without_observations_passes_the_poses_untouched():
    """No observations: serve's path with the extremities "auto" gives exactly the poses
    it gives with them off (the head stage never runs)."""
    from armocap.clean.live_preset import run_live
    from armocap.extremities import ExtremityOptions

    take = sample_take(seconds=2.0)
    out = {
        m: run_live(take, None, ConvertOptions.as_captured("all"), extremities=ExtremityOptions(m))
        for m in ("off", "auto")
    }
    assert np.array_equal(out["off"].rotations, out["auto"].rotations)
    assert np.array_equal(out["off"].translations, out["auto"].translations)


@pytest.mark.parametrize("compiled", [True, False])
def test_share_over_chain_against_scipy(compiled):
    """The compiled share (frame_kernels._share_rows; and its plain-Python form, as it
    runs without numba) against the definition in scipy: the residual's rotation vector
    v in the chain parent's frame, joint k turned by weights[k] v conjugated through the
    new chain above it; the product is the wanted rotation."""
    from armocap.extremities.head import share_over_chain
    from armocap.frame_kernels import _share_rows

    rng = np.random.default_rng(11)
    n, k = 40, len(NECK_WEIGHTS)
    chain = Rotation.from_rotvec(rng.normal(0, 0.3, (n * k, 3))).as_quat().reshape(n, k, 4)
    wanted = Rotation.from_rotvec(rng.normal(0, 0.8, (n, 3))).as_quat()
    if compiled:
        out = share_over_chain(chain, wanted)
    else:
        out = _share_rows.py_func(chain, wanted, np.array(NECK_WEIGHTS), np.empty_like(chain))
    for r in range(n):
        total = Rotation.identity()
        for j in range(k):
            total = total * Rotation.from_quat(chain[r, j])
        v = (Rotation.from_quat(wanted[r]) * total.inv()).as_rotvec()
        prefix = Rotation.identity()
        for j in range(k):
            piece = Rotation.from_rotvec(NECK_WEIGHTS[j] * v)
            want_j = prefix.inv() * piece * prefix * Rotation.from_quat(chain[r, j])
            assert np.degrees((want_j.inv() * Rotation.from_quat(out[r, j])).magnitude()) < 1e-9
            prefix = prefix * Rotation.from_quat(out[r, j])
        assert np.degrees((prefix.inv() * Rotation.from_quat(wanted[r])).magnitude()) < 1e-9


def test_live_hold_keeps_the_faces_own_torso():
    """Live: the faces stop while ARKit's torso is turned 90 degrees on the last frames
    that still show them (a heading flip); once the hold starts, the head sits on the
    (restored) torso as the faces saw it - yaw 30 degrees - not as that frame's clamp
    against the flipped torso left it."""
    from armocap.extremities.head import LiveHead
    from armocap.vision import face_angles

    live = LiveHead(60.0)
    still = np.array([0.0, 0.0, 0.0, 1.0])
    chain = np.tile(still, (len(NECK_CHAIN), 1))
    head_pos = np.array([0.0, 1.5, 0.0])
    cam = np.eye(4)
    cam[:3, 3] = (0.0, 1.5, 2.0)  # in front of the performer, looking at the face (-Z)
    head = Rotation.from_euler("Y", 30, degrees=True)
    angles = face_angles(head.as_matrix(), 1)
    flipped = Rotation.from_euler("Y", 90, degrees=True).as_quat()
    t = 0.0
    for i in range(12):
        t = i / 15.0
        assert live.add(t, still, chain, head_pos, cam, angles, 1, 0.9)
        live.step(t + 1 / 60, still, chain)
    _, src = live.step(t + 0.1, flipped, chain)  # the last frame the face's track still covers
    assert src == SOURCE_CAMERA
    q, src = live.step(t + 0.3, still, chain)  # stale: held
    assert src == SOURCE_HELD
    product = Rotation.identity()
    for k in range(len(NECK_CHAIN)):
        product = product * Rotation.from_quat(q[k])
    assert np.degrees((product.inv() * head).magnitude()) < 1e-6
