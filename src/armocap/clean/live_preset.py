"""The live preset's one home: frames in, cleaned poses out, a frame at a time - what
``armocap serve`` shows (live.server), and what ``--preset live`` does to a take or a BVH
(``armocap clean``, ``convert --clean``, the Blender extension, the lab), so files
measure exactly what is served.

Per frame of a take (``LivePipeline.step``): the conversion of ``convert.take_to_motion``
(the same functions, on one frame: BVH-space local rotations in world-aligned rest
frames, the root in ARKit's world), lost frames and untracked joints held at their last
good value, the live cleaner (``clean.live``), the joints ARKit freezes solved
(extremities.live), then the root relative to the origin (the first tracked frame, or
the last ``zero``), the floor at that frame's lowest foot, and the rig. A frame of a
motion already converted (a BVH's: ``LivePipeline.of_motion``, ``step_converted``) joins
at the cleaner. ``run_live`` is the one loop over a whole take or motion.

>>> from armocap import sample_take
>>> take = sample_take(seconds=1.0)
>>> pipe = LivePipeline(header_of(take))
>>> pose = pipe.step(frame_of(take, 0))
>>> pose.q.shape, pose.root.shape
((91, 4), (3,))
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..convert import (
    ConvertOptions,
    apply_root_origin,
    bvh_rotations,
    captured_bones,
    joint_subset,
    lowest_foot,
    output_skeleton,
    root_origin,
)
from ..errors import ArmocapError, DegenerateFrame
from ..extremities.evidence import observations_of
from ..finite import check_motion
from ..frame_kernels import FRAME_OPS, all_rigid
from ..motion import Motion
from ..resample import camera_clock, resample, sample_times
from ..skeleton import FrameFK, Skeleton
from ..take import Take, lost_gaps, never_moving, remove_basis_scale
from ..transforms import SCALE_TOLERANCE, quat_apply, quat_from_matrix
from .live import LiveCleaner, LiveParams
from .live_frame import LiveFrame, LiveHeader, take_of_header

if TYPE_CHECKING:
    from ..extremities import ExtremityOptions
    from ..extremities.live import LiveExtremities
    from ..rigs import RigMap

# LivePipeline's default: the live cleaner with its own defaults (no look-ahead)
DEFAULT_PARAMS = LiveParams()


@dataclass
class LivePose:
    """One output frame: t seconds (the phone's clock, of the frame shown: ``delay``
    frames back), q (K, 4) cleaned local rotations and root (3,) metres (root relative
    to the origin, floor at y = 0), raw_q / raw_root the same frame uncleaned, and
    rig_q (R, 4) / rig_root (3,) on the rig when there is one (the root scaled to the
    rig's legs) and hips (3,) the take's hips unscaled (metres, floor at y = 0: what
    VMC's root fits to an avatar), sources the extremity groups' source codes
    (extremities.evidence) when that stage ran."""

    t: float
    q: np.ndarray
    root: np.ndarray
    raw_q: np.ndarray
    raw_root: np.ndarray
    rig_q: np.ndarray | None = None
    rig_root: np.ndarray | None = None
    hips: np.ndarray | None = None
    sources: dict[str, int] | None = None


def header_of(take: Take) -> LiveHeader:
    """A take's skeleton as the live link's header."""
    return LiveHeader(list(take.names), take.parents, take.neutral_local, take.fps, take.space, dict(take.source))


def frame_of(take: Take, k: int) -> LiveFrame:
    """Frame k of a take as a live frame (its camera observations as a one-row
    VisionObservations, when it carries any)."""
    jt = None if take.joint_tracked is None else take.joint_tracked[k]
    camera = None if take.camera is None or not np.isfinite(take.camera[k]).all() else take.camera[k]
    obs = observations_of(take)
    vision = obs.rows(slice(k, k + 1)) if obs is not None and obs.present[k] else None
    return LiveFrame(
        float(take.times[k]),
        take.anchors[k],
        take.transforms[k],
        bool(take.tracked[k]),
        jt,
        float(take.scale[k]),
        camera=camera,
        vision=vision,
    )


class LivePipeline:
    """Frames of one performer in, cleaned poses out (see the module doc).

    header: the skeleton; params: the live cleaner's settings (delay_frames among them;
    clean.live.live_params reads them from the options), None for no cleaning (preset
    "none"); rig: a preset name, rig file or None;
    joints: "all" or "body" (as ConvertOptions); root: "start" (relative to the origin),
    "world" or "in-place"; floor: "auto" (the origin frame's lowest foot at y = 0) or
    "none"; extremities: the joints ARKit freezes, solved frame by frame
    (extremities.live: "auto" once observations arrive, "on", "off"); solvers: those
    of the mode to run (ExtremityOptions.solvers), None: all of them."""

    def __init__(
        self,
        header: LiveHeader,
        params: LiveParams | None = DEFAULT_PARAMS,
        rig: str | None = None,
        joints: str = "all",
        root: str = "start",
        floor: str = "auto",
        extremities: str = "auto",
        solvers: frozenset[str] | None = None,
    ):
        self.header, self.params = header, params
        if params is not None:
            params.check()
        self.rig_spec, self.root_mode, self.floor_mode = rig, root, floor
        self.extremities_mode, self.solvers = extremities, solvers
        self.extremities: LiveExtremities | None = None
        self._proto = take_of_header(header)  # one frame: the conversion's functions run on it
        warnings: list[str] = []
        self.keep = joint_subset(self._proto, joints, warnings)
        self.warnings = warnings
        self._set_neutral(header.neutral_local)
        self.skeleton: Skeleton | None = None
        self.rig_map: RigMap | None = None
        self.rig_fk: FrameFK | None = None
        self.cleaner: LiveCleaner | None = None
        self.origin: tuple[np.ndarray, np.ndarray] | None = None
        self.floor = 0.0
        self._want_zero = self._want_calibrate = False
        self.last_q: np.ndarray | None = None
        self.last_root: np.ndarray | None = None
        self.pending: list[tuple[float, np.ndarray, np.ndarray]] = []  # (t, raw q, raw root) awaiting the delay
        self.frames = self.lost = 0

    def _set_neutral(self, neutral_local: np.ndarray) -> None:
        self._proto.neutral_local = neutral_local
        # the neutral pose's bases made rigid once (each frame's are in _load)
        self._proto.neutral_local = remove_basis_scale(self._proto).neutral_local
        neutral_model = self._proto.neutral_model()
        self.q_neutral = quat_from_matrix(neutral_model[self.keep, :3, :3])
        remap = -np.ones(len(self.header.names), np.int64)
        remap[self.keep] = np.arange(len(self.keep))
        self.kp_local = remap[self.header.parents[self.keep][1:]]

    def calibrate(self) -> None:
        """Take the next tracked frame's pose as the rest pose for what follows."""
        self._want_calibrate = True

    def zero(self) -> None:
        """Make the next tracked frame's position and heading the origin."""
        self._want_zero = True

    def _load(self, frame: LiveFrame) -> Take:
        """The frame as a one-frame take, its bases rigid (ARKit's carry scale)."""
        self._proto.transforms[0] = frame.transforms
        self._proto.anchors = frame.anchor[None]
        if all_rigid(self._proto.transforms, SCALE_TOLERANCE) and all_rigid(self._proto.anchors, SCALE_TOLERANCE):
            return self._proto  # nothing to remove (what remove_basis_scale would find, at a glance)
        return remove_basis_scale(self._proto, with_neutral=False)

    def _convert(self, frame: LiveFrame) -> tuple[np.ndarray, np.ndarray]:
        """(K, 4) BVH-space local rotations and (3,) world root position of a frame."""
        take = self._load(frame)
        q, root_t, _ = bvh_rotations(
            take,
            self.keep,
            self.kp_local,
            self.q_neutral,
            np.zeros((1, len(self.keep)), np.int64),
            take.anchors,
            FRAME_OPS,
        )
        a = take.anchors[0]
        return q[0], a[:3, 3] + a[:3, :3] @ root_t[0]

    def _start(self, frame: LiveFrame) -> None:
        """The skeleton (bones of this frame), the cleaner and the rig."""
        take = self._load(frame)
        bones = captured_bones(take, self.keep, np.zeros((1, len(self.keep)), np.int64))
        offsets = np.zeros((len(self.keep), 3))
        offsets[1:] = quat_apply(self.q_neutral[self.kp_local], bones[0])
        self.skeleton = output_skeleton(self._proto, self.keep, offsets)
        self.cleaner = self._cleaner(self.header.fps)
        if self.extremities_mode != "off":
            from ..extremities.live import LiveExtremities

            self.extremities = LiveExtremities(self.skeleton, self.header.fps, self.extremities_mode, self.solvers)
        if self.rig_spec not in (None, "arkit"):
            from ..rigs import RigMap

            # the finger bones too while the extremities may be solved (sent only on solved frames)
            self.rig_map = RigMap(self.rig_spec, self.skeleton, optional=self.extremities_mode != "off")
            self.rig_fk = FrameFK(
                self.skeleton.parents,
                self.skeleton.offsets,
                [s for s in self.rig_map.sources if s >= 0] + [self.rig_map.root_source],
            )

    def step(self, frame: LiveFrame) -> LivePose | None:
        """Take one frame; returns the pose to show (``delay_frames`` back), or None
        while the pipeline waits for the first tracked frame or fills its delay.
        DegenerateFrame (the pipeline unchanged) for a first tracked frame that makes no
        skeleton; ``sanity.check_frame`` finds the other unusable frames before this."""
        self.frames += 1
        tracked = bool(frame.tracked) and np.isfinite(frame.anchor).all() and np.isfinite(frame.transforms).all()
        if not tracked:
            self.lost += 1
            if self.last_q is None or self.last_root is None:
                return None
            q, root = self.last_q, self.last_root
        else:
            if self._want_calibrate or self.skeleton is None:
                self._start_on(frame)
            q, root = self._convert(frame)
            if frame.joint_tracked is not None and self.last_q is not None:
                held = ~np.asarray(frame.joint_tracked, bool)[self.keep]
                q = np.where(held[:, None], self.last_q, q)
            if self.origin is None or self._want_zero:
                self._zero_on(frame, q, root)
        self.last_q, self.last_root = q, root
        if frame.vision is not None and self.extremities is not None:
            self.extremities.observe(frame.vision, frame.camera)
        # without the phone's pose per frame: ARKit's world origin is where it started
        camera = np.zeros(3) if frame.camera is None else frame.camera[:3, 3]
        return self._clean(frame.t, q, root, not tracked, camera)

    @classmethod
    def of_motion(cls, skeleton: Skeleton, fps: float, params: LiveParams | None = DEFAULT_PARAMS) -> "LivePipeline":
        """A pipeline for frames already converted (a BVH's motion on ``skeleton``, ``fps``
        frames a second, placed as its options say): ``step_converted`` gives them to the
        cleaner as ``step`` gives a take's converted frames; no extremities, no rig, the
        root and floor left where they are."""
        pipe = cls.__new__(cls)
        pipe.params = params
        if params is not None:
            params.check()
        pipe.skeleton, pipe.cleaner = skeleton, None
        pipe.cleaner = pipe._cleaner(fps)
        pipe.extremities, pipe.rig_map, pipe.rig_fk = None, None, None
        pipe.root_mode, pipe.origin, pipe.floor = "world", None, 0.0
        pipe.warnings = []
        pipe.last_q = pipe.last_root = None
        pipe.pending = []
        pipe.frames = pipe.lost = 0
        return pipe

    def step_converted(
        self, t: float, q: np.ndarray, root: np.ndarray, tracked: bool = True, camera: np.ndarray | None = None
    ) -> LivePose | None:
        """Take one converted frame (of ``of_motion``'s pipeline): ``t`` seconds, ``q`` (J, 4)
        BVH-space local rotations, ``root`` (3,) metres, ``camera`` (3,) the phone's position
        in the motion's world (None: unknown, no depth test). Returns as ``step`` does."""
        self.frames += 1
        if not tracked:
            self.lost += 1
            if self.last_q is None or self.last_root is None:
                return None
        self.last_q, self.last_root = q, root
        return self._clean(t, q, root, not tracked, camera)

    def _cleaner(self, fps: float) -> LiveCleaner | None:
        """The live cleaner of ``self.skeleton`` (its own copy of the settings), or None."""
        if self.params is None:
            return None
        assert self.skeleton is not None
        return LiveCleaner(fps, self.skeleton, LiveParams(**vars(self.params)))

    def _clean(self, t: float, q: np.ndarray, root: np.ndarray, lost: bool, camera) -> LivePose | None:
        """A converted frame through the cleaner (``lost``: its measurement ignored), and
        the pose it gives back (``delay_frames`` back) solved and placed, or None."""
        self.pending.append((t, q, root))
        if self.cleaner is None:
            out: tuple[np.ndarray, np.ndarray] | None = (q, root)
        else:
            out = self.cleaner.step(q, root, lost, camera)
        if out is None:
            return None
        t, raw_q, raw_root = self.pending.pop(0)
        return self._solved_pose(t, out[0], out[1], raw_q, raw_root)

    def _solved_pose(self, t, q, root, raw_q, raw_root) -> LivePose:
        """The pose with its extremities solved (when that stage is on), placed."""
        sources = None
        if self.extremities is not None and self.extremities.active:
            q, sources = self.extremities.step(t, q, root)
        pose = self._pose(t, q, root, raw_q, raw_root)
        pose.sources = sources
        return pose

    def flush(self) -> list[LivePose]:
        """The poses still held back by the delay (at the end of a take)."""
        outs = self.cleaner.flush() if self.cleaner is not None else []
        poses = []
        for (q, root), (t, raw_q, raw_root) in zip(outs, self.pending):
            poses.append(self._solved_pose(t, q, root, raw_q, raw_root))
        self.pending = []
        return poses

    def _pose(self, t, q, root, raw_q, raw_root) -> LivePose:
        q, root = self._placed(q, root)
        raw_q, raw_root = self._placed(raw_q, raw_root)
        pose = LivePose(t, q, root, raw_q, raw_root)
        if self.rig_map is not None and self.rig_fk is not None:
            rot, pos = self.rig_fk(q, root)
            world_q = np.zeros((len(q), 4))
            world_q[self.rig_fk.joints] = FRAME_OPS.from_matrix(rot[self.rig_fk.joints])
            rig_q, rig_root = self.rig_map.apply(world_q[None], pos[None], FRAME_OPS)
            pose.rig_q, pose.rig_root = rig_q[0], rig_root[0]
            pose.hips = pos[self.rig_map.root_source].copy()
        return pose

    def _placed(self, q: np.ndarray, root: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        q = q.copy()
        if self.root_mode != "world" and self.origin is not None:
            q[0], root = apply_root_origin(q[0], root, self.origin, self.root_mode, FRAME_OPS)
        root = root + [0.0, self.floor, 0.0]
        return q, root

    def _zero_on(self, frame: LiveFrame, q: np.ndarray, root: np.ndarray) -> None:
        self._want_zero = False
        self.origin = root_origin(q[0], root)
        if self.floor_mode == "auto":
            self.floor = -lowest_foot(self._load(frame), np.ones(1, bool))

    def _start_on(self, frame: LiveFrame) -> None:
        """Calibrate on this frame if asked, and build the skeleton, cleaner and rig from
        it when there are none; for a frame that makes no skeleton (bones of no length)
        DegenerateFrame, the pipeline as it was before the frame (a calibration waits
        for the next frame)."""
        saved, neutral = dict(vars(self)), self._proto.neutral_local
        try:
            with np.errstate(invalid="ignore", divide="ignore"):  # bones of no length: refused below
                if self._want_calibrate:
                    self._calibrate_on(frame)
                if self.skeleton is None:
                    self._start(frame)
        except ArmocapError as e:
            vars(self).update(saved)
            self._proto.neutral_local = neutral
            self.frames -= 1
            raise DegenerateFrame(f"no skeleton from this frame: {e}") from None

    def _calibrate_on(self, frame: LiveFrame) -> None:
        """This frame's pose becomes the rest pose: its local transforms are the new
        neutral ones (the skeleton, cleaner and rig are rebuilt on it)."""
        self._want_calibrate = False
        self._set_neutral(self._load(frame).local_transforms()[0])
        self.skeleton, self.last_q, self.last_root = None, None, None


def run_live(
    data: Take | Motion,
    params: LiveParams | None = DEFAULT_PARAMS,
    convert: ConvertOptions | None = None,
    extremities: "ExtremityOptions | None" = None,
    lost: np.ndarray | None = None,
    camera: np.ndarray | None = None,
) -> Motion:
    """The live preset over a whole take or motion, frame by frame as served: the one
    loop of ``--preset live`` on files (``params`` None: preset "none", the same frames
    uncleaned).

    A take (metres, ARKit's world) is converted frame by frame with ``convert``'s joints,
    root and floor (a take's defaults: root "start", floor "auto") and ``extremities``
    (an extremities.ExtremityOptions; None: "auto"), then resampled onto the grid the
    offline path gives it (``fps`` or the take's rate from its first stamp, as many
    frames as its stamps span), each pose on its slot of the camera's clock; grid times
    before the first tracked frame hold its pose. A motion (a BVH's, already placed:
    ``convert`` unused) keeps its frames and rate; ``lost`` (F,) its frames without
    tracking, ``camera`` (3,) or per frame (F, 3) the phone's position in its world (None: no depth test);
    frames before its first tracked one repeat it.

    Returns a Motion whose ``info`` holds, as the offline path's does, ``gaps``,
    ``untracked``, ``frozen`` (a take's, with ``convert.freeze_untracked``),
    ``lost_frames``, ``source_frames``, ``warnings`` (a take's), and ``cleaning`` (what
    the cleaner did; ``live_report``), with the extremities' sources in
    ``info["extremities"]`` when that stage ran.
    """
    if isinstance(data, Motion):
        motion = _run_motion(data, params, lost, camera)
    else:
        motion = _run_take(data, params, convert or ConvertOptions(), extremities)
    return check_motion(motion, "cleaning")


def _poses(pipe: LivePipeline, n_frames: int, step) -> list[LivePose]:
    """The loop: ``step(k)`` for frames k = 0 .. n_frames - 1, then what the delay holds."""
    poses = [p for k in range(n_frames) if (p := step(k)) is not None]
    poses += pipe.flush()
    if not poses:
        raise ArmocapError("the take has no tracked frame")
    return poses


def _run_motion(motion: Motion, params: LiveParams | None, lost, camera) -> Motion:
    pipe = LivePipeline.of_motion(motion.skeleton, motion.fps, params)
    lost = np.zeros(motion.n_frames, bool) if lost is None else np.asarray(lost, bool)
    q, tr = motion.rotations, motion.translations
    cameras = None if camera is None else np.broadcast_to(np.asarray(camera, float), (motion.n_frames, 3))
    poses = _poses(
        pipe,
        motion.n_frames,
        lambda k: pipe.step_converted(
            k / motion.fps, q[k], tr[k, 0], not lost[k], None if cameras is None else cameras[k]
        ),
    )
    poses = [poses[0]] * (motion.n_frames - len(poses)) + poses
    translations = motion.translations.copy()
    translations[:, 0] = [p.root for p in poses]
    out = motion.replace(np.array([p.q for p in poses]), translations)
    out.info["cleaning"] = live_report(pipe)
    return out


def _run_take(take: Take, params: LiveParams | None, convert: ConvertOptions, extremities) -> Motion:
    convert = convert.for_take()
    assert convert.root is not None and convert.floor is not None  # for_take fills them
    mode, solvers = "auto", None
    if extremities is not None:  # (a take the stage would leave alone: as with "off", byte for byte)
        mode, solvers = (extremities.enable if extremities.wanted(take) else "off"), extremities.solvers()
    pipe = LivePipeline(header_of(take), params, None, convert.joints, convert.root, convert.floor, mode, solvers)
    poses = _poses(pipe, take.n_frames, lambda k: pipe.step(frame_of(take, k)))
    # served, a frame is shown as it comes; on a file it keeps its slot on the camera's
    # clock, not a stamp that may be off it (resample.camera_clock), and the motion is
    # on the offline path's grid: from the take's first stamp, as many frames as its stamps span
    times = camera_clock(np.array([p.t for p in poses]), take.fps)
    fps = convert.fps or take.fps
    grid = sample_times(take.times, fps)
    sk = pipe.skeleton
    assert sk is not None  # set by the first tracked frame
    translations = np.broadcast_to(sk.offsets, (len(poses), sk.n_joints, 3)).copy()
    translations[:, 0] = [p.root for p in poses]
    motion = Motion(sk, take.fps, np.array([p.q for p in poses]), translations)
    motion = resample(motion, times, fps, grid)
    untracked = _untracked(take, sk.names)
    motion.info = {
        "warnings": list(take.warnings) + pipe.warnings,
        "source_frames": take.n_frames,
        # the same account of the take as the offline path's: its gaps and frozen joints
        "gaps": lost_gaps(take.tracked, take.times),
        "untracked": untracked,
        "lost_frames": pipe.lost,
        "floor_shift_m": pipe.floor,
        "cleaning": live_report(pipe),
    }
    if any(p.sources for p in poses):
        from ..extremities import GROUPS, joint_group
        from ..extremities.evidence import SOURCE_NAMES, grid_index

        at = grid_index(grid, float(times[0]), take.fps, len(poses))
        motion.info["extremities"] = {
            "source": {g: np.array([(p.sources or {}).get(g, 0) for p in poses], np.int8)[at] for g in GROUPS},
            "source_names": list(SOURCE_NAMES),
        }
        moved = {g for g, codes in motion.info["extremities"]["source"].items() if codes.any()}
        motion.info["untracked"] = [j for j in untracked if joint_group(j) not in moved]
    # --freeze-untracked: the joints that never move written as zero rotation, as convert writes them
    motion.info["frozen"] = list(motion.info["untracked"]) if convert.freeze_untracked else []
    if motion.info["frozen"]:
        motion.rotations[:, [sk.index(j) for j in motion.info["frozen"]]] = [0.0, 0.0, 0.0, 1.0]
    return motion


def live_report(pipe: LivePipeline) -> dict:
    """``info["cleaning"]`` of the live preset: the preset ("live", or "none" without a
    cleaner), ``delay_frames``, joint-frames ``gated``, ``flagged_frames`` (a joint gated or
    reflected) and joint-frames ``depth_reflected`` (clean.live.LiveCleaner's counts)."""
    cleaner = pipe.cleaner
    return {
        "preset": "none" if cleaner is None else "live",
        "delay_frames": 0 if cleaner is None else cleaner.p.delay_frames,
        "gated": cleaner.gated if cleaner else 0,
        "flagged_frames": cleaner.flagged if cleaner else 0,
        "depth_reflected": cleaner.reflected if cleaner else 0,
    }


def _untracked(take: Take, names: list[str]) -> list[str]:
    """The joints of ``names`` (the root aside) whose captured local rotation never moves
    over the take's tracked frames, as convert reports them (take.never_moving)."""
    idx = [take.names.index(n) for n in names[1:] if n in take.names]
    if not idx or not take.tracked.any():
        return []
    q = quat_from_matrix(take.local_transforms()[:, idx, :3, :3])
    still = never_moving(q, np.broadcast_to(take.tracked[:, None], q.shape[:2]))
    return [take.names[i] for i, s in zip(idx, still) if s]
