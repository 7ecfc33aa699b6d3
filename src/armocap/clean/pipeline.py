"""The cleaning pipeline: detect -> fill -> smooth -> feet, with presets.

``offline`` (default for files) looks at the whole take: zero-phase smoothing,
paired-jump glitch detection, gap filling, foot locking. ``live`` works a frame at a
time, as the live link serves it: its one home is ``clean/live_preset.py`` (the frame
loop, for takes and BVH alike) over ``clean/live.py`` (depth, a causal glitch gate and
Wiener filters learnt from the lab's clips, with an optional fixed-lag delay).
``none`` changes nothing. Every stage has its own switch.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from .. import arkit
from ..choices import CLEAN_PRESETS
from ..convert import ConvertOptions, place_root, take_to_motion
from ..errors import ArmocapError
from ..finite import check_motion
from ..machine import map_blocks
from ..motion import Motion
from ..progress import stage
from ..take import Take, grid_frames, lost_on_grid
from .depth import MIN_CAMERA_DISTANCE_M, resolve_depth
from .detect import DetectParams, detect
from .feet import FeetParams, lock_feet
from .fill import fill_positions, fill_rotations
from .live import LiveParams, live_params
from .live_preset import run_live
from .smooth import residual_noise_deg, smooth_positions_zero_phase, smooth_tangent, tangent_residual

if TYPE_CHECKING:
    from ..extremities import ExtremityOptions

PRESETS = CLEAN_PRESETS

# zero-phase cut-offs (Hz) by joint group for a capture as noisy as ARKit's (each is
# scaled by the joint's measured noise; a cleaner capture is smoothed far less)
CUTOFFS = {"root": 3.0, "spine": 3.0, "neck": 3.0, "leg": 3.0, "arm": 3.0, "other": 3.0}
# the frame-to-frame rotation noise (degrees, residual_noise_deg) CUTOFFS were chosen
# for: that of the lab's ARKit-like captures
NOISE_DEG = {"root": 0.6, "spine": 0.6, "neck": 1.6, "leg": 1.8, "arm": 3.7, "other": 3.7}


@dataclass
class CleanOptions:
    preset: str = "offline"
    detect: bool = True
    fill: bool = True
    smooth: bool = True
    feet: bool = True
    max_gap_s: float = 1.0
    cutoffs: dict = field(default_factory=lambda: dict(CUTOFFS))
    adapt_cutoffs: bool = True  # scale the cut-offs by each joint's measured noise
    detect_params: DetectParams = field(default_factory=DetectParams)
    feet_params: FeetParams = field(default_factory=FeetParams)
    delay_frames: int = 0  # live: frames of look-ahead (latency) for a fixed-lag smoother

    def check(self) -> None:
        self.live()
        if not (self.max_gap_s >= 0):
            raise ArmocapError("--max-gap must be zero or more seconds")

    def live(self) -> LiveParams | None:
        """The live cleaner's settings for the live preset, None for the others (the
        preset and delay checked: clean.live.live_params)."""
        return live_params(self.preset, self.delay_frames, PRESETS)


def clean(
    motion: Motion,
    lost: np.ndarray | None = None,
    options: CleanOptions | None = None,
    camera: np.ndarray | None = None,
) -> Motion:
    """Clean a motion (BVH-space rotations, metres). ``lost``: (F,) frames without
    tracking; ``camera``: (3,) or per frame (F, 3) the camera's position in the motion's world, when known
    (ARKit's world origin is the phone), which lets limbs mirrored in depth be
    mirrored back. The result's ``info["cleaning"]`` says what each stage did.

    >>> from armocap import ConvertOptions, sample_take, take_to_motion
    >>> raw = take_to_motion(sample_take(seconds=2.0), ConvertOptions.as_captured("body"))
    >>> cleaned = clean(raw)
    >>> cleaned.rotations.shape == raw.rotations.shape, cleaned.info["cleaning"]["preset"]
    (True, 'offline')
    """
    o = options or CleanOptions()
    o.check()
    if o.preset == "none":
        return motion
    if (live := o.live()) is not None:
        return run_live(motion, live, lost=lost, camera=camera)
    report: dict = {"preset": "offline"}
    q = motion.rotations.copy()
    tr = motion.translations.copy()
    n_frames, n_joints = q.shape[:2]
    bad = np.zeros((n_frames, n_joints), bool)
    root_bad = np.zeros(n_frames, bool)
    if camera is not None and not camera_plausible(motion, camera):
        report["depth_reflected"] = "skipped: the performer is not in front of a camera at the world's origin"
        camera = None
    if o.detect and camera is not None:
        # limbs reflected in depth are reflected back first: that keeps their motion
        with stage("cleaning: depth reflections"):
            motion, depth_mask = resolve_depth(
                motion, np.asarray(camera, float), o.detect_params.depth_cos, o.detect_params.depth_prior
            )
        q = motion.rotations.copy()
        report["depth_reflected"] = int(depth_mask.any(axis=1).sum())
    if o.detect:
        with stage("cleaning: finding glitches"):
            det = detect(motion, lost=lost, params=o.detect_params)
        bad = det.glitch.copy()
        root_bad = det.reasons["root"][:, 0] | (det.reasons["lost"][:, 0] if "lost" in det.reasons else False)
        # a whole-body misdetection (lost frames, a flipped heading) moves the root too
        root_bad |= bad[:, 0]
        report["glitch_frames"] = int(det.glitch_frames().sum())
        report["confidence"] = det.confidence
    elif lost is not None:
        bad[np.asarray(lost, bool)] = True
        root_bad = np.asarray(lost, bool).copy()
    if o.fill and (bad.any() or root_bad.any()):
        max_gap = int(round(o.max_gap_s * motion.fps))
        with stage("cleaning: filling gaps"):
            q, held = fill_rotations(q, bad, max_gap)
            tr[:, 0], held_root = fill_positions(tr[:, 0], root_bad, max_gap)
        report["filled"] = int((bad & ~held).sum())
        report["held_frames"] = int((held.any(axis=1) | held_root).sum())
    if o.smooth:
        groups = [arkit.filter_group(n) for n in motion.skeleton.names]
        cut = np.array([o.cutoffs.get(g, o.cutoffs["other"]) for g in groups])
        ref = np.array([NOISE_DEG.get(g, NOISE_DEG["other"]) for g in groups])
        smoothed = np.empty_like(q)

        def smooth_joints(cols: slice) -> None:
            """Joints ``cols`` smoothed: each joint's filter is its own, so blocks of
            joints run on every core."""
            base, residual = tangent_residual(q[:, cols], motion.fps)
            if o.adapt_cutoffs:
                # the cut-offs suit a capture as noisy as ARKit's; a cleaner one is smoothed less,
                # a noisier one more: cut-off ~ noise^-0.4 (the minimum of noise passed plus
                # motion removed for a spectrum falling as f^-4)
                noise = residual_noise_deg(residual)
                cut[cols] = np.round(cut[cols] * np.clip((ref[cols] / np.maximum(noise, 1e-6)) ** 0.4, 0.5, 4.0), 1)
            smoothed[:, cols] = smooth_tangent(base, residual, motion.fps, cut[cols])

        with stage("cleaning: smoothing"):
            map_blocks(smooth_joints, n_joints)
        if o.adapt_cutoffs:
            report["cutoffs_hz"] = dict(zip(motion.skeleton.names, cut.tolist()))
        q = smoothed
        tr[:, 0] = smooth_positions_zero_phase(tr[:, 0], motion.fps, o.cutoffs["root"])
    out = motion.replace(q, tr)
    if o.feet:
        with stage("cleaning: planting the feet"):
            out, feet_report = lock_feet(out, o.feet_params)
        report["feet"] = feet_report
    out.info["cleaning"] = report
    return check_motion(out, "cleaning")


def camera_plausible(motion: Motion, camera: np.ndarray) -> bool:
    """Whether ``camera`` ((3,) or per frame (F, 3)) can be where the phone was: the performer's root is at
    least MIN_CAMERA_DISTANCE_M from it on most frames. A take whose world is not
    ARKit's (converted from studio mocap, say) has the performer at the origin."""
    distance = np.linalg.norm(motion.translations[:, 0] - np.asarray(camera, float), axis=-1)
    return bool(np.median(distance) >= MIN_CAMERA_DISTANCE_M)


def clean_take(
    take: Take,
    options: CleanOptions | None = None,
    convert: ConvertOptions | None = None,
    extremities: "ExtremityOptions | None" = None,
) -> Motion:
    """Convert a take and clean it; lost tracking comes from the take's flags.

    Cleaning runs in ARKit's world (the root as captured), where the depth test needs
    the phone: its pose per frame when the take carries it (a hand-held phone), else
    the session's origin (a tripod); the root mode and floor of ``convert`` are applied
    afterwards, with ``floor="auto"`` using the floor fitted to the planted feet.
    ``extremities`` (extremities.ExtremityOptions): the joints ARKit freezes solved after
    cleaning, before the placing (None: not at all).

    >>> from armocap import sample_take
    >>> motion = clean_take(sample_take(seconds=2.0), CleanOptions(preset="live"))
    >>> motion.n_frames, motion.info["cleaning"]["preset"]
    (120, 'live')
    """
    convert = (convert or ConvertOptions.as_captured()).for_take()
    assert convert.root is not None and convert.floor is not None  # for_take fills them
    o = options or CleanOptions()
    o.check()
    if (live := o.live()) is not None:  # frame by frame exactly as the live link serves it
        return run_live(take, live, convert, extremities)
    world = ConvertOptions.as_captured(convert.joints, freeze_untracked=convert.freeze_untracked, fps=convert.fps)
    motion = take_to_motion(take, world)
    lost = lost_on_grid(take, motion.fps, motion.n_frames)
    cameras = take.camera_positions()  # the phone's true place per frame, when the take has it
    camera = np.zeros(3) if cameras is None else cameras[grid_frames(take, motion.fps, motion.n_frames)[0]]
    out = clean(motion, lost=lost, options=options, camera=camera)
    if extremities is not None:
        from ..extremities import solve_extremities

        out = solve_extremities(out, take, extremities)
    return place_motion(out, lost, convert)


def place_motion(out: Motion, lost: np.ndarray, convert: ConvertOptions) -> Motion:
    """A motion in ARKit's world (root as captured) placed as ``convert`` asks, in place:
    with ``floor="auto"`` the floor the feet were found on (the extremities' feet, else
    the cleaning feet stage's, else the feet's lowest point, as convert does) at y = 0,
    ``info["floor_shift_m"]`` set; the root mode relative to the first frame not
    ``lost`` ((F,) bool). Returns ``out``."""
    convert = convert.for_take()  # a take's defaults (start, auto) where the options leave them
    assert convert.root is not None
    q, tr = out.rotations, out.translations
    if convert.floor == "auto":
        floor = out.info.get("extremities", {}).get("floor_m")
        if floor is None:
            floor = out.info.get("cleaning", {}).get("feet", {}).get("floor_m")
        if floor is None:  # no feet stage: the lowest point of the feet, as convert does
            floor = float(out.positions()[:, arkit.floor_joints(out.skeleton.names), 1].min())
        tr[:, 0, 1] -= floor
        out.info["floor_shift_m"] = -floor
    first = int(np.argmax(~lost)) if (~lost).any() else 0
    q[:, 0], tr[:, 0] = place_root(q[:, 0], tr[:, 0], convert.root, first)
    return out
