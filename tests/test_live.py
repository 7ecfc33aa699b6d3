"""The live link end to end on 127.0.0.1: a phone written from the protocols' text
streams to ``armocap serve``; the recording, the VMC output (read by python-osc and
rebuilt by FK on the rig), pairing and safety, reconnects, kill -9, the monitor page."""

from __future__ import annotations

import shutil
import signal
import socket
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from armocap import ConvertOptions, load, sample_take
from armocap.clean.pipeline import CleanOptions, clean_take
from armocap.live.pairing import pairing_uri, qr_svg
from armocap.rigs import load_rig, retarget
from armocap.transforms import quat_apply, quat_multiply
from live_client import CODE, VmcReceiver, read, running_server, tyrax_messages, v1_messages


def regular_take(seconds=3.0):
    """The sample take on an exact 60 fps grid (so the file path's resampling is the identity)."""
    take = sample_take(seconds=seconds)
    take.times = np.arange(take.n_frames) / take.fps
    return take


@pytest.fixture(scope="module")
def take():
    return regular_take()


def play(port, first, frames, pace_s=0.002, close=True):
    """Send the messages; returns the welcome (or deny) answer."""
    ws = connect(f"ws://127.0.0.1:{port}/", open_timeout=5, close_timeout=2).__enter__()
    ws.send(first[0])
    answer = read(ws.recv(timeout=5))
    if answer["t"] != "welcome":
        ws.close()
        return answer
    for m in first[1:] + frames:
        ws.send(m)
        if pace_s:
            time.sleep(pace_s)
    if close:
        ws.close()
        return answer
    return answer, ws


def wait_for(cond, timeout=10.0):
    end = time.time() + timeout
    while time.time() < end:
        if cond():
            return True
        time.sleep(0.02)
    return False


def rebuild(frame, rig):
    """Joint positions (R, 3) in ARKit's frame from one VMC frame's local bone poses."""
    n = len(rig.names)
    world_q = np.zeros((n, 4))
    world_p = np.zeros((n, 3))
    for j, name in enumerate(rig.names):
        v = frame["bones"][name]
        p, q = v[:3] * [-1, 1, 1], v[3:] * [1, -1, -1, 1]  # Unity -> ARKit: X mirrored
        par = rig.parents[j]
        if par < 0:
            world_q[j], world_p[j] = q, p
        else:
            world_q[j] = quat_multiply(world_q[par], q)
            world_p[j] = world_p[par] + quat_apply(world_q[par], p)
    return world_p


def vmc_checked(vmc, rec, delay=0):
    """How many of the receiver's full frames match the recording ``rec`` cleaned as a
    file by the same preset (``delay`` frames of look-ahead), rebuilt by FK on the rig,
    within 1 mm; AssertionError on one that does not."""
    rig = load_rig("unity-humanoid").without_optional()  # no camera evidence: the bones it always sent
    options = CleanOptions(preset="live", delay_frames=delay)
    truth = retarget(clean_take(rec, options, ConvertOptions(root="start", floor="auto", joints="body")), rig)
    truth.translations[:, 0] /= truth.info["rig"]["root_scale"]  # VMC's root: the take's hips 1:1 (no --avatar)
    positions = truth.positions()
    t0, checked = rec.times[0], 0
    for fr in vmc.frames:
        if len(fr["bones"]) != len(rig.names):
            continue
        k = int(round((fr["t"] - t0) * rec.fps))
        err = np.linalg.norm(rebuild(fr, rig) - positions[k], axis=-1).max()
        assert err < 1e-3, f"frame {k}: {err * 1000:.3f} mm"
        checked += 1
    return checked


@pytest.mark.parametrize("protocol", ["tyrax", "armocap"])
def test_stream_records_the_take_and_vmc_matches_the_cleaned_motion(take, tmp_path, protocol):
    vmc = VmcReceiver()
    try:
        with running_server(vmc=[("127.0.0.1", vmc.port)], record=str(tmp_path)) as server:
            first, frames = (tyrax_messages if protocol == "tyrax" else v1_messages)(take)
            assert play(server.port, first, frames, pace_s=1 / 120)["t"] == "welcome"
            assert wait_for(lambda: server.stats.frames == take.n_frames and not server.performers)
            wait_for(lambda: len(vmc.frames) >= take.n_frames - 2)
    finally:
        vmc.close()
    files = list(tmp_path.glob("*.take.jsonl"))
    assert len(files) == 1
    rec = load(files[0])
    assert rec.n_frames == take.n_frames
    assert np.allclose(rec.times - rec.times[0], take.times - take.times[0], atol=1e-6)
    assert np.allclose(rec.anchors, take.anchors, atol=2e-6)
    if protocol == "tyrax":  # rotations only on the wire: local transforms at the neutral translations
        assert np.allclose(rec.local_transforms(), take.local_transforms(), atol=2e-6)
        assert np.allclose(rec.neutral_local, take.neutral_local, atol=2e-6)
    else:
        assert np.allclose(rec.model_transforms(), take.model_transforms(), atol=2e-6)
    # VMC, rebuilt by FK on the rig, against the take cleaned as a file by the same preset
    assert vmc.types_ok and all(r == ("root", 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0) for r in vmc.root)
    assert vmc_checked(vmc, rec) >= 0.9 * take.n_frames  # UDP: a loaded machine may drop a datagram


def test_wrong_code_is_denied_and_five_lock_the_address_out(take):
    first, frames = v1_messages(take, code="000000")
    with running_server() as server:
        for _ in range(5):
            answer = play(server.port, first, [])
            assert answer == {"t": "deny", "reason": "wrong pairing code"}
        right, _ = v1_messages(take)
        answer = play(server.port, right, [])
        assert answer["t"] == "deny" and "try again in a minute" in answer["reason"]
        assert server.stats.denied == 6


def test_oversized_message_closes_the_connection(take):
    first, frames = v1_messages(take)
    with running_server() as server:
        answer, ws = play(server.port, first, frames[:3], close=False)
        ws.send(b"\0" * (64 * 1024 + 1))
        with pytest.raises(ConnectionClosed) as e:
            ws.recv(timeout=5)
        assert e.value.rcvd.code == 1009
        assert wait_for(lambda: not server.performers)


def test_second_performer_is_denied_by_default(take):
    first, frames = v1_messages(take)
    with running_server() as server:
        answer, ws = play(server.port, first, frames[:5], close=False)
        second = play(server.port, first, [])
        assert second["t"] == "deny" and "another performer" in second["reason"]
        ws.close()


def test_malformed_flood_does_not_disturb_a_good_client(take, tmp_path):
    """10,000 malformed messages at ten times the frame rate from one client while a
    good client streams at 60 frames/s: the good client loses nothing."""
    long_take = regular_take(seconds=17.0)
    with running_server(record=str(tmp_path), performers=2) as server:
        bad_first, _ = v1_messages(take)
        _, bad = play(server.port, bad_first, [], close=False)
        good_first, good_frames = tyrax_messages(long_take)

        def flood():
            junk = [
                b"",
                b"\x05\x00\x00\x00\x00\x00\x00\x00{bad}",
                b"\xff" * 9,
                b"\x02\x00\x00\x00\x00\x00\x00\x00{}",
                bytes(8) + b"x",
                "text, not binary",
            ]
            t0 = time.perf_counter()
            for i in range(10_000):
                due = t0 + i / 600.0
                while time.perf_counter() < due:
                    time.sleep(0.0005)
                bad.send(junk[i % len(junk)])

        thread = threading.Thread(target=flood)
        thread.start()
        play(server.port, good_first, good_frames, pace_s=1 / 60)
        thread.join()
        assert wait_for(lambda: server.stats.malformed >= 10_000, 20)
        bad.close()
        assert wait_for(lambda: not server.performers)
        assert server.stats.malformed == 10_000
    files = sorted(tmp_path.glob("*.take.jsonl"), key=lambda p: p.stat().st_size)
    good = load(files[-1])
    assert good.n_frames == long_take.n_frames  # not a frame lost


def test_reconnect_mid_take_and_two_performers(take, tmp_path):
    first, frames = v1_messages(take)
    with running_server(record=str(tmp_path), performers=2) as server:
        play(server.port, first, frames[:60])
        play(server.port, first, frames[60:])
        assert wait_for(lambda: not server.performers)
        a, b = tyrax_messages(take), v1_messages(take)
        threads = [threading.Thread(target=play, args=(server.port, f, fr)) for f, fr in (a, b)]
        [t.start() for t in threads]
        [t.join() for t in threads]
        assert wait_for(lambda: not server.performers)
    counts = sorted(load(p).n_frames for p in tmp_path.glob("*.take.jsonl"))
    assert counts == sorted([60, take.n_frames - 60, take.n_frames, take.n_frames])


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_serve(rec):
    """``armocap serve`` in its own process on 127.0.0.1, recording into ``rec``, once its
    banner shows the pairing code and its kernels are ready: (process, port). (These
    tests are about the recording; while serve loads its kernels in the background, a
    loaded machine's serve may fall behind real time for a few seconds.)"""
    from armocap import compiled

    port = free_port()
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
            str(rec),
            "--no-vmc",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert "pairing code:         123456" in "".join(proc.stdout.readline() for _ in range(3))
    while compiled.COMPILED and "fast kernels ready" not in (line := proc.stdout.readline()):
        assert line, "serve ended: " + proc.stderr.read()
    return proc, port


def test_kill_9_mid_recording_leaves_a_take_that_converts(take, tmp_path):
    rec = tmp_path / "rec"
    proc, port = start_serve(rec)
    try:
        first, frames = v1_messages(take)
        answer, ws = play(port, first, frames[:100], pace_s=1 / 60, close=False)
        time.sleep(0.1)  # what the server got 100 ms before it dies must be on disk
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
    finally:
        if proc.poll() is None:
            proc.kill()
    (path,) = rec.glob("*.take.jsonl")
    out = tmp_path / "out.bvh"
    r = subprocess.run(
        [sys.executable, "-m", "armocap", "convert", str(path), "-o", str(out)], capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr
    assert load(path).n_frames >= 100 - 6  # at most 100 ms (6 frames at 60 fps) lost


def test_stream_command_plays_a_take_file(take, tmp_path):
    path = tmp_path / "t.take.jsonl"
    from armocap.io.take_json import write_take_jsonl

    write_take_jsonl(take, path)
    with running_server(record=str(tmp_path / "rec")) as server:
        for protocol in ("armocap", "tyrax"):
            r = subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "armocap",
                    "stream",
                    str(path),
                    "--to",
                    f"127.0.0.1:{server.port}",
                    "--code",
                    CODE,
                    "--protocol",
                    protocol,
                    "--speed",
                    "8",
                ],
                capture_output=True,
                text=True,
                timeout=60,
            )
            assert r.returncode == 0, r.stderr
            assert f"sent {take.n_frames} frames" in r.stdout
            assert wait_for(lambda: not server.performers)
        r = subprocess.run(
            [
                sys.executable,
                "-m",
                "armocap",
                "stream",
                str(path),
                "--to",
                f"127.0.0.1:{server.port}",
                "--code",
                "999999",
            ],
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert r.returncode == 2 and "wrong pairing code" in r.stderr and "Traceback" not in r.stderr
    assert sorted(load(p).n_frames for p in (tmp_path / "rec").glob("*.jsonl")) == [take.n_frames] * 2


def test_calibrate_makes_the_current_pose_the_rest_pose(take):
    """The performer holds the pose of frame 90 from then on; after ``calibrate`` that
    pose is the rest pose: every joint below the root at zero rotation."""
    import copy

    from live_client import message

    held = copy.deepcopy(take)
    held.transforms[90:] = held.transforms[90]
    held.anchors[90:] = held.anchors[90]
    first, frames = v1_messages(held)
    before = None

    with running_server(vmc=[]) as server:
        answer, ws = play(server.port, first, frames[:90], close=False)
        ws.send(message({"t": "cmd", "cmd": "calibrate"}))
        for m in frames[90:95]:
            ws.send(m)
        assert wait_for(lambda: server.stats.frames == 95)
        pose = server.performers[0].pose
        angles = 2 * np.degrees(np.arccos(np.clip(np.abs(pose.raw_q[1:, 3]), 0, 1)))
        assert angles.max() < 1e-3
        ws.close()
    with running_server(vmc=[]) as server:  # without the command the pose is not the rest pose
        answer, ws = play(server.port, first, frames[:95], close=False)
        assert wait_for(lambda: server.stats.frames == 95)
        before = server.performers[0].pose
        ws.close()
    assert 2 * np.degrees(np.arccos(np.clip(np.abs(before.raw_q[1:, 3]), 0, 1))).max() > 10


def test_monitor_page_draws_and_updates(take, tmp_path):
    from browser import chromium_page

    long_take = regular_take(seconds=8.0)
    with running_server(vmc=[]) as server:
        first, frames = tyrax_messages(long_take)
        thread = threading.Thread(target=play, args=(server.port, first, frames), kwargs={"pace_s": 1 / 60})
        with chromium_page() as (page, errors):
            page.goto(f"http://127.0.0.1:{server.port}/")
            thread.start()
            page.wait_for_function("() => Number(document.getElementById('canvas').dataset.drawn) > 20", timeout=10000)
            first_count = int(page.inner_text("#frames"))
            page.wait_for_function(
                f"() => Number(document.getElementById('frames').textContent) > {first_count + 30}", timeout=10000
            )
            assert "streaming" in page.inner_text("#state")
            assert float(page.inner_text("#fps").split()[0]) > 30
            # the pairing QR code as the browser shows it, read by an independent decoder
            assert page.evaluate("() => document.getElementById('pairing').naturalWidth") > 0
            shot = tmp_path / "pairing.png"
            page.locator("#pairing").screenshot(path=str(shot))
        thread.join()
        want = pairing_uri(server.hosts(), server.port, CODE)
    assert errors == []
    if shutil.which("zbarimg"):
        out = subprocess.run(["zbarimg", "--raw", "-q", str(shot)], capture_output=True, text=True)
        assert out.stdout.strip() == want
        assert out.stdout.strip().endswith("code=" + CODE)


def test_pairing_qr_leaves_the_code_out_for_other_computers(take):
    """Anyone on the network can open the monitor page: only a page opened on the
    computer itself (from loopback, to a loopback name) gets the code in its QR code -
    not one of another site's name that a DNS trick points at 127.0.0.1."""
    from types import SimpleNamespace

    with running_server(vmc=[]) as server:

        def svg(remote, host=f"127.0.0.1:{server.port}"):
            request = SimpleNamespace(path="/pairing.svg", headers={"Host": host})
            return server.process_request(SimpleNamespace(remote_address=remote), request).body.decode()

        hosts = server.hosts()
        assert svg(("127.0.0.1", 50000)) == qr_svg(pairing_uri(hosts, server.port, CODE))
        assert svg(("::1", 50000, 0, 0), f"[::1]:{server.port}") == qr_svg(pairing_uri(hosts, server.port, CODE))
        assert svg(("127.0.0.1", 50000), f"localhost:{server.port}") == qr_svg(pairing_uri(hosts, server.port, CODE))
        assert svg(("192.168.1.7", 50000)) == qr_svg(pairing_uri(hosts, server.port, None))
        assert svg(("127.0.0.1", 50000), f"evil.example:{server.port}") == qr_svg(pairing_uri(hosts, server.port, None))
        assert pairing_uri(hosts, server.port, None) != pairing_uri(hosts, server.port, CODE)


def test_ctrl_c_closes_the_recording_and_prints_a_summary(take, tmp_path):
    rec = tmp_path / "rec"
    proc, port = start_serve(rec)
    try:
        first, frames = tyrax_messages(take)
        answer, ws = play(port, first, frames[:50], close=False)
        time.sleep(0.2)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=15)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0 and "Traceback" not in err
    summary = out.strip().splitlines()[-1]
    assert summary.startswith("served 50 frames") and "recorded 1 file(s)" in summary
    (path,) = rec.glob("*.take.jsonl")
    assert load(path).n_frames == 50 and path.read_bytes().endswith(b"\n")


@pytest.mark.parametrize("bundle", [True, False])
def test_vmc_datagrams_are_python_oscs_to_the_byte(bundle):
    """The sender writes each frame's float32 arguments into messages python-osc built
    once: the datagrams equal the ones python-osc's builders make for that frame."""
    from pythonosc.osc_bundle_builder import IMMEDIATELY, OscBundleBuilder
    from pythonosc.osc_message_builder import OscMessageBuilder

    from armocap.live.vmc import MAX_BUNDLE, VmcSender, to_unity
    from armocap.rigs import load_rig

    rig = load_rig("unity-humanoid").skeleton()
    sender = VmcSender(rig, [("127.0.0.1", 9)], bundle=bundle)
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.normal(size=(rig.n_joints, 4))
        q /= np.linalg.norm(q, axis=1, keepdims=True)
        root, t = rng.normal(size=3), float(rng.uniform(0, 1000))

        def message(address, *args):
            m = OscMessageBuilder(address)
            for a in args:
                m.add_arg(a, "s" if isinstance(a, str) else "i" if isinstance(a, int) else "f")
            return m.build()

        pos = rig.offsets.copy()
        pos[0] = root
        pos, uq = to_unity(pos, q)
        built = [message("/VMC/Ext/Root/Pos", "root", 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)]
        built += [
            message("/VMC/Ext/Bone/Pos", n, *map(float, pos[k]), *map(float, uq[k])) for k, n in enumerate(rig.names)
        ]
        built += [message("/VMC/Ext/T", t), message("/VMC/Ext/OK", 1, 3, 0)]
        want = [m.dgram for m in built]
        if bundle:
            want, group, size = [], OscBundleBuilder(IMMEDIATELY), 16
            for m in built:
                if size + 4 + m.size > MAX_BUNDLE:
                    want.append(group.build().dgram)
                    group, size = OscBundleBuilder(IMMEDIATELY), 16
                group.add_content(m)
                size += 4 + m.size
            want.append(group.build().dgram)
        assert sender.datagrams(q, root, t) == want
    sender.close()
