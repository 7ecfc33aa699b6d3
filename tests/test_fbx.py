"""FBX export through Blender, read back by Blender's own FBX importer: bone names
are the joints', the armature rests in the T-pose, and every joint lands within
0.1 mm of the motion's forward kinematics."""

import numpy as np
import pytest

from armocap import ConvertOptions, sample_take, take_to_motion

bpy = pytest.importorskip("bpy", reason="bpy (Blender as a Python module) is not installed: pip install 'armocap[fbx]'")


@pytest.mark.parametrize("rig", [None, "mixamo", "ue5-mannequin"])
def test_blender_fbx_import_matches(tmp_path, rig):
    from armocap.io.fbx import write_fbx
    from armocap.rigs import retarget

    take = sample_take(seconds=1.0)
    take.times = np.arange(take.n_frames) / take.fps
    motion = take_to_motion(take, ConvertOptions(joints="body"))
    if rig:
        motion = retarget(motion, rig)
    path = tmp_path / "t.fbx"
    write_fbx(motion, path)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.context.scene.render.fps = int(motion.fps)
    bpy.ops.import_scene.fbx(filepath=str(path), anim_offset=0.0)
    arm = next(o for o in bpy.context.scene.objects if o.type == "ARMATURE")
    names = [b.name for b in arm.pose.bones]
    assert sorted(names) == sorted(motion.skeleton.names)
    # at rest, the armature has the motion's rest shape (the T-pose), wherever it stands
    rest = motion.skeleton.rest_positions()
    mw = np.array(arm.matrix_world)
    heads = {b.name: mw @ np.array([*b.head_local, 1.0]) for b in arm.data.bones}
    root = heads[motion.skeleton.names[0]]
    for name, h in heads.items():
        shape = np.array([h[0] - root[0], h[2] - root[2], -(h[1] - root[1])])
        assert np.abs(shape - rest[motion.skeleton.names.index(name)]).max() < 1e-4
    pos = motion.positions()
    worst = 0.0
    for f in np.linspace(0, motion.n_frames - 1, 8).astype(int):
        bpy.context.scene.frame_set(int(f))  # the take starts at time 0
        mw = np.array(arm.matrix_world)
        for b in arm.pose.bones:
            h = mw @ np.array([*b.head, 1.0])
            worst = max(worst, np.linalg.norm([h[0], h[2], -h[1]] - pos[f, motion.skeleton.names.index(b.name)]))
    assert worst < 1e-4
