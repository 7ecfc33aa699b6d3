"""Batched rigid transforms: column-major 4x4 lists, rotations, quaternion helpers.

Matrices inside the program are numpy (..., 4, 4) arrays in the usual row-major
mathematical layout (``M[..., :3, 3]`` is the translation). ARKit's simd_float4x4
and our take files store them column-major: 16 numbers with the translation in
elements 12, 13 and 14. Quaternions are scalar-last (x, y, z, w), as in scipy.
"""

from __future__ import annotations

from typing import Callable, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from . import compiled as _compiled
from .machine import rows_on_cores


def from_column_major(values: np.ndarray) -> np.ndarray:
    """(..., n*n) column-major numbers -> (..., n, n) matrices (n = 4 for transforms,
    3 for intrinsics: simd's memory order)."""
    values = np.asarray(values)
    n = int(round(values.shape[-1] ** 0.5))
    # a C-ordered copy, converted in the same pass: every reader gives the same layout,
    # and numpy's kernels (einsum's sums above all) give the same bits for the same numbers
    out = np.empty(values.shape[:-1] + (n, n))
    out[...] = np.swapaxes(values.reshape(values.shape[:-1] + (n, n)), -1, -2)
    return out


def to_column_major(matrices: np.ndarray) -> np.ndarray:
    """(..., n, n) matrices -> (..., n*n) column-major numbers."""
    m = np.asarray(matrices)
    return np.swapaxes(m, -1, -2).reshape(m.shape[:-2] + (m.shape[-1] * m.shape[-2],))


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


# Quaternion kernels in plain numpy. scipy's Rotation does the same products and
# matrix conversions, but costs 0.5-1 microseconds per rotation on this project's
# 2-core machine (measured: 1M products 0.47 s, 1M from_matrix 0.66 s), ten to
# twenty times these kernels; the conversion's speed target (20,000 frames/s at
# 91 joints) needs them. tests/test_transforms.py checks each against scipy.
# Euler angles are euler.py's (numpy too, checked against scipy in tests/test_euler.py).


IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])  # the identity rotation as a quat (x, y, z, w)
SCALE_TOLERANCE = 1e-4  # bases this close to orthonormal are left as they are (float32 noise ~1e-7)
DISTORTION_WARN = 0.01  # shear or non-uniform scale beyond 1 %: worth a warning


def split_scale(m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Split (..., 4, 4) affine transforms into their rigid part and the scale of their
    bases: the rotation is the nearest one to the 3x3 part (its polar decomposition),
    the translation is kept.

    Returns (rigid (..., 4, 4), scale (...,) the basis' mean scale (cube root of the
    product of its singular values, 1 for a rotation), distortion (...,) how far the
    basis is from a scaled rotation (0 for uniform scale; shear or non-uniform scale
    show here)). Matrices whose bases are orthonormal within SCALE_TOLERANCE come back
    unchanged, bit for bit; a uniformly scaled basis is divided by its scale; only
    distorted ones pay for an SVD.

    >>> m = np.eye(4); m[:3, :3] *= 1.08; m[:3, 3] = [1, 2, 3]
    >>> rigid, scale, distortion = split_scale(m)
    >>> np.allclose(rigid[:3, :3], np.eye(3)), float(scale.round(6)), float(distortion.round(6))
    (True, 1.08, 0.0)
    """
    m = np.asarray(m, dtype=np.float64)
    a = m[..., :3, :3]
    s2, distortion = _row_gram(m)
    scale = np.sqrt(s2)
    uniform = distortion < SCALE_TOLERANCE
    needs = ~(uniform & (np.abs(scale - 1.0) < SCALE_TOLERANCE))
    if not needs.any():
        return m, np.ones(m.shape[:-2]), distortion
    rigid = m.copy()
    rigid[..., :3, :3] /= np.where(needs & uniform, scale, 1.0)[..., None, None]  # no fancy indexing: a whole take
    # LAPACK's SVD can loop for ever on non-finite input: those are left as they are
    skew = needs & ~uniform & np.isfinite(a).all(axis=(-2, -1))
    if skew.any():
        u, sv, vt = np.linalg.svd(a[skew])
        flip = np.linalg.det(u @ vt) < 0  # a reflection: the nearest proper rotation flips the weakest axis
        u[flip, :, -1] *= -1
        rigid[skew, :3, :3] = u @ vt
        scale[skew] = np.cbrt(np.prod(sv, axis=-1))
    return rigid, np.where(needs, scale, 1.0), distortion


def _row_gram(m: np.ndarray, chunk: int = 16384) -> tuple[np.ndarray, np.ndarray]:
    """For (..., 4, 4) matrices: the mean squared scale s^2 of the 3x3 part a and how far
    a a^T / s^2 is from the identity (0 for a scaled rotation), from the six dot products
    of a's rows, in chunks (a batched 3x3 matmul costs ten times more here)."""
    flat = m.reshape(-1, 16)
    s2 = np.empty(len(flat))
    dev = np.empty(len(flat))
    with np.errstate(invalid="ignore", over="ignore"):  # non-finite input gives NaN: split_scale leaves it
        for i in range(0, len(flat), chunk):
            _gram_chunk(flat[i : i + chunk], s2[i : i + chunk], dev[i : i + chunk])
    return s2.reshape(m.shape[:-2]), dev.reshape(m.shape[:-2])


def _gram_chunk(f: np.ndarray, s2: np.ndarray, dev: np.ndarray) -> None:
    """One chunk of _row_gram: (n, 16) row-major matrices -> s2 (n,) and dev (n,), in place."""
    r0, r1, r2 = f[:, 0:3], f[:, 4:7], f[:, 8:11]
    g = [np.einsum("ij,ij->i", x, y) for x, y in ((r0, r0), (r1, r1), (r2, r2), (r0, r1), (r0, r2), (r1, r2))]
    mean = (g[0] + g[1] + g[2]) / 3.0
    mean = np.where(mean > 0, mean, 1.0)
    d = np.maximum(np.abs(g[0] - mean), np.abs(g[1] - mean))
    d = np.maximum(d, np.abs(g[2] - mean))
    d = np.maximum(np.maximum(d, np.abs(g[3])), np.maximum(np.abs(g[4]), np.abs(g[5])))
    s2[:], dev[:] = mean, d / mean


COMPILED_MIN_ROWS = 8192  # from this many rows on, the compiled loops (smaller: numpy's calls cost less)


def compiled_rows(n: int) -> bool:
    """Whether an operation over ``n`` rows runs as a compiled loop (numba is there, and
    the rows are enough to repay a call)."""
    return _compiled.COMPILED and n >= COMPILED_MIN_ROWS


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a * b of broadcastable (..., 4) quats (rotation b first, then a).

    Large products run as one compiled loop (armocap.compiled) over blocks of rows on the
    cores: the same sums in the same order, so the same bits, at a tenth of numpy's cost.
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    shape = np.broadcast_shapes(a.shape, b.shape) if max(a.size, b.size) >= 4 * COMPILED_MIN_ROWS else ()
    if len(shape) > 1 and compiled_rows(int(np.prod(shape[:-1]))):  # small products skip the shape's 4 us
        rows_a = np.ascontiguousarray(np.broadcast_to(a, shape)).reshape(-1, 4)
        rows_b = np.ascontiguousarray(np.broadcast_to(b, shape)).reshape(-1, 4)
        from .frame_kernels import _qmul  # the same sums, term by term

        return rows_on_cores(_qmul, 4, rows_a, rows_b).reshape(shape)
    ax, ay, az, aw = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bx, by, bz, bw = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    return np.stack(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ],
        axis=-1,
    )


def quat_inverse(q: np.ndarray) -> np.ndarray:
    """Inverse (conjugate) of unit (..., 4) quats."""
    out = np.array(q, dtype=np.float64, copy=True)
    out[..., :3] *= -1.0
    return out


def quat_from_matrix(rot: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotation matrices (nearly orthonormal; float32 input is fine) ->
    (..., 4) unit quats, w >= 0. Shepperd's method: from whichever of the trace and
    the three diagonal terms is largest, so no division is ill-conditioned."""
    m = np.asarray(rot, dtype=np.float64)
    shape = m.shape[:-2]
    m = m.reshape(-1, 3, 3)
    if compiled_rows(len(m)):
        from .frame_kernels import _from_matrix  # the same steps as one loop

        return rows_on_cores(_from_matrix, 4, m).reshape(shape + (4,))  # strided rows as they are: no copy
    diag = np.stack([m[:, 0, 0], m[:, 1, 1], m[:, 2, 2]], axis=-1)
    trace = diag.sum(axis=-1)
    pick = np.argmax(np.concatenate([diag, trace[:, None]], axis=-1), axis=-1)
    q = np.empty((len(m), 4))
    # (dominant component, the pairs (sum or difference) giving the other three)
    for case, (i, j, k) in enumerate(((0, 1, 2), (1, 2, 0), (2, 0, 1))):
        sel = np.flatnonzero(pick == case)
        if len(sel):
            r = m[sel]
            s = np.sqrt(np.maximum(1.0 + 2.0 * r[:, i, i] - trace[sel], 1e-300))
            q[sel, i] = 0.5 * s
            q[sel, j] = (r[:, i, j] + r[:, j, i]) / (2.0 * s)
            q[sel, k] = (r[:, i, k] + r[:, k, i]) / (2.0 * s)
            q[sel, 3] = (r[:, k, j] - r[:, j, k]) / (2.0 * s)
    sel = np.flatnonzero(pick == 3)
    if len(sel):
        r = m[sel]
        s = np.sqrt(np.maximum(1.0 + trace[sel], 1e-300))
        q[sel, 3] = 0.5 * s
        q[sel, 0] = (r[:, 2, 1] - r[:, 1, 2]) / (2.0 * s)
        q[sel, 1] = (r[:, 0, 2] - r[:, 2, 0]) / (2.0 * s)
        q[sel, 2] = (r[:, 1, 0] - r[:, 0, 1]) / (2.0 * s)
    # the squares summed in order, as the compiled loop sums them (einsum pairs them by
    # the machine's vector width): the same bits either way, on any machine
    q /= np.sqrt(((q[:, 0] * q[:, 0] + q[:, 1] * q[:, 1]) + q[:, 2] * q[:, 2]) + q[:, 3] * q[:, 3])[:, None]
    q *= np.where(q[:, 3:4] < 0, -1.0, 1.0)
    return q.reshape(shape + (4,))


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """(..., 4) unit quats -> (..., 3, 3) rotation matrices."""
    q = np.asarray(q, dtype=np.float64)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    m = np.empty(q.shape[:-1] + (3, 3))
    m[..., 0, 0] = 1 - 2 * (y * y + z * z)
    m[..., 0, 1] = 2 * (x * y - z * w)
    m[..., 0, 2] = 2 * (x * z + y * w)
    m[..., 1, 0] = 2 * (x * y + z * w)
    m[..., 1, 1] = 1 - 2 * (x * x + z * z)
    m[..., 1, 2] = 2 * (y * z - x * w)
    m[..., 2, 0] = 2 * (x * z - y * w)
    m[..., 2, 1] = 2 * (y * z + x * w)
    m[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return m


def quat_apply(q: ArrayLike, v: ArrayLike) -> np.ndarray:
    """Rotate broadcastable (..., 3) vectors v by unit (..., 4) quats q."""
    q = np.asarray(q, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    vx, vy, vz = v[..., 0], v[..., 1], v[..., 2]
    # t = 2 (q_v x v); v' = v + w t + q_v x t (np.cross is general and several times slower)
    tx, ty, tz = 2.0 * (y * vz - z * vy), 2.0 * (z * vx - x * vz), 2.0 * (x * vy - y * vx)
    out = np.empty(np.broadcast_shapes(q.shape[:-1], v.shape[:-1]) + (3,))
    out[..., 0] = vx + w * tx + (y * tz - z * ty)
    out[..., 1] = vy + w * ty + (z * tx - x * tz)
    out[..., 2] = vz + w * tz + (x * ty - y * tx)
    return out


def quat_continuous(q: np.ndarray, axis: int = 0) -> np.ndarray:
    """Flip signs of (..., 4) quats so consecutive ones along ``axis`` lie in the same
    hemisphere (q and -q are the same rotation; filters and SLERP need one of them).
    Many run as one compiled loop (frame_kernels), with numpy's bits."""
    if compiled_rows(np.size(q) // 4) and np.ndim(q) > 1:
        from .frame_kernels import _continuous

        moved = np.moveaxis(np.asarray(q, dtype=np.float64), axis, 0)
        rows = moved.reshape(len(moved), -1, 4)  # a view where the axes allow, else a copy
        return np.moveaxis(_continuous(rows, np.empty(rows.shape)).reshape(moved.shape), 0, axis)
    q = np.moveaxis(np.array(q, dtype=np.float64, copy=True), axis, 0)
    dots = np.sum(q[1:] * q[:-1], axis=-1)
    flips = np.cumsum(dots < 0, axis=0) % 2
    q[1:][flips.astype(bool)] *= -1.0
    return np.moveaxis(q, 0, axis)


def quat_angle(a: ArrayLike, b: ArrayLike) -> np.ndarray:
    """Geodesic angle in radians, [0, pi], between broadcastable unit (..., 4) quats
    (either sign of each): 4 atan2(|a - b|, |a + b|) with b's sign matched to a's,
    accurate for tiny angles too, where 2 arccos(|a . b|) loses half its digits.

    >>> round(float(np.degrees(quat_angle([0, 0, 0, 1.0], [0, 0, np.sin(0.5), np.cos(0.5)]))), 6)
    57.29578
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    if a.shape == b.shape and a.ndim > 1 and compiled_rows(a.size // 4):
        from .frame_kernels import _angle  # the formula as one loop (libm's atan2: within an ulp)

        rows = [np.ascontiguousarray(x).reshape(-1, 4) for x in (a, b)]
        return rows_on_cores(_angle, None, *rows).reshape(a.shape[:-1])
    b = np.where(np.sum(a * b, axis=-1, keepdims=True) < 0, -b, b)
    return 4.0 * np.arctan2(np.linalg.norm(a - b, axis=-1), np.linalg.norm(a + b, axis=-1))


def turn_in_world(q_local: np.ndarray, delta: np.ndarray, parent_world: np.ndarray) -> np.ndarray:
    """A joint's local rotation (..., 4) after turning the joint by ``delta`` (..., 4)
    expressed in the world, given its parent's world rotation (..., 4): the local
    rotation that makes the joint's world rotation ``delta * world``."""
    return quat_multiply(quat_multiply(quat_inverse(parent_world), quat_multiply(delta, parent_world)), q_local)


def quat_step_angles(q: np.ndarray) -> np.ndarray:
    """(F, ...) angle in radians each rotation of (F, ..., 4) quats turns from the frame
    before (0 for the first frame)."""
    if q.ndim > 1 and compiled_rows(q.size // 4):  # one compiled loop (libm's acos: within an ulp)
        from .frame_kernels import _step_angles

        rows = np.ascontiguousarray(q, dtype=np.float64).reshape(len(q), -1, 4)
        return _step_angles(rows, np.empty(rows.shape[:2])).reshape(q.shape[:-1])
    out = np.zeros(q.shape[:-1])
    d = np.abs(np.sum(q[1:] * q[:-1], axis=-1))
    out[1:] = 2 * np.arccos(np.clip(d, 0, 1))
    return out


def quat_slerp(a: np.ndarray, b: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """Spherical linear interpolation between (..., 4) unit quats, alpha (...) in [0, 1],
    the short way round; batched over any leading shape (scipy's ``Slerp`` takes one
    key sequence at a time). Many run as the compiled loop (frame_kernels; libm's acos
    and sin, within an ulp of numpy's)."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    alpha = np.asarray(alpha, dtype=np.float64)
    if max(a.size, b.size) >= 4 * COMPILED_MIN_ROWS:  # many: one compiled loop on the cores
        shape = np.broadcast_shapes(a.shape, b.shape, alpha.shape + (4,))
        if len(shape) > 1:
            from .frame_kernels import _slerp

            rows = [np.ascontiguousarray(np.broadcast_to(x, shape)).reshape(-1, 4) for x in (a, b)]
            t = np.ascontiguousarray(np.broadcast_to(alpha, shape[:-1])).reshape(-1)
            if compiled_rows(len(t)):
                return rows_on_cores(_slerp, 4, *rows, t).reshape(shape)
    alpha = alpha[..., None]
    dot = np.sum(a * b, axis=-1, keepdims=True)
    b = np.where(dot < 0, -b, b)
    dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    sin_t = np.sin(theta)
    small = sin_t < 1e-9  # (nearly) the same rotation: linear blend is exact enough
    safe = np.where(small, 1.0, sin_t)
    wa = np.where(small, 1.0 - alpha, np.sin((1.0 - alpha) * theta) / safe)
    wb = np.where(small, alpha, np.sin(alpha * theta) / safe)
    out = wa * a + wb * b
    return out / np.linalg.norm(out, axis=-1, keepdims=True)


def quat_from_rotvec(v: np.ndarray) -> np.ndarray:
    """(..., 3) rotation vectors (axis * angle, radians) -> (..., 4) unit quats. Many
    run as the compiled loop (frame_kernels; libm's sin and cos, within an ulp of
    numpy's vectorised ones)."""
    v = np.asarray(v, dtype=np.float64)
    if v.ndim > 1 and compiled_rows(v.size // 3):
        from .frame_kernels import _from_rotvec

        return rows_on_cores(_from_rotvec, 4, np.ascontiguousarray(v).reshape(-1, 3)).reshape(v.shape[:-1] + (4,))
    angle = np.linalg.norm(v, axis=-1, keepdims=True)
    half = 0.5 * angle
    # sin(half)/angle -> 1/2 as angle -> 0 (series keeps small angles exact)
    scale = np.where(angle > 1e-8, np.sin(half) / np.where(angle > 1e-8, angle, 1.0), 0.5 - angle**2 / 48.0)
    return np.concatenate([v * scale, np.cos(half)], axis=-1)


def quat_log_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(..., 3) rotation vectors (radians) of a^-1 b for (..., 4) unit quats of one shape:
    b relative to a, in a's frame. Many run as one compiled loop (the steps of
    ``quat_to_rotvec(quat_multiply(quat_inverse(a), b))``, within an ulp).

    >>> quat_log_between(np.array([0, 0, 0, 1.0]), np.array([0, 0, np.sin(0.25), np.cos(0.25)])).round(6).tolist()
    [0.0, 0.0, 0.5]
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    if a.shape == b.shape and a.ndim > 1 and compiled_rows(a.size // 4):
        from .frame_kernels import _log_between

        out = np.empty(a.shape[:-1] + (3,))
        rows = [np.ascontiguousarray(x).reshape(-1, 4) for x in (a, b)]
        _log_between(*rows, out.reshape(-1, 3), False)
        return out
    return quat_to_rotvec(quat_multiply(quat_inverse(a), b))


def quat_exp_after(a: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(..., 4) a exp(v): unit quats (..., 4) turned by rotation vectors (..., 3) in their
    own frame (the inverse of quat_log_between). Many run as one compiled loop (the
    steps of ``quat_multiply(a, quat_from_rotvec(v))``, within an ulp)."""
    a = np.asarray(a, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    if a.shape[:-1] == v.shape[:-1] and a.ndim > 1 and compiled_rows(v.size // 3):
        from .frame_kernels import _exp_after

        out = np.empty(a.shape)
        _exp_after(np.ascontiguousarray(a).reshape(-1, 4), np.ascontiguousarray(v).reshape(-1, 3), out.reshape(-1, 4))
        return out
    return quat_multiply(a, quat_from_rotvec(v))


def quat_to_rotvec(q: np.ndarray) -> np.ndarray:
    """(..., 4) unit quats -> (..., 3) rotation vectors (angle in [0, pi]). Many run as
    the compiled loop (frame_kernels; libm's atan2, within an ulp of numpy's)."""
    q = np.asarray(q, dtype=np.float64)
    if q.ndim > 1 and compiled_rows(q.size // 4):
        from .frame_kernels import _to_rotvec

        return rows_on_cores(_to_rotvec, 3, np.ascontiguousarray(q).reshape(-1, 4)).reshape(q.shape[:-1] + (3,))
    q = np.where(q[..., 3:4] < 0, -q, q)
    s = np.linalg.norm(q[..., :3], axis=-1, keepdims=True)
    # a contiguous w: numpy's vectorised arctan2 takes libm's path (other last bits)
    # when its output lands within a strided input's span as it reckons it, which
    # varies from run to run (tests/test_transforms.py, the same-bits test)
    angle = 2.0 * np.arctan2(s, np.ascontiguousarray(q[..., 3:4]))
    scale = np.where(s > 1e-12, angle / np.where(s > 1e-12, s, 1.0), 2.0)
    return q[..., :3] * scale


def unit(v: np.ndarray) -> np.ndarray:
    """(..., 3) vectors scaled to length 1 along the last axis (zero vectors stay zero)."""
    v = np.asarray(v, dtype=np.float64)
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 0, n, 1.0)


def quat_between(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The smallest rotations taking directions u onto v: broadcastable (..., 3) ->
    (..., 4) unit quats (u and v need not be unit). Where they are opposite, half a
    turn about an axis perpendicular to u (any: the shortest way is not unique)."""
    u = np.asarray(u, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    u, v = np.broadcast_arrays(u, v)
    u = u / np.linalg.norm(u, axis=-1, keepdims=True)
    v = v / np.linalg.norm(v, axis=-1, keepdims=True)
    c = np.sum(u * v, axis=-1, keepdims=True)
    q = np.concatenate([np.cross(u, v), 1.0 + c], axis=-1)
    opposite = c[..., 0] < -1 + 1e-9
    if opposite.any():
        uo = u[opposite]
        perp = np.cross(uo, [0.0, 1.0, 0.0])
        weak = np.linalg.norm(perp, axis=-1) < 1e-6
        perp[weak] = np.cross(uo[weak], [1.0, 0.0, 0.0])
        perp /= np.linalg.norm(perp, axis=-1, keepdims=True)
        q[opposite] = np.concatenate([perp, np.zeros(perp.shape[:-1] + (1,))], axis=-1)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


class QuatOps(NamedTuple):
    """The quaternion operations a stage that runs both over whole takes and a frame at
    a time takes as a parameter: numpy's kernels (NUMPY_OPS, for arrays of any size) or
    the live path's compiled ones (frame_kernels.FRAME_OPS, for one frame's rows)."""

    multiply: Callable[[np.ndarray, np.ndarray], np.ndarray]
    from_matrix: Callable[[np.ndarray], np.ndarray]
    inverse: Callable[[np.ndarray], np.ndarray]
    apply: Callable[[np.ndarray, np.ndarray], np.ndarray]


NUMPY_OPS = QuatOps(quat_multiply, quat_from_matrix, quat_inverse, quat_apply)
