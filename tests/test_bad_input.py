"""Bad input: one line naming the file and the place, exit status 2, no traceback,
nothing written, nothing the user had overwritten."""

import json
import subprocess
import sys

import pytest

from armocap import sample_take, save_take
from cli_in_process import armocap_in_process


def run_process(*args):
    """``python -m armocap ARGS`` as a process of its own (what a user runs)."""
    return subprocess.run([sys.executable, "-m", "armocap", *map(str, args)], capture_output=True, text=True)


# the commands' results, run through the CLI's entry point in this process (tests/cli_in_process.py);
# test_missing_file_and_unknown_kind and test_internal_error_is_one_line_and_exit_3 run whole processes
run = armocap_in_process


@pytest.fixture(scope="module")
def good_json(tmp_path_factory):
    path = tmp_path_factory.mktemp("good") / "good.take.json"
    save_take(sample_take(seconds=0.2), path)
    return json.loads(path.read_text())


def _check_failure(result, out, *needles):
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert "Traceback" not in result.stderr
    for n in needles:
        assert n in lines[0], (n, lines[0])
    assert not out.exists()
    assert not list(out.parent.glob(f".{out.name}*")), "a temporary file was left behind"


def _mutate(doc, how):
    doc = json.loads(json.dumps(doc))
    how(doc)
    return doc


CASES = {
    "bad-format": (lambda d: d.update(format="other"), ["format"]),
    "bad-version": (lambda d: d.update(version=7), ["version"]),
    "bad-fps": (lambda d: d.update(fps=-1), ["fps"]),
    "parent-after-child": (lambda d: d["skeleton"]["parents"].__setitem__(3, 10), ["skeleton.parents[3]"]),
    "duplicate-joint": (
        lambda d: d["skeleton"]["joints"].__setitem__(4, d["skeleton"]["joints"][3]),
        ["skeleton.joints[4]"],
    ),
    "short-neutral": (lambda d: d["skeleton"]["neutral_local"].pop(), ["skeleton.neutral_local"]),
    "frame-missing-joint": (lambda d: d["frames"][3]["model"].pop(), ["frame 3", "field 'model'"]),
    "string-in-matrix": (lambda d: d["frames"][2]["model"][20].__setitem__(5, "x"), ["frame 2", "left_arm_joint"]),
    "short-anchor": (lambda d: d["frames"][4]["anchor"].pop(), ["frame 4", "anchor"]),
    "missing-t": (lambda d: d["frames"][1].pop("t"), ["frame 1", "'t'"]),
    "time-backwards": (lambda d: d["frames"][5].update(t=0.0), ["frame 5", "'t'"]),
    "time-damaged-last": (lambda d: d["frames"][-1].update(t=1e12), ["frame 11", "'t'", "span"]),
    "time-damaged-first": (lambda d: d["frames"][0].update(t=-3e9), ["frame 1", "'t'", "span"]),
    "fps-absurd": (lambda d: d.update(fps=1e30), ["fps"]),
    # found by the fuzzer (fuzz/run.py): each was a traceback
    "fps-beyond-float": (lambda d: d.update(fps=10**400), ["fps"]),
    "t-a-list": (lambda d: [f.update(t=[f["t"], 1]) for f in d["frames"]], ["frame 0", "'t'"]),
    "neutral-huge": (lambda d: d["skeleton"]["neutral_local"][2].__setitem__(13, 3e38), ["neutral_local"]),
    "parent-huge": (lambda d: d["skeleton"]["parents"].__setitem__(2, 2**70), ["skeleton.parents[2]"]),
    "number-beyond-float": (lambda d: d["frames"][2]["anchor"].__setitem__(3, 10**400), ["frame 2", "anchor"]),
    "neutral-beyond-float": (
        lambda d: d["skeleton"]["neutral_local"][1].__setitem__(0, -(10**400)),
        ["skeleton.neutral_local"],
    ),
    "bad-tracked": (lambda d: d["frames"][6].update(tracked="yes"), ["frame 6", "tracked"]),
    "no-frames": (lambda d: d.update(frames=[]), ["frames"]),
    "model-and-local": (lambda d: d["frames"][2].update(local=d["frames"][2]["model"]), ["frame 2"]),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_take_json(tmp_path, good_json, case):
    how, needles = CASES[case]
    src = tmp_path / "in.take.json"
    src.write_text(json.dumps(_mutate(good_json, how)))
    out = tmp_path / "out.bvh"
    _check_failure(run("convert", src, "-o", out), out, str(src), *needles)


def test_invalid_json_names_line(tmp_path):
    src = tmp_path / "in.take.json"
    src.write_text('{\n"format": "armocap.take",\n"version": 1,\n"fps": }\n')
    out = tmp_path / "out.bvh"
    _check_failure(run("convert", src, "-o", out), out, str(src), "line 4")


def test_jsonl_bad_middle_line(tmp_path, good_json):
    src = tmp_path / "in.take.jsonl"
    header = {k: v for k, v in good_json.items() if k != "frames"}
    lines = [json.dumps(header)] + [json.dumps(f) for f in good_json["frames"]]
    lines[3] = lines[3][:50]
    src.write_text("\n".join(lines) + "\n")
    out = tmp_path / "out.bvh"
    _check_failure(run("convert", src, "-o", out), out, str(src), "line 4")


def test_missing_file_and_unknown_kind(tmp_path):
    out = tmp_path / "out.bvh"
    _check_failure(
        run_process("convert", tmp_path / "nope.take.json", "-o", out), out, "nope.take.json", "no such file"
    )
    src = tmp_path / "x.txt"
    src.write_text("hello")
    _check_failure(run_process("convert", src, "-o", out), out, "x.txt", "unknown file kind")


def test_bad_bvh_number_names_line_and_frame(tmp_path):
    src = tmp_path / "in.bvh"
    save_take(sample_take(seconds=0.2), tmp_path / "s.take.json")
    assert run("convert", tmp_path / "s.take.json", "-o", src).returncode == 0
    lines = src.read_text().splitlines()
    first = lines.index("MOTION") + 3
    parts = lines[first + 4].split()
    parts[7] = "1.2.3"
    lines[first + 4] = " ".join(parts)
    src.write_text("\n".join(lines) + "\n")
    out = tmp_path / "out.bvh"
    _check_failure(run("convert", src, "-o", out), out, str(src), f"line {first + 5}", "frame 4")


def test_truncated_bvh(tmp_path):
    src = tmp_path / "in.bvh"
    assert run("convert", "--sample", "-o", src).returncode == 0
    text = src.read_text()
    src.write_text(text[: len(text) - 3000])
    out = tmp_path / "out.bvh"
    _check_failure(run("convert", src, "-o", out), out, str(src), "frames")


def test_bad_option_value(tmp_path):
    out = tmp_path / "out.bvh"
    _check_failure(run("convert", "--sample", "-o", out, "--fps", "-5"), out, "--fps")


def test_failed_run_leaves_existing_output_untouched(tmp_path, good_json):
    src = tmp_path / "in.take.json"
    src.write_text(json.dumps(_mutate(good_json, CASES["frame-missing-joint"][0])))
    out = tmp_path / "out.bvh"
    out.write_text("precious")
    r = run("convert", src, "-o", out)
    assert r.returncode == 2 and out.read_text() == "precious"


def test_truncated_jsonl_warns_and_converts(tmp_path, good_json):
    src = tmp_path / "in.take.jsonl"
    header = {k: v for k, v in good_json.items() if k != "frames"}
    text = "\n".join([json.dumps(header)] + [json.dumps(f) for f in good_json["frames"]])
    src.write_text(text[:-100])
    out = tmp_path / "out.bvh"
    r = run("convert", src, "-o", out)
    assert r.returncode == 0, r.stderr
    assert "warning" in r.stderr and "cut off" in r.stderr
    assert out.exists()


def test_summary_printed(tmp_path):
    out = tmp_path / "s.bvh"
    r = run("convert", "--sample", "-o", out)
    assert r.returncode == 0
    for word in ("frames:", "duration:", "fps:", "joints:", "lost tracking:", "never-moving joints:"):
        assert word in r.stdout
    r = run("info", out, "--json")
    info = json.loads(r.stdout)
    assert info["frames"] > 400 and info["joints"] == 30


@pytest.mark.parametrize("where", ["last", "tail"])
def test_damaged_time_stamp_in_binary_take(tmp_path, where):
    """A .take.bin with a huge time stamp once asked numpy for 50 TiB in resampling."""
    import numpy as np

    take = sample_take(seconds=0.5)
    src = tmp_path / "in.take.bin"
    save_take(take, src)
    # find frame k's time stamp by its float32 bytes: the record layout is documented
    data = bytearray(src.read_bytes())
    k = take.n_frames - 1 if where == "last" else take.n_frames // 2
    stamp = np.float32(take.times[k]).tobytes()
    pos = data.rindex(stamp) if where == "last" else data.index(stamp)
    data[pos : pos + 4] = np.float32(4e11).tobytes()
    if where == "tail":  # every later stamp damaged too, so the times still increase
        rec = (len(data) - pos) // (take.n_frames - k)
        for i in range(1, take.n_frames - k):
            data[pos + i * rec : pos + i * rec + 4] = np.float32(4e11 * (1 + 1e-3 * i)).tobytes()
    src.write_bytes(bytes(data))
    out = tmp_path / "out.bvh"
    _check_failure(run("convert", src, "-o", out), out, str(src), "'t'", "span")


_BOOM = (
    "import sys, armocap.api as api\n"
    "def boom(*a, **k): raise RuntimeError('deliberate bug')\n"
    "api.convert_file = boom\n"
    "from armocap.cli import main\n"
    "sys.argv = ['armocap'] + sys.argv[1:]\n"
    "main()\n"
)


@pytest.mark.parametrize("debug", [False, True])
def test_internal_error_is_one_line_and_exit_3(tmp_path, debug):
    import os

    log = tmp_path / "crash.log"
    env = {**os.environ, "ARMOCAP_CRASH_LOG": str(log)}  # not the session's log: this bug is meant
    args = ["convert", "--sample", "-o", str(tmp_path / "x.bvh")] + (["--debug"] if debug else [])
    r = subprocess.run([sys.executable, "-c", _BOOM, *args], capture_output=True, text=True, env=env)
    assert r.returncode == 3
    last = r.stderr.strip().splitlines()[-1]
    assert last == "armocap: internal error in convert: RuntimeError: deliberate bug; please report it"
    assert ("Traceback" in r.stderr) == debug
    if not debug:
        assert len(r.stderr.strip().splitlines()) == 1
    assert "deliberate bug" in log.read_text()
    assert not (tmp_path / "x.bvh").exists()


def _gltf(nodes, joints):
    return json.dumps({"asset": {"version": "2.0"}, "nodes": nodes, "skins": [{"joints": joints}]})


RIG_CASES = {  # found by the fuzzer (fuzz/run.py): each was a traceback
    "json-not-utf8": ("rig.json", b'{"format": "armocap.rig", "name": "\xe6\x28"}', "byte"),
    "json-a-list": ("rig.json", b"[1, 2]", "format"),
    "json-bad-source": (
        "rig.json",
        json.dumps(
            {"format": "armocap.rig", "joints": [{"name": "a", "position": [0, 0, 0], "source": "elbow"}]}
        ).encode(),
        "joints[0]",
    ),
    "gltf-cycle": ("rig.gltf", _gltf([{"children": [1]}, {"children": [0]}], [0, 1]).encode(), "cycle"),
    "gltf-self-child": ("rig.gltf", _gltf([{"children": [0]}], [0]).encode(), "nodes[0]"),
    "gltf-joint-out-of-range": ("rig.gltf", _gltf([{}], [3]).encode(), "skins[0].joints"),
    "gltf-bad-rotation": ("rig.gltf", _gltf([{"rotation": [0, 0, "x", 1]}], [0]).encode(), "nodes[0].rotation"),
    "gltf-deep-chain": (
        "rig.gltf",
        _gltf([{"children": [k + 1]} for k in range(5000)] + [{}], list(range(5001))).encode(),
        "match",
    ),
}


def _bvh_with_joints(n: int, frames_line: str | None = None) -> str:
    """A flat BVH: a root with n - 1 children, one frame of zeros."""
    body = "".join(
        f"JOINT j{k}\n{{\nOFFSET 0 1 0\nCHANNELS 3 Zrotation Xrotation Yrotation\nEnd Site\n{{\nOFFSET 0 1 0\n}}\n}}\n"
        for k in range(1, n)
    )
    values = " ".join(["0"] * (6 + 3 * (n - 1)))
    return (
        f"HIERARCHY\nROOT r\n{{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
        f"{body}}}\nMOTION\n{frames_line or 'Frames: 1'}\nFrame Time: 0.1\n{values}\n"
    )


RESOURCE_CASES = {  # inputs that once cost seconds, gigabytes or a traceback; each is a clear error now
    "json-nested-deep": ("in.take.json", "[" * 200_000 + "]" * 200_000, "nested too deeply"),
    "jsonl-nested-deep": ("in.take.jsonl", "[" * 200_000 + "]" * 200_000, "line 1"),
    "bvh-too-many-joints": ("in.bvh", _bvh_with_joints(10_001), "more than 10000 joints"),
    "bvh-frames-beyond-the-file": ("in.bvh", _bvh_with_joints(3, "Frames: 1000000000"), "1000000000 frames"),
    "bvh-frame-time-absurd": (
        "in.bvh",
        _bvh_with_joints(3).replace("Frame Time: 0.1", "Frame Time: 1e-12"),
        "Frame Time",
    ),
}


@pytest.mark.parametrize("case", sorted(RIG_CASES) + sorted(RESOURCE_CASES))
def test_damaged_file_is_one_line(tmp_path, case):
    """A rig file (``--rig``) or an input from the tables above: one line naming it."""
    is_rig = case in RIG_CASES
    name, data, needle = RIG_CASES[case] if is_rig else RESOURCE_CASES[case]
    src = tmp_path / name
    src.write_bytes(data if isinstance(data, bytes) else data.encode())
    out = tmp_path / "out.bvh"
    args = ("convert", "--sample", "--rig", src, "-o", out) if is_rig else ("convert", src, "-o", out)
    _check_failure(run(*args), out, str(src), needle)


def test_binary_header_claiming_a_billion_frames_reads_the_frames_there(tmp_path):
    """.tmocap's header carries a frame count: a damaged one sizes nothing."""
    import struct

    from test_formats import _tmocap_bytes

    take = sample_take(seconds=0.1)
    data = bytearray(_tmocap_bytes(take))
    struct.pack_into("<I", data, 20, 10**9)  # the header's frame count
    src = tmp_path / "in.tmocap"
    src.write_bytes(bytes(data))
    out = tmp_path / "out.bvh"
    r = run("convert", src, "-o", out)
    assert r.returncode == 0, r.stderr
    assert "promises 1000000000 frames" in r.stderr
    assert f"frames: {take.n_frames}" in r.stdout


def test_bvh_without_frames_reads_as_a_rest_pose(tmp_path):
    """Found by the fuzzer: 'Frames: 0' was a reshape error. A BVH of no frames is a
    skeleton (a rig file, say): it reads, as a rig and as a motion of no frames."""
    from armocap import read_bvh
    from armocap.rigs import load_rig

    src = tmp_path / "rest.bvh"
    assert run("convert", "--sample", "-o", src).returncode == 0
    text = src.read_text()
    head = text[: text.index("Frames:")]
    src.write_text(head + "Frames: 0\nFrame Time: 0.0166667\n")
    motion = read_bvh(src)
    assert motion.n_frames == 0 and motion.skeleton.n_joints > 20
    rig = load_rig(str(src))
    assert len(rig.names) == motion.skeleton.n_joints
    for command, ending in (("convert", ".glb"), ("convert", ".csv"), ("convert", ".bvh"), ("clean", ".bvh")):
        out = tmp_path / f"out{ending}"
        _check_failure(run(command, src, "-o", out), out, str(src), "no frames")


def test_huge_finite_numbers_are_lost_frames_not_nan(tmp_path):
    """Found by the fuzzer: float32 numbers near 3e38 are finite, but overflow once
    multiplied, and came out of cleaning as NaN rotations. Beyond 1e6 they are damage:
    the frame is lost tracking, with a warning."""
    import numpy as np

    from armocap import load

    take = sample_take(seconds=0.5)
    take.anchors[5, 0, 1] = 3e38
    src = tmp_path / "in.take.bin"
    save_take(take, src)
    assert not load(src).tracked[5]
    out = tmp_path / "out.bvh"
    r = run("clean", src, "-o", out)
    assert r.returncode == 0 and "beyond" in r.stderr, r.stderr
    from armocap import read_bvh

    assert np.isfinite(read_bvh(out).rotations).all()


def test_live_hello_with_huge_neutral_is_denied():
    """Found by the fuzzer: such a hello once sent numpy's SVD into an endless loop."""
    import numpy as np

    from armocap.live import v1
    from armocap.live.wire import ProtocolError, unpack

    take = sample_take(seconds=0.1)
    take.neutral_local = take.neutral_local.copy()
    take.neutral_local[3, 0, 0] = 3e38
    hello, trailer = unpack(v1.encode_hello(take, "000000"))
    with pytest.raises(ProtocolError, match="implausibly large"):
        v1.decode_hello(hello, trailer)
    assert np.isfinite(take.neutral_local).all()
