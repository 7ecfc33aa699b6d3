"""Retargeting a take onto the user's own character (the active armature): its bones
mapped to ARKit's joints by name (``armocap.rigs.guess_sources``: ARKit's names and the
presets' - Mixamo, Unity's humanoid and VRM, Unreal's mannequin, SMPL), the map kept on
the armature (saved with the .blend, editable in the panel's list, exportable as an
armocap rig file), and armocap's retargeting (``armocap.rigs.retarget``: rest poses
aligned bone by bone, so an A-pose character takes a T-pose capture; root travel scaled
by leg length) baked into one action on the character.

Axes: armocap works in +Y up metres; Blender in +Z up. ``TO_BLENDER`` turns one into
the other (x, y, z) -> (x, -z, y), a quarter turn about +X.
"""

from __future__ import annotations

import json

import bpy
import numpy as np

TO_BLENDER = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
_Q_TO_BLENDER = np.array([np.sin(np.pi / 4), 0.0, 0.0, np.cos(np.pi / 4)])  # the same turn, (x, y, z, w)


def bones_in_order(arm) -> list:
    """The armature's bones, every parent before its children, the first root first."""
    out, todo = [], [b for b in arm.data.bones if b.parent is None]
    while todo:
        b = todo.pop(0)
        out.append(b)
        todo = list(b.children) + todo
    return out


def fill_map(arm) -> int:
    """Fill the armature's bone map from the bone names; the number of bones mapped."""
    from armocap.rigs import guess_sources

    bones = bones_in_order(arm)
    arm.armocap_map.clear()
    for b, s in zip(bones, guess_sources([b.name for b in bones])):
        item = arm.armocap_map.add()
        item.bone, item.source = b.name, s or ""
    return sum(bool(i.source) for i in arm.armocap_map)


def rig_of(arm):
    """The armature as an armocap Rig: its bones (parents first), rest heads in world
    metres and armocap's axes, the ARKit joint each follows from its map."""
    from armocap.rigs import Rig

    sources = {i.bone: (i.source or None) for i in arm.armocap_map}
    bones = bones_in_order(arm)
    index = {b.name: k for k, b in enumerate(bones)}
    mw = np.array(arm.matrix_world)
    heads = np.array([(mw @ np.array([*b.head_local, 1.0]))[:3] for b in bones])
    positions = heads @ TO_BLENDER  # Blender -> armocap: the inverse (transpose) turn
    parents = np.array([index[b.parent.name] if b.parent else -1 for b in bones])
    return Rig(arm.name, [b.name for b in bones], parents, positions, [sources.get(b.name) for b in bones], "rest")


def export_rig(arm, path: str) -> None:
    """The armature and its map as an armocap rig file (``--rig path`` on the command line)."""
    from armocap.io.files import atomic_write

    rig = rig_of(arm)
    doc = {
        "format": "armocap.rig",
        "version": 1,
        "name": rig.name,
        "rest": rig.rest,
        "units": "m",
        "up": "+Y",
        "forward": "+Z",
        "joints": [
            {
                "name": n,
                "parent": rig.names[p] if p >= 0 else None,
                "source": s,
                "position": [round(float(v), 6) for v in x],
            }
            for n, p, s, x in zip(rig.names, rig.parents, rig.sources, rig.positions)
        ],
    }
    with atomic_write(path) as f:
        f.write(json.dumps(doc, indent=1).encode())


def _quat_wxyz(q: np.ndarray) -> np.ndarray:
    return q[..., [3, 0, 1, 2]]


def bake(motion, arm, name: str):
    """Bake ``motion`` (armocap, ARKit's joints) onto the armature as a new action named
    ``name``, through its map; returns the action. Every mapped bone's rotation and the
    root's location are keyed on every frame, from the scene's frame 1."""
    from armocap.rigs import retarget
    from armocap.transforms import quat_from_matrix, quat_inverse, quat_multiply

    on_rig = retarget(motion, rig_of(arm))
    bones = bones_in_order(arm)
    n_frames = on_rig.n_frames
    # armocap's local rotations (world-aligned rest frames, +Y up) in the armature's
    # space: turned into Blender's axes, then into the armature object's frame
    obj_q = quat_from_matrix(np.array(arm.matrix_world)[:3, :3] / np.linalg.norm(np.array(arm.matrix_world)[:3, 0]))
    frame_q = quat_multiply(quat_inverse(obj_q), _Q_TO_BLENDER)
    local = quat_multiply(quat_multiply(frame_q, on_rig.rotations), quat_inverse(frame_q))
    # a pose bone's rotation is relative to its rest, in its own axes: rest^-1 L rest
    rest_q = quat_from_matrix(np.array([np.array(b.matrix_local)[:3, :3] for b in bones]))
    basis = quat_multiply(quat_multiply(quat_inverse(rest_q)[None], local), rest_q[None])
    # the root: its head where the (scaled) capture's root is, in the armature's space
    inv = np.linalg.inv(np.array(arm.matrix_world))
    world = on_rig.translations[:, 0] @ TO_BLENDER.T
    head = (np.c_[world, np.ones(n_frames)] @ inv.T)[:, :3]
    root = bones[0]
    rest_root = np.array(root.matrix_local)
    loc = (head - rest_root[:3, 3]) @ rest_root[:3, :3]  # in the root bone's rest axes (unit scale)

    if arm.animation_data is None:
        arm.animation_data_create()
    action = bpy.data.actions.new(name)
    arm.animation_data.action = action
    frames = np.arange(1, n_frames + 1, dtype=np.float64)
    mapped = {i.bone for i in arm.armocap_map if i.source}
    for k, b in enumerate(bones):
        pb = arm.pose.bones[b.name]
        pb.rotation_mode = "QUATERNION"
        channels = [("rotation_quaternion", _quat_wxyz(basis[:, k]))] if b.name in mapped or k == 0 else []
        if k == 0:
            channels.append(("location", loc))
        for prop, values in channels:
            for i in range(values.shape[1]):
                fc = _fcurve(action, arm, f'pose.bones["{b.name}"].{prop}', i, b.name)
                fc.keyframe_points.add(n_frames)
                fc.keyframe_points.foreach_set("co", np.column_stack([frames, values[:, i]]).ravel())
                fc.update()
    return action


def _fcurve(action, arm, path: str, index: int, group: str):
    if hasattr(action, "fcurve_ensure_for_datablock"):  # Blender 4.4+: layered actions
        return action.fcurve_ensure_for_datablock(arm, path, index=index, group_name=group)
    return action.fcurves.new(path, index=index, action_group=group)
