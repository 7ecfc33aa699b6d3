"""The live path's compiled per-frame kernels (armocap.frame_kernels) against the numpy
kernels of armocap.transforms and armocap.skeleton, on random rows (and, compiled or
not, the Python functions themselves)."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import armocap.compiled
from armocap import frame_kernels as kernels
from armocap import transforms as tf
from armocap.skeleton import FrameFK, forward_kinematics


@pytest.fixture(scope="module")
def rows():
    rng = np.random.default_rng(4)
    a = Rotation.random(200, random_state=1).as_quat()
    b = Rotation.random(200, random_state=2).as_quat()
    b[:50] = a[:50]  # equal ones (zero angles, the small-angle branches)
    b[50:60] = -a[50:60]  # the other sign
    v = rng.normal(0, 1.5, (200, 3))
    v[:10] *= 1e-10  # tiny angles
    return a, b, v


def test_products_and_angles(rows):
    a, b, _ = rows
    assert np.allclose(kernels.quat_multiply_rows(a, b), tf.quat_multiply(a, b), rtol=0, atol=1e-15)
    assert np.allclose(kernels.quat_multiply_rows(a[:1], b), tf.quat_multiply(a[:1], b), rtol=0, atol=1e-15)
    assert np.allclose(kernels.quat_multiply_rows(a[3], b[4]), tf.quat_multiply(a[3], b[4]), rtol=0, atol=1e-15)
    assert np.allclose(kernels.quat_angle_rows(a, b), tf.quat_angle(a, b), rtol=0, atol=1e-12)
    assert np.array_equal(kernels.quat_inverse_rows(a), tf.quat_inverse(a))


def test_rotation_vectors(rows):
    a, _, v = rows
    assert np.allclose(kernels.quat_from_rotvec_rows(v), tf.quat_from_rotvec(v), rtol=0, atol=1e-15)
    assert np.allclose(kernels.quat_to_rotvec_rows(a), tf.quat_to_rotvec(a), rtol=0, atol=1e-12)
    assert np.allclose(kernels.quat_to_rotvec_rows(-a), tf.quat_to_rotvec(-a), rtol=0, atol=1e-12)


def test_from_matrix_every_branch(rows):
    a, _, _ = rows
    m = Rotation.from_quat(a).as_matrix()
    # each of Shepperd's four cases: near-identity (trace) and half turns about x, y, z
    extra = Rotation.from_rotvec([[1e-9, 0, 0], [np.pi, 0, 0], [0, np.pi, 0], [0, 0, np.pi], [2.0, 2.0, 2.0]])
    m = np.concatenate([m, extra.as_matrix(), np.eye(3)[None]]).astype(np.float32).astype(np.float64)
    assert np.allclose(kernels.quat_from_matrix_rows(m), tf.quat_from_matrix(m), rtol=0, atol=1e-12)


def test_frame_fk_equals_forward_kinematics():
    rng = np.random.default_rng(5)
    parents = np.array([-1, 0, 1, 2, 1, 4, 0, 6])
    offsets = rng.normal(0, 0.3, (8, 3))
    q = Rotation.random(8, random_state=3).as_quat()
    root = np.array([0.1, 0.9, -2.0])
    translations = np.broadcast_to(offsets, (1, 8, 3)).copy()
    translations[0, 0] = root
    world_q, world_p = forward_kinematics(parents, q[None], translations)
    rot, pos = FrameFK(parents, offsets, [3, 5])(q, root)
    need = [0, 1, 2, 3, 4, 5]
    assert np.allclose(pos[need], world_p[0, need], atol=1e-12)
    assert np.allclose(rot[need], tf.quat_to_matrix(world_q[0, need]), atol=1e-12)
    assert not rot[[6, 7]].any()


def test_rigid_check():
    m = np.tile(np.eye(4), (5, 1, 1))
    m[:, :3, :3] = Rotation.random(5, random_state=4).as_matrix()
    assert kernels.all_rigid(m, 1e-4)
    scaled = m.copy()
    scaled[2, :3, :3] *= 1.001
    assert not kernels.all_rigid(scaled, 1e-4)
    scaled[2, :3, :3] = np.nan
    assert not kernels.all_rigid(scaled, 1e-4)


@pytest.mark.skipif(not kernels.COMPILED, reason="numba is not installed: the kernels run as Python")
def test_compiled_equals_python(rows):
    """numba's loops give what the same functions give as Python."""
    a, b, v = rows
    assert np.allclose(kernels._qmul(a, b, np.empty((200, 4))), kernels._qmul.py_func(a, b, np.empty((200, 4))))
    m = Rotation.from_quat(a).as_matrix()
    assert np.allclose(
        kernels._from_matrix(m, np.empty((200, 4))), kernels._from_matrix.py_func(m, np.empty((200, 4))), atol=1e-15
    )
    assert np.allclose(kernels._to_rotvec(a, np.empty((200, 3))), kernels._to_rotvec.py_func(a, np.empty((200, 3))))


def test_apply(rows):
    a, _, v = rows
    assert np.allclose(kernels.quat_apply_rows(a, v), tf.quat_apply(a, v), rtol=0, atol=1e-14)
    assert np.allclose(kernels.quat_apply_rows(a[0], v[0]), tf.quat_apply(a[0], v[0]), rtol=0, atol=1e-14)


def test_the_live_path_without_numba_gives_the_same_poses(monkeypatch):
    """Where numba is missing (Blender's Python, say) the kernels run as Python: the live
    pipeline's poses equal the compiled ones."""
    from armocap import sample_take
    from armocap.clean.live import LiveParams
    from armocap.clean.live_preset import LivePipeline, frame_of, header_of

    take = sample_take(seconds=1.0)

    def poses():
        pipe = LivePipeline(header_of(take), params=LiveParams(delay_frames=2), rig="unity-humanoid", joints="body")
        out = [p for k in range(take.n_frames) if (p := pipe.step(frame_of(take, k))) is not None]
        return out + pipe.flush()

    compiled = poses()
    kernels_in_module = [k for k in vars(kernels).values() if isinstance(k, kernels.compiled)]
    assert len(kernels_in_module) >= 8
    monkeypatch.setattr(armocap.compiled, "COMPILED", False)
    for k in kernels_in_module:
        monkeypatch.setattr(k, "_run", None)  # recompiled on next call: as Python now
    python = poses()
    ran = [k for k in kernels_in_module if k._run is not None]  # (the whole-take ones are not the live path's)
    assert len(ran) >= 5 and all(k._run is k.py_func for k in ran)
    assert len(python) == len(compiled) == take.n_frames
    for a, b in zip(python, compiled):
        assert np.allclose(a.q, b.q, atol=1e-12) and np.allclose(a.root, b.root, atol=1e-12)
        assert np.allclose(a.rig_q, b.rig_q, atol=1e-12)


def test_shapes_as_numpy_broadcasts_them_and_misuse_refused(rows):
    """A frame's (1, K, 4) with (K, 4) comes back (1, K, 4), as numpy's kernels give it;
    operands that would need numpy's general broadcasting are refused, not misread."""
    a, b, _ = rows
    assert np.allclose(kernels.quat_multiply_rows(a[None, :30], b[:30]), tf.quat_multiply(a[None, :30], b[:30]))
    assert kernels.quat_multiply_rows(a[None, :30], b[:30]).shape == (1, 30, 4)
    assert kernels.quat_from_matrix_rows(np.eye(3)).shape == (4,)
    for x, y in ((a[:1], b[:5]), (a[None, :1], b[:5]), (a[0], b[None, :5]), (a[:5], b[None, 0])):
        assert kernels.quat_multiply_rows(x, y).shape == tf.quat_multiply(x, y).shape
    assert kernels.quat_to_rotvec_rows(a[None, :5]).shape == (1, 5, 3)
    with pytest.raises(ValueError, match="one to one"):
        kernels.quat_multiply_rows(np.tile(a[:3], (2, 1, 1)), b[:3])  # (2, 3, 4) with (3, 4)


def test_compiled_two_bone_ik_matches_numpys(monkeypatch):
    """The feet's two-bone IK as one compiled loop gives the numpy steps' rotations
    within 1e-12: over a take many thousand frames long, with straight legs (the knee's
    plane from the fallback axis) and targets out of reach (the clamped distance); and
    its quat_between (the helper) agrees with transforms' for opposite directions."""
    import armocap.compiled
    from armocap import ConvertOptions, sample_take, take_to_motion
    from armocap.clean import feet

    if not kernels.COMPILED:
        pytest.skip("numba is not installed: the IK runs as numpy only")
    motion = take_to_motion(sample_take(seconds=160.0), ConvertOptions.as_captured("body"))
    legs = {s: feet.leg_joints(motion.skeleton.names, s) for s in ("left", "right")}
    hip, knee, ankle, _ = legs["left"]
    q0 = motion.rotations.copy()
    q0[:200, knee] = [0.0, 0.0, 0.0, 1.0]  # straight legs
    world_q, pos = feet._fk(motion, q0, motion.translations, legs)
    rng = np.random.default_rng(12)
    target = pos[:, ankle] + rng.normal(0, 0.05, (motion.n_frames, 3))
    target[300:400] += [0.0, -2.0, 0.0]  # beyond reach
    rows = np.arange(0, motion.n_frames)
    foot = world_q[:, ankle]

    def solve():
        q = q0.copy()
        feet._two_bone_ik(q, world_q, pos, motion.skeleton.parents, rows, hip, knee, ankle, target, foot)
        return q

    fast = solve()
    monkeypatch.setattr(armocap.compiled, "COMPILED", False)
    slow = solve()
    assert len(rows) >= tf.COMPILED_MIN_ROWS and not np.array_equal(fast, q0)
    np.testing.assert_allclose(fast, slow, rtol=0, atol=1e-12)
    u = np.array([[0.3, -0.2, 0.9], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
    for a in u:
        np.testing.assert_allclose(kernels._between(*a, *(-a)), tf.quat_between(a, -a), atol=1e-12)
        np.testing.assert_allclose(kernels._between(*a, *(a + 0.1)), tf.quat_between(a, a + 0.1), atol=1e-12)


def test_compiled_tangent_space_smoothing_matches_numpys(monkeypatch):
    """The smoothing's tangent-space steps as compiled loops (the log map after the
    mean, the exp map after the filter) give the numpy steps' residuals and rotations
    within 1e-12, per-joint cut-offs in groups included."""
    import armocap.compiled
    from armocap.clean import smooth

    if not kernels.COMPILED:
        pytest.skip("numba is not installed: the smoothing runs as numpy only")
    rng = np.random.default_rng(15)
    q = Rotation.from_rotvec(np.cumsum(rng.normal(0, 0.05, (3000, 6, 3)), axis=0).reshape(-1, 3)).as_quat()
    q = q.reshape(3000, 6, 4)
    q[::7] *= -1.0  # signs as captured
    cut = np.array([3.0, 3.0, 4.5, 4.5, 6.0, 3.0])

    def run():
        base, residual = smooth.tangent_residual(q, 60.0)
        return base, residual, smooth.smooth_tangent(base, residual, 60.0, cut)

    assert q.size // 4 >= tf.COMPILED_MIN_ROWS
    fast = run()
    monkeypatch.setattr(armocap.compiled, "COMPILED", False)
    slow = run()
    for a, b in zip(fast, slow):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)
    assert tf.quat_angle(fast[2], q).max() < 0.2  # a low-pass of the same motion


def test_compiled_depth_hypotheses_match_numpys(monkeypatch):
    """The depth stage's per-frame hypotheses (the bone now and reflected about the
    camera's ray) and the hinge's vectors in the parent's frame as compiled loops: the
    same reflections found, rotations within 1e-12 of the numpy steps, on a capture
    many thousand frames long with the simulator's depth reflections."""
    import armocap.compiled
    from armocap import ConvertOptions, sample_take, take_to_motion
    from armocap.clean.depth import resolve_depth
    from armocap.lab.simulate import only, simulate

    if not kernels.COMPILED:
        pytest.skip("numba is not installed: the depth stage runs as numpy only")
    take, _ = simulate(sample_take(seconds=150.0), only("depth"), seed=3)
    motion = take_to_motion(take, ConvertOptions.as_captured("body"))
    cameras = take.camera_positions()
    camera = np.zeros(3) if cameras is None else cameras[: motion.n_frames]
    assert motion.n_frames >= tf.COMPILED_MIN_ROWS
    fast, fast_mask = resolve_depth(motion, camera)
    monkeypatch.setattr(armocap.compiled, "COMPILED", False)
    slow, slow_mask = resolve_depth(motion, camera)
    assert fast_mask.sum() > 100
    np.testing.assert_array_equal(fast_mask, slow_mask)
    np.testing.assert_allclose(fast.rotations, slow.rotations, rtol=0, atol=1e-12)


def test_compiled_deviation_from_the_window_median_matches_numpys(monkeypatch):
    """The detection's deviation of each rotation from its window's median rotation
    (normalized and compared in one compiled loop) within a few ulps of the numpy steps."""
    import armocap.compiled
    from armocap.clean import detect

    if not kernels.COMPILED:
        pytest.skip("numba is not installed: the detection runs as numpy only")
    rng = np.random.default_rng(17)
    q = Rotation.from_rotvec(np.cumsum(rng.normal(0, 0.05, (3000, 6, 3)), axis=0).reshape(-1, 3)).as_quat()
    q = tf.quat_continuous(q.reshape(3000, 6, 4), axis=0)
    q[1000, 2] = [1.0, 0.0, 0.0, 0.0]  # an outlier
    fast = detect._deviation_from_median(q, 9, 512)
    monkeypatch.setattr(armocap.compiled, "COMPILED", False)
    slow = detect._deviation_from_median(q, 9, 512)
    np.testing.assert_allclose(fast, slow, rtol=0, atol=4e-15)
    assert fast[1000, 2] > 1.0 and np.median(fast) < 0.1


def test_compiled_resampling_matches_numpys(monkeypatch):
    """Resampling irregular frames to a constant rate as one compiled loop (the SLERP
    reading the frames in place) within a few ulps of the numpy steps, over many of
    its chunks, with the positions as they were."""
    import armocap.compiled
    import armocap.resample as resample

    if not kernels.COMPILED:
        pytest.skip("numba is not installed: resampling runs as numpy only")
    rng = np.random.default_rng(18)
    q = Rotation.from_rotvec(np.cumsum(rng.normal(0, 0.05, (5000, 4, 3)), axis=0).reshape(-1, 3)).as_quat()
    q = tf.quat_continuous(q.reshape(5000, 4, 4), axis=0)
    p = rng.normal(size=(5000, 1, 3))
    times = np.arange(5000) / 60.0 + rng.uniform(-0.004, 0.004, 5000)
    monkeypatch.setattr(resample, "_CHUNK", 97)
    fast = resample.resample_arrays(times, 60.0, q, p)
    monkeypatch.setattr(armocap.compiled, "COMPILED", False)
    slow = resample.resample_arrays(times, 60.0, q, p)
    assert fast[0].shape == slow[0].shape and len(fast[0]) > 4900
    np.testing.assert_allclose(fast[0], slow[0], rtol=0, atol=4e-15)
    np.testing.assert_array_equal(fast[1], slow[1])
