"""armocap's own live protocol, version 1 (docs/live-protocol.md), both ways.

The framing is tyrax-mocap's (``wire``). Messages:

- ``hello {t, proto: "armocap", version: 1, code, client, fps, joints[], parents[],
  device: {...}}``, trailer: J x 16 float32 neutral local transforms (column-major,
  neutralBodySkeleton3D.jointLocalTransforms) - the take header;
- ``frame {t, seq, ts, tracked, scale, state, reason, vision}``, fixed trailer of
  ``frame_size(J)`` bytes: the anchor (16 f32), the camera (16 f32, all zero when
  unknown), the camera's intrinsics (9 f32, column-major, all zero when unknown), J joint
  model transforms (16 f32 each, column-major), then J bytes of per-joint tracked flags
  (0 or 1) and zero padding to a multiple of 4; ``vision`` (optional) is the take
  format's per-frame ``vision`` object (docs/take-format.md), its garbage dropped and
  counted, never an error;
- ``cmd {cmd: calibrate | zero}``, ``bye {reason}``.
The server answers a hello with ``welcome {project, server, version}`` or ``deny {reason}``.
"""

from __future__ import annotations

import numpy as np

from ..choices import ARKIT_FPS
from ..clean.live_frame import LiveFrame, LiveHeader
from ..io.take_vision import for_writing, parse_vision, vision_object
from ..take import Take
from ..transforms import from_column_major, to_column_major
from .wire import MAX_NUMBER, ProtocolError, floats, number, pack, skeleton

PROTO = "armocap"
VERSION = 1
STATES = ("normal", "limited", "notAvailable")


def is_hello(message: dict) -> bool:
    return message.get("t") == "hello" and message.get("proto") == PROTO


def frame_size(n_joints: int) -> int:
    """Bytes of a frame's trailer for ``n_joints`` joints."""
    return 4 * (16 + 16 + 9 + 16 * n_joints) + -(-n_joints // 4) * 4


def decode_hello(message: dict, trailer: bytes) -> LiveHeader:
    """A v1 ``hello`` -> the take header (model space)."""
    if message.get("version") != VERSION:
        raise ProtocolError(f"hello: protocol version {message.get('version')!r} (this server speaks {VERSION})")
    names, parents = skeleton(message, "hello")
    n = len(names)
    neutral = floats(trailer, 16 * n, "hello").reshape(n, 16)
    fps = number(message, "fps", ARKIT_FPS)
    if not 0 < fps <= 1000:
        raise ProtocolError(f"hello: fps {fps} out of range")
    device = message["device"] if isinstance(message.get("device"), dict) else {}
    source = {
        "app": message.get("client", ""),
        "live_protocol": f"{PROTO}/{VERSION}",
        **{k: v for k, v in device.items() if isinstance(v, (str, int, float, bool))},
    }
    return LiveHeader(names, parents, from_column_major(neutral), fps, "model", source, "armocap")


def decode_frame(message: dict, trailer: bytes, header: LiveHeader) -> LiveFrame:
    """A v1 ``frame`` -> a frame; the trailer must be exactly ``frame_size(J)`` bytes."""
    n = len(header.names)
    if len(trailer) != frame_size(n):
        raise ProtocolError(f"frame: trailer of {len(trailer)} bytes, {frame_size(n)} expected for {n} joints")
    values = floats(trailer, 41 + 16 * n, "frame")
    flags = np.frombuffer(trailer, np.uint8, n, 4 * (41 + 16 * n))
    if (flags > 1).any():
        raise ProtocolError("frame: tracked flags must be 0 or 1")
    seq = message.get("seq")
    if isinstance(seq, bool) or not isinstance(seq, int) or not 0 <= seq <= MAX_NUMBER:
        raise ProtocolError(f"frame: 'seq' must be an integer from 0 to {MAX_NUMBER:.0f}")
    tracked = message.get("tracked", True)
    if not isinstance(tracked, bool):
        raise ProtocolError("frame: 'tracked' must be true or false")
    camera = from_column_major(values[16:32])
    extras: dict = {}
    if values[32:41].any():  # all zero: unknown
        extras["intrinsics"] = values[32:41].tolist()
    for key in ("state", "reason"):
        if isinstance(message.get(key), str):
            extras[key] = message[key][:64]
    t = number(message, "ts")
    vision = None
    if message.get("vision") is not None:
        vision = parse_vision([message["vision"]], np.array([t]))
    return LiveFrame(
        t,
        from_column_major(values[:16]),
        from_column_major(values[41:].reshape(n, 16)),
        tracked,
        flags.astype(bool),
        number(message, "scale", 1.0),
        seq,
        camera if camera.any() else None,
        extras,
        vision,
    )


def encode_hello(take: Take, code: str, client: str = "armocap stream") -> bytes:
    """The take's header as a v1 ``hello``."""
    device = {k: v for k, v in take.source.items() if isinstance(v, (str, int, float, bool))}
    return pack(
        {
            "t": "hello",
            "proto": PROTO,
            "version": VERSION,
            "code": code,
            "client": client,
            "fps": take.fps,
            "joints": list(take.names),
            "parents": [int(p) for p in take.parents],
            "device": device,
        },
        to_column_major(take.neutral_local).astype("<f4").tobytes(),
    )


def encode_frames(take: Take, camera: np.ndarray | None = None):
    """One v1 ``frame`` message per frame of the take, as bytes; ``camera`` (F, 4, 4)
    the phone's world transform per frame (default: all zero, unknown; intrinsics are
    sent as unknown too); the take's Vision observations as each frame's ``vision``."""
    n = take.n_joints
    model = to_column_major(take.model_transforms()).astype("<f4")
    anchors = to_column_major(take.anchors).astype("<f4")
    cams = np.zeros((take.n_frames, 16), "<f4") if camera is None else to_column_major(camera).astype("<f4")
    intrinsics = np.zeros(9, "<f4")
    jt = np.ones((take.n_frames, n), bool) if take.joint_tracked is None else take.joint_tracked
    pad = bytes(frame_size(n) - 4 * (41 + 16 * n) - n)
    vision = None if take.vision is None else for_writing(take.vision)
    for k in range(take.n_frames):
        obs = None if vision is None else vision_object(vision, k)
        trailer = (
            anchors[k].tobytes()
            + cams[k].tobytes()
            + intrinsics.tobytes()
            + model[k].tobytes()
            + jt[k].astype(np.uint8).tobytes()
            + pad
        )
        yield pack(
            {
                "t": "frame",
                "seq": k,
                "ts": float(take.times[k]),
                "tracked": bool(take.tracked[k]),
                "scale": float(take.scale[k]),
                "state": "normal",
                **({} if obs is None else {"vision": obs}),
            },
            trailer,
        )
