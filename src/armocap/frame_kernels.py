"""Quaternion and vector arithmetic as compiled loops (armocap.compiled), for two uses:

- the live path, a frame at a time: one frame is a few dozen joints, where numpy's
  cost is its per-call overhead (a quaternion product of 30 joints is some 40 numpy
  calls, 39 us here; one compiled loop, under 2 us);
- whole takes: where a stage chains many numpy calls over millions of rows, each call
  a pass through memory with its temporaries, one loop does the chain in one pass
  (the conversion, the smoothing's tangent space, the depth and feet stages). Their
  callers dispatch to them from ``transforms.COMPILED_MIN_ROWS`` rows on.

Compiled by numba when it is installed (cached on disk: the first run compiles them in a
few seconds); without it the same functions run as plain Python, slower, with the same
results. The formulas are those of ``armocap.transforms`` and the stages (the same
products in the same order: numpy's bits, or within an ulp where libm's transcendental
functions stand in for numpy's), written over rows, with the shared ones as helpers:

>>> import numpy as np
>>> q = np.array([[0.0, 0.0, np.sin(0.25), np.cos(0.25)]])
>>> quat_multiply_rows(q, q).round(6).tolist()  # half a radian about z, twice
[[0.0, 0.0, 0.479426, 0.877583]]
"""

from __future__ import annotations

import math

import numpy as np

from .compiled import COMPILED as COMPILED  # re-exported: whether the kernels are compiled
from .compiled import compiled, helper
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


@helper
def _hamilton(ax, ay, az, aw, bx, by, bz, bw):
    """The Hamilton product a * b, as transforms.quat_multiply sums it, term by term."""
    return (
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )


@helper
def _rotate(x, y, z, w, vx, vy, vz):
    """The vector v rotated by the unit quat (x, y, z, w): transforms.quat_apply."""
    tx, ty, tz = 2.0 * (y * vz - z * vy), 2.0 * (z * vx - x * vz), 2.0 * (x * vy - y * vx)
    return vx + w * tx + (y * tz - z * ty), vy + w * ty + (z * tx - x * tz), vz + w * tz + (x * ty - y * tx)


@compiled
def _qmul(a, b, out):
    n = out.shape[0]
    for j in range(n):
        i = j if a.shape[0] > 1 else 0
        k = j if b.shape[0] > 1 else 0
        out[j, 0], out[j, 1], out[j, 2], out[j, 3] = _hamilton(
            a[i, 0], a[i, 1], a[i, 2], a[i, 3], b[k, 0], b[k, 1], b[k, 2], b[k, 3]
        )
    return out


@_qmul.numpy_path
def _qmul_numpy(a, b, out):
    out[:, 0], out[:, 1], out[:, 2], out[:, 3] = _hamilton.py_func(*a.T, *b.T)  # (the helper is arithmetic only)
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
        out[n, 0], out[n, 1], out[n, 2] = _rotate(q[i, 0], q[i, 1], q[i, 2], q[i, 3], v[k, 0], v[k, 1], v[k, 2])
    return out


def quat_apply_rows(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(..., 3) vectors rotated by unit (..., 4) quats (see _pair: rows one to one, or one)."""
    q2, v2, shape = _pair(q, v, 4, 3)
    return _apply(q2, v2, np.empty((max(len(q2), len(v2)), 3))).reshape(shape + (3,))


def quat_inverse_rows(q: np.ndarray) -> np.ndarray:
    """The conjugates of unit (..., 4) quats."""
    return q * np.array([-1.0, -1.0, -1.0, 1.0])


@helper
def _shepperd(m):
    """The unit quat (x, y, z, w), w >= 0, of the rotation ``m`` (3x3, or the basis of a
    4x4): Shepperd's method in transforms.quat_from_matrix's steps."""
    d0, d1, d2 = m[0, 0], m[1, 1], m[2, 2]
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
        w, x = 0.5 * s, (m[2, 1] - m[1, 2]) / (2.0 * s)
        y, z = (m[0, 2] - m[2, 0]) / (2.0 * s), (m[1, 0] - m[0, 1]) / (2.0 * s)
    elif case == 0:  # (i, j, k) = (0, 1, 2)
        s = math.sqrt(max(1.0 + 2.0 * d0 - trace, 1e-300))
        x, y = 0.5 * s, (m[0, 1] + m[1, 0]) / (2.0 * s)
        z, w = (m[0, 2] + m[2, 0]) / (2.0 * s), (m[2, 1] - m[1, 2]) / (2.0 * s)
    elif case == 1:  # (1, 2, 0)
        s = math.sqrt(max(1.0 + 2.0 * d1 - trace, 1e-300))
        y, z = 0.5 * s, (m[1, 2] + m[2, 1]) / (2.0 * s)
        x, w = (m[1, 0] + m[0, 1]) / (2.0 * s), (m[0, 2] - m[2, 0]) / (2.0 * s)
    else:  # (2, 0, 1)
        s = math.sqrt(max(1.0 + 2.0 * d2 - trace, 1e-300))
        z, x = 0.5 * s, (m[2, 0] + m[0, 2]) / (2.0 * s)
        y, w = (m[2, 1] + m[1, 2]) / (2.0 * s), (m[1, 0] - m[0, 1]) / (2.0 * s)
    norm = math.sqrt(((x * x + y * y) + z * z) + w * w)
    sign = -1.0 if w / norm < 0 else 1.0
    return x / norm * sign, y / norm * sign, z / norm * sign, w / norm * sign


@compiled
def _from_matrix(m, out):
    for n in range(m.shape[0]):
        out[n, 0], out[n, 1], out[n, 2], out[n, 3] = _shepperd(m[n])
    return out


@_from_matrix.numpy_path
def _from_matrix_numpy(m, out):
    from .transforms import COMPILED_MIN_ROWS, quat_from_matrix

    step = COMPILED_MIN_ROWS - 1  # numpy's steps: fewer rows than would send it back to this kernel
    for i in range(0, m.shape[0], step):
        out[i : i + step] = quat_from_matrix(m[i : i + step, :3, :3])
    return out


@compiled
def _model_rotations(rows, kp, qn_inv, anchors, q_ref, cos_tol, q, length, moved, g):
    """A chunk of convert._convert_frames' work on whole frames of model transforms as
    one loop: convert.rows_to_rotations' rotations and bones, and which joints moved.
    ``rows`` (n, K, 4, 4), ``kp`` (K-1,) each joint's parent among them, ``qn_inv``
    (K, 4), ``anchors`` (n, 4, 4); fills ``q`` (n, K, 4), ``length`` (n, K-1) and sets
    ``moved[j]`` (K,) where |q . q_ref[j]| < cos_tol, with ``g`` (K, 4) room for one
    frame's M_j N_j^-1."""
    for f in range(rows.shape[0]):
        for j in range(rows.shape[1]):
            x, y, z, w = _shepperd(rows[f, j])
            n = qn_inv[j]
            g[j, 0], g[j, 1], g[j, 2], g[j, 3] = _hamilton(x, y, z, w, n[0], n[1], n[2], n[3])
        a = _shepperd(anchors[f])
        q[f, 0, 0], q[f, 0, 1], q[f, 0, 2], q[f, 0, 3] = _hamilton(
            a[0], a[1], a[2], a[3], g[0, 0], g[0, 1], g[0, 2], g[0, 3]
        )
        for j in range(1, rows.shape[1]):
            p = kp[j - 1]
            q[f, j, 0], q[f, j, 1], q[f, j, 2], q[f, j, 3] = _hamilton(
                -g[p, 0], -g[p, 1], -g[p, 2], g[p, 3], g[j, 0], g[j, 1], g[j, 2], g[j, 3]
            )
            b0 = rows[f, j, 0, 3] - rows[f, p, 0, 3]
            b1 = rows[f, j, 1, 3] - rows[f, p, 1, 3]
            b2 = rows[f, j, 2, 3] - rows[f, p, 2, 3]
            length[f, j - 1] = math.sqrt((b0 * b0 + b1 * b1) + b2 * b2)
        for j in range(rows.shape[1]):
            dot = ((q[f, j, 0] * q_ref[j, 0] + q[f, j, 1] * q_ref[j, 1]) + q[f, j, 2] * q_ref[j, 2]) + q[
                f, j, 3
            ] * q_ref[j, 3]
            if abs(dot) < cos_tol:
                moved[j] = True


def quat_from_matrix_rows(rot: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotation matrices -> (..., 4) unit quats, w >= 0 (Shepperd's method,
    as transforms.quat_from_matrix)."""
    m = np.ascontiguousarray(rot, dtype=np.float64).reshape(-1, 3, 3)
    return _from_matrix(m, np.empty((len(m), 4))).reshape(np.shape(rot)[:-2] + (4,))


@helper
def _exp(vx, vy, vz):
    """The unit quat of the rotation vector v (axis * angle): transforms.quat_from_rotvec."""
    angle = math.sqrt(vx * vx + vy * vy + vz * vz)
    half = 0.5 * angle
    scale = math.sin(half) / angle if angle > 1e-8 else 0.5 - angle**2 / 48.0
    return vx * scale, vy * scale, vz * scale, math.cos(half)


@compiled
def _from_rotvec(v, out):
    for n in range(v.shape[0]):
        out[n, 0], out[n, 1], out[n, 2], out[n, 3] = _exp(v[n, 0], v[n, 1], v[n, 2])
    return out


def quat_from_rotvec_rows(v: np.ndarray) -> np.ndarray:
    """(..., 3) rotation vectors (axis * angle, radians) -> (..., 4) unit quats."""
    v2 = _rows(v, 3)
    return _from_rotvec(v2, np.empty((len(v2), 4))).reshape(np.shape(v)[:-1] + (4,))


@helper
def _log(x, y, z, w):
    """The rotation vector (angle in [0, pi]) of the unit quat: transforms.quat_to_rotvec."""
    sign = -1.0 if w < 0 else 1.0
    x, y, z, w = x * sign, y * sign, z * sign, w * sign
    s = math.sqrt(x * x + y * y + z * z)
    angle = 2.0 * math.atan2(s, w)
    scale = angle / s if s > 1e-12 else 2.0
    return x * scale, y * scale, z * scale


@compiled
def _to_rotvec(q, out):
    for n in range(q.shape[0]):
        out[n, 0], out[n, 1], out[n, 2] = _log(q[n, 0], q[n, 1], q[n, 2], q[n, 3])
    return out


def quat_to_rotvec_rows(q: np.ndarray) -> np.ndarray:
    """(..., 4) unit quats -> (..., 3) rotation vectors (angle in [0, pi])."""
    q2 = _rows(q, 4)
    return _to_rotvec(q2, np.empty((len(q2), 3))).reshape(np.shape(q)[:-1] + (3,))


@helper
def _geodesic(ax, ay, az, aw, bx, by, bz, bw):
    """The angle (radians) between unit quats a and b, either sign: transforms.quat_angle."""
    dot = ax * bx + ay * by + az * bz + aw * bw
    sign = -1.0 if dot < 0 else 1.0
    d = (ax - sign * bx) ** 2 + (ay - sign * by) ** 2 + (az - sign * bz) ** 2 + (aw - sign * bw) ** 2
    s = (ax + sign * bx) ** 2 + (ay + sign * by) ** 2 + (az + sign * bz) ** 2 + (aw + sign * bw) ** 2
    return 4.0 * math.atan2(math.sqrt(d), math.sqrt(s))


@compiled
def _angle(a, b, out):
    for n in range(out.shape[0]):
        i = n if a.shape[0] > 1 else 0
        k = n if b.shape[0] > 1 else 0
        out[n] = _geodesic(a[i, 0], a[i, 1], a[i, 2], a[i, 3], b[k, 0], b[k, 1], b[k, 2], b[k, 3])
    return out


@compiled
def _angle_to_direction(a, b, out):
    """out (n,): the angles between unit quats a (n, 4) and b (n, 4) scaled to length 1
    (the detection's window medians)."""
    for n in range(out.shape[0]):
        bx, by, bz, bw = b[n, 0], b[n, 1], b[n, 2], b[n, 3]
        norm = math.sqrt(((bx * bx + by * by) + bz * bz) + bw * bw)
        out[n] = _geodesic(a[n, 0], a[n, 1], a[n, 2], a[n, 3], bx / norm, by / norm, bz / norm, bw / norm)
    return out


@compiled
def _step_angles(q, out):
    """transforms.quat_step_angles over (F, R, 4) -> out (F, R): the angle each rotation
    turns from the frame before (0 on the first)."""
    for r in range(q.shape[1]):
        out[0, r] = 0.0
    for t in range(1, q.shape[0]):
        for r in range(q.shape[1]):
            dot = q[t, r, 0] * q[t - 1, r, 0] + q[t, r, 1] * q[t - 1, r, 1]
            dot = abs((dot + q[t, r, 2] * q[t - 1, r, 2]) + q[t, r, 3] * q[t - 1, r, 3])
            out[t, r] = 2 * math.acos(min(max(dot, 0.0), 1.0))
    return out


def quat_angle_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(...) geodesic angles in radians between (..., 4) unit quats (either sign), as
    transforms.quat_angle (see _pair: rows one to one, or one)."""
    a2, b2, shape = _pair(a, b, 4, 4)
    return _angle(a2, b2, np.empty(max(len(a2), len(b2)))).reshape(shape)


@helper
def _slerp4(ax, ay, az, aw, bx, by, bz, bw, alpha):
    """transforms.quat_slerp of two unit quats at alpha in [0, 1] (libm's acos and sin,
    within an ulp of numpy's)."""
    dot = ax * bx + ay * by + az * bz + aw * bw
    sign = -1.0 if dot < 0 else 1.0
    dot = abs(dot)
    theta = math.acos(min(max(dot, -1.0), 1.0))
    sin_t = math.sin(theta)
    if sin_t < 1e-9:  # (nearly) the same rotation: a linear blend
        wa, wb = 1.0 - alpha, alpha
    else:
        wa, wb = math.sin((1.0 - alpha) * theta) / sin_t, math.sin(alpha * theta) / sin_t
    wb *= sign
    x, y, z, w = wa * ax + wb * bx, wa * ay + wb * by, wa * az + wb * bz, wa * aw + wb * bw
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    return x / norm, y / norm, z / norm, w / norm


@compiled
def _slerp(a, b, t, out):
    """transforms.quat_slerp over rows: (n, 4), (n, 4), (n,) -> out (n, 4)."""
    for n in range(out.shape[0]):
        out[n, 0], out[n, 1], out[n, 2], out[n, 3] = _slerp4(
            a[n, 0], a[n, 1], a[n, 2], a[n, 3], b[n, 0], b[n, 1], b[n, 2], b[n, 3], t[n]
        )
    return out


@compiled
def _resample_frames(q, i0, i1, alpha, out):
    """resample.resample_arrays' rotations: out[t, j] = slerp(q[i0[t], j], q[i1[t], j],
    alpha[t]) for (F, J, 4) ``q`` and (N,) indices and weights, without gathering."""
    for t in range(out.shape[0]):
        a, b, w = i0[t], i1[t], alpha[t]
        for j in range(q.shape[1]):
            out[t, j, 0], out[t, j, 1], out[t, j, 2], out[t, j, 3] = _slerp4(
                q[a, j, 0], q[a, j, 1], q[a, j, 2], q[a, j, 3], q[b, j, 0], q[b, j, 1], q[b, j, 2], q[b, j, 3], w
            )


@compiled
def _continuous(q, out):
    """transforms.quat_continuous along the first axis of (F, R, 4) quats: q[t] flipped
    when the unflipped q[t] and q[t - 1] have a negative dot product an odd number of
    times up to t."""
    flip = np.zeros(q.shape[1], np.bool_)
    for t in range(q.shape[0]):
        for r in range(q.shape[1]):
            if t > 0:
                dot = q[t, r, 0] * q[t - 1, r, 0] + q[t, r, 1] * q[t - 1, r, 1]
                dot = (dot + q[t, r, 2] * q[t - 1, r, 2]) + q[t, r, 3] * q[t - 1, r, 3]
                if dot < 0:
                    flip[r] = not flip[r]
            for c in range(4):
                out[t, r, c] = -q[t, r, c] if flip[r] else q[t, r, c]
    return out


# -- rotations relative to others, as rotation vectors -----------------------------------------


@compiled
def _log_between(a, b, res, normalize):
    """res (n, 3) = log(a^-1 b) for rows (n, 4) of unit quats (transforms.quat_log_between);
    with ``normalize``, the rows of ``a`` are first scaled to length 1, in place (the
    smoothing's base, a mean of quats)."""
    for n in range(a.shape[0]):
        ax, ay, az, aw = a[n, 0], a[n, 1], a[n, 2], a[n, 3]
        if normalize:
            norm = math.sqrt(((ax * ax + ay * ay) + az * az) + aw * aw)
            ax, ay, az, aw = ax / norm, ay / norm, az / norm, aw / norm
            a[n, 0], a[n, 1], a[n, 2], a[n, 3] = ax, ay, az, aw
        r = _hamilton(-ax, -ay, -az, aw, b[n, 0], b[n, 1], b[n, 2], b[n, 3])
        res[n, 0], res[n, 1], res[n, 2] = _log(r[0], r[1], r[2], r[3])


@compiled
def _exp_after(a, v, out):
    """out (n, 4) = a exp(v) for rows (n, 4) of unit quats and (n, 3) rotation vectors
    (transforms.quat_exp_after)."""
    for n in range(a.shape[0]):
        e = _exp(v[n, 0], v[n, 1], v[n, 2])
        out[n, 0], out[n, 1], out[n, 2], out[n, 3] = _hamilton(
            a[n, 0], a[n, 1], a[n, 2], a[n, 3], e[0], e[1], e[2], e[3]
        )


# -- limbs along the camera's ray (clean.depth) ----------------------------------------------


@helper
def _unit3(x, y, z):
    """The vector scaled to length 1 (zero stays zero): transforms.unit."""
    n = math.sqrt(x * x + y * y + z * z)
    if n > 0:
        return x / n, y / n, z / n
    return x, y, z


@compiled
def _limb_rays(now_pos, pos0, camera, j, tip, near_cos, current, back, near):
    """clean.depth.resolve_depth's hypotheses for bone j -> tip on every frame: the
    bone's direction now (``current`` (F, 3)), the captured one reflected in depth about
    the camera's ray (``back``), and whether the bone is within acos(near_cos) of the
    ray (``near`` (F,)). ``camera`` (F, 3), or (1, 3) for a phone that stood still."""
    for f in range(now_pos.shape[0]):
        c = f if camera.shape[0] > 1 else 0
        cx, cy, cz = _unit3(
            now_pos[f, tip, 0] - now_pos[f, j, 0],
            now_pos[f, tip, 1] - now_pos[f, j, 1],
            now_pos[f, tip, 2] - now_pos[f, j, 2],
        )
        dx, dy, dz = _unit3(
            pos0[f, tip, 0] - pos0[f, j, 0], pos0[f, tip, 1] - pos0[f, j, 1], pos0[f, tip, 2] - pos0[f, j, 2]
        )
        vx, vy, vz = _unit3(pos0[f, j, 0] - camera[c, 0], pos0[f, j, 1] - camera[c, 1], pos0[f, j, 2] - camera[c, 2])
        along = dx * vx + dy * vy + dz * vz
        current[f, 0], current[f, 1], current[f, 2] = cx, cy, cz
        back[f, 0], back[f, 1], back[f, 2] = dx - 2 * along * vx, dy - 2 * along * vy, dz - 2 * along * vz
        near[f] = abs(along) > near_cos


@compiled
def _in_parent_frame(parent_q, vectors, out):
    """out (F, K, 3): vectors (F, K, 3) rotated by the inverses of parent_q (F, 4)."""
    for f in range(vectors.shape[0]):
        x, y, z, w = -parent_q[f, 0], -parent_q[f, 1], -parent_q[f, 2], parent_q[f, 3]
        for k in range(vectors.shape[1]):
            out[f, k, 0], out[f, k, 1], out[f, k, 2] = _rotate(
                x, y, z, w, vectors[f, k, 0], vectors[f, k, 1], vectors[f, k, 2]
            )


@compiled
def _hinge_flexion(local, axis, margin, out):
    """clean.depth._hyperextension's costs: for (F, 3, 3) ``local`` (the upper bone and
    the bone's two hypotheses in the parent's frame) and the hinge's unit ``axis`` (3,),
    out[f, k] = max(0, -flexion - margin), flexion the signed angle about the axis from
    the upper bone to hypothesis k."""
    ax, ay, az = axis[0], axis[1], axis[2]
    for f in range(local.shape[0]):
        ux, uy, uz = local[f, 0, 0], local[f, 0, 1], local[f, 0, 2]
        for k in range(2):
            hx, hy, hz = local[f, 1 + k, 0], local[f, 1 + k, 1], local[f, 1 + k, 2]
            cx, cy, cz = uy * hz - uz * hy, uz * hx - ux * hz, ux * hy - uy * hx
            flex = math.atan2(cx * ax + cy * ay + cz * az, ux * hx + uy * hy + uz * hz)
            out[f, k] = max(0.0, -flex - margin)


# -- two-bone IK over the frames of a take (clean.feet) ------------------------------------
# (here, beside the helpers it uses: numba's cache of a kernel checks its own file only)


@helper
def _between(ux, uy, uz, vx, vy, vz):
    """The smallest rotation taking direction u onto v: transforms.quat_between."""
    nu = math.sqrt(ux * ux + uy * uy + uz * uz)
    nv = math.sqrt(vx * vx + vy * vy + vz * vz)
    ux, uy, uz, vx, vy, vz = ux / nu, uy / nu, uz / nu, vx / nv, vy / nv, vz / nv
    c = ux * vx + uy * vy + uz * vz
    if c < -1 + 1e-9:  # opposite: half a turn about an axis perpendicular to u
        px, py, pz = -uz, 0.0, ux  # u x (0, 1, 0)
        if math.sqrt(px * px + py * py + pz * pz) < 1e-6:
            px, py, pz = 0.0, uz, -uy  # u x (1, 0, 0)
        n = math.sqrt(px * px + py * py + pz * pz)
        return px / n, py / n, pz / n, 0.0
    x, y, z, w = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx, 1.0 + c
    n = math.sqrt(x * x + y * y + z * z + w * w)
    return x / n, y / n, z / n, w / n


@compiled
def _two_bone(q, world_q, pos, rows, hip, knee, ankle, hip_parent, target, foot_world):
    """clean.feet._two_bone_ik's steps, a row at a time (see there), in place on q."""
    for i in range(len(rows)):
        f = rows[i]
        hx, hy, hz = pos[f, hip, 0], pos[f, hip, 1], pos[f, hip, 2]
        kx, ky, kz = pos[f, knee, 0] - hx, pos[f, knee, 1] - hy, pos[f, knee, 2] - hz  # knee - hip
        sx, sy, sz = (
            pos[f, ankle, 0] - pos[f, knee, 0],
            pos[f, ankle, 1] - pos[f, knee, 1],
            pos[f, ankle, 2] - pos[f, knee, 2],
        )
        l1 = math.sqrt(kx * kx + ky * ky + kz * kz)
        l2 = math.sqrt(sx * sx + sy * sy + sz * sz)
        tx, ty, tz = target[i, 0] - hx, target[i, 1] - hy, target[i, 2] - hz
        nt = math.sqrt(tx * tx + ty * ty + tz * tz)
        d = min(max(nt, abs(l1 - l2) + 1e-6), l1 + l2 - 1e-6)
        ux, uy, uz = tx / nt, ty / nt, tz / nt
        along = kx * ux + ky * uy + kz * uz
        px, py, pz = kx - along * ux, ky - along * uy, kz - along * uz
        pn = math.sqrt(px * px + py * py + pz * pz)
        if pn > 1e-6:
            px, py, pz = px / max(pn, 1e-12), py / max(pn, 1e-12), pz / max(pn, 1e-12)
        else:  # u x (1, 0, 0)
            fn = math.sqrt(uz * uz + uy * uy) + 1e-12
            px, py, pz = 0.0, uz / fn, -uy / fn
        cos_a = min(max((l1 * l1 + d * d - l2 * l2) / (2 * l1 * d), -1.0), 1.0)
        sin_a = math.sqrt(1 - cos_a * cos_a)
        nkx, nky, nkz = l1 * (cos_a * ux + sin_a * px), l1 * (cos_a * uy + sin_a * py), l1 * (cos_a * uz + sin_a * pz)
        # hip: turn the thigh onto the new knee, in the world
        d1 = _between(kx, ky, kz, nkx, nky, nkz)
        gp = world_q[f, hip_parent]
        t = _hamilton(d1[0], d1[1], d1[2], d1[3], gp[0], gp[1], gp[2], gp[3])
        t = _hamilton(-gp[0], -gp[1], -gp[2], gp[3], t[0], t[1], t[2], t[3])
        qh = _hamilton(t[0], t[1], t[2], t[3], q[f, hip, 0], q[f, hip, 1], q[f, hip, 2], q[f, hip, 3])
        q[f, hip, 0], q[f, hip, 1], q[f, hip, 2], q[f, hip, 3] = qh
        g_hip = _hamilton(gp[0], gp[1], gp[2], gp[3], qh[0], qh[1], qh[2], qh[3])
        # knee: turn the (moved) shin onto the new ankle (a_new - k_new = u d - (k_new - h))
        shin = _rotate(d1[0], d1[1], d1[2], d1[3], sx, sy, sz)
        d2 = _between(shin[0], shin[1], shin[2], ux * d - nkx, uy * d - nky, uz * d - nkz)
        g_old = _hamilton(
            g_hip[0], g_hip[1], g_hip[2], g_hip[3], q[f, knee, 0], q[f, knee, 1], q[f, knee, 2], q[f, knee, 3]
        )
        g_knee = _hamilton(d2[0], d2[1], d2[2], d2[3], g_old[0], g_old[1], g_old[2], g_old[3])
        qk = _hamilton(-g_hip[0], -g_hip[1], -g_hip[2], g_hip[3], g_knee[0], g_knee[1], g_knee[2], g_knee[3])
        q[f, knee, 0], q[f, knee, 1], q[f, knee, 2], q[f, knee, 3] = qk
        fw = foot_world[i]
        qa = _hamilton(-g_knee[0], -g_knee[1], -g_knee[2], g_knee[3], fw[0], fw[1], fw[2], fw[3])
        q[f, ankle, 0], q[f, ankle, 1], q[f, ankle, 2], q[f, ankle, 3] = qa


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


@_frame_fk.numpy_path
def _frame_fk_numpy(q, joints, parent, offset, root, rots, poss):
    x, y, z, w = q[joints].T
    m = np.empty((len(joints), 3, 3))  # the local rotations' matrices, as the loop writes them
    m[:, 0, 0], m[:, 0, 1], m[:, 0, 2] = 1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)
    m[:, 1, 0], m[:, 1, 1], m[:, 1, 2] = 2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)
    m[:, 2, 0], m[:, 2, 1], m[:, 2, 2] = 2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)
    for k in range(len(joints)):
        j, p = joints[k], parent[k]
        if p < 0:
            rots[j], poss[j] = m[k], root
            continue
        pj = joints[p]
        rots[j] = rots[pj] @ m[k]
        poss[j] = poss[pj] + rots[pj] @ offset[k]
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


# -- the live cleaner's gate and filters (clean.live), one frame --------------------------------


@compiled
def _joint_gate(q, last_raw, held, gate, max_frames, glitch, glitch_frames):
    """clean.live's glitch gate for the joints of one frame, in place: ``q`` (J, 4) the
    frame, ``last_raw`` the frame before, ``held`` (J, 4) the pose each joint left
    (updated), ``gate`` (J,) radians, ``max_frames`` (J,), ``glitch`` (J,) bools and
    ``glitch_frames`` (J,) ints (updated): a joint stepping further than its gate opens a
    glitch, which ends when the capture jumps back towards the pose it left, comes back
    within the gate of it, or has lasted ``max_frames``."""
    for j in range(q.shape[0]):
        x, y, z, w = q[j, 0], q[j, 1], q[j, 2], q[j, 3]
        rx, ry, rz, rw = last_raw[j, 0], last_raw[j, 1], last_raw[j, 2], last_raw[j, 3]
        hx, hy, hz, hw = held[j, 0], held[j, 1], held[j, 2], held[j, 3]
        step = _geodesic(x, y, z, w, rx, ry, rz, rw)
        away = _geodesic(x, y, z, w, hx, hy, hz, hw)
        jumped = step > gate[j]
        if glitch[j]:
            left = _geodesic(rx, ry, rz, rw, hx, hy, hz, hw)
            glitch[j] = not ((jumped and away < left) or away <= gate[j] or glitch_frames[j] >= max_frames[j])
        else:
            glitch[j] = jumped
        if glitch[j]:
            glitch_frames[j] += 1
        else:
            glitch_frames[j] = 0
            for c in range(4):
                held[j, c] = q[j, c]


@compiled
def _filter_step(ring, newest, q, skip, root_ring, root, skip_root, taps, root_taps, out, out_root):
    """clean.live's filters for one frame: frame t into the rings after row ``newest``
    (a skipped joint, or root, keeps the value it had at t - 1; each rotation on the
    hemisphere of its value at t - 1), then ``out`` (J, 4) the taps' blend of each
    joint's last L rotations, normalised, and ``out_root`` (3,) the root taps' blend of
    its positions. ``ring`` (L, J, 4), ``root_ring`` (L, 3); ``taps`` (J, L) and
    ``root_taps`` (L,), tap k for the frame k back. Returns the row frame t went to."""
    n_rows = ring.shape[0]
    new = (newest + 1) % n_rows
    for j in range(q.shape[0]):
        src = ring[newest, j] if skip[j] else q[j]
        dot = src[0] * ring[newest, j, 0] + src[1] * ring[newest, j, 1] + src[2] * ring[newest, j, 2]
        sign = -1.0 if dot + src[3] * ring[newest, j, 3] < 0 else 1.0
        for c in range(4):
            ring[new, j, c] = sign * src[c]
    for c in range(3):
        root_ring[new, c] = root_ring[newest, c] if skip_root else root[c]
    for j in range(q.shape[0]):
        m0 = m1 = m2 = m3 = 0.0
        for k in range(n_rows):
            row = (new - k) % n_rows
            w = taps[j, k]
            m0 += w * ring[row, j, 0]
            m1 += w * ring[row, j, 1]
            m2 += w * ring[row, j, 2]
            m3 += w * ring[row, j, 3]
        norm = math.sqrt(m0 * m0 + m1 * m1 + m2 * m2 + m3 * m3)
        out[j, 0], out[j, 1], out[j, 2], out[j, 3] = m0 / norm, m1 / norm, m2 / norm, m3 / norm
    for c in range(3):
        total = 0.0
        for k in range(n_rows):
            total += root_taps[k] * root_ring[(new - k) % n_rows, c]
        out_root[c] = total
    return new


@_filter_step.numpy_path
def _filter_step_numpy(ring, newest, q, skip, root_ring, root, skip_root, taps, root_taps, out, out_root):
    n_rows = ring.shape[0]
    new = (newest + 1) % n_rows
    src = np.where(skip[:, None], ring[newest], q)
    ring[new] = np.where(((src * ring[newest]).sum(axis=1) < 0)[:, None], -src, src)
    root_ring[new] = root_ring[newest] if skip_root else root
    rows = (new - np.arange(n_rows)) % n_rows  # row k: the frame k back
    m = np.einsum("jk,kjc->jc", taps, ring[rows])
    out[:] = m / np.sqrt((m * m).sum(axis=1, keepdims=True))
    out_root[:] = root_taps @ root_ring[rows]
    return new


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


@_rigid.numpy_path
def _rigid_numpy(m, tolerance):
    a = m[:, :3, :3].astype(np.float64)
    dots = np.einsum("nrk,nck->nrc", a, a)  # every pair of the bases' rows
    return bool((np.abs(dots - np.eye(3)) < tolerance).all())  # NaN is not rigid either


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
    one, flag, count = np.ones(1), np.zeros(1, np.bool_), np.zeros(1, np.int64)
    _joint_gate(q, q, q.copy(), one, count, flag, count.copy())
    _filter_step(
        np.tile(q, (2, 1, 1)),
        0,
        q,
        flag,
        np.zeros((2, 3)),
        np.zeros(3),
        False,
        np.full((1, 2), 0.5),
        np.full(2, 0.5),
        q.copy(),
        np.zeros(3),
    )
    all_rigid(np.eye(4, dtype=np.float32)[None], 1e-4)  # a take's matrices as read


@helper
def _clamp_yxz(x, y, z, w, lim):
    """A unit quat with its intrinsic YXZ angles (R = Ry(a) Rx(b) Rz(c), scipy's "YXZ")
    clipped to ``lim`` (6,) radians (a low, a high, b low, b high, c low, c high):
    extremities.evidence.clamp_yxz for one row; returns the quat and how far (radians)
    the farthest angle lay beyond its range."""
    a = math.atan2(2.0 * (x * z + w * y), 1.0 - 2.0 * (x * x + y * y))
    b = math.asin(min(max(-2.0 * (y * z - w * x), -1.0), 1.0))
    c = math.atan2(2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z))
    ca, cb, cc = min(max(a, lim[0]), lim[1]), min(max(b, lim[2]), lim[3]), min(max(c, lim[4]), lim[5])
    beyond = max(abs(a - ca), abs(b - cb), abs(c - cc))
    sa, sb, sc = math.sin(0.5 * ca), math.sin(0.5 * cb), math.sin(0.5 * cc)
    wa, wb, wc = math.cos(0.5 * ca), math.cos(0.5 * cb), math.cos(0.5 * cc)
    px, py, pz, pw = _hamilton(0.0, sa, 0.0, wa, sb, 0.0, 0.0, wb)
    qx, qy, qz, qw = _hamilton(px, py, pz, pw, 0.0, 0.0, sc, wc)
    return qx, qy, qz, qw, beyond


@compiled
def _clamp_rows(q, lim, out, beyond):
    """_clamp_yxz over rows: (n, 4) -> out (n, 4), beyond (n,)."""
    for n in range(out.shape[0]):
        out[n, 0], out[n, 1], out[n, 2], out[n, 3], beyond[n] = _clamp_yxz(q[n, 0], q[n, 1], q[n, 2], q[n, 3], lim)
    return out


@compiled
def _foot_rows(leg, foot, toes, shin, height, weight, shape, lim, toe_lim, out_foot, out_toes):
    """extremities.feet.foot_rows over rows (see there): ``shape`` (5,) the planted
    ankle height, the ball of the foot's rest y and z from the ankle (metres), the
    push-off gain and the heel's dead band; ``lim``, ``toe_lim`` (6,) YXZ limits."""
    planted, by, bz, gain, dead = shape[0], shape[1], shape[2], shape[3], shape[4]
    r = math.sqrt(by * by + bz * bz)
    for n in range(out_foot.shape[0]):
        lx, ly, lz, lw = leg[n, 0], leg[n, 1], leg[n, 2], leg[n, 3]
        cx, cy, cz, cw = _hamilton(lx, ly, lz, lw, foot[n, 0], foot[n, 1], foot[n, 2], foot[n, 3])
        psi = math.atan2(2.0 * (cx * cz + cw * cy), 1.0 - 2.0 * (cx * cx + cy * cy))
        hy, hw = math.sin(0.5 * psi), math.cos(0.5 * psi)
        # in contact: flat, or pivoting on the ball once the heel is up
        raised = max(height[n] - planted - dead, 0.0)
        pivot = 0.0
        if raised > 0.0:
            h = min(max(planted + raised, -r), r)
            pivot = max(math.acos(min(max(-h / r, -1.0), 1.0)) - math.atan2(bz, by), 0.0)
        tx, ty, tz, tw = _hamilton(0.0, hy, 0.0, hw, math.sin(0.5 * pivot), 0.0, 0.0, math.cos(0.5 * pivot))
        # between contacts: ARKit's rigid foot, plus push-off as the shin leans back
        lean = math.atan2(shin[n, 0] * math.sin(psi) + shin[n, 2] * math.cos(psi), -shin[n, 1])
        push = 0.5 * gain * max(-lean, 0.0)
        sx, sy, sz, sw = _hamilton(cx, cy, cz, cw, math.sin(push), 0.0, 0.0, math.cos(push))
        fx, fy, fz, fw = _slerp4(sx, sy, sz, sw, tx, ty, tz, tw, weight[n])
        # relative to the shin, within the ankle's limits
        ax, ay, az, aw = _hamilton(-lx, -ly, -lz, lw, fx, fy, fz, fw)
        ax, ay, az, aw, _ = _clamp_yxz(ax, ay, az, aw, lim)
        out_foot[n, 0], out_foot[n, 1], out_foot[n, 2], out_foot[n, 3] = ax, ay, az, aw
        gx, gy, gz, gw = _hamilton(lx, ly, lz, lw, ax, ay, az, aw)
        # the toes flat on the floor (the heading), as far as the contact weighs
        kx, ky, kz, kw = _hamilton(-gx, -gy, -gz, gw, 0.0, hy, 0.0, hw)
        ox, oy, oz, ow = _slerp4(toes[n, 0], toes[n, 1], toes[n, 2], toes[n, 3], kx, ky, kz, kw, weight[n])
        ox, oy, oz, ow, _ = _clamp_yxz(ox, oy, oz, ow, toe_lim)
        out_toes[n, 0], out_toes[n, 1], out_toes[n, 2], out_toes[n, 3] = ox, oy, oz, ow
    return out_foot


@compiled
def _share_rows(chain_q, wanted, weights, out):
    """head.share_over_chain's loop: per row, the residual wanted * inverse(product of
    the chain) split along its axis by ``weights``, each piece acting in the chain
    parent's frame (conjugated through the new chain above the joint)."""
    for n in range(chain_q.shape[0]):
        tx, ty, tz, tw = 0.0, 0.0, 0.0, 1.0
        for j in range(chain_q.shape[1]):
            tx, ty, tz, tw = _hamilton(
                tx, ty, tz, tw, chain_q[n, j, 0], chain_q[n, j, 1], chain_q[n, j, 2], chain_q[n, j, 3]
            )
        dx, dy, dz, dw = _hamilton(wanted[n, 0], wanted[n, 1], wanted[n, 2], wanted[n, 3], -tx, -ty, -tz, tw)
        vx, vy, vz = _log(dx, dy, dz, dw)
        px, py, pz, pw = 0.0, 0.0, 0.0, 1.0  # the new chain down to joint j's parent
        for j in range(chain_q.shape[1]):
            sx, sy, sz, sw = _exp(weights[j] * vx, weights[j] * vy, weights[j] * vz)
            ax, ay, az, aw = _hamilton(-px, -py, -pz, pw, sx, sy, sz, sw)
            ax, ay, az, aw = _hamilton(ax, ay, az, aw, px, py, pz, pw)
            ax, ay, az, aw = _hamilton(
                ax, ay, az, aw, chain_q[n, j, 0], chain_q[n, j, 1], chain_q[n, j, 2], chain_q[n, j, 3]
            )
            out[n, j, 0], out[n, j, 1], out[n, j, 2], out[n, j, 3] = ax, ay, az, aw
            px, py, pz, pw = _hamilton(px, py, pz, pw, ax, ay, az, aw)
    return out
