"""Take -> Motion: rest-pose correction, root motion, floor, lost tracking, resampling.

The proof of the rest correction. Let N_j be joint j's neutral (T-pose) rotation in
model space and W_j its captured world rotation (anchor @ model). A BVH joint's
rest frame is world-aligned, so its world rotation in the BVH must be
G_j = W_j @ inverse(N_j): the identity in the T-pose, and it carries the T-pose
bone offsets (world-aligned, N_p applied) onto the captured bones. The BVH local
rotation is then Q_j = inverse(G_p) @ G_j = N_p @ inverse(W_p) @ W_j @ inverse(N_j)
= N_p @ L_j @ inverse(N_j), with L_j the captured local rotation (the anchor
cancels for every joint but the root). Forward kinematics of the BVH gives joint
positions p_j = p_p + G_p @ offset_j with offset_j = N_p @ l_j, where l_j is the
captured local translation: that is W_p's position plus W_p's rotation applied to
l_j, the captured position. Zero rotations give G = I: the neutral T-pose.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from . import arkit
from .choices import FLOOR_MODES, JOINT_SETS, ROOT_MODES
from .errors import ArmocapError
from .machine import cores
from .motion import Motion
from .resample import resample
from .skeleton import Skeleton
from .choices import MAX_FPS
from .take import UNTRACKED_TOLERANCE_RAD, Take, lost_gaps, remove_basis_scale
from .transforms import quat_apply, quat_from_matrix, quat_inverse, quat_multiply

_CHUNK = 1024  # frames per chunk


@dataclass
class ConvertOptions:
    """How to turn a take into a motion.

    root: "start" (horizontal position and heading relative to the first tracked
        frame), "world" (the anchor as captured) or "in-place" (as start, with no
        horizontal translation).
    floor: "auto" (shift vertically so the lowest foot or toe joint over the take is
        at y = 0) or "none" (keep ARKit's heights, whose origin is the phone).
    joints: "body" (solved joints and what reaches them, see arkit.BODY_JOINTS) or "all".
    freeze_untracked: write joints that never move as zero rotation.
    fps: output frame rate; None keeps the take's nominal rate.
    """

    root: str = "start"
    floor: str = "auto"
    joints: str = "body"
    freeze_untracked: bool = False
    fps: float | None = None

    @classmethod
    def as_captured(cls, joints: str = "all", **others) -> "ConvertOptions":
        """The exact conversion: the root where ARKit put it (its world: the phone at the
        origin), the floor untouched; what the proofs, the lab and cleaning compare.

        >>> ConvertOptions.as_captured("body")
        ConvertOptions(root='world', floor='none', joints='body', freeze_untracked=False, fps=None)
        """
        return cls(root="world", floor="none", joints=joints, **others)

    def check(self) -> None:
        for name, value, allowed in (
            ("root", self.root, ROOT_MODES),
            ("floor", self.floor, FLOOR_MODES),
            ("joints", self.joints, JOINT_SETS),
        ):
            if value not in allowed:
                raise ArmocapError(f"--{name} must be one of {', '.join(allowed)}, not {value!r}")
        if self.fps is not None and not (np.isfinite(self.fps) and 0 < self.fps <= MAX_FPS):
            raise ArmocapError(f"--fps must be a number in (0, {MAX_FPS:g}], not {self.fps}")


def take_to_motion(take: Take, options: ConvertOptions | None = None) -> Motion:
    """Convert a take into a Motion whose zero pose is the take's neutral T-pose.

    Args:
        take: the capture (metres, ARKit world and model spaces).
        options: see ConvertOptions.

    Returns:
        Motion at a constant rate, metres, world-aligned rest frames (+Y up, facing
        +Z at rest). ``info`` holds: ``gaps`` (list of (first_frame, last_frame,
        start_s, end_s) of lost tracking in the take), ``lost_frames``,
        ``untracked`` (names of output joints that never move), ``frozen``
        (those written as zero rotation), ``floor_shift_m``, ``bone_length_spread_m``
        (largest change of a bone's length over the take: how far FK can stray from
        the capture), ``joint_set``, ``source_frames``, ``warnings``, ``basis_scale`` (the
            scale found in the take's matrices and removed, or None).

    >>> from armocap import sample_take
    >>> motion = take_to_motion(sample_take(seconds=1.0), ConvertOptions(joints="body"))
    >>> motion.rotations.shape, motion.translations.shape, motion.fps
    ((60, 30, 4), (60, 30, 3), 60.0)
    >>> motion.skeleton.names[:3], motion.info["lost_frames"]
    (['root', 'hips_joint', 'left_upLeg_joint'], 0)
    """
    options = options or ConvertOptions()
    options.check()
    take = remove_basis_scale(take)  # rigid bases: rotations and offsets from scaled ones are wrong
    warnings = list(take.warnings)
    names = take.names
    keep = joint_subset(take, options.joints, warnings)
    valid_frame, valid = _validity(take)
    frames = _convert_frames(take, keep, valid_frame, valid[:, keep])
    rotations, root_pos = frames.rotations, frames.root_pos

    untracked = ~frames.moved
    untracked[0] = False
    frozen = []
    if options.freeze_untracked:
        rotations[:, untracked] = [0.0, 0.0, 0.0, 1.0]
        frozen = [names[keep[k]] for k in np.flatnonzero(untracked)]

    # Root motion relative to the first tracked frame.
    rotations[:, 0], root_pos = place_root(rotations[:, 0], root_pos, options.root, int(np.argmax(valid_frame)))

    floor_shift = 0.0
    if options.floor == "auto":
        floor_shift = -lowest_foot(take, valid_frame)
        root_pos[:, 1] += floor_shift

    skeleton = output_skeleton(take, keep, frames.offsets)
    translations = np.broadcast_to(skeleton.offsets, (take.n_frames, len(keep), 3)).copy()
    translations[:, 0] = root_pos
    motion = resample(Motion(skeleton, take.fps, rotations, translations), take.times, options.fps or take.fps)
    motion.info = {
        "gaps": lost_gaps(take.tracked, take.times),
        "lost_frames": int((~take.tracked).sum()),
        "untracked": [names[keep[k]] for k in np.flatnonzero(untracked)],
        "frozen": frozen,
        "floor_shift_m": floor_shift,
        "bone_length_spread_m": frames.spread,
        "joint_set": options.joints if len(keep) < take.n_joints or options.joints == "all" else "all",
        "source_frames": take.n_frames,
        "warnings": warnings,
        "basis_scale": take.basis_scale,
    }
    return motion


def _validity(take: Take) -> tuple[np.ndarray, np.ndarray]:
    """(F,) the frames with the body tracked, and (F, J) per joint: tracked frame and
    joint (a joint never flagged tracked keeps the frame's flag); ArmocapError when no
    frame is tracked."""
    valid_frame = take.tracked.copy()
    if not valid_frame.any():
        raise ArmocapError("the take has no tracked frame")
    valid = np.broadcast_to(valid_frame[:, None], (take.n_frames, take.n_joints)).copy()
    if take.joint_tracked is not None:
        per_joint = valid & take.joint_tracked
        has_any = per_joint.any(axis=0)
        valid[:, has_any] = per_joint[:, has_any]
    return valid_frame, valid


@dataclass
class _Frames:
    """What the pass over the take's frames found, on the take's own frames."""

    rotations: np.ndarray  # (F, K, 4) BVH local rotations
    root_pos: np.ndarray  # (F, 3) the root in ARKit's world, metres
    moved: np.ndarray  # (K,) whether each joint's rotation ever moves
    offsets: np.ndarray  # (K, 3) the captured bones, world-aligned (metres)
    spread: float  # the largest change of a bone's length over the take, metres


def _convert_frames(take: Take, keep: np.ndarray, valid_frame: np.ndarray, valid_kept: np.ndarray) -> _Frames:
    """Every frame's rotations and root position, holding the last good value over
    lost frames and untracked joints, and the bones: in frame chunks, which keep the
    temporaries in cache (whole-take temporaries of a long take cost more in page faults
    than in arithmetic), on every core (numpy releases the GIL in its kernels)."""
    hold = _hold_index(valid_kept)
    anchor_idx = _hold_index(valid_frame[:, None])[:, 0]
    q_neutral = quat_from_matrix(take.neutral_model()[keep, :3, :3])  # (K, 4)
    kp_local = _kept_parent_index(take, keep)
    n_frames, n_keep = take.n_frames, len(keep)
    rotations = np.empty((n_frames, n_keep, 4))
    root_pos = np.empty((n_frames, 3))
    first_valid = hold[np.argmax(valid_kept, axis=0), np.arange(n_keep)][None]
    anchor_first = take.anchors[anchor_idx[np.argmax(valid_kept, axis=0)]]
    q_ref, _, _ = bvh_rotations(take, keep, kp_local, q_neutral, first_valid, anchor_first[:1])
    cos_tol = np.cos(UNTRACKED_TOLERANCE_RAD / 2)

    def convert_chunk(f0: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        rows = slice(f0, f0 + _CHUNK)
        anchors = take.anchors[anchor_idx[rows]]
        q, root_t, lengths = bvh_rotations(take, keep, kp_local, q_neutral, hold[rows], anchors)
        rotations[rows] = q
        root_pos[rows] = anchors[:, :3, 3] + np.einsum("fij,fj->fi", anchors[:, :3, :3], root_t)
        # Q_j is the local rotation conjugated by a constant: it moves exactly when L_j does
        moved = (np.abs(np.sum(q * q_ref, axis=-1)) < cos_tol).any(axis=0)
        return moved, lengths.min(axis=0), lengths.max(axis=0)

    # Offsets: the captured bones (median over the tracked frames), world-aligned by the
    # parent's neutral rotation. Held frames repeat tracked ones, so extremes over all
    # frames are extremes over the tracked ones.
    step = max(1, n_frames // 4096)  # ARKit's bones are rigid to micrometres: a sample suffices
    sample = np.arange(0, n_frames, step)

    def bones_chunk(k: int) -> np.ndarray:
        return captured_bones(take, keep, hold[sample[k : k + _CHUNK]])

    with ThreadPoolExecutor(max_workers=cores()) as pool:
        parts = list(pool.map(convert_chunk, range(0, n_frames, _CHUNK)))
        bones = list(pool.map(bones_chunk, range(0, len(sample), _CHUNK))) if n_keep > 1 else []
    offsets = np.zeros((n_keep, 3))
    spread = 0.0
    if n_keep > 1:
        offsets[1:] = quat_apply(q_neutral[kp_local], _bone_median(np.concatenate(bones), valid_kept[sample, 1:]))
        spread = float(np.max(np.max([p[2] for p in parts], 0) - np.min([p[1] for p in parts], 0)))
    return _Frames(rotations, root_pos, np.logical_or.reduce([p[0] for p in parts]), offsets, spread)


def place_root(root_q: np.ndarray, root_pos: np.ndarray, mode: str, first: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Root rotations (F, 4) and positions (F, 3) for a root mode: "world" as they are;
    "start" with horizontal position and heading relative to frame ``first``;
    "in-place" as start without horizontal translation."""
    if mode not in ("start", "in-place"):
        return root_q, root_pos
    return apply_root_origin(root_q, root_pos, root_origin(root_q[first], root_pos[first]), mode)


def root_origin(root_q: np.ndarray, root_pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The origin a root pose defines: (4,) the inverse of its heading (a turn about +Y)
    and (3,) its horizontal position (metres, y = 0), from a (4,) rotation and (3,)
    position in the world."""
    forward = quat_apply(np.asarray(root_q, float), np.array([0.0, 0.0, 1.0]))
    half = -0.5 * np.arctan2(forward[0], forward[2])
    return np.array([0.0, np.sin(half), 0.0, np.cos(half)]), np.asarray(root_pos, float) * [1.0, 0.0, 1.0]


def apply_root_origin(
    root_q: np.ndarray, root_pos: np.ndarray, origin: tuple[np.ndarray, np.ndarray], mode: str = "start"
) -> tuple[np.ndarray, np.ndarray]:
    """Root rotations (..., 4) and positions (..., 3) relative to ``origin`` (see
    ``root_origin``); ``mode="in-place"`` also drops the horizontal travel."""
    heading_inv, start = origin
    root_pos = quat_apply(heading_inv, root_pos - start)
    root_q = quat_multiply(heading_inv, root_q)
    if mode == "in-place":
        root_pos[..., [0, 2]] = 0.0
    return root_q, root_pos


def bvh_rotations(
    take: Take, keep: np.ndarray, kp_local: np.ndarray, q_neutral: np.ndarray, hold: np.ndarray, anchors: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """BVH local rotations of the kept joints, joint k taken at frame ``hold[i, k]``.

    With model transforms M: Q_j = inverse(M_p N_p^-1) (M_j N_j^-1), the same as
    N_p L_j N_j^-1 with L_j = inverse(M_p) M_j, in two products instead of three.
    The root: Q_0 = A M_0 N_0^-1 with A the anchor (rows (n, 4, 4)).
    ``kp_local`` (K-1,) is the parent of kept joints 1.. among the kept joints.

    Returns (n, K, 4) rotations, (n, 3) the root's captured translation in the
    anchor's frame (metres), and (n, K-1) bone lengths (metres).
    """
    q_n_inv = quat_inverse(q_neutral)[None]  # (1, K, 4)
    q_anchor = quat_from_matrix(anchors[:, :3, :3])
    if take.space == "local":
        local = take.transforms[hold, keep[None, :]]
        q_local = quat_from_matrix(local[..., :3, :3])
        q = np.empty_like(q_local)
        q[:, 1:] = quat_multiply(quat_multiply(q_neutral[kp_local][None], q_local[:, 1:]), q_n_inv[:, 1:])
        q[:, 0] = quat_multiply(q_anchor, quat_multiply(q_local[:, 0], q_n_inv[:, 0]))
        return q, local[:, 0, :3, 3], np.linalg.norm(local[:, 1:, :3, 3], axis=-1)
    model, parent = _model_rows(take, keep, hold)
    g = quat_multiply(quat_from_matrix(model[..., :3, :3]), q_n_inv)  # M_j N_j^-1
    if parent is None:  # whole frames held: each model matrix converted once
        g_parent, parent = g[:, kp_local], model[:, kp_local]
    else:
        g_parent = quat_multiply(quat_from_matrix(parent[..., :3, :3]), q_n_inv[:, kp_local])
    q = np.empty_like(g)
    q[:, 1:] = quat_multiply(quat_inverse(g_parent), g[:, 1:])
    q[:, 0] = quat_multiply(q_anchor, g[:, 0])
    bone = model[:, 1:, :3, 3] - parent[..., :3, 3]
    return q, model[:, 0, :3, 3], np.sqrt(np.einsum("fji,fji->fj", bone, bone))


def captured_bones(take: Take, keep: np.ndarray, hold: np.ndarray) -> np.ndarray:
    """(n, K-1, 3) the captured bone of each kept joint but the root - its translation
    in its parent's frame, metres - joint k taken at frame ``hold[i, k]``."""
    if take.space == "local":
        return take.transforms[hold[:, 1:], keep[None, 1:], :3, 3]
    model, parent = _model_rows(take, keep, hold)
    if parent is None:
        parent = model[:, _kept_parent_index(take, keep)]
    bone = model[:, 1:, :3, 3] - parent[..., :3, 3]
    return np.einsum("fjik,fji->fjk", parent[..., :3, :3], bone)


def _kept_parent_index(take: Take, keep: np.ndarray) -> np.ndarray:
    """(K-1,) the parent of kept joints 1.. among the kept joints (-1: not kept)."""
    remap = -np.ones(take.n_joints, np.int64)
    remap[keep] = np.arange(len(keep))
    return remap[take.parents[keep[1:]]]


def _model_rows(take: Take, keep: np.ndarray, hold: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """The kept joints' model transforms (n, K, 4, 4) at ``hold``, and their parents'
    (n, K-1, 4, 4) - or None when whole frames are held, so the parents are among the
    rows (the caller picks them, converting each matrix once)."""
    if (hold == hold[:, :1]).all():
        frames = hold[:, 0]
        if len(frames) > 1 and (np.diff(frames) == 1).all():
            model = take.transforms[frames[0] : frames[-1] + 1]  # a view, no copy
        else:
            model = take.transforms[frames]
        return (model if len(keep) == take.n_joints else model[:, keep]), None
    parents = take.parents[keep[1:]]
    return take.transforms[hold, keep[None, :]], take.transforms[hold[:, 1:], parents[None, :]]


def _hold_index(valid: np.ndarray) -> np.ndarray:
    """(F, K) bools -> (F, K) frame index of the last valid frame at or before each
    frame (the first valid one before any), per column."""
    n = valid.shape[0]
    idx = np.where(valid, np.arange(n)[:, None], -1)
    idx = np.maximum.accumulate(idx, axis=0)
    first = np.argmax(valid, axis=0)
    return np.where(idx < 0, first[None, :], idx)


def _bone_median(t_local: np.ndarray, valid: np.ndarray, samples: int = 4096) -> np.ndarray:
    """(F, K, 3) bone vectors, (F, K) mask -> (K, 3) median over the valid frames, from
    at most ``samples`` evenly spaced frames (ARKit's bones are rigid to micrometres:
    the median of a few thousand frames is the median of all)."""
    step = max(1, len(t_local) // samples)
    x, m = t_local[::step], valid[::step]
    if m.all():
        return np.median(x, axis=0)
    med = np.nanmedian(np.where(m[..., None], x, np.nan), axis=0)
    return np.where(np.isnan(med), x[0], med)


def lowest_foot(take: Take, valid_frame: np.ndarray) -> float:
    """The lowest world height of the foot and toe joints (of every joint when the
    skeleton has no ARKit foot names) over the tracked frames, metres."""
    feet = arkit.floor_joints(take.names)
    lowest = np.inf
    for f0 in range(0, take.n_frames, _CHUNK):
        rows = np.flatnonzero(valid_frame[f0 : f0 + _CHUNK]) + f0
        if not len(rows):
            continue
        if take.space == "model":
            model = take.transforms[rows][:, feet]
        else:
            model = take.model_transforms_of(rows)[:, feet]
        anchors = take.anchors[rows]
        heights = anchors[:, None, 1, 3] + np.einsum("fk,fjk->fj", anchors[:, 1, :3], model[..., :3, 3])
        lowest = min(lowest, float(heights.min()))
    return lowest


def joint_subset(take: Take, joints: str, warnings: list[str]) -> np.ndarray:
    if joints == "all":
        return np.arange(take.n_joints)
    missing = [n for n in arkit.BODY_JOINTS if n not in take.names]
    if missing:
        warnings.append(f"--joints body needs ARKit's joint names ({missing[0]} is missing): writing all joints")
        return np.arange(take.n_joints)
    return np.array(sorted(take.names.index(n) for n in arkit.BODY_JOINTS))


def output_skeleton(take: Take, keep: np.ndarray, offsets: np.ndarray) -> Skeleton:
    """The output skeleton, with End Sites on its leaves: at the dropped child named in
    arkit.BODY_END_SITES, above the head, or along the last bone."""
    neutral = take.neutral_model()
    n_pos = neutral[:, :3, 3]
    names = take.names
    parents = np.concatenate([[-1], _kept_parent_index(take, keep)])  # keep[0] is the root
    sk = Skeleton([names[k] for k in keep], parents, offsets)
    scale = _size_ratio(take, keep, offsets)
    for k in sk.leaves():
        name = sk.names[k]
        j = int(keep[k])
        end_name = arkit.BODY_END_SITES.get(name)
        kids = [c for c in range(take.n_joints) if take.parents[c] == j]
        if end_name in names:
            sk.end_sites[k] = (n_pos[names.index(end_name)] - n_pos[j]) * scale
        elif name == "head_joint":
            sk.end_sites[k] = np.array([0.0, arkit.HEAD_TOP * scale, 0.0])
        elif kids:
            sk.end_sites[k] = (n_pos[kids[0]] - n_pos[j]) * scale
    return sk


def _size_ratio(take: Take, keep: np.ndarray, offsets: np.ndarray) -> float:
    """Captured over neutral skeleton size, to scale End Sites with the captured body."""
    neutral = take.neutral_model()[:, :3, 3]
    n_len = np.linalg.norm(neutral[keep[1:]] - neutral[take.parents[keep[1:]]], axis=-1).sum()
    c_len = np.linalg.norm(offsets[1:], axis=-1).sum()
    return float(c_len / n_len) if n_len > 1e-9 else 1.0
