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

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from . import arkit
from .errors import ArmocapError
from .motion import Motion
from .resample import resample
from .skeleton import Skeleton
from .take import Take, lost_gaps, never_moving

ROOT_MODES = ("start", "world", "in-place")
FLOOR_MODES = ("auto", "none")
JOINT_SETS = ("body", "all")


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

    def check(self) -> None:
        for name, value, allowed in (
            ("root", self.root, ROOT_MODES),
            ("floor", self.floor, FLOOR_MODES),
            ("joints", self.joints, JOINT_SETS),
        ):
            if value not in allowed:
                raise ArmocapError(f"--{name} must be one of {', '.join(allowed)}, not {value!r}")
        if self.fps is not None and not (np.isfinite(self.fps) and self.fps > 0):
            raise ArmocapError(f"--fps must be a positive number, not {self.fps}")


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
        the capture), ``joint_set``, ``source_frames``, ``warnings``.
    """
    options = options or ConvertOptions()
    options.check()
    warnings = list(take.warnings)
    names, parents = take.names, take.parents
    keep = _joint_subset(take, options.joints, warnings)
    kept_parents = parents[keep]

    valid_frame = take.tracked.copy()
    if not valid_frame.any():
        raise ArmocapError("the take has no tracked frame")
    valid = np.broadcast_to(valid_frame[:, None], (take.n_frames, take.n_joints)).copy()
    if take.joint_tracked is not None:
        per_joint = valid & take.joint_tracked
        has_any = per_joint.any(axis=0)
        valid[:, has_any] = per_joint[:, has_any]  # a joint never flagged tracked keeps the frame flag

    # Captured local rotations (quats) and translations of the kept joints.
    if take.space == "local":
        local = take.transforms[:, keep]
        q_local = _quats(local[..., :3, :3])
        t_local = local[..., :3, 3]
    else:
        need = np.unique(np.concatenate([keep, parents[keep[1:]]])) if len(keep) > 1 else keep
        model = take.transforms
        q_model = np.zeros((take.n_frames, take.n_joints, 4))
        q_model[:, need] = _quats(model[:, need][..., :3, :3])
        q_local = np.empty((take.n_frames, len(keep), 4))
        q_local[:, 0] = q_model[:, keep[0]]
        t_local = np.empty((take.n_frames, len(keep), 3))
        t_local[:, 0] = model[:, keep[0], :3, 3]
        if len(keep) > 1:
            kj, kp = keep[1:], parents[keep[1:]]
            q_local[:, 1:] = _mul(_inv(q_model[:, kp]), q_model[:, kj])
            rp = model[:, kp][..., :3, :3]
            t_local[:, 1:] = np.einsum("fjik,fji->fjk", rp, model[:, kj][..., :3, 3] - model[:, kp][..., :3, 3])

    # Hold the last good value over lost frames and untracked joints.
    hold = _hold_index(valid[:, keep])
    q_local = np.take_along_axis(q_local, hold[..., None], axis=0)
    t_local = np.take_along_axis(t_local, hold[..., None], axis=0)
    anchor_idx = _hold_index(valid_frame[:, None])[:, 0]
    anchors = take.anchors[anchor_idx]

    neutral_model = take.neutral_model()
    q_neutral = _quats(neutral_model[keep, :3, :3])  # (K, 4)
    remap = -np.ones(take.n_joints, np.int64)
    remap[keep] = np.arange(len(keep))
    kp_local = remap[kept_parents[1:]]

    # Q_j = N_p L_j N_j^-1; root: G_0 = A L_0 N_0^-1
    rotations = np.empty_like(q_local)
    if len(keep) > 1:
        rotations[:, 1:] = _mul(_mul(q_neutral[kp_local][None], q_local[:, 1:]), _inv(q_neutral[1:])[None])
    q_anchor = _quats(anchors[:, :3, :3])
    rotations[:, 0] = _mul(_mul(q_anchor, q_local[:, 0]), _inv(q_neutral[0])[None])
    root_pos = anchors[:, :3, 3] + np.einsum("fij,fj->fi", anchors[:, :3, :3], t_local[:, 0])

    # Offsets: the captured bones, world-aligned by the parent's neutral rotation.
    valid_kept = valid[:, keep]
    offsets = np.zeros((len(keep), 3))
    spread = 0.0
    if len(keep) > 1:
        med = _masked_median(t_local[:, 1:], valid_kept[:, 1:])
        offsets[1:] = Rotation.from_quat(q_neutral[kp_local]).apply(med)
        lengths = np.linalg.norm(t_local[:, 1:], axis=-1)
        lengths = np.where(valid_kept[:, 1:], lengths, np.nan)
        spread = float(np.nanmax(np.nanmax(lengths, 0) - np.nanmin(lengths, 0)))

    untracked = never_moving(q_local, valid_kept)
    untracked[0] = False
    frozen = []
    if options.freeze_untracked:
        rotations[:, untracked] = [0.0, 0.0, 0.0, 1.0]
        frozen = [names[keep[k]] for k in np.flatnonzero(untracked)]

    # Root motion relative to the first tracked frame.
    first = int(np.argmax(valid_frame))
    if options.root in ("start", "in-place"):
        forward = Rotation.from_quat(rotations[first, 0]).apply([0.0, 0.0, 1.0])
        heading = Rotation.from_euler("y", np.arctan2(forward[0], forward[2]))
        start = root_pos[first] * [1.0, 0.0, 1.0]
        root_pos = heading.inv().apply(root_pos - start)
        rotations[:, 0] = (heading.inv() * Rotation.from_quat(rotations[:, 0])).as_quat()
        if options.root == "in-place":
            root_pos[:, [0, 2]] = 0.0

    floor_shift = 0.0
    if options.floor == "auto":
        floor_shift = -_lowest_foot(take, valid_frame)
        root_pos[:, 1] += floor_shift

    gaps = lost_gaps(take.tracked, take.times)
    skeleton = _output_skeleton(take, keep, offsets)
    translations = np.broadcast_to(skeleton.offsets, (take.n_frames, len(keep), 3)).copy()
    translations[:, 0] = root_pos
    motion = Motion(skeleton, take.fps, rotations, translations)
    fps = options.fps or take.fps
    motion = resample(motion, take.times, fps)
    motion.info = {
        "gaps": gaps,
        "lost_frames": int((~take.tracked).sum()),
        "untracked": [names[keep[k]] for k in np.flatnonzero(untracked)],
        "frozen": frozen,
        "floor_shift_m": floor_shift,
        "bone_length_spread_m": spread,
        "joint_set": options.joints if len(keep) < take.n_joints or options.joints == "all" else "all",
        "source_frames": take.n_frames,
        "warnings": warnings,
    }
    return motion


def _quats(m: np.ndarray) -> np.ndarray:
    shape = m.shape[:-2]
    return Rotation.from_matrix(m.reshape(-1, 3, 3)).as_quat().reshape(shape + (4,))


def _mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    a, b = np.broadcast_arrays(a, b)
    return (Rotation.from_quat(a.reshape(-1, 4)) * Rotation.from_quat(b.reshape(-1, 4))).as_quat().reshape(a.shape)


def _inv(q: np.ndarray) -> np.ndarray:
    out = np.array(q, dtype=np.float64, copy=True)
    out[..., :3] *= -1.0
    return out


def _hold_index(valid: np.ndarray) -> np.ndarray:
    """(F, K) bools -> (F, K) frame index of the last valid frame at or before each
    frame (the first valid one before any), per column."""
    n = valid.shape[0]
    idx = np.where(valid, np.arange(n)[:, None], -1)
    idx = np.maximum.accumulate(idx, axis=0)
    first = np.argmax(valid, axis=0)
    return np.where(idx < 0, first[None, :], idx)


def _masked_median(x: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """(F, K, 3) values, (F, K) mask -> (K, 3) median over the masked frames."""
    y = np.where(mask[..., None], x, np.nan)
    med = np.nanmedian(y, axis=0)
    return np.where(np.isnan(med), x[0], med)


def _lowest_foot(take: Take, valid_frame: np.ndarray) -> float:
    """The lowest world height of the foot and toe joints (of every joint when the
    skeleton has no ARKit foot names) over the tracked frames, metres."""
    feet = [take.names.index(n) for n in arkit.FOOT_JOINTS if n in take.names] or list(range(take.n_joints))
    model = take.model_transforms()[valid_frame][:, feet]
    anchors = take.anchors[valid_frame]
    heights = anchors[:, None, 1, 3] + np.einsum("fk,fjk->fj", anchors[:, 1, :3], model[..., :3, 3])
    return float(heights.min())


def _joint_subset(take: Take, joints: str, warnings: list[str]) -> np.ndarray:
    if joints == "all":
        return np.arange(take.n_joints)
    missing = [n for n in arkit.BODY_JOINTS if n not in take.names]
    if missing:
        warnings.append(f"--joints body needs ARKit's joint names ({missing[0]} is missing): writing all joints")
        return np.arange(take.n_joints)
    return np.array(sorted(take.names.index(n) for n in arkit.BODY_JOINTS))


def _output_skeleton(take: Take, keep: np.ndarray, offsets: np.ndarray) -> Skeleton:
    """The output skeleton, with End Sites on its leaves: at the dropped child named in
    arkit.BODY_END_SITES, above the head, or along the last bone."""
    neutral = take.neutral_model()
    n_pos = neutral[:, :3, 3]
    names = take.names
    remap = -np.ones(take.n_joints, np.int64)
    remap[keep] = np.arange(len(keep))
    parents = np.where(take.parents[keep] >= 0, remap[np.maximum(take.parents[keep], 0)], -1)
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
