"""Blender's own BVH importer with armocap's conventions (``bpy``: the FBX export and the
Blender extension): metres, the file's rotation order, BVH's +Y up and -Z forward onto
Blender's +Z up, the scene's frame rate and length from the file, the take's frame 0 at
the scene's frame 1. Bones run from each joint to its child."""

from __future__ import annotations

import os


def import_bvh(path: str | os.PathLike):
    """Import ``path`` into the current scene; the armature object it made."""
    import bpy

    before = set(bpy.context.scene.objects)
    result = bpy.ops.import_anim.bvh(
        filepath=os.fspath(path),
        target="ARMATURE",
        global_scale=1.0,
        frame_start=1,
        rotate_mode="NATIVE",
        axis_forward="-Z",
        axis_up="Y",
        update_scene_fps=True,
        update_scene_duration=True,
    )
    if "FINISHED" not in result:
        raise RuntimeError("Blender's BVH importer failed")
    return next(o for o in bpy.context.scene.objects if o not in before and o.type == "ARMATURE")
