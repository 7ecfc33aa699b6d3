"""The conversion is right by proof: forward kinematics of the BVH reproduces the
capture (anchor @ model) for random skeletons, rest orientations, motions and every
rotation order, checked with an independent BVH reader and FK."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import reference_bvh
from armocap import ConvertOptions, read_bvh, take_to_motion, write_bvh
from armocap.euler import ROTATION_ORDERS
from random_takes import random_take

EXACT = ConvertOptions.as_captured()
TOL_M = 1e-5  # 0.01 mm


@settings(max_examples=30, deadline=None)
@given(
    seed=st.integers(0, 2**31),
    n_joints=st.integers(2, 14),
    n_frames=st.integers(1, 6),
    order=st.sampled_from(ROTATION_ORDERS),
    space=st.sampled_from(["model", "local"]),
)
def test_bvh_fk_reproduces_capture(tmp_path_factory, seed, n_joints, n_frames, order, space):
    take, expected = random_take(seed, n_joints, n_frames, space)
    motion = take_to_motion(take, EXACT)
    assert np.abs(motion.positions() - expected).max() < TOL_M
    path = tmp_path_factory.mktemp("fk") / "out.bvh"
    write_bvh(motion, path, rotation_order=order)
    names, positions = reference_bvh.world_positions(path)
    assert sorted(names) == sorted(take.names)  # the file lists joints depth-first
    order = [names.index(n) for n in take.names]
    assert np.abs(positions[:, order] - expected).max() < TOL_M


@pytest.mark.parametrize("units,scale", [("m", 1.0), ("cm", 0.01)])
def test_units(tmp_path, units, scale):
    take, expected = random_take(3, 10, 4)
    path = tmp_path / "out.bvh"
    write_bvh(take_to_motion(take, EXACT), path, units=units)
    names, positions = reference_bvh.world_positions(path, scale=scale)
    order = [names.index(n) for n in take.names]
    assert np.abs(positions[:, order] - expected).max() < TOL_M
    back = read_bvh(path, units=units)
    assert back.skeleton.names == names
    assert np.abs(back.positions()[:, order] - expected).max() < TOL_M


def test_seed_formula_is_wrong_for_non_identity_rest():
    """The seed's `local @ inverse(neutral local)` is not the BVH rotation when the
    neutral orientations are not the identity: the test can tell them apart."""
    from scipy.spatial.transform import Rotation

    take, _ = random_take(5, 6, 3, "local")
    motion = take_to_motion(take, EXACT)
    lr = take.transforms[:, 2, :3, :3]
    nr = take.neutral_local[2, :3, :3]
    seed_q = Rotation.from_matrix(lr @ nr.T)
    ours = Rotation.from_quat(motion.rotations[:, 2])
    assert (seed_q.inv() * ours).magnitude().max() > 1e-3


@settings(max_examples=30, deadline=None)
@given(
    seed=st.integers(0, 2**31),
    n_joints=st.integers(2, 14),
    n_frames=st.integers(1, 6),
    order=st.sampled_from(ROTATION_ORDERS),
    space=st.sampled_from(["model", "local"]),
)
def test_bvh_fk_reproduces_capture_with_scaled_bases(tmp_path_factory, seed, n_joints, n_frames, order, space):
    """ARKit's matrices carry scale in their bases (automatic skeleton scale estimation):
    a uniform scale per joint and frame in 0.8-1.25, and a scaled anchor. The joints
    still land on anchor @ model within 0.01 mm, and the summary reports the scale."""
    from random_takes import scaled_take

    take, expected = scaled_take(seed, n_joints, n_frames, space)
    motion = take_to_motion(take, EXACT)
    assert np.abs(motion.positions() - expected).max() < TOL_M
    found = motion.info["basis_scale"]
    assert 0.79 < found["joints"][0] <= found["joints"][1] < 1.26
    path = tmp_path_factory.mktemp("fk") / "out.bvh"
    write_bvh(motion, path, rotation_order=order)
    names, positions = reference_bvh.world_positions(path)
    order = [names.index(n) for n in take.names]
    assert np.abs(positions[:, order] - expected).max() < TOL_M


@pytest.mark.parametrize("space", ["model", "local"])
def test_live_path_removes_basis_scale_too(space):
    """Frame by frame (what armocap serve does with protocol v1's model transforms), a
    take with scaled bases lands where the whole-take conversion puts it."""
    from armocap.clean.live_preset import run_live
    from random_takes import scaled_take

    take, expected = scaled_take(11, 9, 40, space)
    live = run_live(take, None, ConvertOptions.as_captured("all"))
    assert np.abs(live.positions() - expected).max() < TOL_M


def test_shear_in_a_basis_is_warned_once_and_reported(tmp_path):
    from armocap import load, save_take

    take, _ = random_take(8, 6, 4)
    take.transforms = take.transforms.copy()
    take.transforms[:, 3, :3, :3] = take.transforms[:, 3, :3, :3] @ np.array([[1.0, 0.2, 0.0], [0, 1, 0], [0, 0, 1.1]])
    save_take(take, tmp_path / "s.take.json")
    back = load(tmp_path / "s.take.json")
    shear = [w for w in back.warnings if "shear" in w]
    assert len(shear) == 1 and "4 matrices" in shear[0]
    motion = take_to_motion(back, EXACT)
    assert motion.info["basis_scale"]["joints"][1] > 1.0
    rot = back.transforms[:, 3, :3, :3]
    assert np.allclose(rot @ np.swapaxes(rot, -1, -2), np.eye(3), atol=1e-9)
