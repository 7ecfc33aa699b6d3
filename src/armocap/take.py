"""Take: a body-tracking capture as recorded, before any conversion.

All transforms are (..., 4, 4) row-major numpy matrices in metres (the readers turn
the files' column-major numbers into these). World space is ARKit's: right-handed,
+Y up, origin where the AR session started.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from . import compiled as _compiled
from .choices import MAX_FPS
from .errors import ArmocapError
from .frame_kernels import all_rigid
from .intervals import true_runs
from .skeleton import depth_levels, validate_tree
from .transforms import DISTORTION_WARN, SCALE_TOLERANCE, quat_angle, rigid_inverse, split_scale
from .vision import VisionObservations

# a joint whose local rotation never strays this far from its first value is "untracked"
# (ARKit's frozen joints do not change by a single float bit; float32 noise is ~1e-7)
UNTRACKED_TOLERANCE_RAD = 1e-5

# Numbers in a take's matrices beyond this (metres; a rotation's entries are at most 1) are
# damage, not data: finite float32 values near 3e38 overflow once multiplied.
MAX_ABS_VALUE = 1e6


# The time stamps of F frames at ``fps`` may span at most (2 F + fps x SPAN_SLACK_S) / fps
# seconds: lost tracking can leave holes (half the take, or ten seconds in a short one),
# but a span beyond that is a damaged stamp, and resampling it would allocate a grid far
# larger than the data.
SPAN_SLACK_S = 10.0


@dataclass
class Take:
    """A capture.

    Attributes:
        names: (J,) joint names (ARKit: ARSkeletonDefinition.defaultBody3D order).
        parents: (J,) parent indices, -1 for the root, parents before children.
        neutral_local: (J, 4, 4) neutral (T-pose) transform of each joint relative to
            its parent (neutralBodySkeleton3D.jointLocalTransforms).
        fps: nominal frame rate.
        times: (F,) seconds since the take started, increasing.
        anchors: (F, 4, 4) ARBodyAnchor.transform: world transform of the root.
        transforms: (F, J, 4, 4) per-joint transforms, model space (relative to the
            root) when ``space == "model"``, parent space when ``space == "local"``.
        space: "model" or "local".
        tracked: (F,) bool, ARBodyAnchor.isTracked.
        scale: (F,) estimatedScaleFactor.
        joint_tracked: (F, J) bool or None (ARSkeleton.isJointTracked).
        source: free-form facts about the recorder (app, device, settings).
        warnings: what the reader found and worked around (lost frames, a cut tail).
        camera: (F, 4, 4) the phone's camera in ARKit's world per frame
            (ARFrame.camera.transform: world from camera, looking along its -Z), NaN
            where a frame did not say; None when the take does not carry it (a tripod
            at the session's origin is then assumed).
        intrinsics: (F, 3, 3) ARFrame.camera.intrinsics (pixels), NaN where unknown, or None.
        tracking_state, tracking_reason: (F,) ARCamera.trackingState per frame
            ("normal", "limited", "notAvailable"; the reason of a limited state:
            "initializing", "excessiveMotion", "insufficientFeatures",
            "relocalizing"), "" where unknown, or None.
        vision: Vision's hand and face observations, F rows aligned with ``times``
            (armocap.vision.VisionObservations; garbage already dropped and counted in
            its ``dropped``), or None when the take carries none.
        basis_scale: the scale the reader found in the matrices' bases and removed
            ({"anchor", "joints", "neutral"}: (min, max)), or None (see
            ``remove_basis_scale``).
    """

    names: list[str]
    parents: np.ndarray
    neutral_local: np.ndarray
    fps: float
    times: np.ndarray
    anchors: np.ndarray
    transforms: np.ndarray
    space: str = "model"
    # None when made: all tracked, scale 1 (__post_init__ fills them, so they are arrays after)
    tracked: np.ndarray = None  # type: ignore[assignment]
    scale: np.ndarray = None  # type: ignore[assignment]
    joint_tracked: np.ndarray | None = None
    source: dict = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    basis_scale: dict | None = None
    camera: np.ndarray | None = None
    intrinsics: np.ndarray | None = None
    tracking_state: list[str] | None = None
    tracking_reason: list[str] | None = None
    vision: VisionObservations | None = None

    def __post_init__(self) -> None:
        self.parents = np.asarray(self.parents, dtype=np.int64)
        self.times = np.asarray(self.times, dtype=np.float64)
        n = len(self.times)
        if self.tracked is None:
            self.tracked = np.ones(n, bool)
        if self.scale is None:
            self.scale = np.ones(n)
        self.tracked = np.asarray(self.tracked, bool)
        self.scale = np.asarray(self.scale, dtype=np.float64)

    @property
    def n_frames(self) -> int:
        return len(self.times)

    @property
    def n_joints(self) -> int:
        return len(self.names)

    @property
    def duration(self) -> float:
        return float(self.times[-1] - self.times[0]) if self.n_frames else 0.0

    def camera_positions(self) -> np.ndarray | None:
        """(F, 3) the camera's position in ARKit's world per frame, frames without one
        holding the nearest known one; None when no frame has one."""
        if self.camera is None:
            return None
        pos = self.camera[:, :3, 3]
        known = np.isfinite(pos).all(axis=1)
        if not known.any():
            return None
        idx = np.flatnonzero(known)
        k = np.arange(len(pos))
        j = np.searchsorted(idx, k)  # a known frame finds itself: its distance is 0
        after, before = idx[np.minimum(j, len(idx) - 1)], idx[np.maximum(j - 1, 0)]
        return pos[np.where(k - before < after - k, before, after)]

    def neutral_model(self) -> np.ndarray:
        """(J, 4, 4) neutral transforms relative to the root, by forward kinematics."""
        return model_from_local(self.parents, self.neutral_local[None])[0]

    def model_transforms(self) -> np.ndarray:
        """(F, J, 4, 4) joint transforms relative to the root."""
        if self.space == "model":
            return self.transforms
        return model_from_local(self.parents, self.transforms)

    def model_transforms_of(self, frames: np.ndarray) -> np.ndarray:
        """(n, J, 4, 4) joint transforms relative to the root at the given frames."""
        if self.space == "model":
            return self.transforms[frames]
        return model_from_local(self.parents, self.transforms[frames])

    def local_transforms(self) -> np.ndarray:
        """(F, J, 4, 4) joint transforms relative to the parent:
        ``inverse(model[parent]) @ model[j]`` when the take holds model transforms."""
        if self.space == "local":
            return self.transforms
        return local_from_model(self.parents, self.transforms)


def select_joints(take: Take, keep: np.ndarray) -> Take:
    """The take on joints ``keep`` (K,) only: increasing indices that hold every kept
    joint's parent (the root first). Frames are shared where they can be, the joints'
    matrices copied.

    >>> from armocap import sample_take
    >>> legs = select_joints(sample_take(seconds=0.1), np.array([0, 1, 2, 3]))
    >>> legs.names, legs.parents.tolist(), legs.transforms.shape
    (['root', 'hips_joint', 'left_upLeg_joint', 'left_leg_joint'], [-1, 0, 1, 2], (6, 4, 4, 4))
    """
    keep = np.asarray(keep, np.int64)
    remap = -np.ones(take.n_joints, np.int64)
    remap[keep] = np.arange(len(keep))
    parents = np.where(take.parents[keep] < 0, -1, remap[take.parents[keep]])
    if keep[0] != 0 or (parents[1:] < 0).any():
        raise ValueError("the joints kept must hold the root and each kept joint's parent")
    return replace(
        take,
        names=[take.names[k] for k in keep],
        parents=parents,
        neutral_local=take.neutral_local[keep],
        # np.take keeps the frames outermost in memory (``[:, keep]`` puts the joints
        # outermost: every later pass over frames then strides across the whole take)
        transforms=np.take(take.transforms, keep, axis=1),
        joint_tracked=None if take.joint_tracked is None else np.take(take.joint_tracked, keep, axis=1),
    )


def model_from_local(parents: np.ndarray, local: np.ndarray) -> np.ndarray:
    """(F, J, 4, 4) parent-relative transforms -> (F, J, 4, 4) root-relative ones.
    The root's model transform is its local one (the identity in ARKit)."""
    model = np.empty_like(local, dtype=np.float64)
    levels = depth_levels(parents)
    model[:, levels[0]] = local[:, levels[0]]
    for level in levels[1:]:
        model[:, level] = model[:, parents[level]] @ local[:, level]
    return model


def local_from_model(parents: np.ndarray, model: np.ndarray) -> np.ndarray:
    """(F, J, 4, 4) root-relative transforms -> parent-relative ones:
    ``inverse(model[parent]) @ model[j]``; the root keeps its own."""
    local = np.empty_like(model, dtype=np.float64)
    local[:, 0] = model[:, 0]
    local[:, 1:] = rigid_inverse(model[:, parents[1:]]) @ model[:, 1:]
    return local


def plausible(values: np.ndarray) -> np.ndarray:
    """Elementwise: finite and within MAX_ABS_VALUE."""
    return np.abs(values) <= MAX_ABS_VALUE  # False for NaN and infinities too


def validate_take(take: Take, file: str | None = None) -> Take:
    """Check a take read from ``file``: structure errors raise ArmocapError; frames
    with non-finite numbers are marked lost (tracked False) with a warning; the bases
    are made rigid (``remove_basis_scale``).

    Returns the take (modified in place for lost frames; a new one when bases had scale)."""
    validate_header(take, file)
    lost = validate_frames(take, file)
    check_span(take.times, take.fps, file)
    if len(lost):
        take.warnings.append(lost_warning(lost, file))
    if take.vision is not None and take.vision.dropped:
        take.warnings.append(vision_warning(take.vision.dropped, file))
    return remove_basis_scale(take, file)


def validate_header(take: Take, file: str | None = None) -> None:
    """Check what a take holds besides its frames: the joint tree, the neutral pose
    (J, 4, 4), the fps. Raises ArmocapError naming ``file`` and the field."""
    validate_tree(take.names, take.parents, file)
    j = take.n_joints
    if take.neutral_local.shape != (j, 4, 4):
        raise ArmocapError(
            f"neutral_local has {take.neutral_local.shape[0]} matrices for {j} joints", file, "skeleton.neutral_local"
        )
    bad = np.flatnonzero(~plausible(take.neutral_local).all(axis=(1, 2)))
    if len(bad):
        raise ArmocapError(
            f"non-finite number, or one beyond {MAX_ABS_VALUE:g}",
            file,
            f"skeleton.neutral_local, joint {take.names[bad[0]]}",
        )
    if not np.isfinite(take.fps) or not 0 < take.fps <= MAX_FPS:
        raise ArmocapError(f"fps must be a number in (0, {MAX_FPS:g}], not {take.fps}", file, "fps")


def validate_frames(
    take: Take, file: str | None = None, first_frame: int = 0, after: float = -np.inf, where=None
) -> np.ndarray:
    """Check a take's frames - the whole take, or a piece of one whose first frame is
    frame ``first_frame`` of the file and comes after time ``after`` (seconds): array
    shapes, increasing finite time stamps (the span is for ``check_span``, over the
    whole take). Structure errors raise ArmocapError naming the frame (``where(k)``
    labels frame k of the file; default "frame k"). Frames with non-finite numbers, or
    numbers beyond MAX_ABS_VALUE, are marked lost in place (tracked False, identity
    transforms).

    Returns (n,) the lost frames' indices in the file."""
    where = where or frame_label
    j = take.n_joints
    f = take.n_frames
    if f == 0:
        raise ArmocapError("the take has no frames", file, "frames")
    if take.anchors.shape != (f, 4, 4) or take.transforms.shape != (f, j, 4, 4):
        raise ArmocapError("frame arrays do not match the skeleton", file, "frames")
    if take.space not in ("model", "local"):
        raise ArmocapError(f"unknown transform space {take.space!r}", file, "frames")
    if not np.isfinite(take.times).all():
        k = int(np.flatnonzero(~np.isfinite(take.times))[0])
        raise ArmocapError("time stamp is not a finite number", file, f"{where(first_frame + k)}, field 't'")
    times = np.concatenate([[after], take.times])
    back = np.flatnonzero(np.diff(times) <= 0)
    if len(back):
        k = int(back[0])  # the piece's frame k comes after times[k]
        raise ArmocapError(
            f"time stamps must increase ({times[k + 1]} after {times[k]})", file, f"{where(first_frame + k)}, field 't'"
        )
    for name, value, shape in (("camera", take.camera, (f, 4, 4)), ("intrinsics", take.intrinsics, (f, 3, 3))):
        if value is not None and np.shape(value) != shape:
            raise ArmocapError(f"{name} does not match the frames", file, "frames")
    lists: tuple[tuple[str, list | None], ...] = (("state", take.tracking_state), ("reason", take.tracking_reason))
    for name, listed in lists:
        if listed is not None and len(listed) != f:
            raise ArmocapError(f"{name} does not match the frames", file, "frames")
    if take.vision is not None and take.vision.n_frames != f:
        raise ArmocapError("vision does not match the frames", file, "frames")
    if take.joint_tracked is not None and take.joint_tracked.shape != (f, j):
        raise ArmocapError("joint_tracked does not match the skeleton", file, "frames")
    finite = (
        plausible(take.anchors).all(axis=(1, 2))
        & plausible(take.transforms).all(axis=(1, 2, 3))
        & plausible(take.scale)
    )
    lost = np.flatnonzero(~finite)
    if len(lost):
        take.tracked[lost] = False
        take.anchors[lost] = np.eye(4)
        take.transforms[lost] = np.eye(4)
        take.scale[lost] = 1.0
    return lost + first_frame


def frame_label(k: int) -> str:
    """The place of frame k of a file in an error: "frame k" (JSON Lines readers name the line too)."""
    return f"frame {k}"


def vision_warning(dropped: dict[str, int], file: str | None = None) -> str:
    """The warning for Vision observations dropped as garbage (counts by reason)."""
    reasons = ", ".join(f"{reason}: {n}" for reason, n in sorted(dropped.items()))
    return (
        f"{file or 'take'}: {sum(dropped.values())} Vision observation(s) were garbage and dropped ({reasons});"
        " their frames keep the captured pose"
    )


def lost_warning(lost: np.ndarray, file: str | None = None) -> str:
    """The warning for frames ``validate_frames`` marked lost, (n,) indices."""
    shown = ", ".join(str(k) for k in lost[:5]) + (" ..." if len(lost) > 5 else "")
    return (
        f"{file or 'take'}: {len(lost)} frame(s) with non-finite numbers (or beyond {MAX_ABS_VALUE:g}) treated as"
        f" lost (frames {shown})"
    )


def remove_basis_scale(take: Take, file: str | None = None, with_neutral: bool = True) -> Take:
    """``take`` with every transform rigid (a new Take; the same one when it has no
    scale to remove), keeping each joint's world
    position ``anchor @ model`` exactly: ARKit's matrices carry the skeleton's estimated
    scale in their bases (tyrax-mocap normalizes the columns for that reason), and a
    rotation taken from a scaled basis, or an offset measured in a scaled parent frame,
    is wrong. See ``rigid_bases`` for how; what was found goes to ``take.basis_scale``
    ({"anchor", "joints", "neutral"}: (min, max)), and a warning names shear or clearly
    non-uniform scale. ``with_neutral`` False leaves the neutral pose as it is (the live
    link normalizes it once, not per frame)."""
    rigid, found, distorted = rigid_bases(take, with_neutral)
    if found is None:
        return take
    warnings = list(take.warnings)
    if distorted:
        warnings.append(distortion_warning(distorted, file))
    return replace(rigid, basis_scale=found, warnings=warnings)


def distortion_warning(distorted: int, file: str | None = None) -> str:
    """The warning for ``distorted`` matrices with shear or non-uniform scale."""
    return (
        f"{file or 'take'}: {distorted} matrices have shear or non-uniform scale in their bases; "
        "each was taken as its nearest rotation (polar decomposition)"
    )


def rigid_bases(take: Take, with_neutral: bool = True) -> tuple[Take, dict | None, int]:
    """The work of ``remove_basis_scale``, frame by frame (a piece of a take gives the
    frames the whole take would).

    Bases: the rotation nearest each 3x3 (transforms.split_scale). The anchor's scale is
    folded into the model translations (R_a^T A_3 t: the world position a + A_3 t is
    unchanged) on the frames whose anchor has scale; local takes are composed to model
    space with their full matrices first (and back, on the frames that had scale), and
    the neutral pose likewise.

    Returns (the take, rigid: a new Take, or the same one when it has no scale; the
    scale found, {"anchor", "joints", "neutral"}: (min, max), or None when none; how
    many matrices had shear or non-uniform scale)."""
    neutral_rigid = not with_neutral or (split_scale(take.neutral_local)[1] == 1).all()
    if neutral_rigid and _compiled.worth(take.anchors.shape[0] + int(np.prod(take.transforms.shape[:-2]))):
        # every row dot product within a third of the tolerance of the identity's: then
        # split_scale finds scale 1 and distortion < SCALE_TOLERANCE everywhere (what it would
        # find, in one compiled pass instead of its six numpy ones)
        tight = SCALE_TOLERANCE / 3
        if all_rigid(take.anchors, tight) and all_rigid(take.transforms, tight):
            return take, None, 0
    anchors, s_anchor, d_anchor = split_scale(take.anchors)
    stored, s_stored, d_stored = split_scale(take.transforms)  # rigid parts compose to rigid models: check these first
    if (s_anchor == 1).all() and (s_stored == 1).all() and neutral_rigid:
        return take, None, 0
    model_in = take.model_transforms()
    model, s_joint, d_joint = (stored, s_stored, d_stored) if take.space == "model" else split_scale(model_in)
    neutral_local, s_neutral, d_neutral = take.neutral_local, np.ones(1), np.zeros(1)
    if with_neutral:
        neutral_local, s_neutral, d_neutral = rigid_neutral(take.parents, take.neutral_local)
    # the anchor's basis beyond its rotation, applied to the model translations instead
    fold = np.einsum("fki,fkj->fij", anchors[:, :3, :3], take.anchors[:, :3, :3])  # R_a^T A_3
    off = np.flatnonzero(~np.isclose(fold, np.eye(3), rtol=1e-5, atol=SCALE_TOLERANCE).all(axis=(1, 2)))
    if len(off):
        model = model.copy() if model is model_in else model
        model[off, :, :3, 3] = np.einsum("fij,fkj->fki", fold[off], model_in[off, :, :3, 3])
    distorted = sum(int((d > DISTORTION_WARN).sum()) for d in (d_anchor, d_joint, d_neutral))
    transforms = model
    if take.space == "local":  # back to local on the frames that changed; the others as they were, bit for bit
        changed = (s_anchor != 1) | (s_stored != 1).any(axis=1) | (s_joint != 1).any(axis=1)
        changed[off] = True
        transforms = take.transforms.copy()
        transforms[changed] = local_from_model(take.parents, model[changed])
    rigid = replace(take, anchors=anchors, transforms=transforms, neutral_local=neutral_local)
    found = {
        name: (float(s.min()), float(s.max()))
        for name, s in (("anchor", s_anchor), ("joints", s_joint), ("neutral", s_neutral))
    }
    return rigid, found, distorted


def rigid_neutral(parents: np.ndarray, neutral_local: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(J, 4, 4) neutral local transforms with rigid model-space bases (composed with
    their full matrices first, as ``rigid_bases`` does), and (J,) the scale and (J,) the
    distortion of each joint's neutral model basis (see split_scale)."""
    neutral_model, scale, distortion = split_scale(model_from_local(parents, neutral_local[None])[0])
    if (scale != 1).any():
        neutral_local = local_from_model(parents, neutral_model[None])[0]
    return neutral_local, scale, distortion


def merge_found_scale(a: dict, b: dict) -> dict:
    """Two ``rigid_bases`` findings (pieces of one take) as one: the smallest minimum and
    the largest maximum of each."""
    return {k: (min(a[k][0], b[k][0]), max(a[k][1], b[k][1])) for k in a}


def check_span(times: np.ndarray, fps: float, file: str | None = None) -> None:
    """Raise ArmocapError when (F,) increasing time stamps (seconds) span more than F
    frames at ``fps`` can (see SPAN_SLACK_S), naming the frame after the largest step."""
    span = float(times[-1] - times[0]) if len(times) else 0.0
    limit = (2 * len(times) + fps * SPAN_SLACK_S) / fps
    if span > limit:
        k = int(np.argmax(np.diff(times))) + 1
        raise ArmocapError(
            f"time stamps span {span:.6g} s, more than {len(times)} frames at {fps:g} fps can (at most "
            f"{limit:.6g} s); the largest step is {times[k] - times[k - 1]:.6g} s, from frame {k - 1}: "
            "a damaged time stamp",
            file,
            f"frame {k}, field 't'",
        )


def grid_frames(take: Take, fps: float, n_frames: int) -> tuple[np.ndarray, np.ndarray]:
    """For the output grid of ``n_frames`` at ``fps`` from the take's first time: the
    take frames just before and after each output time, (N,) indices each (the two a
    resampled frame is made of)."""
    grid = take.times[0] + np.arange(n_frames) / fps
    before = np.clip(np.searchsorted(take.times, grid - 0.5 / fps), 0, take.n_frames - 1)
    return before, np.clip(before + 1, 0, take.n_frames - 1)


def lost_on_grid(take: Take, fps: float, n_frames: int) -> np.ndarray:
    """(N,) bools: output frames made from a lost take frame (either of the two around
    it). The one definition the cleaner fills and the report's timeline shows."""
    before, after = grid_frames(take, fps, n_frames)
    return ~take.tracked[before] | ~take.tracked[after]


def never_moving(q_local: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """(F, K, 4) quats, (F, K) mask -> (K,) True where the rotation never moves."""
    ref = q_local[np.argmax(valid, axis=0), np.arange(q_local.shape[1])]
    angle = quat_angle(q_local, ref[None])
    return np.asarray(~(np.where(valid, angle, 0.0) > UNTRACKED_TOLERANCE_RAD).any(axis=0))


def lost_gaps(tracked: np.ndarray, times: np.ndarray) -> list[tuple[int, int, float, float]]:
    """Runs of lost frames: (first frame, last frame, start s, end s)."""
    return [(a, b - 1, float(times[a]), float(times[b - 1])) for a, b in true_runs(~tracked)]
