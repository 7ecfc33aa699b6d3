"""tyrax-mocap's live protocol (its PROTOCOL.md, doctorspider42/tyrax-mocap), both ways.

- ``hello {t, proto: 1, code, name, model, client, body: true}``;
- ``bodyrest {joints[], parents[]}``, trailer: J x 3 float32 neutral local positions,
  then J x 4 float32 neutral local quaternions (x, y, z, w);
- ``body {ts, h: [3], r: [4], cq, fa, ia, hl, hr}``, trailer: J x 4 float32 local
  quaternions; ``h``, ``r`` the anchor's position and rotation (``r`` absent in older
  versions: the identity); the Vision keys are kept as they came;
- ``cmd {cmd: calibrate | zero}``, ``bye {reason}``.
The wire carries no local translations: a joint's local translation is its neutral one.
"""

from __future__ import annotations

import numpy as np

from ..take import Take
from ..transforms import compose, quat_from_matrix, quat_to_matrix
from .messages import LiveFrame, LiveHeader
from .wire import ProtocolError, floats, number, pack, skeleton, vector

VISION_KEYS = ("cq", "fa", "ia", "hl", "hr")


def is_hello(message: dict) -> bool:
    return message.get("t") == "hello" and message.get("proto") == 1


def decode_bodyrest(message: dict, trailer: bytes) -> LiveHeader:
    """A ``bodyrest`` message -> the header (local space, fps unknown: 60)."""
    names, parents = skeleton(message, "bodyrest")
    n = len(names)
    rest = floats(trailer, 7 * n, "bodyrest")
    pos, quat = rest[: 3 * n].reshape(n, 3), rest[3 * n :].reshape(n, 4)
    norm = np.linalg.norm(quat, axis=-1, keepdims=True)
    if (np.abs(norm - 1) > 1e-3).any():
        raise ProtocolError("bodyrest: the rest pose needs finite positions and unit quaternions")
    neutral = compose(quat_to_matrix(quat / norm), pos)
    return LiveHeader(names, parents, neutral, 60.0, "local", protocol="tyrax")


def decode_body(message: dict, trailer: bytes, header: LiveHeader) -> LiveFrame:
    """A ``body`` message -> a frame (local transforms: the received rotations at the
    neutral local translations)."""
    n = len(header.names)
    quat = floats(trailer, 4 * n, "body").reshape(n, 4)
    norm = np.linalg.norm(quat, axis=-1, keepdims=True)
    if (np.abs(norm - 1) > 1e-3).any():
        raise ProtocolError("body: the trailer must hold unit quaternions")
    anchor_q = vector(message, "r", 4, [0.0, 0.0, 0.0, 1.0])
    if abs(np.linalg.norm(anchor_q) - 1) > 1e-3:
        raise ProtocolError("body: 'r' must be a unit quaternion")
    anchor = compose(quat_to_matrix(anchor_q / np.linalg.norm(anchor_q)), vector(message, "h", 3, [0.0, 0.0, 0.0]))
    local = compose(quat_to_matrix(quat / norm), header.neutral_local[:, :3, 3])
    extras = {k: message[k] for k in VISION_KEYS if k in message}
    return LiveFrame(number(message, "ts"), anchor, local, extras={"vision": extras} if extras else {})


def encode_hello(code: str, name: str = "armocap stream", model: str = "", client: str = "armocap") -> bytes:
    return pack({"t": "hello", "proto": 1, "code": code, "name": name, "model": model, "client": client, "body": True})


def encode_bodyrest(take: Take) -> bytes:
    """The take's skeleton and neutral pose as a ``bodyrest`` message."""
    rest = np.concatenate(
        [take.neutral_local[:, :3, 3].ravel(), quat_from_matrix(take.neutral_local[:, :3, :3]).ravel()]
    )
    return pack(
        {"t": "bodyrest", "joints": list(take.names), "parents": [int(p) for p in take.parents]},
        rest.astype("<f4").tobytes(),
    )


def encode_bodies(take: Take):
    """One ``body`` message per frame of the take, as bytes (the phone's rotations:
    local quaternions, the anchor's position and rotation)."""
    local = take.local_transforms()
    quats = quat_from_matrix(local[..., :3, :3]).astype("<f4")
    anchor_q = quat_from_matrix(take.anchors[:, :3, :3])
    t0 = take.times[0]
    for k in range(take.n_frames):
        yield pack(
            {
                "t": "body",
                "ts": float(take.times[k] - t0),
                "h": take.anchors[k, :3, 3].tolist(),
                "r": anchor_q[k].tolist(),
            },
            quats[k].tobytes(),
        )
