"""Euler angles at the BVH boundary: continuous sequences from quaternions and back.

Orders are written as BVH channel letters, e.g. "ZXY" for the channels
``Zrotation Xrotation Yrotation``: intrinsic rotations, R = Rz @ Rx @ Ry, which is
scipy's upper-case (intrinsic) convention. Angles are in degrees.
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy.spatial.transform import Rotation

ROTATION_ORDERS = ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")
_CHUNK = 2048  # frames per chunk


def euler_to_quats(angles_deg: np.ndarray, order: str) -> np.ndarray:
    """(..., 3) angles in degrees, in channel order -> (..., 4) quats (x, y, z, w)."""
    shape = angles_deg.shape[:-1]
    rot = Rotation.from_euler(order.upper(), angles_deg.reshape(-1, 3), degrees=True)
    return rot.as_quat().reshape(shape + (4,))


def quats_to_euler(quats: np.ndarray, order: str) -> np.ndarray:
    """(F, J, 4) quats -> (F, J, 3) degrees in channel order, continuous over frames.

    Each rotation has two Tait-Bryan triples, (a, b, c) and (a+180, 180-b, c+180),
    each up to 360-degree turns. Frame by frame we keep the triple closest to the
    previous frame's, then unwrap, so curves have neither wraps nor branch flips.
    The choice is made for all frames at once: whether a frame's principal triple
    or its twin is closer to the previous principal triple toggles a parity, and the
    running parity (a cumulative sum) picks the branch.
    """
    order = order.upper()
    if order not in ROTATION_ORDERS:
        raise ValueError(f"rotation order must be one of {', '.join(ROTATION_ORDERS)}, not {order!r}")
    n_frames, n_joints = quats.shape[:2]
    out = np.empty((n_frames, n_joints, 3))
    prev_principal = prev_out = None
    parity = np.zeros(n_joints, bool)
    for f0 in range(0, n_frames, _CHUNK):  # chunks keep temporaries in cache
        chunk = quats[f0 : f0 + _CHUNK]
        n = len(chunk)
        with warnings.catch_warnings():  # gimbal lock: scipy warns and sets the third angle to 0
            warnings.simplefilter("ignore", UserWarning)
            principal = Rotation.from_quat(chunk.reshape(-1, 4)).as_euler(order).reshape(n, n_joints, 3)
        twin = _twin(principal)
        before = np.concatenate([prev_principal[None], principal[:-1]]) if prev_principal is not None else principal[:-1]
        after, after_twin = (principal, twin) if prev_principal is not None else (principal[1:], twin[1:])
        toggles = _wrapped_distance(before, after_twin) < _wrapped_distance(before, after)
        flips = np.cumsum(toggles, axis=0) % 2 == 1
        if prev_principal is None:
            flips = np.concatenate([np.zeros((1, n_joints), bool), flips])
        flips ^= parity[None]
        chosen = np.where(flips[..., None], twin, principal)
        if prev_out is not None:
            chosen = np.unwrap(np.concatenate([prev_out[None], chosen]), axis=0)[1:]
        else:
            chosen = np.unwrap(chosen, axis=0)
        out[f0 : f0 + n] = chosen
        prev_principal, prev_out, parity = principal[-1], chosen[-1], flips[-1]
    return np.degrees(out)


def _twin(angles: np.ndarray) -> np.ndarray:
    """The other Tait-Bryan triple of the same rotation (radians)."""
    twin = np.empty_like(angles)
    twin[..., 0] = angles[..., 0] + np.pi
    twin[..., 1] = np.pi - angles[..., 1]
    twin[..., 2] = angles[..., 2] + np.pi
    return twin


def _wrapped_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Sum over the 3 angles of the absolute difference modulo 2*pi (radians)."""
    d = np.abs((b - a + np.pi) % (2 * np.pi) - np.pi)
    return d.sum(axis=-1)
