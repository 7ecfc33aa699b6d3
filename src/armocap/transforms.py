"""Batched rigid transforms: column-major 4x4 lists, rotations, quaternion helpers.

Matrices inside the program are numpy (..., 4, 4) arrays in the usual row-major
mathematical layout (``M[..., :3, 3]`` is the translation). ARKit's simd_float4x4
and our take files store them column-major: 16 numbers with the translation in
elements 12, 13 and 14. Quaternions are scalar-last (x, y, z, w), as in scipy.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation


def from_column_major(values: np.ndarray) -> np.ndarray:
    """(..., 16) column-major numbers -> (..., 4, 4) matrices."""
    values = np.asarray(values, dtype=np.float64)
    return np.swapaxes(values.reshape(values.shape[:-1] + (4, 4)), -1, -2)


def to_column_major(matrices: np.ndarray) -> np.ndarray:
    """(..., 4, 4) matrices -> (..., 16) column-major numbers."""
    m = np.asarray(matrices)
    return np.swapaxes(m, -1, -2).reshape(m.shape[:-2] + (16,))


def compose(rotations: np.ndarray, translations: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotations and (..., 3) translations -> (..., 4, 4) rigid matrices."""
    shape = translations.shape[:-1]
    m = np.zeros(shape + (4, 4))
    m[..., :3, :3] = rotations
    m[..., :3, 3] = translations
    m[..., 3, 3] = 1.0
    return m


def rigid_inverse(m: np.ndarray) -> np.ndarray:
    """Inverse of (..., 4, 4) rigid transforms (rotation + translation), batched."""
    r_t = np.swapaxes(m[..., :3, :3], -1, -2)
    t = -np.einsum("...ij,...j->...i", r_t, m[..., :3, 3])
    return compose(r_t, t)


def quat_from_matrix(rot: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotation matrices (nearly orthonormal; float32 input is fine) -> (..., 4) quats."""
    shape = rot.shape[:-2]
    return Rotation.from_matrix(rot.reshape(-1, 3, 3)).as_quat().reshape(shape + (4,))


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a * b of broadcastable (..., 4) quats (rotation b first, then a)."""
    a, b = np.broadcast_arrays(a, b)
    shape = a.shape
    out = Rotation.from_quat(a.reshape(-1, 4)) * Rotation.from_quat(b.reshape(-1, 4))
    return out.as_quat().reshape(shape)


def quat_inverse(q: np.ndarray) -> np.ndarray:
    """Inverse (conjugate) of unit (..., 4) quats."""
    out = np.array(q, dtype=np.float64, copy=True)
    out[..., :3] *= -1.0
    return out


def quat_apply(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate broadcastable (..., 3) vectors v by unit (..., 4) quats q."""
    q = np.asarray(q, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    qv = q[..., :3]
    w = q[..., 3:4]
    t = 2.0 * np.cross(qv, v)
    return v + w * t + np.cross(qv, t)


def quat_continuous(q: np.ndarray, axis: int = 0) -> np.ndarray:
    """Flip signs of (..., 4) quats so consecutive ones along ``axis`` lie in the same
    hemisphere (q and -q are the same rotation; filters and SLERP need one of them)."""
    q = np.moveaxis(np.array(q, dtype=np.float64, copy=True), axis, 0)
    dots = np.sum(q[1:] * q[:-1], axis=-1)
    flips = np.cumsum(dots < 0, axis=0) % 2
    q[1:][flips.astype(bool)] *= -1.0
    return np.moveaxis(q, 0, axis)


def quat_angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Geodesic angle in radians between broadcastable unit (..., 4) quats."""
    d = np.abs(np.sum(a * b, axis=-1))
    return 2.0 * np.arccos(np.clip(d, 0.0, 1.0))


def quat_slerp(a: np.ndarray, b: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """Spherical linear interpolation between (..., 4) unit quats, alpha (...) in [0, 1].

    Always takes the short way round. Batched over any leading shape, which scipy's
    ``Slerp`` (one key sequence at a time) is not.
    """
    a, b = np.broadcast_arrays(a, b)
    shape = a.shape
    ra = Rotation.from_quat(a.reshape(-1, 4))
    rb = Rotation.from_quat(b.reshape(-1, 4))
    delta = (ra.inv() * rb).as_rotvec()
    alpha = np.broadcast_to(np.asarray(alpha, dtype=np.float64), shape[:-1]).reshape(-1, 1)
    return (ra * Rotation.from_rotvec(delta * alpha)).as_quat().reshape(shape)
