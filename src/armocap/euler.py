"""Euler angles at the BVH boundary: continuous sequences from quaternions and back.

Orders are written as BVH channel letters, e.g. "ZXY" for the channels
``Zrotation Xrotation Yrotation``: intrinsic rotations, R = Rz @ Rx @ Ry, which is
scipy's upper-case (intrinsic) convention. Angles are in degrees.

Both directions are plain vectorized numpy: scipy's ``Rotation`` costs about 1 us a
rotation here (``from_euler`` 1059 ns measured with scipy 1.17), and every BVH read pays
it per joint and frame. The quaternion -> Euler kernel is the one scipy uses (Bernardes &
Viollet, "Quaternion to Euler angles conversion: a direct, general and computationally
efficient method", PLoS ONE 2022), so the principal angles agree with scipy's to the
bit, gimbal lock included; tests/test_euler.py checks both against scipy.
"""

from __future__ import annotations

import numpy as np

from .choices import ROTATION_ORDERS
from .machine import map_rows

_CHUNK = 2048  # frames per chunk
_AXIS = {"X": 0, "Y": 1, "Z": 2}
GIMBAL_EPS = 1e-7  # radians: within this of gimbal lock, the third angle is set to 0 (as scipy)


def _axes(order: str) -> tuple[int, int, int]:
    order = order.upper()
    if order not in ROTATION_ORDERS:
        raise ValueError(f"rotation order must be one of {', '.join(ROTATION_ORDERS)}, not {order!r}")
    return _AXIS[order[0]], _AXIS[order[1]], _AXIS[order[2]]


def euler_to_quats(angles_deg: np.ndarray, order: str) -> np.ndarray:
    """(..., 3) angles in degrees, in channel order -> (..., 4) quats (x, y, z, w):
    the intrinsic product q1 q2 q3 of the three channels' rotations (the same numbers
    and signs as scipy's ``Rotation.from_euler(order, ..., degrees=True).as_quat()``).

    >>> euler_to_quats(np.array([90.0, 0.0, 0.0]), "ZXY").round(6).tolist()
    [0.0, 0.0, 0.707107, 0.707107]
    """
    angles = np.asarray(angles_deg, dtype=np.float64)
    flat = angles.reshape(-1, 3)
    out = map_rows(lambda part: _euler_to_quats(part, order), flat, np.empty((len(flat), 4)))
    return out.reshape(angles.shape[:-1] + (4,))


def _euler_to_quats(angles_deg: np.ndarray, order: str) -> np.ndarray:
    i, j, k = _axes(order)
    half = np.radians(angles_deg) * 0.5
    s, c = np.sin(half), np.cos(half)
    s1, s2, s3 = s[..., 0], s[..., 1], s[..., 2]
    c1, c2, c3 = c[..., 0], c[..., 1], c[..., 2]
    sign = 1.0 if (j - i) % 3 == 1 else -1.0  # e_i x e_j = sign e_k
    # p = q1 q2 = (s1 c2 e_i + c1 s2 e_j + sign s1 s2 e_k, c1 c2); then p q3 about e_k
    pw, pi, pj, pk = c1 * c2, s1 * c2, c1 * s2, sign * s1 * s2
    out = np.empty(half.shape[:-1] + (4,))
    out[..., i] = c3 * pi + sign * pj * s3
    out[..., j] = c3 * pj - sign * pi * s3
    out[..., k] = c3 * pk + pw * s3
    out[..., 3] = pw * c3 - pk * s3
    return out


def principal_euler(quats: np.ndarray, order: str) -> np.ndarray:
    """(..., 4) quats (x, y, z, w; normalised here) -> (..., 3) radians in channel
    order: the principal triple, first and third angles in [-pi, pi], the middle one in
    [-pi/2, pi/2]; within ``GIMBAL_EPS`` of gimbal lock the third angle is 0. The same
    numbers as scipy's ``Rotation.from_quat(q).as_euler(order)``.
    """
    q = np.asarray(quats, dtype=np.float64)
    flat = q.reshape(-1, 4)
    out = map_rows(lambda part: _principal_euler(part, order), flat, np.empty((len(flat), 3)))
    return out.reshape(q.shape[:-1] + (3,))


def _principal_euler(q: np.ndarray, order: str) -> np.ndarray:
    with np.errstate(invalid="ignore"):  # a damaged (non-finite) row gives NaN angles, checked by the writers
        q = q / np.sqrt(np.einsum("...i,...i->...", q, q))[..., None]
    # intrinsic (a, b, c) about axes (o0, o1, o2) is extrinsic (c, b, a) about (o2, o1, o0)
    k, j, i = _axes(order)
    sign = float((i - j) * (j - k) * (k - i) // 2)
    w = q[..., 3]
    a = w - q[..., j]
    b = q[..., i] + q[..., k] * sign
    c = q[..., j] + w
    d = q[..., k] * sign - q[..., i]
    mid = 2 * np.arctan2(np.hypot(c, d), np.hypot(a, b))
    half_sum, half_diff = np.arctan2(b, a), np.arctan2(d, c)
    at_zero, at_pi = np.abs(mid) <= GIMBAL_EPS, np.abs(mid - np.pi) <= GIMBAL_EPS
    out = np.empty(q.shape[:-1] + (3,))
    out[..., 0] = sign * np.where(at_zero, 2 * half_sum, np.where(at_pi, 2 * half_diff, half_sum + half_diff))
    out[..., 1] = mid - np.pi / 2
    out[..., 2] = np.where(at_zero | at_pi, 0.0, half_sum - half_diff)
    return np.where(out < -np.pi, out + 2 * np.pi, np.where(out > np.pi, out - 2 * np.pi, out))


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

    The choice needs no loop: with the principal triples (``principal_euler``, |b| <= pi/2), and
    wa, wc the wrapped differences of a and c between two frames, the twin is
    closer exactly when wa + wc + max(|b_prev|, |b|) > 3 pi / 2 (the twin's
    distance is 3 pi - wa - wc - |b + b_prev|, the principal's wa + wc + |b - b_prev|).
    Each such toggle flips a parity; its running sum picks the branch.
    """
    _axes(order)  # checks the order
    n_frames, n_joints = quats.shape[:2]
    prev_principal = prev_out = None
    parity = np.zeros(n_joints, bool)
    for f0 in range(0, n_frames, chunk):  # chunks keep temporaries in cache
        part = quats[f0 : f0 + chunk]
        principal = principal_euler(part, order)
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
        chosen = _unwrap(chosen, chosen[0] if prev_out is None else prev_out)
        prev_principal, prev_out, parity = principal[-1], chosen[-1], flips[-1]
        yield f0, np.degrees(chosen)


def _unwrap(x: np.ndarray, before: np.ndarray) -> np.ndarray:
    """(n, ...) angles in radians with whole turns added so that no step - from
    ``before`` (the previous chunk's last row) and then frame to frame - exceeds pi:
    ``np.unwrap`` over the rows, in fewer passes (it sits on the BVH writer's path)."""
    turns = np.rint(np.diff(x, axis=0, prepend=before[None]) * (0.5 / np.pi))
    return x - (2 * np.pi) * np.cumsum(turns, axis=0)
