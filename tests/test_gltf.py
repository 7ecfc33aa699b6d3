"""glTF/GLB export: the Khronos validator reports no errors, and Blender's own glTF
importer places every joint within 0.1 mm of the motion's forward kinematics."""

import json
import os
import shutil
import subprocess

import numpy as np
import pytest

from armocap import ConvertOptions, sample_take, take_to_motion
from armocap.io.gltf import write_gltf
from conftest import REPO

VALIDATOR_DIRS = [os.environ.get("ARMOCAP_GLTF_VALIDATOR", ""), str(REPO / ".ci" / "node" / "node_modules")]


def _validator_path():
    node = shutil.which("node")
    for d in VALIDATOR_DIRS:
        if node and d and os.path.isdir(os.path.join(d, "gltf-validator")):
            return node, d
    pytest.skip("the Khronos glTF validator is not installed (npm install gltf-validator; .ci/run does)")


@pytest.fixture(scope="module")
def motion():
    take = sample_take(seconds=1.5)
    take.times = np.arange(take.n_frames) / take.fps
    return take_to_motion(take, ConvertOptions(joints="body"))


@pytest.mark.parametrize("ext,rig", [("glb", None), ("gltf", None), ("glb", "mixamo"), ("glb", "ue5-mannequin")])
def test_khronos_validator_reports_no_errors(tmp_path, motion, ext, rig):
    node, modules = _validator_path()
    if rig:
        from armocap.rigs import retarget

        motion = retarget(motion, rig)
    path = tmp_path / f"t.{ext}"
    write_gltf(motion, path)
    r = subprocess.run(
        [node, str(REPO / "tests" / "js" / "validate_gltf.js"), str(path)],
        capture_output=True,
        text=True,
        env={**os.environ, "NODE_PATH": modules},
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    report = json.loads(r.stdout)
    assert report["issues"]["numErrors"] == 0, report["issues"]["messages"][:5]
    assert report["info"]["animationCount"] == 1 and report["info"]["hasSkins"]


def test_validator_sees_a_broken_file(tmp_path, motion):
    node, modules = _validator_path()
    path = tmp_path / "bad.gltf"
    write_gltf(motion, path)
    doc = json.loads(path.read_text())
    doc["accessors"][0]["count"] += 1000  # points past the end of its buffer view
    path.write_text(json.dumps(doc))
    r = subprocess.run(
        [node, str(REPO / "tests" / "js" / "validate_gltf.js"), str(path)],
        capture_output=True,
        text=True,
        env={**os.environ, "NODE_PATH": modules},
        timeout=120,
    )
    assert json.loads(r.stdout)["issues"]["numErrors"] > 0


@pytest.mark.parametrize("rig", [None, "mixamo", "ue5-mannequin", "smpl"])
def test_blender_gltf_import_matches(tmp_path, motion, rig):
    bpy = pytest.importorskip("bpy", reason="bpy (Blender as a Python module) is not installed")
    if rig:
        from armocap.rigs import retarget

        motion = retarget(motion, rig)
    path = tmp_path / "t.glb"
    write_gltf(motion, path)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.context.scene.render.fps = int(motion.fps)  # the importer keys frame = time * fps
    bpy.ops.import_scene.gltf(filepath=str(path))
    arm = next(o for o in bpy.context.scene.objects if o.type == "ARMATURE")
    names = [b.name for b in arm.pose.bones]
    assert sorted(names) == sorted(motion.skeleton.names)
    pos = motion.positions()
    worst = 0.0
    for f in np.linspace(0, motion.n_frames - 1, 10).astype(int):
        bpy.context.scene.frame_set(int(f))
        mw = np.array(arm.matrix_world)
        for b in arm.pose.bones:
            h = mw @ np.array([*b.head, 1.0])
            p = np.array([h[0], h[2], -h[1]])  # Blender Z up -> glTF Y up
            worst = max(worst, np.linalg.norm(p - pos[f, motion.skeleton.names.index(b.name)]))
    assert worst < 1e-4
