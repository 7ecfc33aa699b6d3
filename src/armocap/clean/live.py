"""Cleaning a frame at a time, for the live link (and ``--preset live`` on files).

Per frame, in this order:
1. depth: a limb bone near the camera's ray whose capture jumped to its reflection in
   depth (d' = d - 2 (d.v) v, v the ray) is reflected back when that is cheaper in
   continuity with the frame before, in how far it bends an elbow or knee backwards,
   and in how seldom an arm has pointed that way (``clean.live_depth``: the causal half
   of the offline depth stage);
2. the glitch gate: a joint whose rotation steps further in one frame than a human
   joint moves (``gate_deg``; the root's heading and position have their own gates)
   opens a glitch; the joint's measurements are ignored until the capture jumps back
   towards the pose it left, comes back within the gate of it, or ``joint_max_glitch_s``
   passes (the root's rotation: ``max_glitch_s``; then the new pose was real). Lost
   frames are ignored whole;
3. a fixed-lag Wiener filter on each joint's rotation and on the root position
   (``clean.wiener``): the output for frame t - N (N = ``delay_frames``, 0 by default)
   is a weighted sum of the last ``past_frames`` + N measurements, the weights solved
   when the cleaner starts from how each filter group's joints move and how noisy
   ARKit's capture of them is (autocovariances learnt from the lab's clips) and a price
   on jerk (``steadiness``). A measurement the gate ignores keeps the value it had the
   frame before.

``LiveCleaner.step(q (J, 4), root (3,), lost, camera (3,) or None)`` takes one frame
(BVH-space local rotations in world-aligned rest frames, the root's world position in
metres) and returns the cleaned frame N frames back, or None while the first N arrive;
``flush()`` returns the last N at the end of a take. The cleaner's one caller is the
live preset's frame loop (``clean.live_preset``: serve, and ``--preset live`` on takes
and BVH); ``live_params`` reads ``--preset``/``--delay-frames`` into its settings.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import arkit
from ..choices import CLEAN_PRESETS
from ..errors import ArmocapError
from ..frame_kernels import _filter_step, _joint_gate
from ..skeleton import Skeleton
from . import wiener
from .depth import DEPTH_COS
from .live_depth import LiveDepth

# per filter group (arkit.filter_group): the price on jerk against squared error of the
# group's Wiener filter (clean.wiener; radians, per frame) - chosen on the lab's yardstick
# (docs/cleaning.md): the spine, slow and everything's parent, is held steadiest; the
# hips' rotation, which turns the whole body, least
STEADINESS = {"root": 1.0, "spine": 1000.0, "neck": 60.0, "leg": 60.0, "arm": 60.0, "other": 60.0}


@dataclass
class LiveParams:
    """Settings of the live cleaner (angles in degrees, times in seconds, metres)."""

    # a joint stepping further in one frame opens a glitch (limbs reach ~19 deg/frame at
    # 60 Hz, and ARKit's noise adds up to ~15 more), which ends within joint_max_glitch_s:
    # measured, holding a joint any longer - through a real fast motion taken for a
    # glitch, mostly - cost more than the occlusion glitches it held (docs/cleaning.md)
    gate_deg: float = 50.0
    joint_max_glitch_s: float = 0.034
    root_gate_deg: float = 12.0  # the whole body turns far slower
    root_gate_m: float = 0.07  # a root step this far from the step before (in one frame) is a jump
    max_glitch_s: float = 0.4  # a glitch of the root's lasting longer was real motion
    depth_cos: float = DEPTH_COS  # a limb this near the camera's ray may be reflected (clean.depth)
    depth_prior_deg: float = 3.0  # what believing a reflection costs, as a step angle
    depth_hinge_weight: float = 10.0  # per radian an elbow or knee bends backwards (clean.live_depth)
    depth_direction_weight: float = 0.5  # per unit of an arm pose's -log density (clean.live_depth)
    steadiness: dict = field(default_factory=lambda: dict(STEADINESS))  # by filter group
    # the root's position: a steadier root shakes every joint less but lags a walk more
    # (the yardstick's MPJPE, relative to the root, does not see it; its root error does:
    # 62 mm at 1000, 56 at 300, 51 at 100, for jerk 2.4, 2.5, 2.7x the truth's)
    root_steadiness: float = 300.0
    past_frames: int = 40  # the filters' memory: 0.67 s at 60 fps
    delay_frames: int = 0

    def check(self) -> None:
        for name in (
            "gate_deg",
            "root_gate_deg",
            "root_gate_m",
            "max_glitch_s",
            "joint_max_glitch_s",
        ):
            if not getattr(self, name) > 0:
                raise ArmocapError(f"live cleaning: {name} must be positive, not {getattr(self, name)}")
        table = self.steadiness
        for group in arkit.FILTER_GROUPS:
            if not (isinstance(table, dict) and isinstance(table.get(group), (int, float)) and table[group] >= 0):
                raise ArmocapError(f"live cleaning: steadiness needs a value >= 0 for every group, not {table}")
        for name in ("depth_hinge_weight", "depth_direction_weight", "root_steadiness"):
            if not getattr(self, name) >= 0:
                raise ArmocapError(f"live cleaning: {name} must be zero or more, not {getattr(self, name)}")
        if not 0 <= self.depth_cos < 1:
            raise ArmocapError(f"live cleaning: depth_cos must be in [0, 1), not {self.depth_cos}")
        if not (isinstance(self.past_frames, int) and 1 <= self.past_frames <= 120):
            raise ArmocapError(f"live cleaning: past_frames must be 1 to 120 frames, not {self.past_frames!r}")
        if not (isinstance(self.delay_frames, int) and 0 <= self.delay_frames <= 60):
            raise ArmocapError(f"--delay-frames must be a whole number from 0 to 60, not {self.delay_frames}")


def live_params(preset: str, delay_frames: int = 0, presets: tuple[str, ...] = CLEAN_PRESETS) -> LiveParams | None:
    """The one reading of ``--preset`` and ``--delay-frames`` (``armocap clean``/``convert``
    offer CLEAN_PRESETS, ``serve`` LIVE_PRESETS, as ``presets``): the live cleaner's
    settings for ``"live"``, None for a preset that does not clean frame by frame;
    ArmocapError for a preset not in ``presets``, a delay out of range or a delay
    without the live preset.

    >>> live_params("live", 4).delay_frames, live_params("offline")
    (4, None)
    """
    if preset not in presets:
        raise ArmocapError(f"--preset must be one of {', '.join(presets)}, not {preset!r}")
    params = LiveParams(delay_frames=delay_frames)
    params.check()
    if delay_frames and preset != "live":
        raise ArmocapError("--delay-frames is for --preset live")
    return params if preset == "live" else None


class LiveCleaner:
    """Frame-by-frame cleaning (see the module doc) of a motion on ``skeleton``."""

    def __init__(self, fps: float, skeleton: Skeleton, params: LiveParams | None = None):
        self.p = params or LiveParams()
        self.p.check()
        self.skeleton = skeleton
        n = len(skeleton.names)
        self.gate = np.full(n, np.radians(self.p.gate_deg))
        self.gate[0] = np.radians(self.p.root_gate_deg)
        self.max_glitch = max(1, int(round(self.p.max_glitch_s * fps)))
        self.joint_max_glitch = np.full(n, max(1, int(round(self.p.joint_max_glitch_s * fps))))
        self.joint_max_glitch[0] = self.max_glitch  # the root's rotation: a body turned or flipped
        # each joint's taps, its filter group's (J, L): tap k weighs the frame k back
        d, past = self.p.delay_frames, self.p.past_frames
        groups = [arkit.filter_group(name) for name in skeleton.names]
        taps = {g: wiener.group_taps(g, fps, past, d, float(self.p.steadiness[g])) for g in set(groups)}
        self.taps = np.array([taps[g] for g in groups])
        self.root_taps = wiener.group_taps("position", fps, past, d, float(self.p.root_steadiness))
        self.depth = LiveDepth(skeleton, self.p)
        self.started = False
        self.gated = 0  # joint-frames ignored by the gate
        self.flagged = 0  # frames with a joint gated or reflected back in depth
        self.glitch = np.zeros(n, bool)
        # the gate's and the filters' state, set from the first frame (``step``)
        self.last_raw = self.held = np.zeros((n, 4))
        self.last_root = self.held_root = np.zeros(3)
        self.root_velocity: np.ndarray | None = None  # the root's last step (metres a frame) outside a glitch
        self.glitch_frames = np.zeros(n, np.int64)
        self.root_glitch, self.root_glitch_frames = False, 0
        # the filters' memory: the last L measurements (a gated one replaced by the last
        # kept), rotations on one hemisphere frame to frame so that sums of them blend
        n_taps = past + d
        self.ring = np.zeros((n_taps, n, 4))
        self.root_ring = np.zeros((n_taps, 3))
        self.newest = -1  # the ring's row of the newest frame
        self.pending = 0  # frames taken in but not yet given out (at most delay_frames)

    # -- the stages -------------------------------------------------------------------

    def _gate(self, q: np.ndarray, root: np.ndarray) -> tuple[np.ndarray, bool]:
        """(J,) joints whose measurement to ignore, and whether to ignore the root's position."""
        # a joint's glitch ends when the capture jumps back towards the pose it left, comes
        # back within the gate of it, or has lasted too long to be a misdetection (one
        # compiled loop over the joints: frame_kernels._joint_gate)
        _joint_gate(q, self.last_raw, self.held, self.gate, self.joint_max_glitch, self.glitch, self.glitch_frames)
        # the step measured from where the root was heading: a runner's root moves
        # further than root_gate_m a frame (8 cm at 60 fps in a dash) and was gated on
        # 34 of 38 frames of a flawless capture; a jump is a change of that step
        if self.root_velocity is None:  # the second frame: the first step is the root's motion
            self.root_velocity = root - self.last_root
        root_step = float(np.linalg.norm(root - self.last_root - self.root_velocity))
        root_away = float(np.linalg.norm(root - self.held_root))
        root_jumped = root_step > self.p.root_gate_m
        ended = False
        if self.root_glitch:
            if (
                (root_jumped and root_away < np.linalg.norm(self.last_root - self.held_root))
                or root_away <= self.p.root_gate_m
                or self.root_glitch_frames >= self.max_glitch
            ):
                self.root_glitch = False
                ended = self.root_glitch_frames >= self.max_glitch
        elif root_jumped:
            self.root_glitch = True
        self.root_glitch_frames = self.root_glitch_frames + 1 if self.root_glitch else 0
        if not self.root_glitch:
            self.held_root = root
            if not root_jumped or ended:  # a glitch that outlasted max_glitch was the root's real motion
                self.root_velocity = root - self.last_root
        self.last_raw, self.last_root = q, root
        return self.glitch.copy(), self.root_glitch or bool(self.glitch[0])

    def _advance(
        self, q: np.ndarray, root: np.ndarray, skip: np.ndarray, skip_root: bool
    ) -> tuple[np.ndarray, np.ndarray]:
        """Put frame t in the rings (a joint to ignore keeps the value it had at t - 1,
        rotations on one hemisphere frame to frame) and return frame t - delay_frames:
        the taps' blend of the rings, rotations normalised - for the spreads a joint
        covers in the filters' memory the blend of their rotation vectors to second
        order, and one sum instead of L logarithms (frame_kernels._filter_step)."""
        out, out_root = np.empty((len(q), 4)), np.empty(3)
        self.newest = _filter_step(
            self.ring, self.newest, q, skip, self.root_ring, root, skip_root, self.taps, self.root_taps, out, out_root
        )
        return out, out_root

    # -- the interface ----------------------------------------------------------------

    @property
    def reflected(self) -> int:
        """Joint-frames reflected back in depth so far."""
        return self.depth.reflected

    def step(
        self, q: np.ndarray, root: np.ndarray, lost: bool = False, camera: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """Take frame t: ``q`` (J, 4) local rotations, ``root`` (3,) world position
        (metres), ``lost`` (no tracking: ignored), ``camera`` (3,) the phone's position
        in the same world (enables the depth test). Returns the cleaned (q (J, 4),
        root (3,)) of frame t - delay_frames, or None while the first ones arrive."""
        q = np.ascontiguousarray(q, dtype=np.float64)  # the compiled loops read rows
        root = np.ascontiguousarray(root, dtype=np.float64)
        if not self.started:
            if lost:
                return None
            self.started = True
            self.ring[:], self.root_ring[:] = q, root  # as if the first pose had been held
            self.newest = 0
            self.last_raw, self.held, self.last_root, self.held_root = q, q.copy(), root, root
            self.depth.step(q, root, None)  # notes the bones
            out = q / np.linalg.norm(q, axis=-1, keepdims=True), root.copy()  # the rings' blend: the first pose
        else:
            if lost:
                skip, skip_root = np.ones(len(q), bool), True
            else:
                reflected = self.depth.reflected
                q = self.depth.step(q, root, None if camera is None else np.asarray(camera, float))
                skip, skip_root = self._gate(q, root)
                self.gated += int(skip.sum())
                self.flagged += bool(skip.any() or skip_root or self.depth.reflected > reflected)
            out = self._advance(q, root, skip, skip_root)
        if self.pending < self.p.delay_frames:
            self.pending += 1
            return None
        return out

    def flush(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """The frames still held back by the delay, the last frame standing in for the
        ones that will not come."""
        out = []
        every = np.ones(len(self.ring[0]), bool)
        for _ in range(self.pending):
            out.append(self._advance(self.ring[self.newest], self.root_ring[self.newest], every, True))
        self.pending = 0
        return out
