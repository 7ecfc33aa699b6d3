"""The live link's speed: processing per frame, receive-to-VMC latency and CPU use.

    python bench/bench_live.py [--minutes 10] [--protocol armocap|tyrax]
    python bench/bench_live.py --startup     # serve's start on an empty numba cache


1. Processing: the live pipeline (conversion of a 91-joint frame, live cleaning, the
   unity-humanoid rig) timed frame by frame in this process, for delay 0 and 4.
2. End to end: ``armocap serve`` in its own process on 127.0.0.1, a phone stand-in
   here streaming at 60 frames/s for ``--minutes``, a python-osc VMC receiver here; the
   server's own receive -> VMC-sent latency percentiles (/status.json), frames received
   by the VMC receiver, and the server's CPU use (from /proc) over the run.
3. With ``--startup`` instead: ``armocap serve`` started on an empty numba cache (a
   fresh install: NUMBA_CACHE_DIR a new temporary folder): seconds to its banner, and to
   its kernels ready in the background; then the numpy path's and the compiled path's
   processing per frame, in this process.
Numbers are printed, never asserted.
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import subprocess
import sys
import time
import urllib.request

import numpy as np

from armocap import sample_take
from armocap.clean.live import live_params
from armocap.clean.live_preset import LivePipeline, frame_of, header_of

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))
from live_client import CODE, VmcReceiver, read, tyrax_messages, v1_messages  # noqa: E402


def processing(take, delay: int) -> np.ndarray:
    pipe = LivePipeline(header_of(take), params=live_params("live", delay), rig="unity-humanoid", joints="body")
    frames = [frame_of(take, k) for k in range(take.n_frames)]
    times = []
    for f in frames:
        t0 = time.perf_counter()
        pipe.step(f)
        times.append(time.perf_counter() - t0)
    return np.array(times[10:]) * 1e3


def armocap_compiled() -> bool:
    import armocap.compiled

    return armocap.compiled.COMPILED


def cpu_seconds(pid: int) -> float:
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def startup() -> None:
    """Seconds from starting serve to its banner and to its kernels ready, on an empty cache."""
    import tempfile

    env = dict(os.environ, NUMBA_CACHE_DIR=tempfile.mkdtemp(prefix="armocap-numba-"))
    cmd = [sys.executable, "-m", "armocap", "serve", "--port", "0", "--bind", "127.0.0.1", "--code", CODE, "--no-vmc"]
    t0 = time.perf_counter()
    server = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True, env=env)
    assert server.stdout is not None
    for line in server.stdout:
        if "Ctrl-C stops" in line:
            print(f"serve on an empty numba cache: banner after {time.perf_counter() - t0:.2f} s")
        if "fast kernels ready" in line:
            print(f"  kernels ready after {time.perf_counter() - t0:.1f} s ({line.strip()})")
            break
    server.terminate()
    server.wait(10)
    import armocap.compiled

    take = sample_take(seconds=8.0)
    armocap.compiled._COMPILER = -1  # no thread has this id: every kernel takes its numpy path, as while compiling
    ms = processing(take, 0)
    armocap.compiled._COMPILER = None
    print(f"processing per frame while compiling (numpy path): p50 {np.percentile(ms, 50):.3f} ms")
    processing(take, 0)
    ms = processing(take, 0)
    print(f"processing per frame compiled: p50 {np.percentile(ms, 50):.3f} ms")


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--protocol", choices=["armocap", "tyrax"], default="armocap")
    ap.add_argument("--startup", action="store_true", help="serve's start on an empty numba cache instead")
    args = ap.parse_args()
    if args.startup:
        startup()
        return 0
    take = sample_take(seconds=8.0)
    print(f"take: {take.n_joints} joints at {take.fps:g} fps")
    processing(take, 0)  # once untimed: loads the compiled kernels, as `armocap serve` does before its banner
    for delay in (0, 4):
        ms = processing(take, delay)
        print(
            f"processing per frame, delay {delay}: p50 {np.percentile(ms, 50):.3f} ms,"
            f" p99 {np.percentile(ms, 99):.3f} ms"
        )

    vmc = VmcReceiver()
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    server = subprocess.Popen(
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
            "--vmc",
            f"127.0.0.1:{vmc.port}",
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    assert server.stdout is not None
    for line in server.stdout:  # timed once the kernels are ready (serve compiles them after its banner)
        if "fast kernels ready" in line or "Ctrl-C stops" in line and not armocap_compiled():
            break
    first, frames = (v1_messages if args.protocol == "armocap" else tyrax_messages)(take)
    period = take.n_frames / take.fps
    from websockets.sync.client import connect

    n_total = int(args.minutes * 60 * take.fps)
    cpu0, t_start = cpu_seconds(server.pid), time.perf_counter()
    with connect(f"ws://127.0.0.1:{port}/") as ws:
        ws.send(first[0])
        assert read(ws.recv(timeout=5))["t"] == "welcome"
        for m in first[1:]:
            ws.send(m)
        for i in range(n_total):
            due = t_start + i / take.fps
            while (wait := due - time.perf_counter()) > 0:
                time.sleep(wait)
            loop, k = divmod(i, take.n_frames)
            m = frames[k]
            if loop:  # times keep increasing over the loops
                import struct

                n_json, n_bin = struct.unpack_from("<II", m)
                msg = json.loads(m[8 : 8 + n_json])
                msg["ts"] += loop * period
                if "seq" in msg:
                    msg["seq"] = i
                body = json.dumps(msg).encode()
                m = struct.pack("<II", len(body), n_bin) + body + m[8 + n_json :]
            ws.send(m)
        time.sleep(0.5)
        wall = time.perf_counter() - t_start
        cpu = cpu_seconds(server.pid) - cpu0
        status = json.load(urllib.request.urlopen(f"http://127.0.0.1:{port}/status.json", timeout=5))
    server.terminate()
    server.wait(10)
    vmc.close()
    print(f"\nend to end over {wall:.0f} s at {take.fps:g} frames/s ({args.protocol} protocol):")
    print(f"  frames sent {n_total}, received by the server {status['frames']}, VMC frames received {len(vmc.frames)}")
    print(f"  receive -> VMC sent: p50 {status['latency_ms_p50']:.3f} ms, p99 {status['latency_ms_p99']:.3f} ms")
    print(f"  pose age (frame received -> its pose sent): p50 {status['pose_age_ms_p50']:.3f} ms")
    print(
        f"  processing p99 {status['process_ms_p99']:.3f} ms; malformed {status['malformed']},"
        f" dropped {status['dropped']}"
    )
    print(f"  server CPU: {cpu:.1f} s over {wall:.0f} s = {100 * cpu / wall:.0f} % of one core")
    return 0


if __name__ == "__main__":
    sys.exit(main())
