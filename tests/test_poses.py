"""Hand-computed poses on ARKit's skeleton give the expected BVH channel values."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import reference_bvh
from armocap import ConvertOptions, Take, arkit, take_to_motion, write_bvh
from armocap.take import model_from_local

NAMES = arkit.joint_names()
PARENTS = arkit.joint_parents()


def _subtree(j):
    out = [j]
    for k in range(j + 1, len(PARENTS)):
        if PARENTS[k] in out:
            out.append(k)
    return out


def _posed_take(bends, n_frames=3):
    """Neutral pose with each (joint, world axis, degrees) bend applied about the joint,
    built directly on the model matrices (no armocap conversion code)."""
    neutral_local = arkit.approximate_neutral_local()
    model = model_from_local(PARENTS, neutral_local[None])[0]
    for name, axis, deg in bends:
        j = NAMES.index(name)
        pivot = model[j, :3, 3].copy()
        r = Rotation.from_rotvec(np.radians(deg) * np.array(axis, float)).as_matrix()
        for d in _subtree(j):
            model[d, :3, :3] = r @ model[d, :3, :3]
            model[d, :3, 3] = pivot + r @ (model[d, :3, 3] - pivot)
    frames = np.broadcast_to(model, (n_frames,) + model.shape).copy()
    anchors = np.broadcast_to(np.eye(4), (n_frames, 4, 4)).copy()
    take = Take(NAMES, PARENTS, neutral_local, 60.0, np.arange(n_frames) / 60.0, anchors, frames, "model")
    return take, model


def _channels(path):
    joints, _, data = reference_bvh.parse(path)
    out, col = {}, 0
    for j in joints:
        n = len(j["channels"])
        out[j["name"]] = dict(zip(j["channels"], data[0, col : col + n]))
        col += n
    return out


@pytest.mark.parametrize("joints", ["body", "all"])
def test_tpose_gives_zero_on_every_rotation_channel(tmp_path, joints):
    take, _ = _posed_take([])
    path = tmp_path / "t.bvh"
    write_bvh(take_to_motion(take, ConvertOptions.as_captured(joints)), path)
    ch = _channels(path)
    values = [v for c in ch.values() for k, v in c.items() if k.endswith("rotation")]
    assert len(values) == 3 * len(ch)
    assert np.abs(values).max() < 1e-5


@pytest.mark.parametrize(
    "name,axis,deg,order,expected",
    [
        # left elbow bent 90 degrees: the forearm swings from +X (left) to +Z (forward)
        ("left_forearm_joint", (0, 1, 0), -90.0, "ZXY", {"Yrotation": -90.0}),
        # right knee bent 90 degrees about +X: the shin swings back
        ("right_leg_joint", (1, 0, 0), 90.0, "XYZ", {"Xrotation": 90.0}),
        # left arm raised 45 degrees about +Z (towards +Y)
        ("left_arm_joint", (0, 0, 1), 45.0, "YZX", {"Zrotation": 45.0}),
    ],
)
def test_single_bend_gives_expected_channels(tmp_path, name, axis, deg, order, expected):
    take, model = _posed_take([(name, axis, deg)])
    path = tmp_path / "bend.bvh"
    write_bvh(take_to_motion(take, ConvertOptions.as_captured()), path, rotation_order=order)
    ch = _channels(path)
    for joint, values in ch.items():
        for channel, v in values.items():
            if not channel.endswith("rotation"):
                continue
            want = expected.get(channel, 0.0) if joint == name else 0.0
            assert v == pytest.approx(want, abs=1e-5), (joint, channel)
    names, pos = reference_bvh.world_positions(path)
    assert np.abs(pos[0] - model[[NAMES.index(n) for n in names], :3, 3]).max() < 1e-5


def test_hand_position_after_elbow_bend(tmp_path):
    """The hand of a left arm bent 90 degrees forward is forearm-length in front of the elbow."""
    take, model = _posed_take([("left_forearm_joint", (0, 1, 0), -90.0)])
    motion = take_to_motion(take, ConvertOptions.as_captured("body"))
    pos = motion.positions()[0]
    names = motion.skeleton.names
    elbow, hand = pos[names.index("left_forearm_joint")], pos[names.index("left_hand_joint")]
    assert hand - elbow == pytest.approx([0.0, 0.0, 0.268], abs=1e-6)


def test_a_wrong_entry_in_the_offset_table_is_caught(monkeypatch):
    """The hand-typed table the sample take and the lab's truth are built on is checked
    against ARKit's parents for every joint (left, right and midline)."""
    from armocap import arkit

    good = arkit._left_offsets()
    for joint, wrong_parent in (("left_leg_joint", "hips_joint"), ("spine_3_joint", "spine_1_joint")):
        table = dict(good)
        table[joint] = (wrong_parent, table[joint][1])
        monkeypatch.setattr(arkit, "_left_offsets", lambda t=table: t)
        with pytest.raises(ValueError, match=joint.replace("left_", "(left|right)_")):
            arkit.approximate_neutral_local()
    monkeypatch.setattr(arkit, "_left_offsets", lambda: good)
    assert arkit.approximate_neutral_local().shape == (91, 4, 4)
