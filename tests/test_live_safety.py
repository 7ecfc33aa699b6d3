"""The live link's safety and its loose ends, on 127.0.0.1 with real clients (websockets,
python-osc): control needs serve's secret and a foreign Origin is refused; no message
ends a connection (every kind that once did, mid-stream, and a fuzzed stream); several
performers each with their own VMC target and recording; files at the first frame,
the delay flushed at a disconnect, the pose's age; serve listening before its kernels
are compiled."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from websockets.exceptions import InvalidStatus
from websockets.sync.client import connect

from armocap import load, sample_take
from armocap.errors import ArmocapError
from armocap.live.server import ServeOptions
from live_client import CODE, VmcReceiver, read, running_server, tyrax_messages, v1_messages
from test_live import free_port, play, regular_take, vmc_checked, wait_for

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "fuzz"))
from live_messages import frame, tyrax_bad, v1_bad  # noqa: E402


@pytest.fixture(scope="module")
def take():
    return regular_take(2.0)


def monitor(port, token=None, origin=None):
    """A monitor page's WebSocket (a browser sends its page's origin)."""
    url = f"ws://127.0.0.1:{port}/monitor" + (f"?token={token}" if token else "")
    return connect(url, origin=origin, open_timeout=5, close_timeout=2)


def replies(ws, kind, count, timeout=10.0):
    """The next ``count`` messages of type ``kind`` (the status pushes between them skipped)."""
    found, end = [], time.time() + timeout
    while len(found) < count and time.time() < end:
        msg = json.loads(ws.recv(timeout=max(0.01, end - time.time())))
        if msg.get("t") == kind:
            found.append(msg)
    return found


# -- 1. control needs the secret; foreign origins refused ---------------------------------------


def test_a_foreign_origin_is_refused_at_the_handshake(take):
    """A page of another site open in the user's browser cannot reach serve: its Origin
    is refused (HTTP 403) on the monitor's WebSocket (with or without the token) and on
    the phones'; serve's own origins and none (a phone app) are let in."""
    with running_server(vmc=[]) as server:
        foreign = [
            "http://evil.example",
            f"http://evil.example:{server.port}",
            "null",
            f"http://127.0.0.1:{server.port}.evil.example",
            f"https://127.0.0.1:{server.port + 1}",
        ]
        for path in ("/monitor", f"/monitor?token={server.o.token}", "/"):
            for origin in foreign:
                with pytest.raises(InvalidStatus) as e:
                    connect(f"ws://127.0.0.1:{server.port}{path}", origin=origin, open_timeout=5)
                assert e.value.response.status_code == 403
        assert server.stats.refused == 3 * len(foreign)
        for origin in (None, f"http://127.0.0.1:{server.port}", f"http://localhost:{server.port}"):
            with monitor(server.port, origin=origin) as ws:
                assert json.loads(ws.recv(timeout=5))["t"] == "status"
        first, _ = v1_messages(take)
        with connect(f"ws://127.0.0.1:{server.port}/", origin=f"http://127.0.0.1:{server.port}") as ws:
            ws.send(first[0])  # tyrax-mocap (React Native) sends the typed address as its Origin
            assert read(ws.recv(timeout=5))["t"] == "welcome"


def test_control_needs_the_secret_and_without_it_nothing_changes(tmp_path):
    """record / calibrate / zero from a monitor without the secret, with a wrong token and
    with a wrong pairing code: each refused, the recording goes on in one file, the pose
    is not calibrated and the origin stays; serve's token then stops the recording, the
    pairing code starts it again (a new file at the next frame) and calibrates."""
    import copy

    take = regular_take(3.0)
    held = copy.deepcopy(take)
    held.transforms[150:] = held.transforms[150]
    held.anchors[150:] = held.anchors[150]
    first, frames = v1_messages(held)
    with running_server(vmc=[], record=str(tmp_path)) as server:
        _, phone = play(server.port, first, frames[:60], close=False)
        assert wait_for(lambda: server.stats.frames == 60)
        pipe = server.performers[0].pipeline
        origin = [a.copy() for a in pipe.origin]
        for token in (None, "wrong-token", "000000"):
            with monitor(server.port, token) as ws:
                status = replies(ws, "status", 1)[0]
                assert status["control"] is False
                for cmd in ({"cmd": "record", "on": False}, {"cmd": "calibrate"}, {"cmd": "zero"}):
                    ws.send(json.dumps(cmd))
                assert [r["cmd"] for r in replies(ws, "refused", 3)][-3:] == ["record", "calibrate", "zero"]
        for m in frames[60:120]:
            phone.send(m)
        assert wait_for(lambda: server.stats.frames == 120)
        assert server.recording and len(server.recordings) == 1 and server.recordings[0].frames == 120
        assert not pipe._want_calibrate and not pipe._want_zero
        assert all(np.array_equal(a, b) for a, b in zip(origin, pipe.origin))
        assert server.stats.refused == 3 * 3 + 2  # nine commands, and the two wrong secrets

        with monitor(server.port, server.o.token) as ws:
            assert replies(ws, "status", 1)[0]["control"] is True
            ws.send(json.dumps({"cmd": "record", "on": False}))
            assert wait_for(lambda: not server.recording)
        for m in frames[120:150]:
            phone.send(m)
        assert wait_for(lambda: server.stats.frames == 150)
        with monitor(server.port, CODE) as ws:  # the pairing code is serve's secret too
            assert replies(ws, "status", 1)[0]["control"] is True
            ws.send(json.dumps({"cmd": "record", "on": True}))
            ws.send(json.dumps({"cmd": "calibrate"}))
            assert wait_for(lambda: server.recording and pipe._want_calibrate)
        for m in frames[150:]:
            phone.send(m)
        assert wait_for(lambda: server.stats.frames == take.n_frames)
        raw_q = server.performers[0].pose.raw_q
        assert 2 * np.degrees(np.arccos(np.clip(np.abs(raw_q[1:, 3]), 0, 1))).max() < 1e-3  # calibrated
        phone.close()
        assert wait_for(lambda: not server.performers)
    counts = sorted(load(p).n_frames for p in tmp_path.glob("*.take.jsonl"))
    assert counts == sorted([120, take.n_frames - 150])


def test_five_wrong_secrets_lock_the_monitor_out():
    """A monitor's secret is guessed no faster than a phone's pairing code."""
    with running_server(vmc=[]) as server:
        for k in range(5):
            with monitor(server.port, f"{k:06d}") as ws:
                assert replies(ws, "refused", 1)
        with monitor(server.port, server.o.token) as ws:
            assert replies(ws, "status", 1)[0]["control"] is False
        assert server.stats.refused == 6


# -- 2. no message ends a connection ------------------------------------------------------------


@pytest.mark.parametrize("protocol", ["armocap", "tyrax"])
def test_every_bad_message_mid_stream_and_the_good_frames_after_it(take, tmp_path, protocol):
    """A 400-digit integer (time, sequence, scale, anchor), bools, NaN and the infinities,
    JSON 20,000 deep, NaN and 3e38 in the trailer (malformed), all-zero, mirrored,
    flattened and shrunk bases (degenerate), sent mid-stream: the connection stays, each
    is counted as what it is, and every good frame after them reaches VMC (matching the
    recording cleaned as a file) and the recording."""
    first, frames = (v1_messages if protocol == "armocap" else tyrax_messages)(take)
    bad = v1_bad(frames[40], take.n_joints) if protocol == "armocap" else tyrax_bad(frames[40])
    vmc = VmcReceiver()
    try:
        with running_server(vmc=[("127.0.0.1", vmc.port)], record=str(tmp_path)) as server:
            _, ws = play(server.port, first, frames[:40], close=False, pace_s=1 / 120)
            for m in bad["malformed"] + bad["degenerate"]:
                ws.send(m)
            for m in frames[40:]:
                ws.send(m)
                time.sleep(1 / 120)
            assert wait_for(lambda: server.stats.frames == take.n_frames)
            assert server.performers  # still connected
            ws.send(frame({"t": "bye"}, b""))
            assert wait_for(lambda: not server.performers)
            s = server.stats
            assert (s.malformed, s.degenerate, s.errors) == (len(bad["malformed"]), len(bad["degenerate"]), 0)
            assert wait_for(lambda: len(vmc.frames) >= take.n_frames - 2, 5)
    finally:
        vmc.close()
    (path,) = tmp_path.glob("*.take.jsonl")
    rec = load(path)
    assert rec.n_frames == take.n_frames
    assert np.allclose(rec.times, take.times, atol=1e-6)
    after = [fr for fr in vmc.frames if fr["t"] >= take.times[40] - 1e-6]
    assert len(after) >= 0.9 * (take.n_frames - 40)  # UDP: a loaded machine may drop a datagram
    assert vmc_checked(vmc, rec) >= 0.9 * take.n_frames


def test_a_first_frame_that_makes_no_skeleton_is_dropped(take, tmp_path):
    """Found by the tester: an all-zero first tracked frame ended the connection
    (ZeroDivisionError in RigMap); so did identity bases all at one point (bones of no
    length). Both are dropped and counted; the skeleton comes from the next good frame."""
    first, frames = v1_messages(take)
    n = take.n_joints
    size = len(frames[0]) - frames[0].index(b"}") - 1
    zero = frame({"t": "frame", "seq": 0, "ts": -2.0, "tracked": True}, bytes(size))
    eye = np.tile(np.eye(4).ravel(), 2 + n)
    point = np.concatenate([eye[:32], np.zeros(9), eye[32:]]).astype("<f4").tobytes()
    dot = frame(
        {"t": "frame", "seq": 0, "ts": -1.0, "tracked": True}, point + bytes([1] * n) + bytes(size - len(point) - n)
    )
    vmc = VmcReceiver()
    try:
        with running_server(vmc=[("127.0.0.1", vmc.port)], record=str(tmp_path)) as server:
            play(server.port, [first[0], zero, dot], frames, pace_s=1 / 120)
            assert wait_for(lambda: not server.performers and server.stats.frames == take.n_frames)
            assert (server.stats.degenerate, server.stats.errors) == (2, 0)
            wait_for(lambda: len(vmc.frames) >= take.n_frames - 2, 5)
    finally:
        vmc.close()
    (path,) = tmp_path.glob("*.take.jsonl")
    rec = load(path)
    assert rec.n_frames == take.n_frames
    assert vmc_checked(vmc, rec) >= 0.9 * take.n_frames


@pytest.mark.parametrize("protocol", ["armocap", "tyrax"])
def test_a_short_fuzzed_stream_ends_no_connection(protocol):
    """fuzz/live_smoke.py's smoke, short: 1,500 fuzzed messages between good frames."""
    from live_smoke import smoke

    figures = smoke(1500, protocol, seed=3)
    assert figures["connection survived"] and figures["errors"] == 0, figures
    assert figures["frames served"] >= figures["good frames"]
    assert figures["malformed"] > 500


# -- 3. several performers ----------------------------------------------------------------------


def test_each_performer_gets_its_own_vmc_target_and_recording(tmp_path):
    """Two phones at once, each with its own receiver: not one frame crosses (each
    receiver sees its phone's times, and poses matching its phone's recording), two files."""
    a = regular_take(2.0)
    b = sample_take(seconds=2.0, seed=11)
    b.times = 100.0 + np.arange(b.n_frames) / b.fps
    receivers = [VmcReceiver(), VmcReceiver()]
    try:
        targets = [("127.0.0.1", r.port) for r in receivers]
        with running_server(vmc=targets, record=str(tmp_path), performers=2) as server:
            (fa, ma), (fb, mb) = v1_messages(a), tyrax_messages(b)
            _, wa = play(server.port, fa, ma[:1], close=False)  # A takes the first slot
            assert wait_for(lambda: server.stats.frames == 1)
            threads = [
                threading.Thread(target=play, args=(server.port, fb, mb), kwargs={"pace_s": 1 / 120}),
                threading.Thread(target=lambda: [wa.send(m) or time.sleep(1 / 120) for m in ma[1:]]),
            ]
            [t.start() for t in threads]
            [t.join() for t in threads]
            assert wait_for(lambda: server.stats.frames == a.n_frames + b.n_frames)
            wa.close()
            assert wait_for(lambda: not server.performers)
            for r in receivers:
                wait_for(lambda r=r: len(r.frames) >= 0.95 * a.n_frames, 5)
    finally:
        [r.close() for r in receivers]
    ta, tb = [np.array([fr["t"] for fr in r.frames]) for r in receivers]
    assert len(ta) >= 0.9 * a.n_frames and len(tb) >= 0.9 * b.n_frames
    assert (ta < 50).all() and (tb >= 100 - 1e-3).all()  # 0 frames crossed
    files = {load(p).times[0] > 50: load(p) for p in tmp_path.glob("*.take.jsonl")}
    assert len(files) == 2 and files[False].n_frames == a.n_frames and files[True].n_frames == b.n_frames
    assert vmc_checked(receivers[0], files[False]) >= 0.9 * a.n_frames
    assert vmc_checked(receivers[1], files[True]) >= 0.9 * b.n_frames


def test_vmc_targets_of_several_performers():
    one = ServeOptions(vmc=[("127.0.0.1", 39539)], performers=3, code=CODE)
    one.check()
    assert [one.vmc_of(k) for k in range(3)] == [[("127.0.0.1", 39539)], [("127.0.0.1", 39541)], [("127.0.0.1", 39543)]]
    named = ServeOptions(vmc=[("a", 1), ("b", 2)], performers=2, code=CODE)
    named.check()
    assert [named.vmc_of(k) for k in range(2)] == [[("a", 1)], [("b", 2)]]
    assert ServeOptions(vmc=[("a", 1), ("b", 2)], code=CODE).vmc_of(0) == [("a", 1), ("b", 2)]  # one phone, two apps
    with pytest.raises(ArmocapError, match="one per performer"):
        ServeOptions(vmc=[("a", 1), ("b", 2)], performers=3, code=CODE).check()


# -- 7. files at the first frame; the delay flushed; the pose's age; this run's files ----------


def test_a_file_at_the_first_frame_not_at_pairing(take, tmp_path):
    """Found by the tester: 53 reconnects made 53 header-only files. Pairing without a
    frame makes none; status.json keeps this run's files after the phone has gone."""
    first, frames = v1_messages(take)
    with running_server(vmc=[], record=str(tmp_path)) as server:
        for _ in range(5):
            assert play(server.port, first, [])["t"] == "welcome"
        assert wait_for(lambda: not server.performers)
        assert list(tmp_path.glob("*")) == []
        play(server.port, first, frames[:30])
        assert wait_for(lambda: not server.performers and server.stats.frames == 30)
        status = json.loads(urllib.request.urlopen(f"http://127.0.0.1:{server.port}/status.json", timeout=5).read())
    (path,) = tmp_path.glob("*.take.jsonl")
    assert status["clients"] == [] and status["files"] == [{"path": str(path), "frames": 30, "open": False}]
    assert load(path).n_frames == 30


def test_the_delay_is_flushed_at_a_disconnect_and_the_age_counts_it(take, tmp_path):
    """Found by the tester: with --delay-frames 4 the last 4 frames never reached VMC.
    Now every frame's pose goes out (matching the file path with the same delay), and the
    pose's age, from its frame's arrival, includes the delay: the phone sends a frame
    every 1/60 s, so a pose leaves at least 4 of those after its frame came (asserted
    with half that margin: what a loaded machine cannot take away)."""
    first, frames = v1_messages(take)
    vmc = VmcReceiver()
    try:
        with running_server(vmc=[("127.0.0.1", vmc.port)], record=str(tmp_path), delay_frames=4) as server:
            play(server.port, first, frames, pace_s=1 / 60)
            assert wait_for(lambda: not server.performers)
            assert wait_for(lambda: len(vmc.frames) >= take.n_frames, 5)
            status = server.status(False)
    finally:
        vmc.close()
    times = {round(fr["t"], 4) for fr in vmc.frames}
    assert {round(float(t), 4) for t in take.times[-4:]} <= times
    (path,) = tmp_path.glob("*.take.jsonl")
    rec = load(path)
    assert rec.n_frames == take.n_frames
    assert vmc_checked(vmc, rec, delay=4) >= 0.95 * take.n_frames
    assert status["pose_age_ms_p50"] >= 2 * 1000 / 60 and status["delay_frames"] == 4


# -- 6. ready before the kernels ------------------------------------------------------------------


def test_serve_listens_before_its_kernels_are_compiled(take, tmp_path):
    """On an empty numba cache (a fresh install), serve prints its banner and serves at
    once: the kernels compile in the background (it says so), frames meanwhile take the
    numpy path - and their poses over VMC match the recording cleaned as a file."""
    from armocap import compiled

    if not compiled.COMPILED:
        pytest.skip("numba is not installed: nothing to compile")
    port = free_port()
    vmc = VmcReceiver()
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba-cache"))
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "armocap",
            "serve",
            "--port",
            str(port),
            "--bind",
            "127.0.0.1",
            "--code",
            CODE,
            "--record",
            str(tmp_path / "rec"),
            "--vmc",
            f"127.0.0.1:{vmc.port}",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    try:
        lines = []
        while not lines or "preparing fast kernels" not in lines[-1]:
            lines.append(proc.stdout.readline())
            assert lines[-1], "serve ended: " + proc.stderr.read()
        assert any("pairing code:         123456" in line for line in lines)
        assert any(line.strip() == "Ctrl-C stops" for line in lines)  # the whole banner first
        play(port, *v1_messages(take), pace_s=1 / 120)
        status = json.loads(urllib.request.urlopen(f"http://127.0.0.1:{port}/status.json", timeout=10).read())
        wait_for(lambda: len(vmc.frames) >= take.n_frames - 2, 5)
        proc.send_signal(2)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
        vmc.close()
    lines += out.splitlines(keepends=True)
    assert "Traceback" not in err, err
    assert not any(
        "fast kernels ready" in line for line in lines[: lines.index(next(x for x in lines if "preparing" in x))]
    )
    if status["kernels"] == "preparing":  # (a machine that compiles in the time of a 2 s take: nothing to check)
        assert status["slow_frames"] > 0
    (path,) = (tmp_path / "rec").glob("*.take.jsonl")
    rec = load(path)
    assert rec.n_frames == take.n_frames
    assert vmc_checked(vmc, rec) >= 0.9 * take.n_frames


def test_kernels_run_their_numpy_path_while_compiling_in_the_background():
    """compile_in_background: until its warm-up returns, another thread's call runs the
    kernel's numpy path (here the warm-up waits for the test: an order of events, not
    a time), with the compiled path's result; afterwards the compiled kernel runs."""
    from armocap import compiled, frame_kernels

    kernel = frame_kernels._qmul
    rng = np.random.default_rng(1)
    a, b = rng.normal(size=(30, 4)), rng.normal(size=(30, 4))
    want = kernel(a, b, np.empty((30, 4)))
    calls = []
    numpy_path = kernel.numpy_func
    release, finished = threading.Event(), threading.Event()

    def warm_up():
        release.wait(30)

    try:
        kernel.numpy_func = lambda *args: calls.append(threading.get_ident()) or numpy_path(*args)
        compiled.compile_in_background(warm_up, lambda seconds: finished.set())
        got = kernel(a, b, np.empty((30, 4)))
        assert calls == [threading.get_ident()] and np.allclose(got, want, rtol=0, atol=1e-15)
        release.set()
        assert finished.wait(30)
        kernel(a, b, np.empty((30, 4)))
        assert len(calls) == 1  # the compiled (or, without numba, the Python) kernel now
    finally:
        kernel.numpy_func = numpy_path
        release.set()


def test_a_calibration_on_a_frame_that_makes_no_skeleton_waits_for_the_next():
    """Calibrate rebuilds the skeleton from the next tracked frame: one with bones of no
    length is refused and leaves the pipeline as it was (before, it would have kept a
    rest pose of no length, every later frame refused); the next good frame calibrates."""
    from armocap.clean.live_frame import LiveFrame
    from armocap.clean.live_preset import LivePipeline, frame_of, header_of
    from armocap.live.sanity import DegenerateFrame

    take = sample_take(seconds=0.5)
    pipe = LivePipeline(header_of(take), rig="unity-humanoid", joints="body")
    for k in range(10):
        pipe.step(frame_of(take, k))
    skeleton, frames = pipe.skeleton, pipe.frames
    pipe.calibrate()
    point = LiveFrame(float(take.times[10]), np.eye(4), np.broadcast_to(np.eye(4), take.transforms[10].shape).copy())
    with pytest.raises(DegenerateFrame, match="no length"):
        pipe.step(point)
    assert pipe.skeleton is skeleton and pipe.frames == frames and pipe._want_calibrate
    pose = pipe.step(frame_of(take, 11))
    assert np.isfinite(pose.rig_q).all() and not pipe._want_calibrate
    assert 2 * np.degrees(np.arccos(np.clip(np.abs(pose.raw_q[1:, 3]), 0, 1))).max() < 1e-3  # calibrated on it


def test_the_monitor_page_watches_without_the_secret_and_controls_with_it(tmp_path):
    """The page as another computer gets it (no token in it): the buttons are disabled
    and the page offers to type the secret; with the pairing code typed, Stop recording
    works. Then the address serve prints (#token=...) gives control at once."""
    from browser import chromium_page

    with running_server(vmc=[], record=str(tmp_path)) as server:
        server._local = lambda connection, request: False  # as a request from another computer
        with chromium_page() as (page, errors):
            page.goto(f"http://127.0.0.1:{server.port}/")
            page.wait_for_function("() => document.getElementById('unlock').style.display === ''", timeout=10000)
            assert page.is_disabled("#rec") and page.is_disabled("#calibrate") and page.is_disabled("#zero")
            page.fill("#secret", CODE)
            page.click("#use")
            page.wait_for_function("() => !document.getElementById('rec').disabled", timeout=10000)
            page.click("#rec")
            assert wait_for(lambda: not server.recording)
            page.goto(f"http://127.0.0.1:{server.port}/#token={server.o.token}")
            page.reload()
            page.wait_for_function("() => !document.getElementById('calibrate').disabled", timeout=10000)
        assert server.stats.refused == 0
    assert errors == []
