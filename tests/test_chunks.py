"""Every path that works in chunks of frames, on inputs many chunks long, in every branch:
the result equals the same work done in one piece (or an independent reader's FK)."""

import subprocess
import sys

import numpy as np
import pytest

import reference_bvh
from armocap import read_bvh, take_to_motion, write_bvh
from armocap.io import bvh as bvh_module
from armocap.io import numtext
from armocap.motion import Motion
from conftest import MOCAP
from random_takes import random_take

CMU = MOCAP / "cmu_01_01_forward_jumps_turn.bvh"  # 2,752 frames: two of the writer's chunks
BANDAI = MOCAP / "bandai1_dash_normal_001.bvh"  # position channels on every joint


def _need(path):
    if not path.exists():
        pytest.skip(f"shared mocap clip not found at {path}")


def _tiled(motion: Motion, n_frames: int) -> Motion:
    """The motion repeated forward and backward (no jumps) up to ``n_frames`` frames,
    with its Euler channels kept, as a BVH read keeps them."""
    idx = np.arange(n_frames) % (2 * motion.n_frames - 2)
    idx = np.where(idx < motion.n_frames, idx, 2 * motion.n_frames - 2 - idx)
    euler = motion.euler_channels
    tiled = type(euler)(euler.angles[idx], list(euler.orders))
    return Motion(
        motion.skeleton,
        motion.fps,
        None,
        motion.translations[idx],
        motion.position_channels,
        motion.rotation_order,
        dict(motion.info),
        euler=tiled,
    )


def _near_boundaries(n_frames: int, chunk: int) -> list[int]:
    """Frames on both sides of every chunk boundary, the ends, and a spread between."""
    edges = [b + d for b in range(0, n_frames + 1, chunk) for d in (-2, -1, 0, 1)]
    spread = np.linspace(0, n_frames - 1, 40).astype(int).tolist()
    return sorted({f for f in edges + spread if 0 <= f < n_frames})


def _fk_error(path_a, path_b, frames, scale_b=1.0) -> float:
    """Largest distance between the two files' joints in ``frames``, by the test's own
    FK reader (units of ``path_a``; ``path_b``'s times ``scale_b``)."""
    names_a, pos_a = reference_bvh.world_positions(path_a, frames=frames)
    names_b, pos_b = reference_bvh.world_positions(path_b, scale_b, frames=frames)
    assert names_a == names_b
    assert pos_a.shape == pos_b.shape
    return float(np.abs(pos_a - pos_b).max())


@pytest.mark.parametrize("chunk", [97, bvh_module._CHUNK])
@pytest.mark.parametrize("clip", [CMU, BANDAI], ids=["cmu", "bandai-positions-everywhere"])
@pytest.mark.parametrize("order", ["own", "XYZ", "YZX"])
def test_bvh_writer_over_many_chunks(tmp_path, monkeypatch, clip, order, chunk):
    _need(clip)
    monkeypatch.setattr(bvh_module, "_CHUNK", chunk)
    motion = read_bvh(clip, units="cm")
    n = 3 * chunk + 17 if chunk < 1000 else max(motion.n_frames, 2 * chunk + 17)
    long = _tiled(motion, n)
    src, out = tmp_path / "src.bvh", tmp_path / "out.bvh"
    write_bvh(long, src, units="cm")  # own order: the channels as read
    write_bvh(read_bvh(src, units="cm"), out, rotation_order=None if order == "own" else order, units="cm")
    assert read_bvh(out, units="cm").n_frames == n
    assert _fk_error(src, out, _near_boundaries(n, chunk)) < 2e-3  # cm: six decimals of degrees


def test_convert_own_order_cli_on_a_long_bvh(tmp_path):
    """The reported traceback: `armocap convert walk.bvh -o walk2.bvh` on > 2,048 frames."""
    _need(CMU)
    out = tmp_path / "walk2.bvh"
    run = subprocess.run(
        [sys.executable, "-m", "armocap", "convert", str(CMU), "-o", str(out)], capture_output=True, text=True
    )
    assert run.returncode == 0, run.stderr
    n = read_bvh(CMU).n_frames
    frames = _near_boundaries(n, bvh_module._CHUNK)
    # a BVH keeps its unit (here cgspeed's 0.056444 m) unless --units says otherwise
    assert _fk_error(CMU, out, frames) < 1e-3  # in the file's units, as before


def test_take_conversion_chunks_equal_one_piece(monkeypatch):
    from armocap import convert

    take, _ = random_take(3, n_joints=12, n_frames=700)
    whole = take_to_motion(take)
    monkeypatch.setattr(convert, "_CHUNK", 64)
    parts = take_to_motion(take)
    assert np.array_equal(whole.rotations, parts.rotations)
    assert np.array_equal(whole.translations, parts.translations)
    assert np.array_equal(whole.skeleton.offsets, parts.skeleton.offsets)


def test_arkit_take_with_rig_over_many_chunks(tmp_path, monkeypatch):
    """A full 91-joint take, converted onto a rig and written as BVH with small chunks,
    equals the same conversion done in one piece."""
    from armocap import convert, convert_file, sample_take

    take = sample_take(seconds=12.0)
    assert take.n_frames > 5 * 128
    a, b = tmp_path / "a.bvh", tmp_path / "b.bvh"
    convert_file(take, a, rig="unity-humanoid")
    monkeypatch.setattr(convert, "_CHUNK", 128)
    monkeypatch.setattr(bvh_module, "_CHUNK", 128)
    convert_file(take, b, rig="unity-humanoid")
    assert a.read_bytes() == b.read_bytes()


def test_number_formatter_chunks(monkeypatch):
    rng = np.random.default_rng(0)
    values = rng.normal(scale=300, size=(5000, 37))
    values[::7, 3] = -0.0
    whole = numtext.format_rows(values)
    monkeypatch.setattr(numtext, "_CHUNK", 1000)  # 27 rows a chunk, not a divisor
    assert numtext.format_rows(values) == whole
    lines = whole.decode().splitlines()
    assert len(lines) == 5000
    assert lines[10].split()[5] == f"{values[10, 5]:.6f}"


def test_detection_median_chunks():
    from armocap.clean.detect import DetectParams, detect

    rng = np.random.default_rng(1)
    take, _ = random_take(5, n_joints=10, n_frames=900)
    motion = take_to_motion(take)
    motion.rotations = motion.rotations + rng.normal(scale=0.01, size=motion.rotations.shape)
    motion.rotations /= np.linalg.norm(motion.rotations, axis=-1, keepdims=True)
    a = detect(motion, params=DetectParams())
    b = detect(motion, params=DetectParams(chunk=33))
    assert np.array_equal(a.confidence, b.confidence)
    assert np.array_equal(a.glitch, b.glitch)


def test_basis_scale_check_over_many_chunks():
    """split_scale's rigid check works in chunks of matrices: many chunks long, with
    scaled, sheared and damaged (NaN) bases among rigid ones, it equals one piece."""
    from scipy.spatial.transform import Rotation

    from armocap import transforms

    rng = np.random.default_rng(9)
    n = 3 * 16384 + 5
    m = np.tile(np.eye(4), (n, 1, 1))
    m[:, :3, :3] = Rotation.random(n, random_state=rng).as_matrix()
    m[::7, :3, :3] *= rng.uniform(0.8, 1.25, len(m[::7]))[:, None, None]
    m[3::11, :3, :3] = m[3::11, :3, :3] @ (np.eye(3) + 0.05 * rng.normal(size=(len(m[3::11]), 3, 3)))
    m[5::1000, 1, 1] = np.nan
    whole = transforms._row_gram(m, chunk=n)
    parts = transforms._row_gram(m, chunk=97)
    assert all(np.array_equal(a, b, equal_nan=True) for a, b in zip(whole, parts))
    rigid, scale, _ = transforms.split_scale(m)  # the default chunk: three and a bit chunks
    ok = np.isfinite(m).all(axis=(1, 2))
    r = rigid[ok, :3, :3]
    # bases within SCALE_TOLERANCE of orthonormal are left as they are, by contract
    tol = 3 * transforms.SCALE_TOLERANCE
    assert np.allclose(r @ np.swapaxes(r, -1, -2), np.eye(3), atol=tol)
    assert np.allclose(scale[::7][ok[::7]], np.cbrt(np.abs(np.linalg.det(m[::7, :3, :3][ok[::7]]))), atol=tol)
    assert (scale != 1).sum() > len(m[::7]) * 0.99  # nearly every scaled one was found


def test_forward_kinematics_chunks_equal_one_piece(monkeypatch):
    """FK's numpy path over frame chunks in threads equals FK in one piece (and frame by
    frame)."""
    import armocap.compiled
    import armocap.skeleton as skeleton
    from armocap.skeleton import FrameFK

    take, _ = random_take(8, n_joints=12, n_frames=5000)
    motion = take_to_motion(take)
    motion.rotations[3000, 5] = np.nan  # a damaged frame stays in its frame
    monkeypatch.setattr(armocap.compiled, "COMPILED", False)
    monkeypatch.setattr(skeleton, "cores", lambda: 2)
    monkeypatch.setattr(skeleton, "_FK_CHUNK", 97)  # 52 chunks, the last one short
    whole_q, whole_p = motion.world()
    monkeypatch.setattr(skeleton, "_FK_CHUNK", 10**9)
    one_q, one_p = motion.world()
    np.testing.assert_array_equal(whole_q, one_q)
    np.testing.assert_array_equal(whole_p, one_p)
    assert np.isnan(whole_p[3000]).any() and np.isfinite(np.delete(whole_p, 3000, axis=0)).all()
    motion.rotations[3000, 5] = motion.rotations[2999, 5]
    whole_q, whole_p = motion.world()
    fk = FrameFK(motion.skeleton.parents, motion.skeleton.offsets)
    for k in (0, 2047, 2048, 4999):
        _, p = fk(motion.rotations[k], motion.translations[k, 0])
        np.testing.assert_allclose(p, whole_p[k], atol=1e-9)


@pytest.mark.parametrize("targets", [None, [5, 9]])
def test_compiled_forward_kinematics_gives_numpys_bits(monkeypatch, targets):
    """The compiled FK (frames split over the cores) gives the numpy path's bits, on a
    take many blocks long with a damaged frame, for all joints and for targets."""
    import armocap.compiled
    import armocap.machine as machine
    from armocap.skeleton import forward_kinematics

    if not armocap.compiled.COMPILED:
        pytest.skip("numba is not installed: FK runs its numpy path only")
    take, _ = random_take(9, n_joints=12, n_frames=5001)
    motion = take_to_motion(take)
    motion.rotations[3000, 5] = np.nan
    parents = motion.skeleton.parents
    monkeypatch.setattr(machine, "cores", lambda: 3)  # three blocks of frames, uneven
    fast = forward_kinematics(parents, motion.rotations, motion.translations, targets)
    monkeypatch.setattr(armocap.compiled, "COMPILED", False)
    slow = forward_kinematics(parents, motion.rotations, motion.translations, targets)
    for a, b in zip(fast, slow):
        np.testing.assert_array_equal(a, b)
    assert np.isnan(fast[1][3000]).any() and np.isfinite(fast[1][2999][~np.isnan(slow[1][2999])]).all()


def test_threaded_row_kernels_equal_one_piece_over_many_tasks(monkeypatch):
    """machine.map_rows' threads (the Euler kernels run on them) over many row tasks
    equal one piece to the bit, damaged (non-finite, unnormalised) rows included."""
    import armocap.machine as machine
    from armocap.euler import euler_to_quats, principal_euler

    rng = np.random.default_rng(9)
    angles = rng.uniform(-400, 400, (5000, 3))
    quats = rng.normal(size=(5000, 4))
    angles[123] = np.nan
    quats[4000] = [np.inf, 0.0, 0.0, 1.0]
    whole_q, whole_e = euler_to_quats(angles, "ZXY"), principal_euler(quats, "YZX")
    monkeypatch.setattr(machine, "ROWS_PER_TASK", 97)  # 52 tasks, the last one short
    monkeypatch.setattr(machine, "cores", lambda: 2)  # threads even on a one-core machine
    parts_q, parts_e = euler_to_quats(angles, "ZXY"), principal_euler(quats, "YZX")
    np.testing.assert_array_equal(parts_q, whole_q)
    np.testing.assert_array_equal(parts_e, whole_e)
    assert np.isnan(parts_q[123]).all() and np.isfinite(parts_q[124]).all()
    calls = []
    machine.map_rows(lambda part: calls.append(len(part)) or part, np.zeros(5000), np.empty(5000))
    assert len(calls) == 52 and sum(calls) == 5000  # the threads really ran, every row once


def test_clean_on_every_core_equals_clean_on_one(monkeypatch):
    """Cleaning's threads (joint blocks smoothed apart, detection's tests side by side,
    the legs' FK alone) give the one-thread numbers to the bit, on a take with glitches
    and lost tracking."""
    from armocap import ConvertOptions, machine, sample_take
    from armocap.clean.pipeline import clean_take

    take = sample_take(seconds=20.0)
    take.tracked[300:320] = False
    take.transforms[500:503, 20, :3, 3] += 0.3  # a glitch
    many = clean_take(take, convert=ConvertOptions(joints="body"))
    monkeypatch.setattr(machine, "cores", lambda: 1)
    one = clean_take(take, convert=ConvertOptions(joints="body"))
    assert np.array_equal(many.rotations, one.rotations)
    assert np.array_equal(many.translations, one.translations)
    assert many.info["cleaning"]["glitch_frames"] == one.info["cleaning"]["glitch_frames"]


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_compiled_conversion_gives_numpys_bits(monkeypatch, dtype):
    """Whole chunks of frames convert as one compiled loop (frame_kernels._model_rotations):
    the numpy steps' bits, on a take many chunks long with lost frames and an untracked
    joint inside chunks (those chunks take the numpy path's held rows); a take made in
    code with float32 matrices is converted in float64 as numpy's steps do."""
    import armocap.compiled

    if not armocap.compiled.COMPILED:
        pytest.skip("numba is not installed: the conversion runs its numpy steps only")
    take, _ = random_take(10, n_joints=12, n_frames=5000)
    take.transforms = take.transforms.astype(dtype)
    take.tracked[1500:1520] = False
    take.joint_tracked = np.ones((5000, 12), bool)
    take.joint_tracked[3100:3300, 7] = False
    fast = take_to_motion(take)
    monkeypatch.setattr(armocap.compiled, "COMPILED", False)
    slow = take_to_motion(take)
    np.testing.assert_array_equal(fast.rotations, slow.rotations)
    np.testing.assert_array_equal(fast.translations, slow.translations)
    assert fast.info["bone_length_spread_m"] == slow.info["bone_length_spread_m"]
    assert np.array_equal(fast.rotations[1510], fast.rotations[1499])  # lost frames hold the last good one


def test_splits_inside_a_worker_run_in_that_worker(monkeypatch):
    """machine.map_blocks and map_rows split over the cores from the main thread (itself
    one of the threads), and run in the calling thread inside a worker_pool's worker
    (work already split over the cores is not split again), with the same results."""
    import threading

    import armocap.machine as machine

    monkeypatch.setattr(machine, "cores", lambda: 2)
    monkeypatch.setattr(machine, "ROWS_PER_TASK", 10)

    def threads_of(split) -> set:
        seen: set = set()

        def kernel(x):
            seen.add(threading.get_ident())
            return x

        split(kernel)
        return seen

    def blocks(k):
        machine.map_blocks(lambda b: k(b), 100)

    def rows(k):
        out = machine.map_rows(lambda x: k(x) * 2.0, np.arange(100.0), np.empty(100), min_rows=1)
        assert out.tolist() == (np.arange(100.0) * 2).tolist()

    for split in (blocks, rows):
        outside = threads_of(split)
        assert len(outside) >= 2  # this thread and the pool's
        with machine.worker_pool() as pool:
            inside, worker = pool.submit(lambda s=split: (threads_of(s), threading.get_ident())).result()
        assert inside == {worker}


def test_selected_joints_keep_frames_outermost():
    """select_joints' matrices are frame-major in memory (``[:, keep]`` would put the
    joints outermost, and every later pass over frames would stride across the take)."""
    from armocap.take import select_joints

    take, _ = random_take(11, n_joints=12, n_frames=50)
    part = select_joints(take, np.array([0, 1, 2, 3]))
    assert part.transforms.flags.c_contiguous
    np.testing.assert_array_equal(part.transforms, take.transforms[:, :4])


def test_a_failed_split_waits_for_its_other_blocks_and_raises(monkeypatch):
    """A block that raises: the error reaches the caller after every other block has
    finished (none is left writing into the arrays), and the shared pool serves the
    next split."""
    import time

    import armocap.machine as machine

    monkeypatch.setattr(machine, "cores", lambda: 2)
    done = []

    def kernel(block):
        if block.start == 0:
            raise ValueError("block 0")
        time.sleep(0.2)
        done.append(block.start)

    with pytest.raises(ValueError, match="block 0"):
        machine.map_blocks(kernel, 10)
    assert done == [5]
    x = np.zeros(10)

    def fill(block):
        x[block] = 1.0

    machine.map_blocks(fill, 10)
    assert x.tolist() == [1.0] * 10
