"""A phone for the live tests, written from the protocols' text (tyrax-mocap's
PROTOCOL.md and docs/live-protocol.md), not from armocap's own encoders; a VMC receiver
on python-osc; and a server running in a thread. Loopback (127.0.0.1) only."""

from __future__ import annotations

import asyncio
import contextlib
import json
import socket
import struct
import threading

import numpy as np
from pythonosc.dispatcher import Dispatcher
from pythonosc.osc_server import BlockingOSCUDPServer
from scipy.spatial.transform import Rotation

CODE = "123456"


def message(obj: dict, trailer: bytes = b"") -> bytes:
    body = json.dumps(obj).encode()
    return struct.pack("<II", len(body), len(trailer)) + body + trailer


def read(data: bytes) -> dict:
    n_json, _ = struct.unpack_from("<II", data)
    return json.loads(data[8 : 8 + n_json])


def col_major(m: np.ndarray) -> np.ndarray:
    """(..., 4, 4) row-major -> (..., 16) column-major (simd_float4x4's memory order)."""
    return np.swapaxes(m, -1, -2).reshape(m.shape[:-2] + (16,))


def tyrax_messages(take, code=CODE, vision=None):
    """hello, bodyrest, then one body per frame (local quaternions of each joint);
    ``vision`` (F,) dicts of Vision keys (cq, fa, ia, hl, hr) replacing the default ones."""
    local = take.local_transforms()
    rest = take.neutral_local
    rest_q = Rotation.from_matrix(rest[:, :3, :3]).as_quat()
    hello = message(
        {
            "t": "hello",
            "proto": 1,
            "code": code,
            "name": "test phone",
            "model": "iPhone",
            "client": "test",
            "body": True,
        }
    )
    bodyrest = message(
        {"t": "bodyrest", "joints": take.names, "parents": [int(p) for p in take.parents]},
        np.concatenate([rest[:, :3, 3].ravel(), rest_q.ravel()]).astype("<f4").tobytes(),
    )
    frames = []
    for k in range(take.n_frames):
        q = Rotation.from_matrix(local[k, :, :3, :3]).as_quat().astype("<f4")
        anchor_q = Rotation.from_matrix(take.anchors[k, :3, :3]).as_quat()
        keys = {"cq": [0, 0, 0, 1], "ia": 0.75} if vision is None else vision[k]
        frames.append(
            message(
                {
                    "t": "body",
                    "ts": float(take.times[k]),
                    "h": take.anchors[k, :3, 3].tolist(),
                    "r": anchor_q.tolist(),
                    **keys,
                },
                q.tobytes(),
            )
        )
    return [hello, bodyrest], frames


def v1_messages(take, code=CODE, camera=None, vision=None):
    """armocap v1: hello with the skeleton, then fixed-size frames; ``vision`` (F,) the
    frames' ``vision`` objects (None: none)."""
    n = take.n_joints
    hello = message(
        {
            "t": "hello",
            "proto": "armocap",
            "version": 1,
            "code": code,
            "client": "test",
            "fps": take.fps,
            "joints": take.names,
            "parents": [int(p) for p in take.parents],
            "device": {"model": "test"},
        },
        col_major(take.neutral_local).astype("<f4").tobytes(),
    )
    model = take.model_transforms()
    frames = []
    pad = (-n) % 4
    for k in range(take.n_frames):
        cam = np.zeros(16) if camera is None else col_major(camera[k])
        trailer = (
            col_major(take.anchors[k]).astype("<f4").tobytes()
            + cam.astype("<f4").tobytes()
            + np.zeros(9, "<f4").tobytes()
            + col_major(model[k]).astype("<f4").tobytes()
            + np.ones(n, np.uint8).tobytes()
            + bytes(pad)
        )
        extra = {} if vision is None or vision[k] is None else {"vision": vision[k]}
        frames.append(
            message(
                {
                    "t": "frame",
                    "seq": k,
                    "ts": float(take.times[k]),
                    "tracked": bool(take.tracked[k]),
                    "scale": 1.0,
                    **extra,
                },
                trailer,
            )
        )
    return [hello], frames


class VmcReceiver:
    """Collects VMC frames: each /VMC/Ext/T closes the bones received since the last."""

    def __init__(self):
        self.frames: list[dict] = []
        self.current: dict = {}
        self.root = []
        self.types_ok = True
        d = Dispatcher()
        d.map("/VMC/Ext/Bone/Pos", self._bone)
        d.map("/VMC/Ext/Root/Pos", lambda addr, *a: self.root.append(a))
        d.map("/VMC/Ext/T", self._t)
        self.server = BlockingOSCUDPServer(("127.0.0.1", 0), d)
        # a big receive buffer: UDP drops what a busy test machine does not read in time
        self.server.socket.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 8 << 20)
        self.port = self.server.server_address[1]
        self.thread = threading.Thread(target=self.server.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True)
        self.thread.start()

    def _bone(self, addr, name, *values):
        self.types_ok &= len(values) == 7 and all(isinstance(v, float) for v in values)
        self.current[name] = np.array(values)

    def _t(self, addr, t):
        self.frames.append({"t": t, "bones": self.current})
        self.current = {}

    def close(self):
        self.server.shutdown()
        self.server.server_close()


@contextlib.contextmanager
def running_server(**options):
    """A LiveServer on 127.0.0.1 (an ephemeral port) in a thread of its own."""
    from armocap.live.server import LiveServer, ServeOptions

    server = LiveServer(ServeOptions(port=0, bind="127.0.0.1", code=CODE, **options))
    ready = threading.Event()
    box = {}

    def run():
        async def main():
            loop = asyncio.get_running_loop()
            box["loop"], box["stop"] = loop, loop.create_future()
            await server.run(box["stop"], ready=lambda s: ready.set())

        asyncio.run(main())

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    assert ready.wait(10), "the server did not start"
    try:
        yield server
    finally:
        box["loop"].call_soon_threadsafe(lambda: box["stop"].done() or box["stop"].set_result(None))
        thread.join(10)
