"""tyrax-mocap's live protocol (its PROTOCOL.md, doctorspider42/tyrax-mocap), both ways.

- ``hello {t, proto: 1, code, name, model, client, body: true}``;
- ``bodyrest {joints[], parents[]}``, trailer: J x 3 float32 neutral local positions,
  then J x 4 float32 neutral local quaternions (x, y, z, w);
- ``body {ts, h: [3], r: [4], cq, fa, ia, hl, hr}``, trailer: J x 4 float32 local
  quaternions; ``h``, ``r`` the anchor's position and rotation (``r`` absent in older
  versions: the identity); the Vision keys become the frame's ``vision`` row
  (``vision_of``), their garbage dropped and counted, never an error;
- ``cmd {cmd: calibrate | zero}``, ``bye {reason}``.
The wire carries no local translations: a joint's local translation is its neutral one.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..choices import ARKIT_FPS
from ..clean.live_frame import LiveFrame, LiveHeader
from ..io.take_vision import BAD_CAMERA, BAD_IMAGE, FACE_TYPES, HAND_SHAPE, are_numbers, count_dropped, is_number
from ..take import Take
from ..transforms import compose, quat_from_matrix, quat_to_matrix
from ..vision import HAND_POINTS, N_HAND_POINTS, TYRAX_HAND_POINTS, VisionObservations, drop_garbage
from .wire import ProtocolError, floats, number, pack, skeleton, vector

VISION_KEYS = ("cq", "fa", "ia", "hl", "hr")
# ``ia`` given as one number (width / height) leaves the pixel size unknown: the image is
# then taken to be this many pixels high (ARKit's usual 1920 x 1440 capturedImage). Only
# the ratio to the intrinsics matters, and tyrax sends none: a solver assumes them too.
GUESSED_IMAGE_HEIGHT = 1440.0
_SLOTS = [HAND_POINTS.index(p) for p in TYRAX_HAND_POINTS]
_UNSURE = -1.0  # a point tyrax was not sure of comes as (-1, -1)


def vision_of(message: dict, t: float, camera_position: np.ndarray | None = None) -> VisionObservations | None:
    """A ``body`` message's Vision keys -> one row of observations, or None when it has
    none (``cq`` alone is no observation). Garbage is dropped and counted in the row's
    ``dropped``, never an error.

    Args:
        message: the ``body`` JSON.
        t: the frame's ``ts`` (seconds): tyrax sends no time of its own for the image.
        camera_position: (3,) metres, the camera's position in ARKit's world when known;
            tyrax sends the camera's rotation only (``cq``), so without it the camera is
            taken at the world's origin, where armocap assumes a tripod phone.

    The row: orientation ``up`` (tyrax hands Vision its buffer as it lies); image size
    ``ia`` ([W, H] pixels, or one number W / H: see GUESSED_IMAGE_HEIGHT); ``hl``, ``hr``
    (a confidence, then five (x, y): TYRAX_HAND_POINTS) into hand slots 0 and 1 in that
    order - image order, never the performer's left and right - the five points in
    their HAND_POINTS places, the others missing, (-1, -1) missing, chirality unknown;
    ``fa`` (yaw, pitch, roll, radians) as the face's angles, no box, confidence 1 (tyrax
    sends none); all three zero: no face (tyrax sends a missing angle as 0); ``cq``
    (x, y, z, w) the camera's rotation in ARKit's world.

    >>> row = vision_of({"ia": [1920, 1440], "hl": [0.8, 0.5, 0.5] + [-1, -1] * 4, "fa": [0.1, 0.0, 0.0]}, 2.0)
    >>> row.hand_present().tolist(), row.face_angles.tolist(), row.hands[0, 0, 0].tolist()
    ([[True, False]], [[0.0, 0.1, 0.0]], [0.5, 0.5])
    """
    if not any(k in message for k in ("fa", "ia", "hl", "hr")):
        return None
    obs = VisionObservations.empty(1)
    obs.present[0], obs.time[0] = True, t
    ia: Any = message.get("ia")
    if are_numbers(ia, 2):
        obs.image_size[0] = ia
    elif is_number(ia) and ia > 0:
        obs.image_size[0] = (GUESSED_IMAGE_HEIGHT * ia, GUESSED_IMAGE_HEIGHT)
    else:
        count_dropped(obs, BAD_IMAGE)
        obs.present[0] = False
        return obs
    for slot, key in enumerate(("hl", "hr")):
        hand = message.get(key)
        if hand is None or hand == []:
            continue
        if not are_numbers(hand, 1 + 2 * len(TYRAX_HAND_POINTS)):
            count_dropped(obs, HAND_SHAPE)
            continue
        pts = np.array(hand[1:], float).reshape(-1, 2)
        sure = ~(pts == _UNSURE).all(axis=1)
        obs.hands[0, slot, np.array(_SLOTS)[sure]] = pts[sure]
        obs.hand_confidence[0, slot, np.array(_SLOTS)[sure]] = hand[0]
    fa = message.get("fa")
    if fa is not None:
        if not are_numbers(fa, 3):
            count_dropped(obs, FACE_TYPES)
        elif any(fa):
            yaw, pitch, roll = fa
            obs.face_angles[0] = (roll, yaw, pitch)
            obs.face_confidence[0] = 1.0
    cq = message.get("cq")
    if cq is not None:
        q = np.array(cq, float) if are_numbers(cq, 4) else np.full(4, np.nan)
        norm = np.linalg.norm(q)
        if not abs(norm - 1) <= 1e-3:
            count_dropped(obs, BAD_CAMERA)
        else:
            position = np.zeros(3) if camera_position is None else camera_position
            obs.camera[0] = compose(quat_to_matrix(q / norm), position)
    return drop_garbage(obs)


assert len(_SLOTS) == len(TYRAX_HAND_POINTS) <= N_HAND_POINTS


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
    return LiveHeader(names, parents, neutral, ARKIT_FPS, "local", protocol="tyrax")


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
    t = number(message, "ts")
    return LiveFrame(t, anchor, local, vision=vision_of(message, t))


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
