"""The Blender extension (blender/armocap_extension, built by
tools/build_blender_extension.py) in Blender itself (bpy 5.0 from PyPI, headless): the
built zip installs through Blender's own extension installer and registers; File >
Import > ARKit take lands every bone's head on the take's joint in every frame; the
cleaning options give what ``armocap clean`` gives; a damaged take is one error line and
leaves the scene unchanged; the summary panel's report is written."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from armocap import ConvertOptions, sample_take, save_take
from armocap.api import make_motion
from armocap.clean.pipeline import CleanOptions
from armocap.io.formats import load

bpy = pytest.importorskip(
    "bpy", reason="bpy (Blender as a Python module) is not installed: pip install 'armocap[blender]'"
)
pytestmark = pytest.mark.blender

REPO = Path(__file__).resolve().parents[1]
WHEELHOUSE = REPO / ".ci" / "wheels"  # .ci/run downloads the bundled libraries' wheels here


@pytest.fixture(scope="module")
def addon():
    sys.path.insert(0, str(REPO / "blender"))
    import armocap_extension

    armocap_extension.register()
    yield armocap_extension
    armocap_extension.unregister()
    sys.path.remove(str(REPO / "blender"))


@pytest.fixture(scope="module")
def take_file(tmp_path_factory):
    take = sample_take(seconds=2.0)
    take.times = np.arange(take.n_frames) / take.fps  # on the grid: frame k is take frame k
    # near Blender's origin (float32), as --root start puts it
    take.anchors[:, :3, 3] += [0.0, 0.95, 0.0] - take.anchors[0, :3, 3]
    path = tmp_path_factory.mktemp("ext") / "walk.take.json"
    save_take(take, path)
    return path, take


def heads(arm, frames):
    """(len(frames), bones, 3) bone heads in ARKit's axes (Y up), and the bone names."""
    names = [b.name for b in arm.pose.bones]
    out = np.zeros((len(frames), len(names), 3))
    for i, f in enumerate(frames):
        bpy.context.scene.frame_set(int(f) + 1)  # the take's frame 0 is the scene's frame 1
        mw = np.array(arm.matrix_world)
        for k, b in enumerate(arm.pose.bones):
            h = mw @ np.array([*b.head, 1.0])
            out[i, k] = [h[0], h[2], -h[1]]  # Blender Z up -> ARKit Y up
    return out, names


def import_take(path, **options):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    result = bpy.ops.import_anim.armocap_take(filepath=str(path), **options)
    assert result == {"FINISHED"}
    return bpy.context.scene.objects[Path(path).name.split(".")[0]]


def test_import_lands_every_bone_on_the_take(addon, take_file):
    path, take = take_file
    arm = import_take(path, clean="none", root="world", floor="none", joints="all")
    world = (take.anchors[:, None] @ take.model_transforms())[..., :3, 3]
    pos, names = heads(arm, range(take.n_frames))  # every frame
    assert len(names) == 91
    idx = [take.names.index(n) for n in names]
    assert np.abs(pos - world[:, idx]).max() < 1e-4  # 0.1 mm
    scene = bpy.context.scene
    assert scene.render.fps / scene.render.fps_base == pytest.approx(60.0)
    assert (scene.frame_start, scene.frame_end) == (1, take.n_frames)
    assert len(bpy.data.actions) == 1 and arm.animation_data.action is not None
    # bones point along the body: from a joint to its child
    assert arm.data.bones["left_forearm_joint"].tail_local == arm.data.bones["left_hand_joint"].head_local


def test_cleaning_options_give_what_armocap_clean_gives(addon, take_file):
    path, take = take_file
    options = dict(root="start", floor="auto", joints="body", fps=30.0)
    arm = import_take(path, clean="offline", **options)
    want = make_motion(load(path), ConvertOptions(**options), CleanOptions(preset="offline"))
    assert want.n_frames == bpy.context.scene.frame_end
    frames = np.linspace(0, want.n_frames - 1, 9).astype(int)
    pos, names = heads(arm, frames)
    ref = want.positions()[frames][:, [want.skeleton.names.index(n) for n in names]]
    assert np.abs(pos - ref).max() < 1e-4
    raw = make_motion(load(path), ConvertOptions(**options), None)
    assert np.abs(raw.positions()[frames][:, [raw.skeleton.names.index(n) for n in names]] - ref).max() > 1e-3
    assert bpy.context.scene.render.fps / bpy.context.scene.render.fps_base == pytest.approx(30.0)


def test_damaged_take_is_one_error_line_and_changes_nothing(addon, take_file, tmp_path):
    path, _ = take_file
    import_take(path, clean="none")
    objects, actions = set(bpy.data.objects), set(bpy.data.actions)
    frame_end = bpy.context.scene.frame_end
    bad = tmp_path / "bad.take.json"
    text = path.read_text()
    bad.write_text(text[: len(text) // 2])  # cut in the middle
    with pytest.raises(RuntimeError) as e:  # a script sees the operator's error report as this
        bpy.ops.import_anim.armocap_take(filepath=str(bad))
    message = str(e.value)
    assert message.startswith("Error: ") and str(bad) in message and "\n" not in message.strip()
    assert "Traceback" not in message
    assert set(bpy.data.objects) == objects and set(bpy.data.actions) == actions
    assert bpy.context.scene.frame_end == frame_end


def test_summary_panel_and_report(addon, take_file, tmp_path):
    path, _ = take_file
    arm = import_take(path, clean="offline")
    lines = addon.importer.summary_lines(arm)
    assert lines[0].startswith("120 frames at 60 fps") and any("glitches cleaned" in s for s in lines)
    assert "lost tracking: 0 gap(s), 0 frame(s)" in lines  # the sample loses the body at 6 s, after these 2
    assert any(s.startswith("never-moving joints: ") and not s.endswith(": 0") for s in lines)
    report = addon.importer.write_report(arm, str(tmp_path))
    assert Path(report).exists() and "armocap report" in Path(report).read_text()


def test_built_zip_installs_through_blenders_extension_installer(tmp_path):
    wheels = list(WHEELHOUSE.glob("scipy-*.whl"))
    if not wheels:
        pytest.skip(f"no scipy wheel in {WHEELHOUSE} to bundle (.ci/run downloads it): the zip is not built")
    build = [
        sys.executable,
        str(REPO / "tools" / "build_blender_extension.py"),
        "--platforms",
        "linux-x64",
        "--out",
        str(tmp_path / "dist"),
        "--wheelhouse",
        str(WHEELHOUSE),
        "--offline",
    ]
    r = subprocess.run(build, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    (zip_path,) = (tmp_path / "dist").glob("armocap-*-linux-x64.zip")
    script = f"""
import bpy, os, sys
r = bpy.ops.extensions.package_install_files(filepath={str(zip_path)!r}, repo="user_default", enable_on_install=True)
assert r == {{"FINISHED"}}, r
assert "bl_ext.user_default.armocap" in bpy.context.preferences.addons.keys()
assert hasattr(bpy.ops.import_anim, "armocap_take")
site = os.path.join(os.environ["BLENDER_USER_RESOURCES"], "extensions", ".local", "lib", "python3.11", "site-packages")
assert os.path.isdir(os.path.join(site, "armocap")) and os.path.isdir(os.path.join(site, "scipy")), os.listdir(site)
print("INSTALLED")
"""
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(tmp_path / "blender"))
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300, env=env)
    assert r.returncode == 0 and "INSTALLED" in r.stdout, r.stdout[-2000:] + r.stderr[-2000:]


def _mixamo_character(scale=1.15, a_pose_deg=40.0):
    """An armature with Mixamo's bone names (the preset's), other proportions than the
    take's and an A-pose rest: the arms turned 40 degrees down at the shoulders."""
    from scipy.spatial.transform import Rotation

    from armocap.rigs import load_rig

    rig = load_rig("mixamo")
    pos = rig.positions * scale + [0.0, 1.0, 0.0]
    for side, sign in (("Left", -1.0), ("Right", 1.0)):  # +X is the character's left
        k = rig.names.index(f"mixamorig:{side}Arm")
        turn = Rotation.from_euler("z", sign * a_pose_deg, degrees=True)
        below = [j for j in range(len(rig.names)) if _descends(rig.parents, j, k)]
        pos[below] = pos[k] + turn.apply(pos[below] - pos[k])
    to_blender = np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])
    data = bpy.data.armatures.new("hero")
    obj = bpy.data.objects.new("hero", data)
    bpy.context.scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    bpy.ops.object.mode_set(mode="EDIT")
    edit = {}
    for j, name in enumerate(rig.names):
        b = data.edit_bones.new(name)
        kids = [c for c in range(len(rig.names)) if rig.parents[c] == j]
        tail = pos[kids[0]] if kids else pos[j] + (pos[j] - pos[rig.parents[j]]) * 0.3
        b.head, b.tail = to_blender @ pos[j], to_blender @ tail
        if rig.parents[j] >= 0:
            b.parent = edit[rig.names[rig.parents[j]]]
        edit[name] = b
    bpy.ops.object.mode_set(mode="OBJECT")
    return obj, rig


def _descends(parents, j, k):
    while j >= 0:
        if j == k:
            return True
        j = parents[j]
    return False


def _directions(obj, frames, pairs):
    """(len(frames), len(pairs), 3) unit directions head(a) -> head(b), armocap axes."""
    out = np.zeros((len(frames), len(pairs), 3))
    for i, f in enumerate(frames):
        bpy.context.scene.frame_set(int(f) + 1)
        mw = np.array(obj.matrix_world)
        for k, (a, b) in enumerate(pairs):
            ha = mw @ np.array([*obj.pose.bones[a].head, 1.0])
            hb = mw @ np.array([*obj.pose.bones[b].head, 1.0])
            d = np.array([hb[0] - ha[0], hb[2] - ha[2], -(hb[1] - ha[1])])
            out[i, k] = d / np.linalg.norm(d)
    return out


def test_retarget_onto_a_mixamo_character_in_an_a_pose(addon, take_file):
    path, take = take_file
    take_obj = import_take(path, clean="offline", root="start", floor="auto", joints="body")
    hero, rig = _mixamo_character()
    bpy.ops.object.select_all(action="DESELECT")
    take_obj.select_set(True)
    hero.select_set(True)
    bpy.context.view_layer.objects.active = hero
    assert bpy.ops.armocap.guess_map() == {"FINISHED"}
    mapping = {i.bone: i.source for i in hero.armocap_map}
    assert mapping["mixamorig:LeftForeArm"] == "left_forearm_joint" and mapping["mixamorig:Hips"] == "hips_joint"
    assert bpy.ops.armocap.retarget() == {"FINISHED"}
    motion = make_motion(load(path), ConvertOptions("start", "auto", "body"), CleanOptions(preset="offline"))
    frames = np.linspace(0, motion.n_frames - 1, 10).astype(int)
    # every mapped bone with a mapped child: its direction against the take's same bone
    src = {n: k for k, n in enumerate(motion.skeleton.names)}
    pairs, take_pairs = [], []
    for j, name in enumerate(rig.names):
        kids = [c for c in range(len(rig.names)) if rig.parents[c] == j and mapping.get(rig.names[c])]
        if mapping.get(name) and kids:
            pairs.append((name, rig.names[kids[0]]))
            take_pairs.append((src[mapping[name]], src[mapping[rig.names[kids[0]]]]))
    assert len(pairs) >= 14
    got = _directions(hero, frames, pairs)
    p = motion.positions()[frames]
    want = np.stack([p[:, b] - p[:, a] for a, b in take_pairs], axis=1)
    want /= np.linalg.norm(want, axis=-1, keepdims=True)
    angle = np.degrees(np.arccos(np.clip(np.sum(got * want, axis=-1), -1, 1)))
    assert angle.max() < 1.0, f"{pairs[int(np.argmax(angle.max(axis=0)))]}: {angle.max():.3f} deg"
    # the feet on the floor where the take's are (the root's travel scaled by leg length)
    toe = _heads(hero, frames, "mixamorig:LeftToeBase")
    take_toe = p[:, src["left_toes_joint"]]
    planted = take_toe[:, 1] < 0.03
    assert planted.any()
    assert np.abs(toe[planted, 1] - take_toe[planted, 1] * 1.15).max() < 0.02
    # a corrected map entry takes effect: the forearm no longer follows the capture
    next(i for i in hero.armocap_map if i.bone == "mixamorig:LeftForeArm").source = ""
    assert bpy.ops.armocap.retarget() == {"FINISHED"}
    k = pairs.index(("mixamorig:LeftForeArm", "mixamorig:LeftHand"))
    again = _directions(hero, frames, [pairs[k]])[:, 0]
    off = np.degrees(np.arccos(np.clip(np.sum(again * want[:, k], axis=-1), -1, 1)))
    assert off.max() > 5.0  # the elbow bends in the take; unmapped, the forearm keeps its rest bend
    # (the upper arm, whose mapped child it was, is aligned by its parent's now: armocap.rigs)
    others = [i for i, (a, b) in enumerate(pairs) if "mixamorig:LeftForeArm" not in (a, b)]
    got = _directions(hero, frames, [pairs[i] for i in others])
    still = np.degrees(np.arccos(np.clip(np.sum(got * want[:, others], axis=-1), -1, 1)))
    assert still.max() < 1.0  # and the rest still follow


def _heads(obj, frames, bone):
    out = np.zeros((len(frames), 3))
    for i, f in enumerate(frames):
        bpy.context.scene.frame_set(int(f) + 1)
        h = np.array(obj.matrix_world) @ np.array([*obj.pose.bones[bone].head, 1.0])
        out[i] = [h[0], h[2], -h[1]]
    return out


def test_map_exports_as_a_rig_file_armocap_reads(addon, tmp_path):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    hero, rig = _mixamo_character()
    assert bpy.ops.armocap.guess_map() == {"FINISHED"}
    out = tmp_path / "hero.rig.json"
    assert bpy.ops.armocap.export_rig(filepath=str(out)) == {"FINISHED"}
    from armocap.rigs import load_rig

    back = load_rig(str(out))
    assert dict(zip(back.names, back.sources)) == dict(zip(rig.names, rig.sources))
    assert all(back.names.index(back.names[p]) < k for k, p in enumerate(back.parents) if p >= 0)  # parents first
    np.testing.assert_allclose(
        back.positions[back.names.index("mixamorig:LeftArm")],
        rig.positions[rig.names.index("mixamorig:LeftArm")] * 1.15 + [0, 1.0, 0],
        atol=1e-5,
    )


def _tiny_movie(path, frames=6):
    """An H.264 movie of ``frames`` frames, written by Blender itself (no other encoder here)."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    sc = bpy.context.scene
    sc.render.resolution_x = sc.render.resolution_y = 32
    sc.frame_start, sc.frame_end = 1, frames
    if hasattr(sc.render.image_settings, "media_type"):  # Blender 5: a movie is a media type first
        sc.render.image_settings.media_type = "VIDEO"
    sc.render.image_settings.file_format = "FFMPEG"
    sc.render.ffmpeg.format, sc.render.ffmpeg.codec = "MPEG4", "H264"
    sc.render.filepath = str(path)
    sc.render.engine = "BLENDER_WORKBENCH"
    cam = bpy.data.objects.new("c", bpy.data.cameras.new("c"))
    sc.collection.objects.link(cam)
    sc.camera = cam
    bpy.ops.render.render(animation=True)
    assert path.exists()


@pytest.mark.parametrize("root", ["world", "start"])
def test_the_reference_video_behind_the_phones_camera(addon, tmp_path, root):
    """A take naming its video: the movie is a clip behind a camera at the phone's pose,
    starting at the scene frame of its ``start``; the phone keeps its place relative to
    the body whatever the root mode."""
    from scipy.spatial.transform import Rotation

    take = sample_take(seconds=1.0)
    take.times = np.arange(take.n_frames) / take.fps
    phone = np.eye(4)  # 2.5 m in front of the performer's start, 1.2 m up, turned 20 degrees
    phone[:3, :3] = Rotation.from_euler("y", 20, degrees=True).as_matrix()
    phone[:3, 3] = take.anchors[0, :3, 3] + [0.4, 0.3, 2.5]
    take.camera = np.broadcast_to(phone, (take.n_frames, 4, 4)).copy()
    take.source = {"video": {"file": "walk.mp4", "start": 0.5, "fps": 30}}
    path = tmp_path / "walk.take.json"
    save_take(take, path)
    _tiny_movie(tmp_path / "walk.mp4")
    arm = import_take(path, clean="none", root=root, floor="none", joints="body")
    cam = bpy.context.scene.objects["walk phone"]
    bg = cam.data.background_images[0]
    assert cam.data.show_background_images and bg.source == "MOVIE_CLIP"
    assert bg.clip.frame_duration == 6 and bg.clip.frame_start == 1 + 30  # 0.5 s at the take's 60 fps
    # the phone relative to the hips at the first frame, in ARKit's axes, as the take has it
    bpy.context.scene.frame_set(1)
    mw = np.array(cam.matrix_world)
    cam_pos = np.array([mw[0, 3], mw[2, 3], -mw[1, 3]])  # Blender Z up -> ARKit Y up
    hips = heads(arm, [0])[0][0][[b.name for b in arm.pose.bones].index("hips_joint")]
    world = take_to_motion_world(take)
    want = phone[:3, 3] - world
    if root == "world":
        assert np.allclose(cam_pos, phone[:3, 3], atol=1e-4)
    assert np.linalg.norm(cam_pos - hips) == pytest.approx(np.linalg.norm(want), abs=2e-3)
    # the camera looks along the phone's -Z: in Blender's axes, turned as the body was
    look = -mw[:3, 2]
    look_arkit = np.array([look[0], look[2], -look[1]])
    if root == "world":
        assert np.allclose(look_arkit, -phone[:3, 2], atol=1e-5)


def take_to_motion_world(take):
    """The hips' position at the first frame, in ARKit's world."""
    from armocap import take_to_motion

    m = take_to_motion(take, ConvertOptions.as_captured("body"))
    return m.positions()[0, m.skeleton.names.index("hips_joint")]


def test_a_missing_video_is_a_warning_and_the_take_still_imports(addon, tmp_path):
    """The recorder names its movie before it has one: a take whose movie is not there
    imports, without a camera, and says so."""
    take = sample_take(seconds=0.5)
    take.source = {"video": {"file": "gone.mov", "start": 0.0}}
    path = tmp_path / "gone.take.json"
    save_take(take, path)
    arm = import_take(path, clean="none")
    assert arm.type == "ARMATURE" and "gone phone" not in bpy.context.scene.objects
    _, warning = addon.importer.add_reference_video(bpy.context, str(path), addon.importer.ImportSettings(), None)
    assert "gone.mov" in warning
