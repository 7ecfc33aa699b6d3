"""The add-on's work, apart from its user interface: a take (or BVH) made into an
armature with one action in the current scene, through armocap and Blender's own BVH
importer (which builds bones from each joint to its child: a readable figure).

Everything that can fail on bad input (reading, converting, cleaning) happens before
the scene is touched, so a failed import leaves the scene as it was.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from dataclasses import asdict, dataclass


@dataclass
class ImportSettings:
    """``armocap convert``'s and ``clean``'s options (see ``armocap convert --help``)."""

    clean: str = "offline"  # offline | live | none
    root: str = "start"  # start | world | in-place
    floor: str = "auto"  # auto | none
    joints: str = "body"  # body | all
    fps: float = 0.0  # 0: the take's own rate
    freeze_untracked: bool = False
    extremities: str = "auto"  # auto | on | off: the joints ARKit freezes (armocap.extremities)


def make_motion(path: str, s: ImportSettings, progress=lambda fraction: None):
    """The motion armocap would write for ``path`` with these settings, and its summary."""
    from armocap.api import make_motion as armocap_motion
    from armocap.api import summary_of
    from armocap.clean.pipeline import CleanOptions
    from armocap.convert import ConvertOptions
    from armocap.extremities import ExtremityOptions
    from armocap.io.formats import load

    progress(0.05)
    data = load(path)
    progress(0.25)
    convert = ConvertOptions(s.root, s.floor, s.joints, s.freeze_untracked, s.fps or None)
    clean = None if s.clean == "none" else CleanOptions(preset=s.clean)
    motion = armocap_motion(data, convert, clean, extremities=ExtremityOptions(enable=s.extremities))
    progress(0.6)
    return motion, summary_of(motion)


def add_armature(context, motion, name: str, progress=lambda fraction: None):
    """Put ``motion`` into the scene as an armature named ``name`` with one action;
    set the scene's frame rate and range. Returns the armature object."""
    from armocap.io.blender import import_bvh
    from armocap.io.bvh import write_bvh

    folder = tempfile.mkdtemp(prefix="armocap-blender-")
    try:
        bvh = os.path.join(folder, "take.bvh")
        total = max(1, motion.n_frames)
        write_bvh(motion, bvh, units="m", progress=lambda done: progress(0.6 + 0.25 * done / total))
        arm = import_bvh(bvh)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    arm.name = arm.data.name = name
    if arm.animation_data and arm.animation_data.action:
        arm.animation_data.action.name = f"{name} take"
    context.scene.frame_start, context.scene.frame_end = 1, motion.n_frames
    progress(1.0)
    return arm


def phone_pose(take, s: ImportSettings, motion) -> tuple | None:
    """(3,) position and (3, 3) rotation of the phone's camera (looking along its -Z, +Y
    up) at the take's first frame that has one, in the imported motion's world (+Y up:
    the take's root mode and floor applied as the motion had them), or None when the
    take does not say where the phone was."""
    import numpy as np

    from armocap.convert import ConvertOptions, root_origin, take_to_motion
    from armocap.transforms import quat_apply, quat_to_matrix

    if take.camera is None:
        return None
    known = np.flatnonzero(np.isfinite(take.camera).all(axis=(1, 2)))
    if not len(known):
        return None
    cam = take.camera[known[0]]
    pos, rot = cam[:3, 3].copy(), cam[:3, :3].copy()
    if s.root in ("start", "in-place"):  # the same origin the conversion took: the first tracked frame's root
        captured = take_to_motion(take, ConvertOptions.as_captured("body"))
        first = int(np.argmax(take.tracked)) if take.tracked.any() else 0
        first = min(first, captured.n_frames - 1)
        heading_inv, start = root_origin(captured.rotations[first, 0], captured.translations[first, 0])
        pos = quat_apply(heading_inv, pos - start)
        rot = quat_to_matrix(heading_inv) @ rot
    pos[1] += float(motion.info.get("floor_shift_m", 0.0) or 0.0)
    return pos, rot


def add_reference_video(context, path: str, s: ImportSettings, motion) -> tuple[object | None, str | None]:
    """The take's reference video (``source.video``, beside the take) as a movie clip,
    shown behind a camera named for the take at the phone's pose, in step with the
    action: the scene's frame 1 is the take's first frame, so the clip starts at frame
    1 + start x fps. Returns (the camera, None); (None, None) when the take names no
    video; (None, a warning) when it names one that is not there (a recorder names the
    movie before it has one, and a phone that could not make it keeps the take)."""
    import bpy
    import numpy as np
    from mathutils import Matrix

    from armocap.io.formats import load
    from armocap.video import video_file, video_of

    take = load(path)
    ref = video_of(take.source, path)
    if ref is None:
        return None, None
    movie = video_file(ref, path)
    if not os.path.isfile(movie):
        return None, f"the take names its video {ref.file}, which is not beside it: imported without it"
    clip = bpy.data.movieclips.load(movie, check_existing=True)
    clip.frame_start = 1 + int(round(ref.start * motion.fps))
    name = os.path.basename(path).split(".")[0] or "take"
    data = bpy.data.cameras.new(f"{name} phone")
    data.show_background_images = True
    bg = data.background_images.new()
    bg.source = "MOVIE_CLIP"
    bg.clip = clip
    bg.alpha = 0.8
    cam = bpy.data.objects.new(f"{name} phone", data)
    context.scene.collection.objects.link(cam)
    pose = phone_pose(take, s, motion)
    if pose is not None:
        # +Y up -> Blender's +Z up, as the BVH import turned the armature (forward -Z, up Y)
        axes = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
        world = np.eye(4)
        world[:3, :3] = axes @ pose[1]
        world[:3, 3] = axes @ pose[0]
        cam.matrix_world = Matrix(world.tolist())
    cam["armocap_video"] = movie
    return cam, None


def remember(arm, path: str, s: ImportSettings, summary: dict) -> None:
    """The take's source, settings and summary on the armature (saved with the .blend):
    the summary panel and the quality report read them."""
    arm["armocap_source"] = path
    arm["armocap_settings"] = json.dumps(asdict(s))
    arm["armocap_summary"] = json.dumps(summary, default=str)


def summary_lines(arm) -> list[str]:
    """The take's summary for the panel: duration, lost tracking, glitches cleaned,
    never-moving joints."""
    s = json.loads(arm.get("armocap_summary", "{}"))
    lines = [f"{s.get('frames', 0)} frames at {s.get('fps', 0):g} fps, {s.get('duration_s', 0):.1f} s"]
    gaps = s.get("gaps") or []
    lines.append(f"lost tracking: {len(gaps)} gap(s), {s.get('lost_frames', 0)} frame(s)")
    cleaning = s.get("cleaning") or {}
    if cleaning:
        lines.append(f"glitches cleaned: {cleaning.get('glitch_frames', 0)} joint-frames ({cleaning.get('preset')})")
    never = s.get("untracked") or []
    lines.append(f"never-moving joints: {len(never)}")
    return lines


def write_report(arm, folder: str) -> str:
    """Write the HTML quality report of the armature's take; its path."""
    from armocap.clean.pipeline import CleanOptions
    from armocap.lab.files import report_file

    path = arm["armocap_source"]
    s = ImportSettings(**json.loads(arm["armocap_settings"]))
    out = os.path.join(folder, os.path.basename(path).split(".")[0] + ".report.html")
    cleaned = None
    if s.clean != "none":
        from armocap.api import make_motion as armocap_motion
        from armocap.convert import ConvertOptions
        from armocap.io.formats import load

        data = load(path)
        cleaned = armocap_motion(data, ConvertOptions.as_captured(s.joints), CleanOptions(preset=s.clean))
    report_file(path, out, cleaned=cleaned)
    return out
