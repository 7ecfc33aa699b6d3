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
3. constant-velocity Kalman filters (``stages`` in cascade) on each joint's rotation
   (on the rotation group: prediction q exp(w dt), innovation log(q_pred^-1 z)) and on
   the root position, with steady-state gains - each filter group's from how fast its
   joints move and how noisy their capture is (ROTATION_ACCEL, ROTATION_NOISE_DEG); a
   missing measurement is a prediction with the velocity damped.
   With ``delay_frames`` N > 0 the output is frame t - N, smoothed by a fixed-lag
   Rauch-Tung-Striebel pass over the N newer frames (the same steady-state model).

``LiveCleaner.step(q (J, 4), root (3,), lost, camera (3,) or None)`` takes one frame
(BVH-space local rotations in world-aligned rest frames, the root's world position in
metres) and returns the cleaned frame N frames back, or None while the first N arrive;
``flush()`` returns the last N at the end of a take.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np

from .. import arkit
from ..errors import ArmocapError
from ..motion import Motion
from ..skeleton import Skeleton
from ..frame_kernels import quat_angle_rows as angle
from ..frame_kernels import quat_from_rotvec_rows as from_rotvec
from ..frame_kernels import quat_inverse_rows as qinv
from ..frame_kernels import quat_multiply_rows as qmul
from ..frame_kernels import quat_to_rotvec_rows as to_rotvec
from .live_depth import LiveDepth


# per filter group (arkit.filter_group): how fast its joints change speed (rad/s^2 per
# sqrt(Hz): the process noise) and how noisy the captured rotations are (degrees, per
# axis) - the median over the group's joints of the lab's 18 clips (their angular
# acceleration; the ARKit-like captures' error), either half of the clips giving the
# same within 11 % but for the root's noise (docs/cleaning.md); the spine's and neck's
# floors keep them from freezing
ROTATION_ACCEL = {"root": 1.5, "spine": 0.3, "neck": 0.5, "leg": 3.6, "arm": 2.0, "other": 4.6}
ROTATION_NOISE_DEG = {"root": 1.8, "spine": 0.75, "neck": 2.0, "leg": 2.0, "arm": 4.4, "other": 2.3}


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
    root_gate_m: float = 0.07  # a root step further than this in one frame is a jump
    max_glitch_s: float = 0.4  # a glitch of the root's lasting longer was real motion
    depth_cos: float = 0.5  # a limb within acos(0.5) = 60 degrees of the camera's ray may be reflected
    depth_prior_deg: float = 3.0  # what believing a reflection costs, as a step angle
    depth_hinge_weight: float = 10.0  # per radian an elbow or knee bends backwards (clean.live_depth)
    depth_direction_weight: float = 0.5  # per unit of an arm pose's -log density (clean.live_depth)
    rotation_noise_deg: dict = field(default_factory=lambda: dict(ROTATION_NOISE_DEG))  # by filter group
    rotation_accel: dict = field(default_factory=lambda: dict(ROTATION_ACCEL))  # by filter group
    root_noise_m: float = 0.006
    root_accel: float = 0.5  # m/s^2 per sqrt(Hz)
    velocity_damping: float = 0.85  # per frame without a measurement
    stages: int = 2  # Kalman filters in cascade: each rolls the noise off further, none lags a steady motion
    delay_frames: int = 0

    def check(self) -> None:
        for name in (
            "gate_deg",
            "root_gate_deg",
            "root_gate_m",
            "max_glitch_s",
            "joint_max_glitch_s",
            "root_noise_m",
            "root_accel",
        ):
            if not getattr(self, name) > 0:
                raise ArmocapError(f"live cleaning: {name} must be positive, not {getattr(self, name)}")
        for name in ("rotation_noise_deg", "rotation_accel"):
            table = getattr(self, name)
            for group in arkit.FILTER_GROUPS:
                if not (isinstance(table, dict) and isinstance(table.get(group), (int, float)) and table[group] > 0):
                    raise ArmocapError(f"live cleaning: {name} needs a positive value for every group, not {table}")
        for name in ("depth_hinge_weight", "depth_direction_weight"):
            if not getattr(self, name) >= 0:
                raise ArmocapError(f"live cleaning: {name} must be zero or more, not {getattr(self, name)}")
        if not 0 <= self.depth_cos < 1:
            raise ArmocapError(f"live cleaning: depth_cos must be in [0, 1), not {self.depth_cos}")
        if not 0 <= self.velocity_damping <= 1:
            raise ArmocapError(f"live cleaning: velocity_damping must be in [0, 1], not {self.velocity_damping}")
        if not (isinstance(self.delay_frames, int) and 0 <= self.delay_frames <= 60):
            raise ArmocapError(f"--delay-frames must be a whole number from 0 to 60, not {self.delay_frames}")


def steady_gains(dt: float, accel: float, noise: float) -> tuple[np.ndarray, np.ndarray]:
    """Steady-state gains of a constant-velocity Kalman filter sampled every ``dt`` s,
    white acceleration of spectral density ``accel``^2 and measurement noise sd
    ``noise``: the filter gain K (2,) and the Rauch-Tung-Striebel smoother gain C (2, 2)."""
    f = np.array([[1.0, dt], [0.0, 1.0]])
    q = accel**2 * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]])
    r = noise**2
    p = np.eye(2) * r
    for _ in range(2000):  # the Riccati recursion converges in a few hundred steps
        pp = f @ p @ f.T + q
        k = pp[:, 0] / (pp[0, 0] + r)
        p_new = pp - np.outer(k, pp[0])
        if np.allclose(p_new, p, rtol=1e-12, atol=0):
            break
        p = p_new
    pp = f @ p @ f.T + q
    return k, p @ f.T @ np.linalg.inv(pp)


class LiveCleaner:
    """Frame-by-frame cleaning (see the module doc) of a motion on ``skeleton``."""

    def __init__(self, fps: float, skeleton: Skeleton, params: LiveParams | None = None):
        self.p = params or LiveParams()
        self.p.check()
        self.dt = 1.0 / fps
        self.skeleton = skeleton
        n = len(skeleton.names)
        self.gate = np.full(n, np.radians(self.p.gate_deg))
        self.gate[0] = np.radians(self.p.root_gate_deg)
        self.max_glitch = max(1, int(round(self.p.max_glitch_s * fps)))
        self.joint_max_glitch = np.full(n, max(1, int(round(self.p.joint_max_glitch_s * fps))))
        self.joint_max_glitch[0] = self.max_glitch  # the root's rotation: a body turned or flipped
        # each joint's gains, those of its filter group: K (J, 2, 1), C (J, 2, 2, 1)
        groups = [arkit.filter_group(name) for name in skeleton.names]
        gains = {
            g: steady_gains(self.dt, self.p.rotation_accel[g], np.radians(self.p.rotation_noise_deg[g]))
            for g in set(groups)
        }
        self.k_rot = np.array([gains[g][0] for g in groups])[..., None]
        self.c_rot = np.array([gains[g][1] for g in groups])[..., None]
        self.k_pos, self.c_pos = steady_gains(self.dt, self.p.root_accel, self.p.root_noise_m)
        self.depth = LiveDepth(skeleton, self.p)
        self.started = False
        self.window: deque = deque()  # filtered states (q, w, root, v) of the last N frames
        self.gated = 0  # joint-frames ignored by the gate
        self.glitch = np.zeros(n, bool)
        self.frames = 0
        # the gate's and the filters' state, set from the first frame (``step``)
        self.last_raw = self.held = np.zeros((n, 4))
        self.last_root = self.held_root = np.zeros(3)
        self.glitch_frames = np.zeros(n, int)
        self.root_glitch, self.root_glitch_frames = False, 0
        self.stages: list[list[np.ndarray]] = []

    # -- the stages -------------------------------------------------------------------

    def _gate(self, q: np.ndarray, root: np.ndarray) -> tuple[np.ndarray, bool]:
        """(J,) joints whose measurement to ignore, and whether to ignore the root's position."""
        step = angle(q, self.last_raw)
        away = angle(q, self.held)
        jumped = step > self.gate
        # a glitch ends when the capture jumps back towards the pose it left, comes back
        # within the gate of it, or has lasted too long to be a misdetection
        back = jumped & (away < angle(self.last_raw, self.held))
        ends = self.glitch & (back | (away <= self.gate) | (self.glitch_frames >= self.joint_max_glitch))
        starts = ~self.glitch & jumped
        self.glitch = (self.glitch & ~ends) | starts
        self.glitch_frames = np.where(self.glitch, self.glitch_frames + 1, 0)
        self.held = np.where(self.glitch[:, None], self.held, q)
        root_step = float(np.linalg.norm(root - self.last_root))
        root_away = float(np.linalg.norm(root - self.held_root))
        root_jumped = root_step > self.p.root_gate_m
        if self.root_glitch:
            if (
                (root_jumped and root_away < np.linalg.norm(self.last_root - self.held_root))
                or root_away <= self.p.root_gate_m
                or self.root_glitch_frames >= self.max_glitch
            ):
                self.root_glitch = False
        elif root_jumped:
            self.root_glitch = True
        self.root_glitch_frames = self.root_glitch_frames + 1 if self.root_glitch else 0
        if not self.root_glitch:
            self.held_root = root
        self.last_raw, self.last_root = q, root
        return self.glitch.copy(), self.root_glitch or bool(self.glitch[0])

    def _filter(self, q: np.ndarray, root: np.ndarray, skip: np.ndarray, skip_root: bool) -> None:
        """One step of the cascade of Kalman filters (the first takes the measurement,
        each next one the output of the one before); appends the last one's state to
        the window."""
        dt, damping = self.dt, self.p.velocity_damping
        use = ~skip[:, None]
        for stage in self.stages:
            sq, sw, sr, sv = stage
            qp = qmul(sq, from_rotvec(sw * dt))
            e = to_rotvec(qmul(qinv(qp), q))
            sq = qmul(qp, from_rotvec(np.where(use, self.k_rot[:, 0] * e, 0.0)))
            sw = np.where(use, sw + self.k_rot[:, 1] * e, sw * damping)
            rp = sr + sv * dt
            if skip_root:
                sr, sv = rp, sv * damping
            else:
                e_r = root - rp
                sr, sv = rp + self.k_pos[0] * e_r, sv + self.k_pos[1] * e_r
            stage[:] = [sq, sw, sr, sv]
            q, root = sq, sr
        self.window.append(tuple(self.stages[-1]))

    def _smoothed(self) -> tuple[np.ndarray, np.ndarray]:
        """The oldest frame of the window, smoothed by a backward pass over the rest."""
        states = list(self.window)
        qs, ws, rs, vs = states[-1]
        dt = self.dt
        c, cp = self.c_rot, self.c_pos
        for qf, wf, rf, vf in reversed(states[:-1]):
            d_rot = to_rotvec(qmul(qinv(qmul(qf, from_rotvec(wf * dt))), qs))
            d_w = ws - wf
            qs = qmul(qf, from_rotvec(c[:, 0, 0] * d_rot + c[:, 0, 1] * d_w))
            ws = wf + c[:, 1, 0] * d_rot + c[:, 1, 1] * d_w
            d_r, d_v = rs - (rf + vf * dt), vs - vf
            rs, vs = rf + cp[0, 0] * d_r + cp[0, 1] * d_v, vf + cp[1, 0] * d_r + cp[1, 1] * d_v
        return qs, rs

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
        q = np.asarray(q, dtype=np.float64)
        root = np.asarray(root, dtype=np.float64)
        self.frames += 1
        if not self.started:
            if lost:
                return None
            self.started = True
            self.stages = [[q.copy(), np.zeros((len(q), 3)), root.copy(), np.zeros(3)] for _ in range(self.p.stages)]
            self.last_raw, self.held, self.last_root, self.held_root = q, q, root, root
            self.glitch_frames = np.zeros(len(q), int)
            self.root_glitch, self.root_glitch_frames = False, 0
            self.depth.step(q, root, None)  # notes the bones
            self.window.append(tuple(self.stages[-1]))
        else:
            if lost:
                skip, skip_root = np.ones(len(q), bool), True
            else:
                q = self.depth.step(q, root, None if camera is None else np.asarray(camera, float))
                skip, skip_root = self._gate(q, root)
                self.gated += int(skip.sum())
            self._filter(q, root, skip, skip_root)
        if len(self.window) <= self.p.delay_frames:
            return None
        out = self._smoothed()
        self.window.popleft()
        return out

    def flush(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """The frames still held back by the delay, smoothed with what there is."""
        out = []
        while self.window:
            out.append(self._smoothed())
            self.window.popleft()
        return out


def clean_live(
    motion: Motion, lost: np.ndarray | None = None, params: LiveParams | None = None, camera: np.ndarray | None = None
) -> Motion:
    """The live cleaner run over a whole motion, a frame at a time, exactly as the live
    link runs it. ``lost`` (F,) frames without tracking; ``camera`` (3,) the phone's
    position in the motion's world. Frames before the first tracked one repeat it."""
    cleaner = LiveCleaner(motion.fps, motion.skeleton, params)
    lost = np.zeros(motion.n_frames, bool) if lost is None else np.asarray(lost, bool)
    outs = []
    for t in range(motion.n_frames):
        out = cleaner.step(motion.rotations[t], motion.translations[t, 0], bool(lost[t]), camera)
        if out is not None:
            outs.append(out)
    outs += cleaner.flush()
    if not outs:
        raise ArmocapError("the take has no tracked frame")
    missing = motion.n_frames - len(outs)
    outs = [outs[0]] * missing + outs
    tr = motion.translations.copy()
    tr[:, 0] = [r for _, r in outs]
    result = motion.replace(np.array([q for q, _ in outs]), tr)
    result.info["cleaning"] = {
        "preset": "live",
        "delay_frames": cleaner.p.delay_frames,
        "gated": cleaner.gated,
        "depth_reflected": cleaner.reflected,
    }
    return result
