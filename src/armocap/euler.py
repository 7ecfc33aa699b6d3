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
    """(F, J, 4) quats -> (F, J, 3) degrees in channel order, continuous over frames
    (see ``euler_chunks``)."""
    out = np.empty(quats.shape[:2] + (3,))
    for f0, angles in euler_chunks(quats, order):
        out[f0 : f0 + len(angles)] = angles
    return out


def euler_chunks(quats: np.ndarray, order: str, chunk: int = _CHUNK):
    """Yield (first frame, (n, J, 3) degrees) for consecutive chunks of (F, J, 4) quats:
    Euler angles in channel order, continuous over frames and across chunks.

    Each rotation has two Tait-Bryan triples, (a, b, c) and its twin
    (a + pi, pi - b, c + pi), each up to whole turns. Frame by frame we keep the
    triple closest to the previous frame's (summed wrapped differences), then unwrap,
    so curves have neither 360-degree wraps nor flips between the two triples.

    The choice needs no loop: with scipy's principal triples (|b| <= pi/2), and
    wa, wc the wrapped differences of a and c between two frames, the twin is
    closer exactly when wa + wc + max(|b_prev|, |b|) > 3 pi / 2 (the twin's
    distance is 3 pi - wa - wc - |b + b_prev|, the principal's wa + wc + |b - b_prev|).
    Each such toggle flips a parity; its running sum picks the branch.
    """
    order = order.upper()
    if order not in ROTATION_ORDERS:
        raise ValueError(f"rotation order must be one of {', '.join(ROTATION_ORDERS)}, not {order!r}")
    n_frames, n_joints = quats.shape[:2]
    prev_principal = prev_out = None
    parity = np.zeros(n_joints, bool)
    for f0 in range(0, n_frames, chunk):  # chunks keep temporaries in cache
        part = quats[f0 : f0 + chunk]
        n = len(part)
        with warnings.catch_warnings():  # gimbal lock: scipy warns and sets the third angle to 0
            warnings.simplefilter("ignore", UserWarning)
            principal = Rotation.from_quat(part.reshape(-1, 4)).as_euler(order).reshape(n, n_joints, 3)
        ext = principal if prev_principal is None else np.concatenate([prev_principal[None], principal])
        step = np.abs(np.remainder(np.diff(ext[..., ::2], axis=0) + np.pi, 2 * np.pi) - np.pi)
        b_abs = np.abs(ext[..., 1])
        toggles = step.sum(axis=-1) + np.maximum(b_abs[1:], b_abs[:-1]) > 1.5 * np.pi
        flips = np.cumsum(toggles, axis=0) % 2 == 1
        if prev_principal is None:
            flips = np.concatenate([np.zeros((1, n_joints), bool), flips])
        flips ^= parity[None]
        chosen = principal.copy()
        chosen[..., 0] += np.pi * flips
        chosen[..., 2] += np.pi * flips
        chosen[..., 1] = np.where(flips, np.pi - principal[..., 1], principal[..., 1])
        if prev_out is not None:
            chosen = np.unwrap(np.concatenate([prev_out[None], chosen]), axis=0)[1:]
        else:
            chosen = np.unwrap(chosen, axis=0)
        prev_principal, prev_out, parity = principal[-1], chosen[-1], flips[-1]
        yield f0, np.degrees(chosen)
