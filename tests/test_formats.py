"""Take forms: JSON, JSON Lines, binary and .tmocap, written and read back."""

import json
import struct

import numpy as np
import pytest

from armocap import ConvertOptions, load, sample_take, save_take, take_to_motion
from armocap.transforms import to_column_major


@pytest.fixture(scope="module")
def take():
    t = sample_take(seconds=1.0)
    t.times = np.arange(t.n_frames) / t.fps  # on the grid: motion frame k is take frame k
    t.joint_tracked = np.ones((t.n_frames, t.n_joints), bool)
    t.joint_tracked[5, [3, 40, 90]] = False
    return t


@pytest.mark.parametrize("ext,tol", [(".take.json", 1e-8), (".take.jsonl", 1e-8), (".take.bin", 2e-6)])
def test_round_trip(tmp_path, take, ext, tol):
    path = tmp_path / f"t{ext}"
    save_take(take, path)
    back = load(path)
    assert back.names == take.names and (back.parents == take.parents).all()
    assert np.abs(back.transforms - take.transforms).max() < tol
    assert np.abs(back.anchors - take.anchors).max() < tol
    assert np.abs(back.times - take.times).max() < 1e-6
    assert (back.tracked == take.tracked).all()
    assert (back.joint_tracked == take.joint_tracked).all()
    assert back.fps == take.fps and back.space == take.space


@pytest.mark.parametrize("n_joints", [3, 32, 33])
@pytest.mark.parametrize("ext", [".take.json", ".take.jsonl", ".take.bin"])
def test_tracked_bits_of_small_skeletons(tmp_path, ext, n_joints):
    """Found by the fuzzer's seeds: a binary take of 32 joints or fewer with tracked bits
    could not be written (one word of bits was not an array)."""
    from random_takes import random_take

    take, _ = random_take(2, n_joints=n_joints, n_frames=6)
    take.joint_tracked = np.random.default_rng(0).random((6, n_joints)) > 0.3
    path = tmp_path / f"t{ext}"
    save_take(take, path)
    assert (load(path).joint_tracked == take.joint_tracked).all()


def test_json_matrices_are_column_major(tmp_path, take):
    path = tmp_path / "t.take.json"
    save_take(take, path)
    doc = json.loads(path.read_text())
    anchor = doc["frames"][0]["anchor"]
    assert anchor[12:15] == pytest.approx(take.anchors[0, :3, 3].tolist(), abs=1e-8)
    assert anchor[3] == 0 and anchor[7] == 0 and anchor[11] == 0 and anchor[15] == 1


@pytest.fixture(scope="module")
def plain():
    t = sample_take(seconds=1.0)
    t.times = np.arange(t.n_frames) / t.fps
    return t


def test_joint_tracked_flags_hold_the_joint(take, plain):
    a = take_to_motion(plain, ConvertOptions.as_captured())
    b = take_to_motion(take, ConvertOptions.as_captured())
    k = take.names.index("left_leg_joint")
    assert np.abs(b.rotations[5, k] - a.rotations[4, k]).max() < 1e-12  # held from frame 4
    assert np.abs(b.rotations[6] - a.rotations[6]).max() < 1e-12


def test_local_only_take_converts_like_model_take(tmp_path, plain):
    take = plain
    local = take.local_transforms()
    t2 = type(take)(
        take.names, take.parents, take.neutral_local, take.fps, take.times, take.anchors, local, "local", take.tracked
    )
    a = take_to_motion(take, ConvertOptions(joints="all"))
    b = take_to_motion(t2, ConvertOptions(joints="all"))
    assert np.abs(a.positions() - b.positions()).max() < 1e-9


def _cut_into_last_line(data):
    return data[: data.rfind(b"\n", 0, len(data) - 1) + 200]


@pytest.mark.parametrize(
    "ext,cut,warning",
    [
        (".take.jsonl", _cut_into_last_line, "cut off"),  # into the middle of the last line
        (".take.bin", lambda data: data[:-1000], "ends inside frame"),  # into the last record
    ],
)
def test_truncated_file_keeps_complete_frames(tmp_path, take, ext, cut, warning):
    path = tmp_path / f"t{ext}"
    save_take(take, path)
    path.write_bytes(cut(path.read_bytes()))
    back = load(path)
    assert back.n_frames == take.n_frames - 1
    assert any(warning in w for w in back.warnings)


def test_non_finite_frame_is_lost_with_warning(tmp_path, take):
    path = tmp_path / "t.take.json"
    save_take(take, path)
    doc = json.loads(path.read_text())
    doc["frames"][7]["model"][20][12] = None
    path.write_text(json.dumps(doc))
    back = load(path)
    assert not back.tracked[7] and back.tracked[6]
    assert any("non-finite" in w for w in back.warnings)


def _tmocap_bytes(take, n_frames=None, cut=0):
    """A .tmocap file written by hand from its PROTOCOL (not by armocap)."""
    local = take.local_transforms()
    f = take.n_frames
    out = b"TMCP" + struct.pack("<IIfIIf", 1, 0, take.fps, take.n_joints, n_frames or f, take.duration)
    for name, p in zip(take.names, take.parents):
        b = name.encode()
        out += struct.pack("<H", len(b)) + b + struct.pack("<h", p)
    out += to_column_major(take.neutral_local).astype("<f4").tobytes()
    for k in range(f):
        out += struct.pack("<f", take.times[k])
        out += to_column_major(take.anchors[k]).astype("<f4").tobytes()
        out += to_column_major(local[k]).astype("<f4").tobytes()
    return out[: len(out) - cut] if cut else out


def test_tmocap_import(tmp_path, plain):
    take = plain
    path = tmp_path / "t.tmocap"
    path.write_bytes(_tmocap_bytes(take))
    back = load(path)
    assert back.space == "local" and back.n_frames == take.n_frames
    a = take_to_motion(take, ConvertOptions(joints="all"))
    b = take_to_motion(back, ConvertOptions(joints="all"))
    assert np.abs(a.positions() - b.positions()).max() < 1e-5  # float32 in the file


def test_tmocap_truncated(tmp_path, take):
    path = tmp_path / "t.tmocap"
    path.write_bytes(_tmocap_bytes(take, cut=10))
    back = load(path)
    assert back.n_frames == take.n_frames - 1 and back.warnings


def test_written_json_follows_the_schema(tmp_path, take):
    jsonschema = pytest.importorskip("jsonschema")
    from conftest import REPO

    schema = json.loads((REPO / "docs" / "take.schema.json").read_text())
    path = tmp_path / "t.take.json"
    save_take(take, path)
    doc = json.loads(path.read_text())
    jsonschema.validate(doc, schema)
    del doc["frames"][0]["anchor"]
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(doc, schema)


@pytest.mark.parametrize("ext", [".take.json", ".take.jsonl", ".take.bin"])
def test_version_1_takes_still_read(tmp_path, plain, ext):
    """Takes written before version 2 (no camera fields; the binary's version word 1)."""
    path = tmp_path / f"t{ext}"
    save_take(plain, path)
    data = path.read_bytes()
    if ext == ".take.bin":
        assert struct.unpack_from("<I", data, 8)[0] == 3  # armocap writes version 3 (Vision's observations)
        data = data[:8] + struct.pack("<I", 1) + data[12:]
    else:
        assert b'"version":3' in data
        data = data.replace(b'"version":3', b'"version":1', 1)
    path.write_bytes(data)
    back = load(path)
    assert back.camera is None and np.allclose(back.transforms, plain.transforms, atol=2e-6)


def test_camera_fields_round_trip(tmp_path, plain):
    take = plain
    f = take.n_frames
    cam = np.tile(np.eye(4), (f, 1, 1))
    cam[:, :3, 3] = np.linspace([0, 0, 0], [0.5, 0.1, -0.3], f)
    cam[4] = np.nan  # a frame that did not say
    intrinsics = np.tile([[1500.0, 0, 960], [0, 1500, 720], [0, 0, 1]], (f, 1, 1))
    state = ["normal"] * f
    state[3] = "limited"
    reason = [""] * f
    reason[3] = "excessiveMotion"
    from dataclasses import replace

    # (Vision's observations, version 3, have their own tests: test_take_vision.py)
    with_camera = replace(take, camera=cam, intrinsics=intrinsics, tracking_state=state, tracking_reason=reason)
    for ext in (".take.json", ".take.jsonl", ".take.bin"):
        path = tmp_path / f"c{ext}"
        save_take(with_camera, path)
        back = load(path)
        assert np.allclose(np.nan_to_num(back.camera, nan=9.0), np.nan_to_num(cam, nan=9.0), atol=1e-6), ext
        assert np.allclose(back.intrinsics, intrinsics) and back.intrinsics[0, 0, 2] == 960.0
        assert back.tracking_state[3] == "limited" and back.tracking_reason[3] == "excessiveMotion"
        assert np.allclose(back.camera_positions()[4], cam[3, :3, 3]) or np.allclose(
            back.camera_positions()[4], cam[5, :3, 3]
        )
