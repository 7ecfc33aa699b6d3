"""Takes read and converted a chunk of frames at a time (io.take_chunks): on takes many
chunks long, with damage in every branch (lost frames across chunk boundaries, joints
tracked late, a frame of non-finite numbers, scale in some chunks' bases and not in
others, fields some frames lack, a cut tail), the pieces join to what one piece gives,
the streamed conversion equals the conversion of the take in memory, errors name the
frame in the file, and memory holds the motion, not the take."""

import json
import tracemalloc

import numpy as np
import pytest

from armocap import convert as convert_module
from armocap import load, sample_take, save_take, take_to_motion
from armocap.convert import ConvertOptions
from armocap.errors import ArmocapError
from armocap.io.formats import open_take
from armocap.io.take_chunks import TakeChunks
from random_takes import random_take, scaled_take

N_FRAMES = 150
FIELDS = ("times", "anchors", "transforms", "tracked", "scale", "joint_tracked", "camera", "intrinsics")


def _damaged(space: str, seed: int = 3):
    """A take whose damage falls across chunk boundaries of 7 (and of 64)."""
    rigid, _ = random_take(seed, n_joints=8, n_frames=N_FRAMES, space=space)
    scaled, _ = scaled_take(seed, n_joints=8, n_frames=N_FRAMES, space=space)
    take = scaled
    take.transforms[:60] = rigid.transforms[:60]  # scale in the bases from frame 60 on only
    take.anchors[:60] = rigid.anchors[:60]
    take.tracked[[5, 6, 7, 8, 63, 64, 65, 100]] = False
    take.joint_tracked = np.ones((N_FRAMES, 8), bool)
    take.joint_tracked[:20, 3] = False  # tracked late: held at frame 20 before
    take.joint_tracked[40:90, 5] = False  # lost over seven chunks of 7
    take.joint_tracked[:, 6] = False  # never flagged: the frame's flag counts
    take.transforms[77, 2, 1, 1] = np.nan  # a frame of damage: lost
    take.camera = np.broadcast_to(np.eye(4), (N_FRAMES, 4, 4)).copy()
    take.camera[:, 0, 3] = np.arange(N_FRAMES) * 0.01
    take.camera[30:50] = np.nan  # frames that did not say
    take.tracking_state = ["normal"] * N_FRAMES
    take.tracking_state[64] = "limited"
    return take


def _file(tmp_path, take, ext, cut=0):
    """The damaged take as a recorder would have written it: straight through the form's
    writer (save_take refuses a non-finite number, as armocap never writes one)."""
    from armocap.io.formats import TAKE_WRITERS, kind_of

    path = tmp_path / f"damaged{ext}"
    TAKE_WRITERS[kind_of(path)](take, path)
    if cut:
        path.write_bytes(path.read_bytes()[:-cut])
    return path


def _assert_same_take(a, b):
    for name in FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        assert (x is None) == (y is None), name
        if x is not None:
            assert x.shape == y.shape and np.array_equal(x, y, equal_nan=True), name
    assert a.tracking_state == b.tracking_state
    assert np.array_equal(a.neutral_local, b.neutral_local)
    assert a.warnings == b.warnings
    assert a.basis_scale == b.basis_scale
    assert a.space == b.space and a.names == b.names


# the readers: binary, and JSON Lines line by line or through polars wherever a chunk allows it
READERS = [(".take.bin", "bin"), (".take.jsonl", "lines"), (".take.jsonl", "fast")]


def _reading(monkeypatch, how: str) -> None:
    from armocap.io import take_json

    monkeypatch.setattr(take_json, "FAST_PARSE_MIN_BYTES", 0 if how == "fast" else 1 << 60)


@pytest.mark.parametrize("ext, how", READERS)
@pytest.mark.parametrize("space", ["model", "local"])
@pytest.mark.parametrize("cut", [0, 100])
def test_pieces_join_to_one_piece(tmp_path, monkeypatch, ext, how, space, cut):
    _reading(monkeypatch, how)
    path = _file(tmp_path, _damaged(space), ext, cut)
    whole = open_take(path).read(10**9)
    assert whole.basis_scale is not None and whole.basis_scale["joints"][0] < 1 < whole.basis_scale["joints"][1]
    assert not whole.tracked[77] and any("non-finite" in w for w in whole.warnings)
    assert any("cut" in w or "ends inside" in w for w in whole.warnings) == bool(cut)
    for size in (1, 7, 64):
        _assert_same_take(open_take(path).read(size), whole)
    _assert_same_take(load(path), whole)


def test_jsonl_frames_lacking_optional_fields_join_filled(tmp_path):
    """Some chunks carry joint_tracked and camera, others do not: joined, they read as
    the whole-file reading fills them."""
    take = _damaged("model")
    path = _file(tmp_path, take, ".take.jsonl")
    lines = path.read_text().splitlines()
    for k in range(1, 30):  # frames 0..28 without the optional keys
        frame = json.loads(lines[k])
        for key in ("joint_tracked", "camera", "state"):
            frame.pop(key, None)
        lines[k] = json.dumps(frame)
    path.write_text("\n".join(lines) + "\n")
    whole = open_take(path).read(10**9)
    assert whole.joint_tracked[:29].all() and np.isnan(whole.camera[:29]).all()
    assert whole.tracking_state[:29] == [""] * 29
    _assert_same_take(open_take(path).read(7), whole)


@pytest.mark.parametrize("ext, how", READERS)
@pytest.mark.parametrize("space", ["model", "local"])
@pytest.mark.parametrize(
    "options",
    [
        ConvertOptions(joints="all"),
        ConvertOptions(joints="all", root="in-place", freeze_untracked=True, fps=24.0),
        ConvertOptions.as_captured(),
    ],
    ids=["default", "in-place-frozen-24fps", "as-captured"],
)
def test_streamed_conversion_equals_the_take_in_memory(tmp_path, monkeypatch, ext, how, space, options):
    _reading(monkeypatch, how)
    path = _file(tmp_path, _damaged(space), ext)
    in_memory = take_to_motion(load(path), options)  # one chunk: 150 frames < 1024
    monkeypatch.setattr(convert_module, "_CHUNK", 7)
    streamed = take_to_motion(open_take(path), options)
    assert np.array_equal(streamed.rotations, in_memory.rotations)
    assert np.array_equal(streamed.translations, in_memory.translations)
    assert np.array_equal(streamed.skeleton.offsets, in_memory.skeleton.offsets)
    assert streamed.fps == in_memory.fps
    assert streamed.info == in_memory.info
    assert streamed.info["lost_frames"] == 9 and streamed.info["untracked"] == []


def test_conversion_in_chunks_equals_one_piece_on_a_sample_take(monkeypatch):
    """The sample take in chunks of 7 - held joints carried across every boundary -
    against one piece."""
    take = sample_take(seconds=3.0)
    take.tracked[50:60] = False
    take.joint_tracked = np.ones((take.n_frames, take.n_joints), bool)
    take.joint_tracked[:33, 20] = False
    one = take_to_motion(take, ConvertOptions(joints="all"))
    monkeypatch.setattr(convert_module, "_CHUNK", 7)
    many = take_to_motion(TakeChunks.of(take), ConvertOptions(joints="all"))
    assert np.array_equal(many.rotations, one.rotations)
    assert np.array_equal(many.translations, one.translations)


@pytest.mark.parametrize("ext, place", [(".take.bin", "frame 50, field 't'"), (".take.jsonl", "line 52 (frame 50)")])
def test_errors_name_the_frame_in_the_file(tmp_path, ext, place):
    take, _ = random_take(5, n_joints=4, n_frames=N_FRAMES)
    take.times[50] = take.times[49] - 0.001
    path = _file(tmp_path, take, ext)
    with pytest.raises(ArmocapError) as err:
        open_take(path).read(7)
    assert place in str(err.value) and str(path) in str(err.value)
    with pytest.raises(ArmocapError) as err:
        take_to_motion(open_take(path))
    assert place in str(err.value)


def test_jsonl_bad_frame_named_by_line_across_chunks(tmp_path):
    take, _ = random_take(6, n_joints=4, n_frames=N_FRAMES)
    path = _file(tmp_path, take, ".take.jsonl")
    lines = path.read_text().splitlines()
    frame = json.loads(lines[41])
    frame["model"][2] = [1.0, "x"] + [0.0] * 14
    lines[41] = json.dumps(frame)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ArmocapError) as err:
        open_take(path).read(7)
    assert "line 42 (frame 40), joint j2" in str(err.value)


def test_streamed_conversion_holds_the_motion_not_the_take(tmp_path):
    """Python's own allocation tracer, on a take and one three times as long: what a
    streamed conversion's peak grows by is well under the added float32 transforms
    (the motion at 30 joints is a third of them; the chunks in work stay the same);
    loading the take whole first grows by over twice them."""
    peaks = {}
    for seconds in (60.0, 180.0):
        path = tmp_path / f"long{seconds:g}.take.bin"
        save_take(sample_take(seconds=seconds), path)
        for name, source in (("streamed", open_take), ("whole", load)):
            tracemalloc.start()
            motion = take_to_motion(source(path), ConvertOptions(joints="body"))
            peaks[name, seconds] = tracemalloc.get_traced_memory()[1]
            tracemalloc.stop()
            assert abs(motion.n_frames - seconds * 60) <= 1
    added = 120.0 * 60 * 91 * 16 * 4  # float32 transforms of the added 120 s
    streamed = (peaks["streamed", 180.0] - peaks["streamed", 60.0]) / added
    whole = (peaks["whole", 180.0] - peaks["whole", 60.0]) / added
    assert streamed < 0.75, (streamed, whole)
    assert whole > 2.0, (streamed, whole)


# --- the JSON Lines fast path (polars) reads what the line-by-line path reads ----------------------


def _mutated(text: str, change: str) -> str:
    """A take's JSON Lines text with one kind of oddity in frames 3 and 11."""
    lines = text.splitlines()
    for k in (4, 12):  # frames 3 and 11 (line 1 is the header)
        fr = json.loads(lines[k])
        if change == "no-tracked":
            del fr["tracked"]
        elif change == "no-scale":
            del fr["scale"]
        elif change == "joint-tracked-some":
            fr["joint_tracked"] = [True, False] * 2
        elif change == "camera-some":
            fr["camera"] = [float(i) for i in range(16)]
        elif change == "state-number":
            fr["state"] = 5
        elif change == "t-string":
            fr["t"] = str(fr["t"])
        elif change == "short-anchor":
            fr["anchor"] = fr["anchor"][:15]
        elif change == "short-matrix":
            fr["model"][1] = fr["model"][1][:12]
        elif change == "missing-joint":
            fr["model"] = fr["model"][:3]
        elif change == "integers":
            fr["anchor"] = [int(round(x)) for x in fr["anchor"]]
        elif change == "tracked-number":
            fr["tracked"] = 1
        elif change == "unicode-state":
            fr["state"] = "normal \u00e9\u4e2d" * 10
        elif change == "escaped-state":
            fr["state"] = 'normal \\ "' * 10
        if change in ("null-number", "dup-key", "exponent", "spaces", "nan-text", "big-int"):
            line = json.dumps(fr)
            if change == "null-number":
                line = line.replace('"anchor": [', '"anchor": [null, ', 1).replace(", 1.0]", "]", 1)
            elif change == "dup-key":
                line = line[:-1] + ', "t": 99.5}'
            elif change == "exponent":
                line = line.replace('"scale": 1.0', '"scale": 1.0E0')
            elif change == "spaces":
                line = line.replace('"t": ', '"t" :  ')
            elif change == "nan-text":
                line = line.replace('"scale": 1.0', '"scale": NaN')
            elif change == "big-int":
                line = line.replace('"scale": 1.0', '"scale": 100000000000000000000000000000')
            lines[k] = line
        else:
            lines[k] = json.dumps(fr, separators=(",", ":"), ensure_ascii=change != "unicode-state")
    return "\n".join(lines) + "\n"


CHANGES = [
    "none", "no-tracked", "no-scale", "joint-tracked-some", "camera-some", "state-number", "t-string",
    "short-anchor", "short-matrix", "missing-joint", "integers", "tracked-number", "unicode-state", "escaped-state",
    "null-number", "dup-key", "exponent", "spaces", "nan-text", "big-int",
]  # fmt: skip


FAST_READS = {"none", "no-tracked", "no-scale", "joint-tracked-some", "camera-some", "integers", "unicode-state"}
FAST_READS |= {"exponent"}  # "spaces" before a colon: read line by line


@pytest.mark.parametrize("change", CHANGES)
def test_jsonl_fast_path_reads_as_the_line_by_line_path(tmp_path, monkeypatch, change):
    from armocap.io import take_json

    take, _ = random_take(8, n_joints=4, n_frames=20)
    take.tracking_state = ["normal"] * 20
    path = tmp_path / "odd.take.jsonl"
    save_take(take, path)
    path.write_text(_mutated(path.read_text(), change))
    results = {}
    for name, threshold in (("fast", 0), ("lines", 1 << 60)):
        monkeypatch.setattr(take_json, "FAST_PARSE_MIN_BYTES", threshold)
        try:
            results[name] = open_take(path).read(8)
        except ArmocapError as e:
            results[name] = str(e)
    fast, lines = results["fast"], results["lines"]
    if isinstance(lines, str):
        assert fast == lines
    else:
        _assert_same_take(fast, lines)
    if change in FAST_READS:  # these the fast path reads itself: the line-by-line builder is not called
        monkeypatch.setattr(take_json, "_piece", None)
        monkeypatch.setattr(take_json, "FAST_PARSE_MIN_BYTES", 0)
        _assert_same_take(open_take(path).read(8), lines)


@pytest.mark.parametrize("ext", [".take.bin", ".take.jsonl", ".take.json"])
@pytest.mark.parametrize("fps", [None, 30.0])
def test_streamed_body_conversion_equals_the_loaded_take(tmp_path, ext, fps):
    """ARKit's body joints: the take in memory converts its kept joints only, the
    streamed one picks them from every chunk; the same bits either way (found by the
    batch test: a layout-dependent sum once made the bones differ in the last bit)."""
    path = tmp_path / f"sample{ext}"
    save_take(sample_take(seconds=3.0), path)
    options = ConvertOptions(fps=fps)
    loaded, streamed = take_to_motion(load(path), options), take_to_motion(open_take(path), options)
    assert loaded.skeleton.n_joints == 30
    assert np.array_equal(loaded.rotations, streamed.rotations)
    assert np.array_equal(loaded.translations, streamed.translations)
    assert np.array_equal(loaded.skeleton.offsets, streamed.skeleton.offsets)
    assert loaded.info == streamed.info


@pytest.mark.parametrize("ext", [".take.bin", ".take.jsonl"])
def test_a_take_still_being_recorded_converts_as_it_was_first_read(tmp_path, monkeypatch, ext):
    """A recording grows while it converts (armocap serve or the phone still appending):
    the second pass converts the frames the first pass found, and a file that shrank
    between the passes is a clear error, not a traceback."""
    take = sample_take(seconds=2.0)
    path = _file(tmp_path, take, ext)
    whole = take_to_motion(load(path), ConvertOptions(joints="all"))
    more = tmp_path / f"more{ext}"
    save_take(sample_take(seconds=3.0), more)
    full_bytes, more_bytes = path.read_bytes(), more.read_bytes()
    monkeypatch.setattr(convert_module, "_CHUNK", 16)
    for change, grown in (("grows", more_bytes), ("shrinks", full_bytes[: len(full_bytes) // 2])):
        path.write_bytes(full_bytes)
        chunks = open_take(path)
        passes = []
        real = chunks._pieces

        def pieces(size, warnings, real=real, grown=grown, passes=passes):
            passes.append(size)
            if len(passes) == 2:  # between the passes, the file changed
                path.write_bytes(grown)
            yield from real(size, warnings)

        chunks._pieces = pieces
        if change == "grows":
            motion = take_to_motion(chunks, ConvertOptions(joints="all"))
            assert np.array_equal(motion.rotations, whole.rotations)
            assert motion.info["source_frames"] == take.n_frames
        else:
            with pytest.raises(ArmocapError, match="changed while it was read"):
                take_to_motion(chunks, ConvertOptions(joints="all"))
