"""The live link under fuzzed messages, end to end: a phone on 127.0.0.1 pairs with a
real ``armocap serve`` (in this process, its own thread) and sends good frames with
fuzzed messages between them (fuzz/live_messages.py: every kind that once ended a
connection, and random mutations of good messages); the connection must survive them
all, the server must meet no error of its own, and the good frames must arrive.

    python fuzz/live_smoke.py --messages 100000      # the documented smoke (docs/live.md)
    python fuzz/live_smoke.py --messages 2000 --protocol tyrax

Exit status 1 when a check fails. tests/test_live_safety.py runs a short one.
"""

from __future__ import annotations

import argparse
import random
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent / "tests"))


# the good frames' times, seconds (as an iPhone's uptime could be)
BASE_S = 1e5
LAST_S = 1e7


def smoke(messages: int, protocol: str = "armocap", seed: int = 0, every: int = 10, record: str | None = None) -> dict:
    """Send ``messages`` fuzzed messages, a good frame after every ``every``, then one
    last good frame; returns the figures (and ``ok``: the checks passed)."""
    import numpy as np
    from live_messages import mutate_one, tyrax_bad, v1_bad
    from websockets.sync.client import connect

    from armocap import sample_take
    from live_client import read, running_server, tyrax_messages, v1_messages

    take = sample_take(seconds=2.0)
    first, frames = (v1_messages if protocol == "armocap" else tyrax_messages)(take)
    bad = v1_bad(frames[1], take.n_joints) if protocol == "armocap" else tyrax_bad(frames[1])
    rng = random.Random(seed)
    period = float(np.diff(take.times).mean())
    t0 = time.perf_counter()
    with (
        running_server(vmc=[], record=record) as server,
        connect(f"ws://127.0.0.1:{server.port}/", open_timeout=5, close_timeout=2, max_size=2**20) as ws,
    ):
        for m in first:
            ws.send(m)
        assert read(ws.recv(timeout=5))["t"] == "welcome"
        good = 0
        for k in range(messages):
            t = BASE_S + good * period
            if k % every == 0:  # a good frame, later than any a fuzzed message could have set
                ws.send(_retimed(frames[good % len(frames)], t, good))
                good += 1
            if rng.random() < 0.2:  # one of the kinds that once ended a connection
                kind = rng.choice(["malformed", "degenerate"] if bad["degenerate"] else ["malformed"])
                m = rng.choice(bad[kind])
                ws.send(_retimed(m, t + period / 2, good) if kind == "degenerate" else m)
            else:  # a good frame in the slot before the next, mutated
                m = mutate_one(_retimed(frames[rng.randrange(len(frames))], t + period / 2, good), rng)
                ws.send(_in_slot(m, t + period / 2, t + 0.9 * period))
        ws.send(_retimed(frames[-1], LAST_S, good))
        end = time.time() + 120
        while time.time() < end and server.performers and server.performers[0].last_t != LAST_S:
            time.sleep(0.02)
        s = server.stats
        alive = bool(server.performers) and server.performers[0].last_t == LAST_S
        figures = {
            "messages": messages,
            "good frames": good + 1,
            "frames served": s.frames,
            "malformed": s.malformed,
            "degenerate": s.degenerate,
            "out of order": s.out_of_order,
            "errors": s.errors,
            "seconds": round(time.perf_counter() - t0, 1),
            "connection survived": alive,
        }
    figures["ok"] = alive and s.errors == 0 and s.frames >= good + 1
    return figures


def _in_slot(message: bytes, ts: float, latest: float) -> bytes:
    """A mutated message whose time still parses beyond ``latest`` gets ``ts`` back: a
    frame from the future would put every later good frame out of order."""
    import json
    import struct

    try:
        n_json, _ = struct.unpack_from("<II", message)
        header = json.loads(message[8 : 8 + n_json])
        ts_now = header["ts"]
        late = isinstance(ts_now, (int, float)) and not isinstance(ts_now, bool) and ts_now > latest
    except (ValueError, KeyError, TypeError, struct.error, RecursionError):
        return message
    return _retimed(message, ts, header.get("seq", 0)) if late else message


def _retimed(message: bytes, ts: float, seq: int) -> bytes:
    """A good frame message with another time (and sequence number, for v1)."""
    import json
    import struct

    from live_messages import frame

    n_json, _ = struct.unpack_from("<II", message)
    header = json.loads(message[8 : 8 + n_json])
    header["ts"] = ts
    if "seq" in header:
        header["seq"] = seq
    return frame(header, message[8 + n_json :])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--messages", type=int, default=100_000)
    ap.add_argument("--protocol", choices=("armocap", "tyrax"), default="armocap")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    figures = smoke(a.messages, a.protocol, a.seed)
    for key, value in figures.items():
        print(f"{key:<20} {value}")
    return 0 if figures["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
