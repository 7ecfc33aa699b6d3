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

from collections import deque
from dataclasses import dataclass, replace

import numpy as np

from . import arkit
from .choices import FLOOR_MODES, JOINT_SETS, MAX_FPS, ROOT_MODES
from .errors import ArmocapError
from .finite import check_motion
from .io.take_chunks import TakeChunks
from .machine import cores, worker_pool
from .motion import Motion
from .resample import resample_arrays
from .skeleton import Skeleton, with_ancestors
from .take import UNTRACKED_TOLERANCE_RAD, Take, lost_gaps, select_joints
from .transforms import NUMPY_OPS, QuatOps, compiled_rows, quat_apply, quat_from_matrix, quat_inverse
from .vision import observed_frames

_CHUNK = 1024  # frames per chunk


@dataclass
class ConvertOptions:
    """How to turn a take into a motion.

    root: "start" (horizontal position and heading relative to the first tracked
        frame), "world" (the anchor as captured) or "in-place" (as start, with no
        horizontal translation); None: the input's own default, "start" for a take and
        "world" for a motion (a BVH stays where its file puts it).
    floor: "auto" (shift vertically so the lowest foot or toe joint over the take is
        at y = 0) or "none" (keep ARKit's heights, whose origin is the phone); None:
        "auto" for a take, "none" for a motion.
    joints: "body" (solved joints and what reaches them, see arkit.BODY_JOINTS) or "all".
    freeze_untracked: write joints that never move as zero rotation.
    fps: output frame rate; None keeps the take's nominal rate.
    """

    root: str | None = None
    floor: str | None = None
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

    def for_take(self) -> "ConvertOptions":
        """These options with a take's defaults filled in (root "start", floor "auto").

        >>> ConvertOptions().for_take().root, ConvertOptions(floor="none").for_take().floor
        ('start', 'none')
        """
        return replace(self, root=self.root or "start", floor=self.floor or "auto")

    def for_motion(self) -> "ConvertOptions":
        """These options with a motion's (a BVH's) defaults filled in (root "world",
        floor "none": as the file has it).

        >>> ConvertOptions().for_motion().root, ConvertOptions(root="in-place").for_motion().root
        ('world', 'in-place')
        """
        return replace(self, root=self.root or "world", floor=self.floor or "none")

    def check(self) -> None:
        for name, value, allowed in (
            ("root", self.root, ROOT_MODES),
            ("floor", self.floor, FLOOR_MODES),
            ("joints", self.joints, JOINT_SETS),
        ):
            if value is None and name != "joints":
                continue
            if value not in allowed:
                raise ArmocapError(f"--{name} must be one of {', '.join(allowed)}, not {value!r}")
        if self.fps is not None and not (np.isfinite(self.fps) and 0 < self.fps <= MAX_FPS):
            raise ArmocapError(f"--fps must be a number in (0, {MAX_FPS:g}], not {self.fps}")


def take_to_motion(take: Take | TakeChunks, options: ConvertOptions | None = None) -> Motion:
    """Convert a take into a Motion whose zero pose is the take's neutral T-pose.

    Args:
        take: the capture (metres, ARKit world and model spaces): a Take, or a take
            file opened in chunks (io.take_chunks; ``armocap.open_take``), which is read
            twice, a chunk at a time - once for the take-wide facts (tracking, the
            floor), once to convert - so memory holds the motion, not the take.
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
    if isinstance(take, Motion):  # a BVH's: the same options, as convert applies them
        return motion_with_options(take, options)
    options = (options or ConvertOptions()).for_take()
    options.check()
    assert options.root is not None and options.floor is not None  # for_take fills them
    own_warnings: list[str] = []
    if isinstance(take, TakeChunks):
        chunks, head = take, take.head
        keep = joint_subset(head, options.joints, own_warnings)
        work = keep  # the kept joints among the chunks' joints
    else:  # in memory: the joints read only (the kept ones, and the feet for the floor), nor checked for scale
        head = take
        keep = joint_subset(take, options.joints, own_warnings)
        feet = arkit.floor_joints(take.names) if options.floor == "auto" else []
        read = with_ancestors(take.parents, list(keep) + feet)
        chunks = TakeChunks.of(select_joints(take, np.flatnonzero(read)) if not read.all() else take)
        work = np.searchsorted(np.flatnonzero(read), keep)
    scan = _scan(chunks, options.floor == "auto")
    names = head.names
    valid_frame, valid = _validity(scan, chunks.head.n_joints)
    frames = _convert_frames(chunks, work, scan, valid_frame, valid[:, work])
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
        floor_shift = -scan.lowest_foot
        root_pos[:, 1] += floor_shift

    skeleton = output_skeleton(head, keep, frames.offsets)
    out_fps = options.fps or head.fps
    # resampled before the translations are made: one motion in memory at a time, not two
    rotations, root_pos = resample_arrays(scan.times, out_fps, rotations, root_pos[:, None])
    spread = frames.spread
    del frames
    translations = np.broadcast_to(skeleton.offsets, (len(rotations), len(keep), 3)).copy()
    translations[:, 0] = root_pos[:, 0]
    motion = Motion(skeleton, out_fps, rotations, translations)
    motion.info = {
        "gaps": lost_gaps(scan.tracked, scan.times),
        "lost_frames": int((~scan.tracked).sum()),
        "untracked": [names[keep[k]] for k in np.flatnonzero(untracked)],
        "frozen": frozen,
        "floor_shift_m": floor_shift,
        "bone_length_spread_m": spread,
        "joint_set": options.joints if len(keep) < head.n_joints or options.joints == "all" else "all",
        "source_frames": len(scan.times),
        "warnings": scan.warnings + own_warnings,
        "basis_scale": scan.basis_scale,
    }
    if scan.vision_frames:  # only then: a take without observations keeps today's info
        motion.info["vision_frames"] = scan.vision_frames
    return check_motion(motion, "converting the take")


def motion_with_options(motion: Motion, options: ConvertOptions | None = None) -> Motion:
    """A motion (a BVH's, metres, +Y up) placed and timed as ``options`` say, as
    take_to_motion places a take: ``root`` on the hips' travel and heading ("start":
    relative to the hips' horizontal position and heading at frame 0; "in-place": as
    start, with the hips kept over the origin), the figure moved as one through its
    root joint; ``floor="auto"``: the lowest point of the feet
    (joints named as feet or toes in any naming.CONVENTIONS, and their End Sites; every
    joint when none is) over the motion at y = 0, ``fps``: resampled. A motion's
    defaults (None) keep it as it is. ``info["floor_shift_m"]`` holds the shift (metres).

    >>> from armocap.skeleton import Skeleton
    >>> sk = Skeleton(["Hips", "LeftFoot"], np.array([-1, 0]), np.array([[0, 0, 0], [0, -0.9, 0.0]]))
    >>> m = Motion(sk, 30.0, np.tile([0, 0, 0, 1.0], (2, 2, 1)), np.array([[[1, 1, 2], [0, -0.9, 0]]] * 2))
    >>> placed = motion_with_options(m, ConvertOptions(root="in-place", floor="auto"))
    >>> placed.translations[:, 0].round(6).tolist(), round(placed.info["floor_shift_m"], 6)
    ([[0.0, 0.9, 0.0], [0.0, 0.9, 0.0]], -0.1)
    """
    from .resample import resample

    options = (options or ConvertOptions()).for_motion()
    options.check()
    if options.root != "world" or options.floor == "auto":
        translations = motion.translations.copy()
        euler = motion.euler_channels  # kept when the rotations stay: a BVH rewritten bit for bit
        rotations = None
        if options.root != "world":
            rotations = motion.rotations.copy()
            hips = _hips(motion.skeleton.names)
            world_q, world_p = motion.world()
            # the whole figure turned and moved as one (through the root joint), by the
            # hips' heading and place: files whose root is a static joint above the hips
            # (Bandai Namco's joint_Root, Unity's Reference) travel in the hips
            origin = root_origin(world_q[0, hips], world_p[0, hips])
            rotations[:, 0], translations[:, 0] = apply_root_origin(rotations[:, 0], translations[:, 0], origin)
            if options.root == "in-place":
                heading_inv, start = origin
                travel = quat_apply(heading_inv, world_p[:, hips] - start)  # the hips' placed path
                translations[:, 0, [0, 2]] -= travel[:, [0, 2]]
        info = dict(motion.info)
        if options.floor == "auto":
            shift = -_lowest_foot(motion.replace(rotations=rotations, translations=translations))
            translations[:, 0, 1] += shift
            info["floor_shift_m"] = shift
        channels = motion.position_channels.copy()
        channels[0] = True  # the root now travels
        if rotations is None and euler is None:
            rotations = motion.rotations
        motion = Motion(
            motion.skeleton,
            motion.fps,
            rotations,
            translations,
            channels,
            motion.rotation_order,
            info,
            euler=euler if rotations is None else None,
        )
    if options.fps is not None and options.fps != motion.fps:
        motion = resample(motion, np.arange(motion.n_frames) / motion.fps, options.fps)
    return check_motion(motion, "placing the motion")


def _hips(names: list[str]) -> int:
    """The index of the hips among joint ``names`` (in any naming convention), else 0."""
    from .naming import guess_names

    sources = guess_names(names).sources
    return sources.index("hips_joint") if "hips_joint" in sources else 0


def _lowest_foot(motion: Motion) -> float:
    """The lowest height (metres) over the motion of its feet and toes (by name, in any
    naming convention) and their End Sites; of every joint when no foot is named."""
    from .naming import guess_names

    sources = guess_names(motion.skeleton.names).sources
    feet = [k for k, s in enumerate(sources) if s in arkit.FOOT_JOINTS]
    feet = feet or list(range(motion.skeleton.n_joints))
    world_q, world_p = motion.world()
    lowest = float(world_p[:, feet, 1].min())
    for k in feet:
        end = motion.skeleton.end_sites.get(k)
        if end is not None:
            tips = world_p[:, k] + quat_apply(world_q[:, k], np.broadcast_to(end, world_p[:, k].shape))
            lowest = min(lowest, float(tips[:, 1].min()))
    return lowest


@dataclass
class _Scan:
    """The take-wide facts of a first pass over a take's frames: (F,) times (seconds),
    tracked, (F, J) joint_tracked or None, (F, 4, 4) anchors; the lowest foot height
    (metres, ARKit's world); the transforms (J, 4, 4) of the frames a joint's first
    valid one can be (``rows``, by frame); the reading's warnings and basis scale."""

    times: np.ndarray
    tracked: np.ndarray
    joint_tracked: np.ndarray | None
    anchors: np.ndarray
    lowest_foot: float
    rows: dict[int, np.ndarray]
    warnings: list[str]
    basis_scale: dict | None
    vision_frames: int = 0  # frames carrying camera observations


def _scan(chunks: TakeChunks, floor: bool = True) -> _Scan:
    """The first pass (see _Scan); the lowest foot only when ``floor`` (else inf)."""
    tracked, joint_tracked, anchors = [], [], []
    rows: dict[int, np.ndarray] = {}
    lowest = np.inf
    observed = 0
    n_joints = chunks.head.n_joints
    found_frame = False  # the first tracked frame's transforms are kept
    found_joint = np.zeros(n_joints, bool)  # and each joint's first tracked frame's
    for first, piece in chunks.chunks(_CHUNK):
        jt = piece.joint_tracked
        tracked.append(piece.tracked)
        joint_tracked.append(jt)
        anchors.append(piece.anchors)
        observed += observed_frames(piece.vision)
        if piece.tracked.any():
            if floor:
                lowest = min(lowest, lowest_foot(piece, piece.tracked))
            wanted = []
            if not found_frame:
                wanted.append(int(np.argmax(piece.tracked)))
                found_frame = True
            per_joint = piece.tracked[:, None] & (np.ones((1, n_joints), bool) if jt is None else jt)
            new = per_joint.any(axis=0) & ~found_joint
            wanted += np.argmax(per_joint[:, new], axis=0).tolist()
            found_joint |= new
            for k in set(wanted):
                rows[first + k] = np.array(piece.transforms[k])
    report = chunks.report
    assert report is not None  # the pass completed
    jt_all = None
    if any(jt is not None for jt in joint_tracked):
        jt_all = np.concatenate(
            [np.ones((len(t), n_joints), bool) if jt is None else jt for t, jt in zip(tracked, joint_tracked)]
        )
    return _Scan(
        report.times,
        np.concatenate(tracked),
        jt_all,
        np.concatenate(anchors),
        lowest,
        rows,
        report.warnings,
        report.basis_scale,
        observed,
    )


def _validity(scan: _Scan, n_joints: int) -> tuple[np.ndarray, np.ndarray]:
    """(F,) the frames with the body tracked, and (F, J) per joint: tracked frame and
    joint (a joint never flagged tracked keeps the frame's flag); ArmocapError when no
    frame is tracked."""
    valid_frame = scan.tracked.copy()
    if not valid_frame.any():
        raise ArmocapError("the take has no tracked frame")
    valid = np.broadcast_to(valid_frame[:, None], (len(valid_frame), n_joints)).copy()
    if scan.joint_tracked is not None:
        per_joint = valid & scan.joint_tracked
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


def _convert_frames(
    chunks: TakeChunks, keep: np.ndarray, scan: _Scan, valid_frame: np.ndarray, valid_kept: np.ndarray
) -> _Frames:
    """The second pass: every frame's rotations and root position, holding the last
    good value over lost frames and untracked joints, and the bones. A chunk at a time
    (whole-take temporaries of a long take cost more in page faults than in
    arithmetic), converted on every core (numpy releases the GIL in its kernels) while
    the next is read.

    A joint holds its last good local transform: its own matrix and its parent's from
    the frame where it was last valid (before its first valid frame, that frame's),
    carried from chunk to chunk."""
    head = chunks.head
    anchor_idx = _hold_index(valid_frame[:, None])[:, 0]
    q_neutral = quat_from_matrix(head.neutral_model()[keep, :3, :3])  # (K, 4)
    kp_local = _kept_parent_index(head, keep)
    parents = head.parents[keep[1:]]  # the kept joints' parents among all joints
    n_frames, n_keep = len(scan.times), len(keep)
    rotations = np.empty((n_frames, n_keep, 4))
    root_pos = np.empty((n_frames, 3))
    first_valid = np.argmax(valid_kept, axis=0)  # (K,)
    carry_model = np.stack([scan.rows[int(f)][j] for f, j in zip(first_valid, keep)])  # (K, 4, 4)
    carry_parent = np.array([scan.rows[int(f)][p] for f, p in zip(first_valid[1:], parents)]).reshape(-1, 4, 4)
    anchor_first = scan.anchors[anchor_idx[first_valid[0]]][None]
    model_space = head.space == "model"
    q_ref, _, _ = rows_to_rotations(
        model_space, carry_model[None], carry_parent[None] if model_space else None, kp_local, q_neutral, anchor_first
    )
    cos_tol = np.cos(UNTRACKED_TOLERANCE_RAD / 2)
    from .frame_kernels import _model_rotations  # (numba itself loads on its first call)

    q_n_inv = quat_inverse(q_neutral)

    def g_room() -> np.ndarray:
        return np.empty((n_keep, 4))  # a thread's own

    # ARKit's bones are rigid to micrometres: a sample of frames suffices
    sample = np.arange(0, n_frames, max(1, n_frames // 4096))
    all_kept = len(keep) == head.n_joints

    def convert_chunk(
        rows: slice, model: np.ndarray, parent: np.ndarray | None, anchors: np.ndarray, picks: np.ndarray
    ):
        whole = model_space and parent is None and model.dtype == anchors.dtype == np.float64
        if whole and compiled_rows(model.shape[0] * n_keep):
            # whole frames: the steps below as one compiled loop, the same bits (in float64,
            # as numpy's steps take them: a take made in code may hold float32)
            q, lengths, moved = rotations[rows], np.empty((len(model), n_keep - 1)), np.zeros(n_keep, bool)
            _model_rotations(model, kp_local, q_n_inv, anchors, q_ref[0], cos_tol, q, lengths, moved, g_room())
            root_t = model[:, 0, :3, 3]
        else:
            q, root_t, lengths = rows_to_rotations(model_space, model, parent, kp_local, q_neutral, anchors)
            rotations[rows] = q
            # Q_j is the local rotation conjugated by a constant: it moves exactly when L_j does
            moved = (np.abs(np.sum(q * q_ref, axis=-1)) < cos_tol).any(axis=0)
        root_pos[rows] = anchors[:, :3, 3] + np.einsum("fij,fj->fi", anchors[:, :3, :3], root_t)
        bones = None
        if n_keep > 1 and len(picks):
            bones = rows_to_bones(model_space, model[picks], None if parent is None else parent[picks], kp_local)
        if n_keep == 1:
            return moved, np.zeros(0), np.zeros(0), bones
        return moved, lengths.min(axis=0), lengths.max(axis=0), bones

    parts = []
    with worker_pool() as pool:
        pending: deque = deque()
        for first, piece in chunks.chunks(_CHUNK, frames=n_frames):  # a recording may have grown since
            n = piece.n_frames
            rows = slice(first, first + n)
            held = valid_kept[rows]
            kept = piece.transforms if all_kept else piece.transforms[:, keep]
            parent: np.ndarray | None = None
            if held.all():  # every joint valid: the rows as they are, parents among them
                model = kept
                last_parent = piece.transforms[-1, parents]
            else:  # each joint's last valid row, from this chunk or carried in
                idx = np.maximum.accumulate(np.where(held, np.arange(1, n + 1)[:, None], 0), axis=0)
                model = np.concatenate([carry_model[None], kept])[idx, np.arange(n_keep)]
                if model_space:
                    own = np.concatenate([carry_parent[None], piece.transforms[:, parents]])
                    parent = own[idx[:, 1:], np.arange(n_keep - 1)]
                last_parent = parent[-1] if parent is not None else piece.transforms[-1, parents]
            carry_model, carry_parent = np.array(model[-1]), np.array(last_parent)
            anchors = scan.anchors[anchor_idx[rows]]
            picks = sample[(sample >= first) & (sample < first + n)] - first
            pending.append(pool.submit(convert_chunk, rows, model, parent, anchors, picks))
            while len(pending) > 2 * cores():  # bounded: a file is read as fast as it converts
                parts.append(pending.popleft().result())
        parts += [fut.result() for fut in pending]
    offsets = np.zeros((n_keep, 3))
    spread = 0.0
    if n_keep > 1:
        bones = np.concatenate([p[3] for p in parts if p[3] is not None])
        offsets[1:] = quat_apply(q_neutral[kp_local], _bone_median(bones, valid_kept[sample, 1:]))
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
    root_q: np.ndarray,
    root_pos: np.ndarray,
    origin: tuple[np.ndarray, np.ndarray],
    mode: str = "start",
    ops: QuatOps = NUMPY_OPS,
) -> tuple[np.ndarray, np.ndarray]:
    """Root rotations (..., 4) and positions (..., 3) relative to ``origin`` (see
    ``root_origin``); ``mode="in-place"`` also drops the horizontal travel. ``ops``:
    the quaternion kernels (the live path's per-frame ones for one frame)."""
    heading_inv, start = origin
    root_pos = ops.apply(heading_inv, root_pos - start)
    root_q = ops.multiply(heading_inv, root_q)
    if mode == "in-place":
        root_pos[..., [0, 2]] = 0.0
    return root_q, root_pos


def bvh_rotations(
    take: Take,
    keep: np.ndarray,
    kp_local: np.ndarray,
    q_neutral: np.ndarray,
    hold: np.ndarray,
    anchors: np.ndarray,
    ops: QuatOps = NUMPY_OPS,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """BVH local rotations of the kept joints, joint k taken at frame ``hold[i, k]``
    (see ``rows_to_rotations``); ``anchors`` (n, 4, 4) the anchor of each row."""
    model, parent = _held_rows(take, keep, hold)
    return rows_to_rotations(take.space == "model", model, parent, kp_local, q_neutral, anchors, ops)


def rows_to_rotations(
    model_space: bool,
    rows: np.ndarray,
    parent: np.ndarray | None,
    kp_local: np.ndarray,
    q_neutral: np.ndarray,
    anchors: np.ndarray,
    ops: QuatOps = NUMPY_OPS,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """BVH local rotations from rows of the kept joints' transforms.

    ``rows`` (n, K, 4, 4): model transforms M (``model_space``) or local ones; for model
    transforms, ``parent`` (n, K-1, 4, 4) the parent's model transform of joints 1..
    from the same frame as the joint's own row, or None when each row is one frame
    (the parents are then among the rows: ``kp_local`` (K-1,), the parent of kept
    joints 1.. among the kept joints). ``q_neutral`` (K, 4) the neutral model
    rotations, ``anchors`` (n, 4, 4) each row's anchor.

    With model transforms: Q_j = inverse(M_p N_p^-1) (M_j N_j^-1), the same as
    N_p L_j N_j^-1 with L_j = inverse(M_p) M_j, in two products instead of three.
    The root: Q_0 = A M_0 N_0^-1 with A the anchor.

    Returns (n, K, 4) rotations, (n, 3) the root's captured translation in the
    anchor's frame (metres), and (n, K-1) bone lengths (metres). ``ops``: the quaternion
    kernels (the live path's per-frame ones for a frame).
    """
    mul, from_matrix, inverse = ops.multiply, ops.from_matrix, ops.inverse
    q_n_inv = inverse(q_neutral)[None]  # (1, K, 4)
    q_anchor = from_matrix(anchors[:, :3, :3])
    if not model_space:
        q_local = from_matrix(rows[..., :3, :3])
        q = np.empty_like(q_local)
        q[:, 1:] = mul(mul(q_neutral[kp_local][None], q_local[:, 1:]), q_n_inv[:, 1:])
        q[:, 0] = mul(q_anchor, mul(q_local[:, 0], q_n_inv[:, 0]))
        return q, rows[:, 0, :3, 3], np.linalg.norm(rows[:, 1:, :3, 3], axis=-1)
    g = mul(from_matrix(rows[..., :3, :3]), q_n_inv)  # M_j N_j^-1
    if parent is None:  # whole frames: each model matrix converted once
        g_parent, parent = g[:, kp_local], rows[:, kp_local]
    else:
        g_parent = mul(from_matrix(parent[..., :3, :3]), q_n_inv[:, kp_local])
    q = np.empty_like(g)
    q[:, 1:] = mul(inverse(g_parent), g[:, 1:])
    q[:, 0] = mul(q_anchor, g[:, 0])
    bone = rows[:, 1:, :3, 3] - parent[..., :3, 3]
    b0, b1, b2 = bone[..., 0], bone[..., 1], bone[..., 2]
    return q, rows[:, 0, :3, 3], np.sqrt((b0 * b0 + b1 * b1) + b2 * b2)  # summed in order, as the loop does


def captured_bones(take: Take, keep: np.ndarray, hold: np.ndarray) -> np.ndarray:
    """(n, K-1, 3) the captured bone of each kept joint but the root - its translation
    in its parent's frame, metres - joint k taken at frame ``hold[i, k]``."""
    model, parent = _held_rows(take, keep, hold)
    return rows_to_bones(take.space == "model", model, parent, _kept_parent_index(take, keep))


def rows_to_bones(model_space: bool, rows: np.ndarray, parent: np.ndarray | None, kp_local: np.ndarray) -> np.ndarray:
    """(n, K-1, 3) the captured bones (metres, in the parent's frame) from rows of the
    kept joints' transforms, as ``rows_to_rotations`` takes them."""
    if not model_space:
        return rows[:, 1:, :3, 3]
    if parent is None:
        parent = rows[:, kp_local]
    bone = rows[:, 1:, :3, 3] - parent[..., :3, 3]
    return np.einsum("fjik,fji->fjk", parent[..., :3, :3], bone)


def _kept_parent_index(take: Take, keep: np.ndarray) -> np.ndarray:
    """(K-1,) the parent of kept joints 1.. among the kept joints (-1: not kept)."""
    remap = -np.ones(take.n_joints, np.int64)
    remap[keep] = np.arange(len(keep))
    return remap[take.parents[keep[1:]]]


def _held_rows(take: Take, keep: np.ndarray, hold: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """The kept joints' transforms (n, K, 4, 4) at ``hold`` (n, K) frame indices, and for
    model transforms their parents' (n, K-1, 4, 4) from the same frames - or None when
    whole frames are held (or the take is local), so the parents are among the rows."""
    if (hold == hold[:, :1]).all():
        frames = hold[:, 0]
        if len(frames) > 1 and (np.diff(frames) == 1).all():
            rows = take.transforms[frames[0] : frames[-1] + 1]  # a view, no copy
        else:
            rows = take.transforms[frames]
        return (rows if len(keep) == take.n_joints else rows[:, keep]), None
    if take.space == "local":
        return take.transforms[hold, keep[None, :]], None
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
            sk.end_sites[k] = arkit.head_top(scale)
        elif kids:
            sk.end_sites[k] = (n_pos[kids[0]] - n_pos[j]) * scale
    return sk


def _size_ratio(take: Take, keep: np.ndarray, offsets: np.ndarray) -> float:
    """Captured over neutral skeleton size, to scale End Sites with the captured body."""
    neutral = take.neutral_model()[:, :3, 3]
    n_len = np.linalg.norm(neutral[keep[1:]] - neutral[take.parents[keep[1:]]], axis=-1).sum()
    c_len = np.linalg.norm(offsets[1:], axis=-1).sum()
    return float(c_len / n_len) if n_len > 1e-9 else 1.0
