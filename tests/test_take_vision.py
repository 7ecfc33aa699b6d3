"""Vision's observations in the take (format version 3): every take form, chunked
reading, conversion between forms, the schema, hand-written files read as
docs/take-format.md says, versions 1 and 2, garbage dropped and counted, `armocap info`,
and tyrax's and armocap's live Vision through decode and `armocap serve` into the
recording."""

import json
import struct
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest

from armocap import load, save_take
from armocap.io.formats import open_take
from armocap.take import select_joints
from armocap.vision import HAND_POINTS, VisionObservations
from random_takes import random_take, random_vision

REPO = Path(__file__).resolve().parents[1]
FORMS = (".take.json", ".take.jsonl", ".take.bin")
ARRAYS = [f.name for f in fields(VisionObservations) if f.name not in ("face_landmarks", "dropped")]


def assert_same_vision(a: VisionObservations, b: VisionObservations, atol=0.0, rtol=0.0):
    """Every field equal (NaN where NaN), landmarks compared padded to the wider."""
    assert a.n_frames == b.n_frames
    for name in ARRAYS:
        x, y = getattr(a, name), getattr(b, name)
        assert x.shape == y.shape, name
        assert np.allclose(x, y, atol=atol, rtol=rtol, equal_nan=True), name
    width = max(0 if v.face_landmarks is None else v.face_landmarks.shape[1] for v in (a, b))
    pads = []
    for v in (a, b):
        lm = np.full((v.n_frames, width, 2), np.nan)
        if v.face_landmarks is not None:
            lm[:, : v.face_landmarks.shape[1]] = v.face_landmarks
        pads.append(lm)
    assert np.allclose(pads[0], pads[1], atol=atol, rtol=rtol, equal_nan=True), "face_landmarks"


def take_with_vision(seed=5, n_frames=60, landmarks=5):
    take, _ = random_take(seed, n_joints=4, n_frames=n_frames)
    take.vision = VisionObservations(**random_vision(seed, take.times, landmarks))
    return take


def run_cli(*args):
    """The armocap command line, in this process (click's runner: what ``armocap ...`` runs)."""
    from click.testing import CliRunner

    from armocap.cli import cli

    return CliRunner().invoke(cli, [str(a) for a in args])


def tol(suffix):
    return dict(atol=2e-6, rtol=1e-6) if suffix == ".take.bin" else {}  # float32 in the binary form


@pytest.mark.parametrize("suffix", FORMS)
def test_vision_through_every_take_form_whole_and_in_chunks(tmp_path, suffix):
    take = take_with_vision(n_frames=120)
    path = tmp_path / f"v{suffix}"
    save_take(take, path)
    back = load(path)
    assert back.warnings == [] and back.vision.dropped == {}
    assert_same_vision(back.vision, take.vision, **tol(suffix))
    # chunks many times smaller than the take: each piece's rows are the take's
    chunks = open_take(path)
    pieces = [(first, piece) for first, piece in chunks.chunks(7)]
    assert len(pieces) == 18
    for first, piece in pieces:
        assert_same_vision(piece.vision, back.vision.rows(slice(first, first + piece.n_frames)))
    assert_same_vision(chunks.read(7).vision, back.vision)


def test_jsonl_chunks_without_vision_lines_mix_with_chunks_with_them(tmp_path):
    # the first 30 frames carry none: their chunk reads without vision and is filled
    take = take_with_vision(n_frames=90)
    take.vision.present[:30] = False
    path = tmp_path / "mix.take.jsonl"
    save_take(take, path)
    lines = path.read_text().splitlines()
    assert not any('"vision"' in line for line in lines[1:31]) and '"vision"' in lines[31]
    back = open_take(path).read(10)
    expected = VisionObservations.concatenate([VisionObservations.empty(30), take.vision.rows(slice(30, 90))])
    assert_same_vision(back.vision, expected)


@pytest.mark.parametrize("src", FORMS)
@pytest.mark.parametrize("dst", FORMS)
def test_convert_between_every_pair_of_forms_keeps_vision(tmp_path, src, dst):
    take = take_with_vision(n_frames=20)
    a, b = tmp_path / f"a{src}", tmp_path / f"b{dst}"
    save_take(take, a)
    r = run_cli("convert", a, "-o", b)
    assert r.exit_code == 0, r.output
    rounded = ".take.bin" in (src, dst)
    assert_same_vision(load(b).vision, take.vision, **tol(".take.bin" if rounded else src))


def test_select_joints_and_slices_keep_vision():
    take = take_with_vision(n_frames=30)
    legs = select_joints(take, np.array([0, 1]))
    assert legs.vision is take.vision
    from armocap.io.take_chunks import piece_of

    part = piece_of(take, slice(10, 20))
    assert_same_vision(part.vision, take.vision.rows(slice(10, 20)))
    assert part.vision.hands.base is not None  # a view, as the take's other arrays


def test_written_v3_follows_the_schema(tmp_path):
    jsonschema = pytest.importorskip("jsonschema")
    schema = json.loads((REPO / "docs" / "take.schema.json").read_text())
    take = take_with_vision(n_frames=40)
    save_take(take, tmp_path / "v.take.json")
    doc = json.loads((tmp_path / "v.take.json").read_text())
    assert doc["version"] == 3 and sum("vision" in fr for fr in doc["frames"]) == take.vision.present.sum()
    jsonschema.validate(doc, schema)
    save_take(take, tmp_path / "v.take.jsonl")
    header, *frames = (json.loads(line) for line in (tmp_path / "v.take.jsonl").read_text().splitlines())
    jsonschema.validate(dict(header, frames=frames), schema)
    # the schema can fail: a hand with 20 points, a face without a confidence
    bad = next(fr for fr in doc["frames"] if fr.get("vision", {}).get("hands"))
    hand = next(h for h in bad["vision"]["hands"] if h)
    hand["points"].pop()
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(doc, schema)


def _frame(t, vision=None):
    fr = {"t": t, "anchor": np.eye(4).ravel().tolist(), "model": [np.eye(4).ravel().tolist()] * 2}
    if vision is not None:
        fr["vision"] = vision
    return fr


def _write_json(path, frames, version=3):
    doc = {
        "format": "armocap.take",
        "version": version,
        "fps": 30.0,
        "skeleton": {
            "joints": ["root", "hips_joint"],
            "parents": [-1, 0],
            "neutral_local": [np.eye(4).ravel().tolist()] * 2,
        },
        "frames": frames,
    }
    path.write_text(json.dumps(doc))


def test_a_hand_written_v3_file_reads_as_the_documentation_says(tmp_path):
    cam = np.eye(4)
    cam[:3, 3] = (0.1, 1.2, 2.5)  # column-major: translation in elements 12-14
    points = [None] * 21
    points[0] = [0.4, 0.3, 0.9]  # wrist
    points[8] = [0.45, 0.5, 0.7]  # indexTip
    vision = {
        "t": 0.01,
        "image": [1920, 1440],
        "orientation": "right",
        "camera": cam.T.ravel().tolist(),
        "intrinsics": [1500, 0, 0, 0, 1400, 0, 960, 720, 1],
        "hands": [None, {"points": points, "chirality": "right"}],
        "face": {
            "box": [0.1, 0.2, 0.3, 0.4],
            "roll": 0.1,
            "yaw": -0.2,
            "pitch": 0.3,
            "confidence": 0.8,
            "landmarks": [[0.2, 0.3], None, [0.25, 0.35]],
        },
    }
    _write_json(tmp_path / "h.take.json", [_frame(0.0), _frame(1 / 30, vision), _frame(2 / 30, {"image": [640, 480]})])
    v = load(tmp_path / "h.take.json").vision
    assert v.present.tolist() == [False, True, True]
    assert v.time[1] == 0.01 and v.time[2] == 2 / 30  # no "t": the frame's own
    assert v.image_size[1].tolist() == [1920, 1440] and v.orientation.tolist() == [1, 6, 1]
    assert v.camera[1, :3, 3].tolist() == [0.1, 1.2, 2.5] and np.isnan(v.camera[2]).all()
    assert v.intrinsics[1, 0, 0] == 1500 and v.intrinsics[1, 1, 1] == 1400 and v.intrinsics[1, 0, 2] == 960
    assert v.hand_present().tolist() == [[False, False], [False, True], [False, False]]
    assert v.hands[1, 1, HAND_POINTS.index("indexTip")].tolist() == [0.45, 0.5]
    assert v.hand_confidence[1, 1, 0] == 0.9 and v.hand_confidence[1, 1, 1] == 0.0
    assert np.isnan(v.hands[1, 1, 1]).all() and v.chirality[1].tolist() == [-1, 1]
    assert v.face_box[1].tolist() == [0.1, 0.2, 0.3, 0.4] and v.face_angles[1].tolist() == [0.1, -0.2, 0.3]
    assert v.face_confidence[1] == 0.8 and not v.face_present()[2]
    assert v.face_landmarks.shape == (3, 3, 2) and np.isnan(v.face_landmarks[1, 1]).all()
    assert v.face_landmarks[1, 2].tolist() == [0.25, 0.35]


def test_a_hand_written_v3_binary_vision_block_reads_as_documented(tmp_path):
    """A .take.bin built byte by byte from docs/take-format.md (struct, not armocap's writer)."""
    n_lm = 2
    head = b"ARMOTAKE" + struct.pack("<IIfI", 3, 8, 30.0, 1) + struct.pack("<H", 4) + b"root" + struct.pack("<h", -1)
    head += struct.pack("<I", 0) + np.eye(4, dtype="<f4").T.tobytes() + struct.pack("<I", n_lm)
    frame = struct.pack("<ffI", 0.5, 1.0, 1) + np.eye(4, dtype="<f4").T.tobytes() * 2
    hands = np.zeros((2, 21, 3), "<f4")
    hands[..., 2] = -1  # missing
    hands[1, 0] = (0.3, 0.4, 0.75)
    hands[1, 20] = (0.35, 0.45, 0.5)
    block = struct.pack("<BBBB", 1, 8, 2 | 4 | 8, 0) + struct.pack("<bb", -1, 0) + bytes(2)
    block += struct.pack("<fff", 0.45, 1280, 720) + bytes(64)
    block += np.array([1000, 0, 0, 0, 1000, 0, 640, 360, 1], "<f4").tobytes() + hands.tobytes()
    block += struct.pack("<4f3ff", 0.2, 0.3, 0.1, 0.1, 0.5, -0.5, 0.25, 0.9) + struct.pack("<4f", 0.3, 0.35, -1, -1)
    assert len(block) == 656 + 8 * n_lm
    (tmp_path / "b.take.bin").write_bytes(head + frame + block)
    v = load(tmp_path / "b.take.bin").vision
    assert v.present.tolist() == [True] and v.orientation.tolist() == [8]
    assert np.isclose(v.time[0], 0.45) and v.image_size[0].tolist() == [1280, 720]
    assert np.isnan(v.camera).all() and v.intrinsics[0, 0, 2] == 640
    assert v.hand_present().tolist() == [[False, True]] and v.chirality.tolist() == [[-1, 0]]
    assert np.allclose(v.hands[0, 1, 0], (0.3, 0.4)) and np.isclose(v.hand_confidence[0, 1, 20], 0.5)
    assert np.isnan(v.hands[0, 1, 1:20]).all()
    assert np.allclose(v.face_box[0], (0.2, 0.3, 0.1, 0.1)) and np.allclose(v.face_angles[0], (0.5, -0.5, 0.25))
    assert np.allclose(v.face_landmarks[0, 0], (0.3, 0.35)) and np.isnan(v.face_landmarks[0, 1]).all()


def test_version_1_and_2_files_still_read(tmp_path):
    _write_json(tmp_path / "v1.take.json", [_frame(0.0), _frame(0.1)], version=1)
    assert load(tmp_path / "v1.take.json").vision is None
    # version 2 reserved 'vision' without a shape: ignored, with a warning naming it
    _write_json(tmp_path / "v2.take.json", [_frame(0.0, {"hands": []}), _frame(0.1)], version=2)
    back = load(tmp_path / "v2.take.json")
    assert back.vision is None and back.n_frames == 2
    assert any("'vision'" in w and "version 2" in w for w in back.warnings)
    # a version 2 binary take (no vision flag) reads as before
    take, _ = random_take(3, n_joints=4, n_frames=6)
    save_take(take, tmp_path / "v.take.bin")
    data = bytearray((tmp_path / "v.take.bin").read_bytes())
    data[8:12] = struct.pack("<I", 2)
    (tmp_path / "v2.take.bin").write_bytes(bytes(data))
    old = load(tmp_path / "v2.take.bin")
    assert old.vision is None and np.allclose(old.transforms, take.transforms, atol=1e-6)


GOOD_POINTS = [[0.5, 0.5, 0.9]] * 21
GARBAGE = [  # (the frame's vision, the reason counted)
    (7, "frame: vision not an object"),
    ([1, 2], "frame: vision not an object"),
    ({"image": "big"}, "frame: bad time, image size or orientation"),
    ({"image": [1920, 0]}, "frame: bad time, image size or orientation"),
    ({"image": [1920, 1440], "t": "now"}, "frame: bad time, image size or orientation"),
    ({"image": [1920, 1440], "orientation": "sideways"}, "frame: bad time, image size or orientation"),
    ({"image": [1920, 1440], "camera": [1, 2]}, "frame: bad camera or intrinsics"),
    ({"image": [1920, 1440], "hands": {"points": []}}, "hand: 'hands' not a list"),
    ({"image": [1920, 1440], "hands": [{"points": GOOD_POINTS}] * 3}, "hand: more than 2 in a frame"),
    (
        {"image": [1920, 1440], "hands": [{"points": GOOD_POINTS[:20]}]},
        "hand: not 21 points of [x, y, confidence] or null",
    ),
    (
        {"image": [1920, 1440], "hands": [{"points": [[0.5, 0.5]] * 21}]},
        "hand: not 21 points of [x, y, confidence] or null",
    ),
    (
        {"image": [1920, 1440], "hands": [{"points": [[0.5, True, 0.9]] * 21}]},
        "hand: not 21 points of [x, y, confidence] or null",
    ),
    ({"image": [1920, 1440], "hands": ["hand"]}, "hand: not 21 points of [x, y, confidence] or null"),
    ({"image": [1920, 1440], "hands": [{"points": GOOD_POINTS, "chirality": "up"}]}, "hand: bad chirality"),
    (
        {"image": [1920, 1440], "hands": [{"points": [[float("nan"), 0.5, 0.9]] + GOOD_POINTS[1:]}]},
        "hand: non-finite point",
    ),
    (
        {"image": [1920, 1440], "hands": [{"points": [[1.5, 0.5, 0.9]] + GOOD_POINTS[1:]}]},
        "hand: point outside the image",
    ),
    (
        {"image": [1920, 1440], "hands": [{"points": [[0.5, 0.5, 1.5]] + GOOD_POINTS[1:]}]},
        "hand: confidence outside [0, 1]",
    ),
    ({"image": [1920, 1440], "face": "smile"}, "face: wrong types"),
    ({"image": [1920, 1440], "face": {"box": [0.1, 0.1, 0.2], "confidence": 0.5}}, "face: wrong types"),
    ({"image": [1920, 1440], "face": {"confidence": 0.5}}, "face: wrong types"),
    ({"image": [1920, 1440], "face": {"box": [0.9, 0.1, 0.5, 0.2], "confidence": 0.5}}, "face: bad box"),
    ({"image": [1920, 1440], "face": {"box": [0.1, 0.1, 0.2, 0.2], "yaw": 0.1, "confidence": 0.5}}, "face: bad angles"),
    (
        {"image": [1920, 1440], "face": {"box": [0.1, 0.1, 0.2, 0.2], "confidence": 2}},
        "face: confidence outside [0, 1]",
    ),
    (
        {"image": [1920, 1440], "face": {"box": [0.1, 0.1, 0.2, 0.2], "confidence": 0.5, "landmarks": [[3, 0.5]]}},
        "face: landmark outside the image",
    ),
]


@pytest.mark.parametrize("suffix", [".take.json", ".take.jsonl"])
def test_json_garbage_of_each_kind_is_dropped_and_counted_the_rest_reads(tmp_path, suffix):
    good = {
        "image": [1920, 1440],
        "hands": [{"points": GOOD_POINTS, "chirality": "left"}],
        "face": {"box": [0.1, 0.1, 0.2, 0.2], "roll": 0, "yaw": 0, "pitch": 0, "confidence": 0.5},
    }
    frames = [_frame(k / 30, good if k % 2 == 0 else GARBAGE[k // 2][0]) for k in range(2 * len(GARBAGE))]
    if suffix == ".take.json":
        _write_json(tmp_path / f"g{suffix}", frames)
    else:
        _write_json(tmp_path / "tmp.json", [])
        header = json.loads((tmp_path / "tmp.json").read_text())
        del header["frames"]
        (tmp_path / f"g{suffix}").write_text("\n".join(json.dumps(x) for x in [header] + frames) + "\n")
    back = load(tmp_path / f"g{suffix}")
    v = back.vision
    expected: dict = {}
    for _, reason in GARBAGE:
        expected[reason] = expected.get(reason, 0) + 1  # (3 hands: the one beyond the second)
    assert v.dropped == expected
    assert back.n_frames == len(frames)
    assert v.hand_present()[0::2, 0].all() and v.face_present()[0::2].all()  # the good frames intact
    assert v.chirality[0::2, 0].tolist() == [0] * len(GARBAGE)
    assert any("garbage and dropped" in w for w in back.warnings)
    # the garbage frames hold nothing of what was dropped
    k = 2 * [r for _, r in GARBAGE].index("hand: point outside the image") + 1
    assert not v.hand_present()[k].any() and v.present[k]


def test_binary_garbage_is_dropped_and_counted(tmp_path):
    take = take_with_vision(n_frames=12, landmarks=0)
    take.vision.present[:] = True
    take.vision.time[:] = take.times
    take.vision.image_size[:] = (1920, 1440)
    take.vision.orientation[:] = 1
    take.vision.hands[:, 0] = 0.5
    take.vision.hand_confidence[:, 0] = 0.5
    save_take(take, tmp_path / "g.take.bin")
    data = bytearray((tmp_path / "g.take.bin").read_bytes())
    head = len(data) - 12 * (656 + 12 + 64 + 4 * 64)
    size = (len(data) - head) // 12

    def block(k):  # the vision block of frame k starts after t, scale, flags, anchor, 4 joints
        return head + k * size + 12 + 64 + 4 * 64

    data[block(1)] = 7  # present flag
    data[block(2) + 1] = 0  # orientation
    data[block(3) + 4] = 5  # chirality of slot 0
    struct.pack_into("<f", data, block(4) + 120, float("nan"))  # slot 0's wrist x
    struct.pack_into("<f", data, block(5) + 120 + 8, 1.5)  # slot 0's wrist confidence
    struct.pack_into("<f", data, block(6) + 120 + 12, 3.0)  # slot 0's thumbCMC x
    (tmp_path / "g.take.bin").write_bytes(bytes(data))
    back = load(tmp_path / "g.take.bin")
    assert back.vision.dropped == {
        "frame: bad present flag": 1,
        "frame: bad time, image size or orientation": 1,
        "hand: bad chirality": 1,
        "hand: non-finite point": 1,
        "hand: confidence outside [0, 1]": 1,
        "hand: point outside the image": 1,
    }
    assert back.vision.hand_present()[:, 0].tolist() == [True] + [False] * 6 + [True] * 5
    assert any("garbage and dropped" in w for w in back.warnings)


def test_info_prints_the_vision_summary_and_json(tmp_path):
    take = take_with_vision(n_frames=60)
    v = take.vision
    v.present[:] = False
    v.present[::3] = True  # an image every third frame at 30 fps: 10 Hz
    v.time[:] = take.times - 0.05  # 50 ms behind
    v.image_size[:] = (1920, 1440)
    v.hands[:], v.hand_confidence[:] = np.nan, 0.0
    v.hands[::3, 0] = 0.5
    v.hand_confidence[::3, 0] = 0.5
    v.hands[::6, 1] = 0.4
    v.hand_confidence[::6, 1] = 0.5
    v.face_box[:], v.face_angles[:] = np.nan, np.nan
    v.face_box[::6] = (0.1, 0.1, 0.2, 0.2)
    v.face_confidence[:] = 0.5
    save_take(take, tmp_path / "i.take.jsonl")
    r = run_cli("info", tmp_path / "i.take.jsonl", "--json")
    assert r.exit_code == 0, r.output
    s = json.loads(r.stdout)["vision"]
    assert s["frames"] == 20 and s["images"] == 20 and s["frames_with_hands"] == 20 and s["hands"] == 30
    assert s["faces"] == 10 and np.isclose(s["analysis_hz"], 10.0) and np.isclose(s["lag_median_s"], 0.05)
    assert s["dropped"] == {}
    r = run_cli("info", tmp_path / "i.take.jsonl")
    assert "vision: 20 frames with observations (20 images, 10 Hz)" in r.stdout
    assert "median 50 ms" in r.stdout


# --- live ------------------------------------------------------------------------------


def tyrax_keys(k):
    """Frame k's Vision keys as tyrax-mocap sends them (its PROTOCOL.md): both hands on
    even frames (hr's thumb unsure), a face on frames divisible by 3."""
    keys = {"cq": [0.0, np.sin(0.2), 0.0, np.cos(0.2)], "ia": [1920, 1440]}
    if k % 2 == 0:
        keys["hl"] = [0.9] + [0.2, 0.3, 0.25, 0.4, 0.22, 0.42, 0.18, 0.41, 0.3, 0.35]
        keys["hr"] = [0.6] + [0.7, 0.3, 0.72, 0.4, 0.7, 0.42, 0.66, 0.41, -1, -1]
    if k % 3 == 0:
        keys["fa"] = [0.3, -0.1, 0.05]  # yaw, pitch, roll
    return keys


def check_tyrax_rows(v: VisionObservations, n: int, times):
    """The observations tyrax_keys(k) must give, from the protocol's text."""
    idx = {p: HAND_POINTS.index(p) for p in ("wrist", "indexMCP", "middleMCP", "littleMCP", "thumbMP")}
    assert v.present.all() and np.allclose(v.time, times) and (v.orientation == 1).all()
    assert (v.image_size == (1920, 1440)).all()
    even = np.arange(n) % 2 == 0
    assert (v.hand_present() == even[:, None]).all() and (v.chirality == -1).all()
    assert np.allclose(v.hands[0, 0, idx["wrist"]], (0.2, 0.3)) and np.allclose(
        v.hands[0, 0, idx["thumbMP"]], (0.3, 0.35)
    )
    assert np.allclose(v.hands[0, 1, idx["littleMCP"]], (0.66, 0.41)) and np.isnan(v.hands[0, 1, idx["thumbMP"]]).all()
    assert np.isclose(v.hand_confidence[0, 0, idx["indexMCP"]], 0.9)
    assert np.isclose(v.hand_confidence[0, 1, idx["middleMCP"]], 0.6)
    others = [i for i in range(21) if i not in idx.values()]
    assert np.isnan(v.hands[:, :, others]).all()
    face = np.arange(n) % 3 == 0
    assert (v.face_present() == face).all() and np.isnan(v.face_box).all()
    assert np.allclose(v.face_angles[face], (0.05, 0.3, -0.1))  # roll, yaw, pitch
    rot = v.camera[:, :3, :3]
    assert np.allclose(rot[:, 0, 0], np.cos(0.4)) and np.allclose(rot[:, 0, 2], np.sin(0.4))  # 0.4 rad about +Y
    assert np.allclose(v.camera[:, :3, 3], 0.0)


def test_tyrax_vision_keys_through_decode():
    from armocap.live import tyrax
    from armocap.live.wire import unpack
    from live_client import tyrax_messages

    take, _ = random_take(9, n_joints=4, n_frames=12)
    first, frames = tyrax_messages(take, vision=[tyrax_keys(k) for k in range(12)])
    header = tyrax.decode_bodyrest(*unpack(first[1]))
    rows = [tyrax.decode_body(*unpack(f), header).vision for f in frames]
    check_tyrax_rows(VisionObservations.concatenate(rows), 12, take.times)
    # garbage in tyrax's keys: dropped and counted, the frame decodes
    bad = tyrax.vision_of(
        {"ia": [1920, 1440], "hl": [0.9, 1, 2], "hr": [0.5] + [5.0] * 10, "fa": "x", "cq": [0, 0, 0, 3]}, 0.0
    )
    assert bad.dropped == {
        "hand: not 21 points of [x, y, confidence] or null": 1,
        "hand: point outside the image": 1,
        "face: wrong types": 1,
        "frame: bad camera or intrinsics": 1,
    }
    assert tyrax.vision_of({"cq": [0, 0, 0, 1]}, 0.0) is None
    ratio = tyrax.vision_of({"ia": 1.5}, 0.0)
    assert ratio.image_size[0].tolist() == [2160.0, 1440.0]


@pytest.mark.parametrize("protocol", ["tyrax", "armocap"])
def test_live_vision_through_serve_into_the_recording(tmp_path, protocol):
    from armocap import sample_take
    from live_client import running_server, tyrax_messages, v1_messages
    from test_live import play, wait_for

    take = sample_take(seconds=0.2)  # 12 frames of ARKit's skeleton: what serve's rig follows
    if protocol == "tyrax":
        first, frames = tyrax_messages(take, vision=[tyrax_keys(k) for k in range(12)])
    else:
        sent = take_with_vision(n_frames=12)
        sent.vision.time = np.where(sent.vision.present, take.times - 0.01, np.nan)  # on this take's clock
        first, frames = v1_messages(take, vision=[_v1_vision(sent.vision, k) for k in range(12)])
    with running_server(record=str(tmp_path)) as server:
        assert play(server.port, first, frames)["t"] == "welcome"
        assert wait_for(lambda: server.stats.frames == take.n_frames and not server.performers)
    (rec_path,) = tmp_path.glob("*.take.jsonl")
    rec = load(rec_path)
    assert rec.n_frames == 12
    if protocol == "tyrax":
        check_tyrax_rows(rec.vision, 12, rec.times)
    else:
        assert_same_vision(rec.vision, sent.vision)


def _v1_vision(obs, k):
    """Frame k's vision object as a phone writes it (the format's JSON, from the
    documented shape; armocap's writer is checked against hand-written files above)."""
    from armocap.io.take_vision import vision_object

    return vision_object(obs, k)


def test_v1_encode_frames_carries_vision():
    from armocap.live import v1
    from armocap.live.wire import unpack

    take = take_with_vision(n_frames=10)
    header = v1.decode_hello(*unpack(v1.encode_hello(take, "123456")))
    rows = [v1.decode_frame(*unpack(m), header).vision for m in v1.encode_frames(take)]
    got = VisionObservations.concatenate([r if r is not None else VisionObservations.empty(1) for r in rows])
    assert_same_vision(got, take.vision, atol=0)


def test_a_version_2_recording_of_tyrax_reads_its_vision_keys(tmp_path):
    """What `armocap serve` recorded from tyrax-mocap before version 3: its Vision keys
    kept as they came under 'vision'. They read as the live link reads them."""
    frames = [_frame(k / 30, tyrax_keys(k)) for k in range(6)]
    frames[5]["vision"] = {"something": "else"}  # not tyrax's: ignored, with a warning
    _write_json(tmp_path / "old.take.json", frames, version=2)
    back = load(tmp_path / "old.take.json")
    check_tyrax_rows(back.vision.rows(slice(0, 5)), 5, back.times[:5])
    assert not back.vision.present[5]
    assert any("1 frame(s) from frame 5 carry 'vision'" in w for w in back.warnings)


def _json_values():
    from hypothesis import strategies as st

    leaf = (
        st.none()
        | st.booleans()
        | st.integers(-3, 3000)
        | st.floats(allow_nan=True, allow_infinity=True)
        | st.sampled_from(["up", "left", "right", "x", ""])
    )
    return st.recursive(
        leaf,
        lambda inner: (
            st.lists(inner, max_size=25)
            | st.dictionaries(
                st.sampled_from(
                    [
                        "t",
                        "image",
                        "orientation",
                        "camera",
                        "intrinsics",
                        "hands",
                        "face",
                        "points",
                        "chirality",
                        "box",
                        "roll",
                        "yaw",
                        "pitch",
                        "confidence",
                        "landmarks",
                        "other",
                    ]
                ),
                inner,
                max_size=8,
            )
        ),
        max_leaves=80,
    )


def _near_valid():
    """A valid vision object with one part replaced by an arbitrary JSON value."""
    from hypothesis import strategies as st

    base = {
        "t": 0.5,
        "image": [1920, 1440],
        "orientation": "up",
        "hands": [{"points": [[0.5, 0.5, 0.5]] * 21, "chirality": "left"}],
        "face": {
            "box": [0.1, 0.1, 0.2, 0.2],
            "roll": 0.1,
            "yaw": 0.2,
            "pitch": 0.3,
            "confidence": 0.5,
            "landmarks": [[0.2, 0.2]],
        },
    }
    paths = [
        ("t",),
        ("image",),
        ("orientation",),
        ("hands",),
        ("hands", 0),
        ("hands", 0, "points"),
        ("hands", 0, "points", 3),
        ("hands", 0, "chirality"),
        ("face",),
        ("face", "box"),
        ("face", "yaw"),
        ("face", "confidence"),
        ("face", "landmarks"),
        ("face", "landmarks", 0),
        ("camera",),
    ]

    def put(path, value):
        doc = json.loads(json.dumps(base))
        node = doc
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value
        return doc

    return st.builds(put, st.sampled_from(paths), _json_values())


def test_any_json_as_vision_never_crashes_and_what_survives_is_clean():
    """Whatever a frame's vision holds: no exception; what survives is garbage-free
    (checking it again drops nothing), and written and read again it is the same."""
    import copy

    from hypothesis import HealthCheck, given, settings
    from hypothesis import strategies as st

    from armocap.io.take_vision import parse_vision, vision_object
    from armocap.vision import drop_garbage

    @settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
    @given(st.lists(_json_values() | _near_valid(), min_size=1, max_size=4))
    def check(values):
        obs = parse_vision(values, np.arange(len(values)) / 30.0)
        again = copy.deepcopy(obs)
        again.dropped = {}
        assert drop_garbage(again).dropped == {}
        written = [vision_object(obs, k) for k in range(obs.n_frames)]
        json.dumps(written, allow_nan=False)  # nothing non-finite is written
        assert_same_vision(parse_vision(written, np.arange(len(values)) / 30.0), obs)

    check()


def test_random_bytes_as_binary_vision_blocks_never_crash_and_survivors_are_clean():
    """Vision blocks of random bytes (half of them nudged toward valid: present 1,
    orientation 1-8): no exception; what survives is garbage-free and packs back to
    blocks that read as the same."""
    import copy

    from armocap.io.take_vision import pack_vision, unpack_vision, vision_dtype
    from armocap.vision import drop_garbage

    rng = np.random.default_rng(0)
    dtype = vision_dtype(2)
    raw = rng.integers(0, 256, (400, dtype.itemsize), dtype=np.uint8)
    raw[::2, 0] = 1
    raw[::2, 1] = rng.integers(1, 9, 200)
    blocks = np.frombuffer(raw.tobytes(), dtype)
    with np.errstate(all="ignore"):
        obs = unpack_vision(blocks)
        again = copy.deepcopy(obs)
        again.dropped = {}
        assert drop_garbage(again).dropped == {}
        assert_same_vision(unpack_vision(pack_vision(obs, obs.n_frames, 2)), obs)
    assert sum(obs.dropped.values()) > 0 and obs.present.any()


def test_convert_of_a_file_with_garbage_warns_once_and_writes_what_survives(tmp_path):
    good = {"image": [1920, 1440], "hands": [{"points": GOOD_POINTS}]}
    frames = [
        _frame(k / 30, good if k % 2 else {"image": [1920, 1440], "hands": [{"points": GOOD_POINTS[:3]}]})
        for k in range(6)
    ]
    _write_json(tmp_path / "g.take.json", frames)
    r = run_cli("convert", tmp_path / "g.take.json", "-o", tmp_path / "g.take.bin")
    assert r.exit_code == 0, r.output
    warned = [line for line in r.output.splitlines() if "garbage and dropped" in line]
    assert len(warned) == 1 and "hand: not 21 points" in warned[0] and "3 Vision observation(s)" in warned[0]
    back = load(tmp_path / "g.take.bin")
    assert back.warnings == [] and back.vision.hand_present()[:, 0].tolist() == [False, True] * 3


def test_jsonl_fast_path_reads_vision_as_python_json_does(tmp_path, monkeypatch):
    """Long JSON Lines go through polars with each line's vision cut out and parsed on its
    own: the same take as the line-by-line path, for vision anywhere in the line, in any
    spacing; lines it cannot be sure of fall back."""
    from armocap.io import take_json

    take = take_with_vision(n_frames=40)
    save_take(take, tmp_path / "a.take.jsonl")
    header, *lines = (tmp_path / "a.take.jsonl").read_text().splitlines()
    odd = []
    for k, line in enumerate(lines):
        fr = json.loads(line)
        if k % 3 == 1 and "vision" in fr:  # vision first, with spaces
            v = fr.pop("vision")
            line = '{"vision" :  ' + json.dumps(v) + " , " + json.dumps(fr)[1:]
        elif k == 5:  # an unknown key holding an object with a 'vision' inside: json ignores it
            fr["extra"] = {"vision": {"image": [1, 1]}}
            line = json.dumps(fr)
        odd.append(line)
    path = tmp_path / "b.take.jsonl"
    path.write_text("\n".join([header] + odd) + "\n")
    used = []
    real = take_json._fast_piece
    monkeypatch.setattr(take_json, "_fast_piece", lambda *a: used.append(real(*a) is not None) or real(*a))
    reads = {}
    for how, threshold in (("fast", 0), ("lines", 1 << 60)):
        monkeypatch.setattr(take_json, "FAST_PARSE_MIN_BYTES", threshold)
        reads[how] = [piece for _, piece in open_take(path).chunks(8)]
    assert used.count(True) == 4 and used.count(False) == 0  # 5 chunks; the one with 'extra' fell back
    for a, b in zip(reads["fast"], reads["lines"]):
        assert np.array_equal(a.transforms, b.transforms) and np.array_equal(a.times, b.times)
        assert_same_vision(a.vision, b.vision)
    whole = VisionObservations.concatenate([p.vision for p in reads["fast"]])
    assert_same_vision(whole, take.vision)


@pytest.mark.parametrize("suffix", FORMS)
def test_a_simulated_capture_keeps_its_observations_in_every_form(tmp_path, suffix):
    """The lab's Vision-like observations (lab.observe, through simulate) survive
    being written and read as a recorder's take would be."""
    from armocap import sample_take
    from armocap.lab.simulate import simulate

    capture, _ = simulate(sample_take(seconds=1.0), seed=3)
    assert capture.vision is not None and capture.vision.hand_present().any()
    save_take(capture, tmp_path / f"s{suffix}")
    back = load(tmp_path / f"s{suffix}")
    assert back.vision.dropped == {}
    assert_same_vision(back.vision, capture.vision, **tol(suffix))
