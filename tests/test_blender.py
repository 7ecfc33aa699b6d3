"""Blender's own BVH importer (bpy from PyPI) agrees with armocap, both ways:
a BVH armocap writes lands every joint where the take has it, and every shared
mocap file armocap reads has the joint positions Blender computes for it."""

import numpy as np
import pytest

from armocap import ConvertOptions, read_bvh, sample_take, take_to_motion, write_bvh
from conftest import mocap_files

bpy = pytest.importorskip(
    "bpy", reason="bpy (Blender as a Python module) is not installed: pip install 'armocap[blender]'"
)
pytestmark = pytest.mark.blender


def blender_positions(path, frames, target="OBJECT"):
    """Import ``path`` with Blender's BVH importer; (names, (len(frames), J, 3), fps):
    joint positions in BVH axes (Y up), in the file's units, at 0-based ``frames``.

    target "OBJECT" makes an empty per joint (exact float32 transforms, but position
    channels are only right on the root); "ARMATURE" makes bones, whose rest matrices
    Blender derives from head, tail and roll in float32, which costs it about 1e-5 of
    a bone's length on bones near its axes.
    """
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_anim.bvh(
        filepath=str(path),
        target=target,
        global_scale=1.0,
        rotate_mode="NATIVE",
        axis_forward="-Z",
        axis_up="Y",
        update_scene_fps=True,
        update_scene_duration=True,
    )
    scene = bpy.context.scene
    if target == "ARMATURE":
        arm = next(o for o in scene.objects if o.type == "ARMATURE")
        names = [b.name for b in arm.pose.bones]
    else:
        ends = {o.name for o in scene.objects if o.parent is not None and not o.children and o.name.endswith("_end")}
        names = [o.name for o in scene.objects if o.type == "EMPTY" and o.name not in ends]
    out = np.zeros((len(frames), len(names), 3))
    for i, f in enumerate(frames):
        # the importer keys BVH frame 0 at scene frame 1; in OBJECT mode it keys an extra
        # rest frame first (its anim_data starts with a zero entry it only skips for bones)
        scene.frame_set(int(f) + (1 if target == "ARMATURE" else 2))
        for k, name in enumerate(names):
            if target == "ARMATURE":
                h = np.array(arm.matrix_world) @ np.array([*arm.pose.bones[name].head, 1.0])
                out[i, k] = [h[0], h[2], -h[1]]  # Blender Z up -> BVH Y up
            else:  # the importer leaves empties in the file's own axes
                out[i, k] = np.array(scene.objects[name].matrix_world.translation)
    fps = scene.render.fps / scene.render.fps_base
    return names, out, fps


@pytest.mark.parametrize("scaled", [False, True], ids=["rigid", "scaled-bases"])
def test_blender_places_our_bvh_on_the_take(tmp_path, scaled):
    take = sample_take(seconds=2.0)
    take.times = np.arange(take.n_frames) / take.fps  # on the grid: BVH frame k is take frame k
    # Blender works in float32: keep the figure near its origin (as `--root start` does),
    # not 2.5 m from the phone, so its rounding stays well below the 0.01 mm checked
    take.anchors[:, :3, 3] += [0.0, 0.95, 0.0] - take.anchors[0, :3, 3]
    if scaled:  # as ARKit with skeleton scale estimation: scale in every basis, a scaled anchor
        rng = np.random.default_rng(3)
        take.transforms = take.transforms.copy()
        take.transforms[..., :3, :3] *= rng.uniform(0.8, 1.25, take.transforms.shape[:2])[..., None, None]
        take.anchors[:, :3, :3] *= 1.08
    world = (take.anchors[:, None] @ take.model_transforms())[..., :3, 3]
    motion = take_to_motion(take, ConvertOptions.as_captured())
    path = tmp_path / "take.bvh"
    write_bvh(motion, path)
    frames = np.linspace(0, motion.n_frames - 1, 12).astype(int)
    names, pos, fps = blender_positions(path, frames)
    idx = [take.names.index(n) for n in names]
    assert len(names) == 91
    assert np.abs(pos - world[frames][:, idx]).max() < 1e-5  # 0.01 mm
    assert fps == pytest.approx(60.0, rel=1e-6)
    names, pos, _ = blender_positions(path, frames, target="ARMATURE")
    idx = [take.names.index(n) for n in names]
    assert len(names) == 91
    assert np.abs(pos - world[frames][:, idx]).max() < 5e-5  # Blender's float32 bone rolls


@pytest.mark.parametrize("order", ["XYZ", "ZYX", "YZX"])
def test_blender_reads_every_rotation_order(tmp_path, order):
    motion = take_to_motion(sample_take(seconds=1.0))
    path = tmp_path / "o.bvh"
    write_bvh(motion, path, rotation_order=order, units="cm")
    frames = np.arange(0, motion.n_frames, 7)
    names, pos, _ = blender_positions(path, frames)
    ours = motion.positions()[frames] * 100.0
    idx = [motion.skeleton.names.index(n) for n in names]
    assert np.abs(pos - ours[:, idx]).max() < 1e-3  # 0.01 mm in cm


@pytest.mark.parametrize("path", mocap_files())
def test_armocap_reader_agrees_with_blender(path):
    """Every shared clip, read by armocap (in metres, unit guessed) and by Blender (in
    file units, scaled the same): joint positions agree within 0.01 mm."""
    motion = read_bvh(path)
    from armocap.io.bvh import UNITS

    scale = UNITS[motion.info["units"]]
    frames = np.unique(np.linspace(0, motion.n_frames - 1, 8).astype(int))
    # Bandai has position channels on every joint, which only the armature import reads
    names, pos, _ = blender_positions(path, frames, target="ARMATURE")
    ours = motion.positions()[frames]
    idx = [motion.skeleton.names.index(n) for n in names]
    assert len(names) == motion.skeleton.n_joints
    assert np.abs(pos * scale - ours[:, idx]).max() < 1e-5
