"""Limbs reflected in depth: the solver's classic error for a bone along the camera's ray.

Seen from the camera, a bone pointing at it (or away) looks the same reflected in
depth: d' = d - 2 (d . v) v, v the unit ray from the camera to the joint. For each
limb bone, parents first, every frame has two hypotheses - the bone as it is, and
reflected back - and the most continuous sequence wins (Viterbi: the cost of a step
is the angle the bone turns, plus a small prior a frame for each reflection, plus,
for elbows and knees, how far a hypothesis bends the hinge backwards - the hinge's
axis fitted to the frames off the ray - plus, for arms, how seldom the take's bone
points that way in its parent's frame on those frames); the reflection is only open where the
bone is near the ray. Needs the camera's position
in the motion's world (ARKit's world origin is the phone).
"""

from __future__ import annotations

import numpy as np

from .. import arkit
from ..intervals import true_runs
from ..motion import Motion
from ..skeleton import depth_levels, forward_kinematics
from ..transforms import compiled_rows, quat_apply, quat_between, quat_inverse, turn_in_world, unit

HINGE_MARGIN = np.radians(15.0)  # backwards bending up to this is noise, not a wrong pose
ATYPICAL_SD = np.radians(20.0)
ATYPICAL_FLOOR = 1e-2  # a density floor: the prior's cost stays bounded
ATYPICAL_WEIGHT = 0.1  # radians a frame per unit of negative log density
SMOOTH_STEP_COS = np.cos(np.radians(20.0))  # a step smaller than this at a run's ends is no jump
MIN_CAMERA_DISTANCE_M = 1.0  # ARKit needs the whole body in view: the phone stands metres away
# A limb within acos(DEPTH_COS) = 60 degrees of the camera's ray may be reflected in depth;
# DEPTH_PRIOR: radians a frame, what believing a reflection costs offline
DEPTH_COS = 0.5
DEPTH_PRIOR = 0.005


def resolve_depth(
    motion: Motion, camera: np.ndarray, near_cos: float = DEPTH_COS, prior: float = DEPTH_PRIOR
) -> tuple[Motion, np.ndarray]:
    """The motion with reflected limb bones reflected back, and the (F, J) mask of the
    frames and joints that were (``camera``: the camera's position in the motion's
    world, metres, (3,) for a phone that stood still or (F, 3) per frame; ``near_cos``:
    the bone within acos of the ray; ``prior``: radians a frame that believing a
    reflection costs)."""
    names, parents = motion.skeleton.names, motion.skeleton.parents
    mask = np.zeros((motion.n_frames, len(names)), bool)
    bones = limb_bones(names, parents)
    if not bones or motion.n_frames < 3:
        return motion, mask
    q = motion.rotations.copy()
    # the limbs, the ends of their bones, and the joints above them: all this stage reads
    targets = [j for j, _ in bones] + [tip for _, tip in bones]
    world0, pos0 = forward_kinematics(parents, q, motion.translations, targets)
    now_q, now_pos = world0, pos0  # copied when a reflection first changes them
    for j, tip in bones:
        current, back, near = _rays(now_pos, pos0, camera, j, tip, near_cos)
        hyps = np.stack([current, back], axis=1)  # (F, 2, 3)
        unary = np.zeros((len(current), 2))
        unary[:, 1] = prior
        if names[j] in arkit.HINGE_JOINTS and parents[j] > 0:
            upper = unit(now_pos[:, j] - now_pos[:, parents[j]])
            unary += _hyperextension(upper, now_q[:, parents[j]], hyps, ~near)
        if names[j] in arkit.ARM_JOINTS:
            unary[near] += _atypical(now_q[:, parents[j]], hyps, ~near, near)
        flipped = _jumped_runs(_best_states(current, back, near, unary), current, back)
        if not flipped.any():
            continue
        rows = np.flatnonzero(flipped)
        delta = quat_between(current[rows], back[rows])
        gp = now_q[rows, parents[j]]
        q[rows, j] = turn_in_world(q[rows, j], delta, gp)
        mask[rows, j] = True
        if now_pos is pos0:
            now_q, now_pos = world0.copy(), pos0.copy()
        # the subtree moved on those rows: refresh its pose there for the limbs below
        now_q[rows], now_pos[rows] = forward_kinematics(parents, q[rows], motion.translations[rows], targets)
    out = motion.replace(q)
    return out, mask


def _jumped_runs(flipped: np.ndarray, current: np.ndarray, back: np.ndarray) -> np.ndarray:
    """The (F,) reflected frames ``flipped`` less the runs at whose every end the capture
    moved on smoothly: the bone's direction (F, 3) ``current`` stepped less than
    acos(SMOOTH_STEP_COS) between the frames either side of the end, and less than its
    reflection ``back`` (F, 3) would have. A reflection
    arrives as a jump of the capture (to the mirror image); the priors, summed over a
    run of a pose the take seldom shows, had flipped a flawless capture's forearm by
    150 degrees for 19 frames with no jump at either end. A run at the take's start and
    end both is kept (nothing to tell it by)."""
    if not flipped.any():
        return flipped
    out = flipped.copy()
    edges = np.flatnonzero(np.diff(np.concatenate([[0], flipped.astype(np.int8), [0]])))
    for a, b in zip(edges[::2], edges[1::2]):
        smooth = []  # per end of the run: the capture moved on smoothly, the reflection would not
        if a > 0:
            step = np.dot(current[a - 1], current[a])
            smooth.append(step > SMOOTH_STEP_COS and step > np.dot(current[a - 1], back[a]))
        if b < len(flipped):
            step = np.dot(current[b], current[b - 1])
            smooth.append(step > SMOOTH_STEP_COS and step > np.dot(current[b], back[b - 1]))
        if smooth and all(smooth):
            out[a:b] = False
    return out


def limb_bones(names: list[str], parents: np.ndarray) -> list[tuple[int, int]]:
    """The limb bones the depth stages test, parents first: (joint, the child its bone
    runs to) for each of arkit.LIMB_JOINTS present with a child."""
    level = {int(j): d for d, joints in enumerate(depth_levels(parents)) for j in joints}
    limbs = sorted((names.index(n) for n in arkit.LIMB_JOINTS if n in names), key=level.__getitem__)
    return [(j, int(np.flatnonzero(parents == j)[0])) for j in limbs if (parents == j).any()]


def _rays(
    now_pos: np.ndarray, pos0: np.ndarray, camera: np.ndarray, j: int, tip: int, near_cos: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bone j -> tip's two hypotheses on every frame: its direction now (F, 3), the
    captured one reflected in depth about the camera's ray (F, 3) (a reflected bone's
    true direction), and (F,) whether the captured bone is within acos(near_cos) of the
    ray. ``now_pos``, ``pos0``: (F, J, 3) world positions now and as captured, metres;
    ``camera``: (3,) or (F, 3). Many frames run as one compiled loop (the same steps)."""
    if compiled_rows(len(now_pos)):
        from ..frame_kernels import _limb_rays

        n = len(now_pos)
        current, back, near = np.empty((n, 3)), np.empty((n, 3)), np.empty(n, bool)
        cam = np.ascontiguousarray(np.asarray(camera, np.float64).reshape(-1, 3))
        _limb_rays(now_pos, pos0, cam, j, tip, near_cos, current, back, near)
        return current, back, near
    current = unit(now_pos[:, tip] - now_pos[:, j])
    d0 = unit(pos0[:, tip] - pos0[:, j])
    v = unit(pos0[:, j] - camera)
    along = np.sum(d0 * v, axis=-1)
    return current, d0 - 2 * along[:, None] * v, np.abs(along) > near_cos


def _in_parent(parent_q: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """(F, K, 3) world vectors (F, K, 3) in the frame of the (F, 4) world rotations."""
    if compiled_rows(vectors.size // 3):
        from ..frame_kernels import _in_parent_frame

        out = np.empty(vectors.shape)
        _in_parent_frame(np.ascontiguousarray(parent_q), np.ascontiguousarray(vectors), out)
        return out
    return quat_apply(quat_inverse(parent_q)[:, None], vectors)


def _hyperextension(upper: np.ndarray, parent_q: np.ndarray, hyps: np.ndarray, trusted: np.ndarray) -> np.ndarray:
    """(F, 2) cost (radians) of each hypothesis bending a hinge (elbow, knee) backwards
    beyond HINGE_MARGIN. ``upper`` (F, 3): the parent bone; ``parent_q`` (F, 4) its world
    rotation; ``hyps`` (F, 2, 3) the bone's two directions; ``trusted`` (F,) frames off
    the camera ray, from which the hinge's axis (in the parent's frame) and its
    forward sense are fitted."""
    local = _in_parent(parent_q, np.concatenate([upper[:, None], hyps], axis=1))  # (F, 3, 3)
    up_l = local[:, 0]
    bend = np.cross(up_l, local[:, 1])  # (F, 3): along the hinge axis, length sin(flexion)
    use = trusted & (np.linalg.norm(bend, axis=-1) > np.sin(np.radians(20)))
    if use.sum() < 10:
        return np.zeros(hyps.shape[:2])
    w, vecs = np.linalg.eigh(bend[use].T @ bend[use])
    axis = vecs[:, -1]
    if np.median(bend[use] @ axis) < 0:
        axis = -axis
    out = np.zeros(hyps.shape[:2])
    if compiled_rows(len(out)):  # the loop below as one compiled loop (libm's atan2)
        from ..frame_kernels import _hinge_flexion

        _hinge_flexion(local, np.ascontiguousarray(axis), HINGE_MARGIN, out)
        return out
    for k in range(2):
        h_l = local[:, 1 + k]
        flex = np.arctan2(np.cross(up_l, h_l) @ axis, np.sum(up_l * h_l, axis=-1))
        out[:, k] = np.maximum(0.0, -flex - HINGE_MARGIN)
    return out


def _atypical(parent_q: np.ndarray, hyps: np.ndarray, trusted: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """(R, 2) cost (radians) on the R frames ``rows`` (bools) of each hypothesis for
    pointing where this take's bone seldom points: ATYPICAL_WEIGHT times the negative
    log of a kernel density (von Mises-Fisher, ATYPICAL_SD wide) of the bone's
    direction in its parent's frame over the trusted frames (off the camera ray),
    relative to the likelier hypothesis. ``parent_q`` (F, 4), ``hyps`` (F, 2, 3)."""
    n_rows = int(rows.sum())
    if trusted.sum() < 10 or not n_rows:
        return np.zeros((n_rows, 2))
    inv = quat_inverse(parent_q)
    seen = quat_apply(inv[trusted], hyps[trusted, 0])
    seen = seen[:: max(1, len(seen) // 400)]
    kappa = 1.0 / ATYPICAL_SD**2
    out = np.zeros((n_rows, 2))
    for k in range(2):
        h_l = quat_apply(inv[rows], hyps[rows, k])
        density = np.exp(kappa * (h_l @ seen.T - 1.0)).mean(axis=1)
        out[:, k] = -np.log(density + ATYPICAL_FLOOR)
    return ATYPICAL_WEIGHT * (out - out.min(axis=1, keepdims=True))


def _best_states(current: np.ndarray, back: np.ndarray, allowed: np.ndarray, unary: np.ndarray) -> np.ndarray:
    """(F,) bools: where the bone is better taken reflected back. Each run of frames
    where reflection is open is decided on its own, from the frame before it to the
    frame after it (both as they are); ``unary`` (F, 2) is each state's own cost."""
    out = np.zeros(len(allowed), bool)
    for a, b in true_runs(allowed):
        lo, hi = max(a - 1, 0), min(b + 1, len(allowed))
        hyp = np.stack([current[lo:hi], back[lo:hi]], axis=1)  # (n, 2, 3)
        step = np.arccos(np.clip(np.einsum("fai,fbi->fab", hyp[:-1], hyp[1:]), -1, 1))
        open_ = allowed[lo:hi].copy()
        if lo < a:
            open_[0] = False
        if hi > b:
            open_[-1] = False
        out[lo:hi] |= _viterbi(step, open_, unary[lo:hi])
    return out


def _viterbi(step: np.ndarray, allowed: np.ndarray, unary: np.ndarray) -> np.ndarray:
    """The cheapest sequence of two states (0 as it is, 1 reflected back) given (n-1, 2, 2)
    transition costs and (n, 2) costs of each state; state 1 is only open where allowed."""
    n = len(allowed)
    big = 1e9
    add0 = unary[:, 0].tolist()
    add = np.where(allowed, unary[:, 1], big).tolist()
    s = step.reshape(-1, 4).tolist()  # plain floats: two states, a short loop
    c0, c1 = add0[0], add[0]
    back = [(0, 0)] * n
    for t in range(1, n):
        s00, s01, s10, s11 = s[t - 1]
        a0, b0 = c0 + s00, c1 + s10
        a1, b1 = c0 + s01, c1 + s11
        p0 = 0 if a0 <= b0 else 1
        p1 = 0 if a1 <= b1 else 1
        c0 = min(a0, b0) + add0[t]
        c1 = min(a1, b1) + add[t]
        back[t] = (p0, p1)
    state = np.zeros(n, bool)
    k = 0 if c0 <= c1 else 1
    for t in range(n - 1, -1, -1):
        state[t] = k == 1
        k = back[t][k]
    return state
