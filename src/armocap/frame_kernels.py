"""The live path's per-frame arithmetic as compiled loops: one frame is a few dozen
joints, where numpy's cost is its per-call overhead (a quaternion product of 30 joints
is some 40 numpy calls, 39 us here; one compiled loop, under 2 us). Compiled by numba
when it is installed (cached on disk: the first run compiles them in a few seconds);
without it the same functions run as plain Python, slower, with the same results.

The formulas are those of ``armocap.transforms`` (the same products in the same order:
the tests require the numpy kernels' results within 1e-12), written over rows:

>>> import numpy as np
>>> q = np.array([[0.0, 0.0, np.sin(0.25), np.cos(0.25)]])
>>> quat_multiply_rows(q, q).round(6).tolist()  # half a radian about z, twice
[[0.0, 0.0, 0.479426, 0.877583]]
"""

from __future__ import annotations

import math

import numpy as np

from .compiled import COMPILED as COMPILED  # re-exported: whether the kernels are compiled
from .compiled import compiled
from .transforms import QuatOps


def _rows(x: np.ndarray, width: int) -> np.ndarray:
    return np.ascontiguousarray(x, dtype=np.float64).reshape(-1, width)


def _pair(a: np.ndarray, b: np.ndarray, width_a: int, width_b: int) -> tuple[np.ndarray, np.ndarray, tuple]:
    """Two operands as rows, and the leading shape of their result as numpy would
    broadcast them (so a stage can call these kernels as it calls numpy's). The rows
    pair one to one, or one side is a single row: (1, K, 4) with (K, 4) is one frame's
    K joints; an operand that would broadcast otherwise is refused, not misread."""
    a2, b2 = _rows(a, width_a), _rows(b, width_b)
    if len(a2) != len(b2) and 1 not in (len(a2), len(b2)):
        raise ValueError(f"per-frame kernels pair rows one to one: shapes {np.shape(a)} and {np.shape(b)}")
    # numpy's broadcast shape of the allowed pairs, without np.broadcast_shapes (4 us a call):
    # the side with more rows, or on a tie the one with more axes
    sa, sb = np.shape(a)[:-1], np.shape(b)[:-1]
    if len(sa) != len(sb) and min(len(a2), len(b2)) == 1 < max(len(a2), len(b2)):
        return a2, b2, np.broadcast_shapes(sa, sb)  # one row against many, of other ranks: numpy decides
    return a2, b2, sa if (len(a2), len(sa)) >= (len(b2), len(sb)) else sb


# -- quaternions (x, y, z, w), rows (n, 4); a side of one row is broadcast --------------------


@compiled
def _qmul(a, b, out):
    n = out.shape[0]
    for j in range(n):
        i = j if a.shape[0] > 1 else 0
        k = j if b.shape[0] > 1 else 0
        ax, ay, az, aw = a[i, 0], a[i, 1], a[i, 2], a[i, 3]
        bx, by, bz, bw = b[k, 0], b[k, 1], b[k, 2], b[k, 3]
        out[j, 0] = aw * bx + ax * bw + ay * bz - az * by
        out[j, 1] = aw * by - ax * bz + ay * bw + az * bx
        out[j, 2] = aw * bz + ax * by - ay * bx + az * bw
        out[j, 3] = aw * bw - ax * bx - ay * by - az * bz
    return out


def quat_multiply_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton products a * b of (..., 4) quats (see _pair: rows one to one, or one)."""
    a2, b2, shape = _pair(a, b, 4, 4)
    return _qmul(a2, b2, np.empty((max(len(a2), len(b2)), 4))).reshape(shape + (4,))


@compiled
def _apply(q, v, out):
    for n in range(out.shape[0]):
        i = n if q.shape[0] > 1 else 0
        k = n if v.shape[0] > 1 else 0
        x, y, z, w = q[i, 0], q[i, 1], q[i, 2], q[i, 3]
        vx, vy, vz = v[k, 0], v[k, 1], v[k, 2]
        tx, ty, tz = 2.0 * (y * vz - z * vy), 2.0 * (z * vx - x * vz), 2.0 * (x * vy - y * vx)
        out[n, 0] = vx + w * tx + (y * tz - z * ty)
        out[n, 1] = vy + w * ty + (z * tx - x * tz)
        out[n, 2] = vz + w * tz + (x * ty - y * tx)
    return out


def quat_apply_rows(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(..., 3) vectors rotated by unit (..., 4) quats (see _pair: rows one to one, or one)."""
    q2, v2, shape = _pair(q, v, 4, 3)
    return _apply(q2, v2, np.empty((max(len(q2), len(v2)), 3))).reshape(shape + (3,))


def quat_inverse_rows(q: np.ndarray) -> np.ndarray:
    """The conjugates of unit (..., 4) quats."""
    return q * np.array([-1.0, -1.0, -1.0, 1.0])


@compiled
def _from_matrix(m, out):
    for n in range(m.shape[0]):
        d0, d1, d2 = m[n, 0, 0], m[n, 1, 1], m[n, 2, 2]
        trace = d0 + d1 + d2
        # numpy's argmax over (d0, d1, d2, trace): the first of the largest
        best, case = d0, 0
        if d1 > best:
            best, case = d1, 1
        if d2 > best:
            best, case = d2, 2
        if trace > best:
            case = 3
        if case == 3:
            s = math.sqrt(max(1.0 + trace, 1e-300))
            w, x = 0.5 * s, (m[n, 2, 1] - m[n, 1, 2]) / (2.0 * s)
            y, z = (m[n, 0, 2] - m[n, 2, 0]) / (2.0 * s), (m[n, 1, 0] - m[n, 0, 1]) / (2.0 * s)
            q = (x, y, z, w)
        else:
            i, j, k = (0, 1, 2) if case == 0 else (1, 2, 0) if case == 1 else (2, 0, 1)
            s = math.sqrt(max(1.0 + 2.0 * m[n, i, i] - trace, 1e-300))
            comp = [0.0, 0.0, 0.0, 0.0]
            comp[i] = 0.5 * s
            comp[j] = (m[n, i, j] + m[n, j, i]) / (2.0 * s)
            comp[k] = (m[n, i, k] + m[n, k, i]) / (2.0 * s)
            comp[3] = (m[n, k, j] - m[n, j, k]) / (2.0 * s)
            q = (comp[0], comp[1], comp[2], comp[3])
        norm = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
        sign = -1.0 if q[3] / norm < 0 else 1.0
        for c in range(4):
            out[n, c] = q[c] / norm * sign
    return out


def quat_from_matrix_rows(rot: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotation matrices -> (..., 4) unit quats, w >= 0 (Shepperd's method,
    as transforms.quat_from_matrix)."""
    m = np.ascontiguousarray(rot, dtype=np.float64).reshape(-1, 3, 3)
    return _from_matrix(m, np.empty((len(m), 4))).reshape(np.shape(rot)[:-2] + (4,))


@compiled
def _from_rotvec(v, out):
    for n in range(v.shape[0]):
        angle = math.sqrt(v[n, 0] * v[n, 0] + v[n, 1] * v[n, 1] + v[n, 2] * v[n, 2])
        half = 0.5 * angle
        scale = math.sin(half) / angle if angle > 1e-8 else 0.5 - angle**2 / 48.0
        for c in range(3):
            out[n, c] = v[n, c] * scale
        out[n, 3] = math.cos(half)
    return out


def quat_from_rotvec_rows(v: np.ndarray) -> np.ndarray:
    """(..., 3) rotation vectors (axis * angle, radians) -> (..., 4) unit quats."""
    v2 = _rows(v, 3)
    return _from_rotvec(v2, np.empty((len(v2), 4))).reshape(np.shape(v)[:-1] + (4,))


@compiled
def _to_rotvec(q, out):
    for n in range(q.shape[0]):
        sign = -1.0 if q[n, 3] < 0 else 1.0
        x, y, z, w = q[n, 0] * sign, q[n, 1] * sign, q[n, 2] * sign, q[n, 3] * sign
        s = math.sqrt(x * x + y * y + z * z)
        angle = 2.0 * math.atan2(s, w)
        scale = angle / s if s > 1e-12 else 2.0
        out[n, 0], out[n, 1], out[n, 2] = x * scale, y * scale, z * scale
    return out


def quat_to_rotvec_rows(q: np.ndarray) -> np.ndarray:
    """(..., 4) unit quats -> (..., 3) rotation vectors (angle in [0, pi])."""
    q2 = _rows(q, 4)
    return _to_rotvec(q2, np.empty((len(q2), 3))).reshape(np.shape(q)[:-1] + (3,))


@compiled
def _angle(a, b, out):
    for n in range(out.shape[0]):
        i = n if a.shape[0] > 1 else 0
        k = n if b.shape[0] > 1 else 0
        dot = a[i, 0] * b[k, 0] + a[i, 1] * b[k, 1] + a[i, 2] * b[k, 2] + a[i, 3] * b[k, 3]
        sign = -1.0 if dot < 0 else 1.0
        d = 0.0
        s = 0.0
        for c in range(4):
            d += (a[i, c] - sign * b[k, c]) ** 2
            s += (a[i, c] + sign * b[k, c]) ** 2
        out[n] = 4.0 * math.atan2(math.sqrt(d), math.sqrt(s))
    return out


def quat_angle_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(...) geodesic angles in radians between (..., 4) unit quats (either sign), as
    transforms.quat_angle (see _pair: rows one to one, or one)."""
    a2, b2, shape = _pair(a, b, 4, 4)
    return _angle(a2, b2, np.empty(max(len(a2), len(b2)))).reshape(shape)


# -- one frame's forward kinematics ---------------------------------------------------------


@compiled
def _frame_fk(q, joints, parent, offset, root, rots, poss):
    for k in range(len(joints)):
        j = joints[k]
        x, y, z, w = q[j, 0], q[j, 1], q[j, 2], q[j, 3]
        m = np.empty((3, 3))
        m[0, 0] = 1 - 2 * (y * y + z * z)
        m[0, 1] = 2 * (x * y - z * w)
        m[0, 2] = 2 * (x * z + y * w)
        m[1, 0] = 2 * (x * y + z * w)
        m[1, 1] = 1 - 2 * (x * x + z * z)
        m[1, 2] = 2 * (y * z - x * w)
        m[2, 0] = 2 * (x * z - y * w)
        m[2, 1] = 2 * (y * z + x * w)
        m[2, 2] = 1 - 2 * (x * x + y * y)
        p = parent[k]
        if p < 0:
            rots[j] = m
            poss[j] = root
            continue
        pj = joints[p]
        for r in range(3):
            for c in range(3):
                rots[j, r, c] = rots[pj, r, 0] * m[0, c] + rots[pj, r, 1] * m[1, c] + rots[pj, r, 2] * m[2, c]
            poss[j, r] = poss[pj, r] + (
                rots[pj, r, 0] * offset[k, 0] + rots[pj, r, 1] * offset[k, 1] + rots[pj, r, 2] * offset[k, 2]
            )
    return rots, poss


def frame_fk(
    q: np.ndarray, joints: np.ndarray, parent: np.ndarray, offset: np.ndarray, root: np.ndarray, n_joints: int
) -> tuple[np.ndarray, np.ndarray]:
    """World rotation matrices (J, 3, 3) and positions (J, 3) (metres) of ``joints`` (m,)
    - parents before children, ``parent`` (m,) each one's parent's place among them
    (-1: the root), ``offset`` (m, 3) its rest offset - from local rotations ``q``
    (J, 4) and the root's position (3,); the other joints' rows are zero."""
    rots = np.zeros((n_joints, 3, 3))
    poss = np.zeros((n_joints, 3))
    return _frame_fk(_rows(q, 4), joints, parent, offset, _rows(root, 3)[0], rots, poss)


# -- bases with scale --------------------------------------------------------------------------


@compiled
def _rigid(m, tolerance):
    for n in range(m.shape[0]):
        for r in range(3):
            for c in range(r, 3):
                a0, a1, a2 = float(m[n, r, 0]), float(m[n, r, 1]), float(m[n, r, 2])  # float32 read as float64
                dot = a0 * float(m[n, c, 0]) + a1 * float(m[n, c, 1]) + a2 * float(m[n, c, 2])
                want = 1.0 if r == c else 0.0
                if not abs(dot - want) < tolerance:  # NaN is not rigid either
                    return False
    return True


def all_rigid(m: np.ndarray, tolerance: float) -> bool:
    """Whether every (..., 4, 4) matrix's 3x3 basis is orthonormal within ``tolerance``
    (of its rows' dot products; transforms.split_scale leaves such matrices as they are)."""
    m = np.asarray(m)
    if m.dtype not in (np.float32, np.float64):
        m = m.astype(np.float64)
    return bool(_rigid(np.ascontiguousarray(m).reshape(-1, 4, 4), tolerance))  # float32 as it is: no copy


# the quaternion operations the conversion and the rig take (transforms.QuatOps), per frame
FRAME_OPS = QuatOps(quat_multiply_rows, quat_from_matrix_rows, quat_inverse_rows, quat_apply_rows)


def warm_up() -> None:
    """Compile every kernel now (a server does before its first frame)."""
    q = np.array([[0.0, 0.0, 0.0, 1.0]])
    quat_multiply_rows(q, q)
    quat_from_matrix_rows(np.eye(3)[None])
    quat_from_rotvec_rows(np.zeros((1, 3)))
    quat_to_rotvec_rows(q)
    quat_angle_rows(q, q)
    quat_apply_rows(q, np.zeros((1, 3)))
    frame_fk(q, np.array([0]), np.array([-1]), np.zeros((1, 3)), np.zeros(3), 1)
    all_rigid(np.eye(4)[None], 1e-4)
    all_rigid(np.eye(4, dtype=np.float32)[None], 1e-4)  # a take's matrices as read
