"""Short human summaries of takes and motions (what `armocap info` prints)."""

from __future__ import annotations

import numpy as np

from .io.take_vision import format_vision_summary, vision_summary
from .motion import Motion
from .take import Take, lost_gaps, never_moving
from .transforms import quat_from_matrix


def take_summary(take: Take) -> dict:
    """Facts about a take: frames, duration (s), nominal and measured rate (Hz),
    joints, tracked frames, gaps of lost tracking, joints that never move, and its
    Vision observations (``vision``: see io.take_vision.vision_summary; None without)."""
    local = take.local_transforms()
    valid = np.broadcast_to(take.tracked[:, None], (take.n_frames, take.n_joints))
    frozen = never_moving(quat_from_matrix(local[..., :3, :3]), valid)
    frozen[0] = False
    measured = (take.n_frames - 1) / take.duration if take.duration > 0 else take.fps
    return {
        "kind": "take",
        "frames": take.n_frames,
        "duration_s": take.duration,
        "fps": take.fps,
        "measured_fps": measured,
        "joints": take.n_joints,
        "transforms": take.space,
        "tracked_frames": int(take.tracked.sum()),
        "gaps": lost_gaps(take.tracked, take.times),
        "untracked": [take.names[j] for j in np.flatnonzero(frozen)],
        "scale": float(np.median(take.scale[take.tracked])) if take.tracked.any() else 1.0,
        "basis_scale": take.basis_scale,
        "vision": None if take.vision is None else vision_summary(take.vision, take.times),
    }


def motion_summary(motion: Motion) -> dict:
    """Facts about a motion: frames, duration, fps, joints, and what the conversion
    recorded in ``motion.info`` (gaps, untracked joints, ...)."""
    out = {
        "kind": "motion",
        "frames": motion.n_frames,
        "duration_s": motion.duration,
        "fps": motion.fps,
        "joints": motion.skeleton.n_joints,
    }
    for key in (
        "gaps",
        "untracked",
        "frozen",
        "units",
        "up",
        "figure_height_m",
        "floor_shift_m",
        "lost_frames",
        "basis_scale",
        "guesses",
    ):
        if key in motion.info:
            out[key] = motion.info[key]
    return out


def floor_line(shift_m: float) -> str:
    """The line saying how the take was moved to put the feet on y = 0 (``shift_m``
    metres, up when positive).

    >>> floor_line(1.2084)
    'floor: moved up 1.208 m so the lowest foot touches y = 0'
    >>> floor_line(-0.007)
    'floor: moved down 0.007 m so the lowest foot touches y = 0'
    """
    way = "up" if shift_m >= 0 else "down"
    return f"floor: moved {way} {abs(shift_m):.3f} m so the lowest foot touches y = 0"


def feet_line(feet: dict) -> str:
    """The cleaning's feet stage in words: where it found the floor (metres, in the
    capture's heights, before the floor option moved it) and how long each foot was
    planted (frames).

    >>> feet_line({"floor_m": -0.997, "contact_frames": {"left": 20, "right": 40}})
    'feet: planted on the floor fitted at y = -0.997 m as captured; in contact: left 20 frames, right 40 frames'
    """
    contact = ", ".join(f"{side} {n} frames" for side, n in feet["contact_frames"].items())
    return f"feet: planted on the floor fitted at y = {feet['floor_m']:.3f} m as captured; in contact: {contact}"


def format_summary(summary: dict) -> list[str]:
    """The summary as short lines for a terminal."""
    lines = [
        f"frames: {summary['frames']}   duration: {summary['duration_s']:.3f} s   "
        f"fps: {summary['fps']:.6g}"
        + (f" (measured {summary['measured_fps']:.4g})" if "measured_fps" in summary else "")
        + f"   joints: {summary['joints']}"
    ]
    if "tracked_frames" in summary:
        lines.append(
            f"tracked frames: {summary['tracked_frames']} of {summary['frames']} ({summary['transforms']} transforms,"
            f" scale {summary['scale']:.3g})"
        )
    if "units" in summary:
        lines.append(f"units read: {summary['units']}")
    if "figure_height_m" in summary:
        lines.append(
            f"figure: {summary['figure_height_m']:.2f} m tall (joints, head to toes), up axis in the file:"
            f" +{str(summary.get('up', 'y')).upper()}"
        )
    gaps = summary.get("gaps")
    if gaps is not None:
        if gaps:
            shown = ", ".join(f"{a:.2f}-{b:.2f} s ({j - i + 1} frames)" for i, j, a, b in gaps[:6])
            more = f" and {len(gaps) - 6} more" if len(gaps) > 6 else ""
            lines.append(f"lost tracking: {len(gaps)} gap(s): {shown}{more} (held at the last good pose)")
        else:
            lines.append("lost tracking: none")
    if "untracked" in summary:
        un = summary["untracked"]
        if un:
            lines.append(f"never-moving joints: {len(un)}: {', '.join(un[:8])}{' ...' if len(un) > 8 else ''}")
        else:
            lines.append("never-moving joints: none")
    if summary.get("frozen"):
        lines.append(f"written as zero rotation (--freeze-untracked): {len(summary['frozen'])} joints")
    if summary.get("basis_scale"):
        b = summary["basis_scale"]
        lines.append(
            "scale in the matrices' bases (removed; positions kept): "
            + ", ".join(
                f"{k} {lo:.3g}-{hi:.3g}" if abs(hi - lo) > 5e-4 else f"{k} {lo:.3g}" for k, (lo, hi) in b.items()
            )
        )
    if summary.get("vision"):
        lines += format_vision_summary(summary["vision"])
    if summary.get("floor_shift_m"):
        lines.append(floor_line(summary["floor_shift_m"]))
    if summary.get("video"):
        v = summary["video"]
        there = "" if "found" not in v else (" (beside the take)" if v["found"] else " (NOT FOUND beside the take)")
        rate = f", {v['fps']:g} fps" if v.get("fps") else ""
        lines.append(f"video: {v['file']}{there}{rate}, its first frame at {v['start']:.3f} s of the take")
    return lines
