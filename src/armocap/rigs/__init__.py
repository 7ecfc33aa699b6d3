"""Target rigs and retargeting onto them (``--rig``).

A rig file (``presets/*.json``, format in docs/rigs.md) lists joints with their
parent, their rest position (metres, +Y up, facing +Z) and the ARKit joint each one
follows (``source``; none: it moves with its parent). Rotations are transferred
relative to each rig's own rest pose: a target bone takes the world rotation of
its source joint times a constant alignment of the rig's rest bone onto ARKit's
rest (T-pose) bone, so a rig resting in an A-pose gets horizontal arms from a
T-pose and the same bone directions as the capture in every frame. ARKit joints
the rig lacks fold into the ones it has; the root's travel is scaled by the ratio
of leg lengths so feet neither float nor sink.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from importlib import resources

import numpy as np

from ..errors import ArmocapError
from ..motion import Motion
from ..skeleton import Skeleton
from ..transforms import quat_between, quat_inverse, quat_multiply

PRESETS = ("arkit", "mixamo", "unity-humanoid", "ue5-mannequin", "smpl")


@dataclass
class Rig:
    """names (J,), parents (J,) (-1 root), rest positions (J, 3) metres, sources (J,)
    ARKit joint names or None, rest pose name ("T-pose", "A-pose")."""

    name: str
    names: list[str]
    parents: np.ndarray
    positions: np.ndarray
    sources: list[str | None]
    rest: str = "T-pose"

    def skeleton(self) -> Skeleton:
        offsets = self.positions.copy()
        offsets[1:] = self.positions[1:] - self.positions[self.parents[1:]]
        offsets[0] = 0.0
        return Skeleton(self.names, self.parents, offsets)


def load_rig(spec: str | os.PathLike) -> Rig:
    """A preset by name (see PRESETS) or a rig file: ``.json`` (the rig format) or
    ``.bvh`` (the skeleton in its rest pose; joints named as ARKit's, or as in a
    preset, find their sources)."""
    spec = os.fspath(spec)
    if spec in PRESETS[1:]:
        return _from_json(json.loads(resources.files(__package__).joinpath("presets", f"{spec}.json").read_text()), spec)
    if spec.lower().endswith(".json"):
        try:
            with open(spec, encoding="utf-8") as f:
                return _from_json(json.load(f), spec)
        except OSError as e:
            raise ArmocapError(f"cannot read: {e.strerror}", spec)
        except json.JSONDecodeError as e:
            raise ArmocapError(f"not valid JSON: {e.msg}", spec, f"line {e.lineno}")
    if spec.lower().endswith(".bvh"):
        return _from_bvh(spec)
    if spec.lower().endswith((".glb", ".gltf")):
        return _from_gltf(spec)
    raise ArmocapError(f"unknown rig {spec!r}: use one of {', '.join(PRESETS)}, or a .json, .bvh or .glb rig file")


def _from_json(doc: dict, where: str) -> Rig:
    if doc.get("format") != "armocap.rig":
        raise ArmocapError("not an armocap rig file ('format' must be 'armocap.rig')", where, "format")
    joints = doc.get("joints")
    if not isinstance(joints, list) or not joints:
        raise ArmocapError("a rig needs a list of joints", where, "joints")
    names = [j.get("name") for j in joints]
    index = {n: k for k, n in enumerate(names)}
    parents = []
    for k, j in enumerate(joints):
        p = j.get("parent")
        if p is None:
            parents.append(-1)
        elif p not in index or index[p] >= k:
            raise ArmocapError(f"joint {names[k]}'s parent {p!r} must be a joint listed before it", where, f"joints[{k}]")
        else:
            parents.append(index[p])
    try:
        positions = np.array([j["position"] for j in joints], dtype=float).reshape(len(joints), 3)
    except (KeyError, ValueError, TypeError):
        raise ArmocapError("every joint needs a 'position' of 3 numbers", where, "joints")
    return Rig(doc.get("name", where), names, np.array(parents), positions, [j.get("source") for j in joints],
               doc.get("rest", "T-pose"))


def _sources_by_name(names: list[str], path: str) -> list[str | None]:
    """The ARKit joint each named joint follows: ARKit's own names, or a preset's."""
    from .. import arkit

    known = {}
    for preset in PRESETS[1:]:
        r = load_rig(preset)
        known.update({n: s for n, s in zip(r.names, r.sources)})
    arkit_names = set(arkit.joint_names())
    sources = [n if n in arkit_names else known.get(n) for n in names]
    if sum(s is not None for s in sources) < 6:
        raise ArmocapError("the rig's joint names match neither ARKit's nor a preset's", path)
    return sources


def _from_bvh(path: str) -> Rig:
    from ..io.bvh import read_bvh

    m = read_bvh(path)
    names = m.skeleton.names
    return Rig(os.path.basename(path), names, m.skeleton.parents, m.skeleton.rest_positions(),
               _sources_by_name(names, path), "BVH rest")


def _from_gltf(path: str) -> Rig:
    """The first skin of a glTF/GLB file, in the pose its nodes are in (the rest pose)."""
    import struct

    from ..io.files import read_bytes
    from ..transforms import quat_apply

    data = read_bytes(path)
    try:
        if data[:4] == b"glTF":
            (length,) = struct.unpack_from("<I", data, 12)
            doc = json.loads(data[20 : 20 + length])
        else:
            doc = json.loads(data)
        skin = doc["skins"][0]
        nodes = doc["nodes"]
    except (ValueError, KeyError, IndexError, struct.error):
        raise ArmocapError("not a glTF file with a skin", path)
    joints = skin["joints"]
    parent_of = {c: k for k, n in enumerate(nodes) for c in n.get("children", [])}
    order, seen = [], set()

    def visit(k):  # parents before children
        if k in seen:
            return
        p = parent_of.get(k)
        if p in joints:
            visit(p)
        seen.add(k)
        order.append(k)

    for k in joints:
        visit(k)
    world_q, world_p = {}, {}

    def world(k):
        if k in world_p:
            return world_q[k], world_p[k]
        n = nodes[k]
        q = np.array(n.get("rotation", [0, 0, 0, 1.0]), float)
        t = np.array(n.get("translation", [0, 0, 0.0]), float)
        p = parent_of.get(k)
        if p is None:
            world_q[k], world_p[k] = q, t
        else:
            pq, pp = world(p)
            world_q[k], world_p[k] = quat_multiply(pq, q), pp + quat_apply(pq, t)
        return world_q[k], world_p[k]

    names = [nodes[k].get("name", f"joint{k}") for k in order]
    parents = np.array([order.index(parent_of[k]) if parent_of.get(k) in order else -1 for k in order])
    if (parents[1:] < 0).any():
        raise ArmocapError("the skin's joints do not form one tree", path)
    positions = np.array([world(k)[1] for k in order])
    positions -= positions[0]
    return Rig(os.path.basename(path), names, parents, positions, _sources_by_name(names, path), "glTF rest")


def retarget(motion: Motion, rig: Rig | str) -> Motion:
    """``motion`` (on ARKit's skeleton, world-aligned rest frames) on the rig's skeleton.

    Returns a Motion whose zero rotations are the rig's rest pose."""
    rig_map = RigMap(rig, motion.skeleton)
    world_q, positions = motion.world()
    local, root = rig_map.apply(world_q, positions)
    sk = rig_map.skeleton
    translations = np.broadcast_to(sk.offsets, (motion.n_frames, len(sk.names), 3)).copy()
    translations[:, 0] = root
    out = Motion(sk, motion.fps, local, translations, None, motion.rotation_order, dict(motion.info))
    out.info["rig"] = {"name": rig_map.rig.name, "rest": rig_map.rig.rest, "root_scale": rig_map.scale}
    return out


class RigMap:
    """How a source skeleton (ARKit joint names, world-aligned rest frames) drives a
    rig: each rig bone's source joint, the constant alignment of the rig's rest bone
    onto the source's rest bone, and the root's scale (ratio of leg lengths). Built once,
    applied to any number of frames (the live link applies it a frame at a time)."""

    def __init__(self, rig: Rig | str, source: Skeleton):
        rig = load_rig(rig) if isinstance(rig, str) else rig
        src = {n: k for k, n in enumerate(source.names)}
        missing = sorted({s for s in rig.sources if s and s not in src})
        if missing:
            raise ArmocapError(f"the motion lacks joints the rig {rig.name} follows: {', '.join(missing[:4])}"
                               " (convert with --joints body or all)")
        s_rest = source.rest_positions()
        n = len(rig.names)
        children = [[c for c in range(n) if rig.parents[c] == j] for j in range(n)]
        aligns = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
        for t in range(n):
            s = rig.sources[t]
            if s is None:
                continue
            kid = next((c for c in children[t] if rig.sources[c]), None)
            if kid is not None:
                u = rig.positions[kid] - rig.positions[t]  # the rig's rest bone
                v = s_rest[src[rig.sources[kid]]] - s_rest[src[s]]  # the same bone in ARKit's T-pose
                aligns[t] = quat_between(u, v)
            elif rig.parents[t] >= 0:  # a leaf keeps its parent's alignment
                aligns[t] = aligns[rig.parents[t]]
        self.rig, self.skeleton, self.aligns = rig, rig.skeleton(), aligns
        self.sources = [src[s] if s else -1 for s in rig.sources]
        self.root_source = src[rig.sources[0]] if rig.sources[0] else 0
        self.scale = _leg_length(rig.names, rig.parents, rig.positions, rig.sources) / _leg_length(
            source.names, source.parents, s_rest, source.names)

    def apply(self, world_q: np.ndarray, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Source world rotations (F, S, 4) and joint positions (F, S, 3) metres -> the
        rig's local rotations (F, R, 4) (relative to its rest, world-aligned rest frames)
        and its root's position (F, 3) metres (the source root's, scaled)."""
        parents = self.rig.parents
        sources = np.asarray(self.sources)
        driven = np.flatnonzero(sources >= 0)
        g = np.empty(world_q.shape[:1] + (len(parents), 4))
        g[:, driven] = quat_multiply(world_q[:, sources[driven]], self.aligns[driven][None])
        for t in np.flatnonzero(sources < 0):  # moves with its parent, in its rest relation to it
            g[:, t] = g[:, parents[t]] if parents[t] >= 0 else [0.0, 0.0, 0.0, 1.0]
        local = g.copy()
        local[:, 1:] = quat_multiply(quat_inverse(g[:, parents[1:]]), g[:, 1:])
        return local, positions[:, self.root_source] * self.scale


def _leg_length(names, parents, positions, sources) -> float:
    """Rest distance hip -> knee -> ankle of the left leg (by ARKit source names)."""
    want = ["left_upLeg_joint", "left_leg_joint", "left_foot_joint"]
    idx = []
    for w in want:
        k = next((i for i, s in enumerate(sources) if s == w), None)
        if k is None:
            raise ArmocapError(f"the rig has no joint following {w}: cannot scale the root")
        idx.append(k)
    return float(sum(np.linalg.norm(positions[b] - positions[a]) for a, b in zip(idx[:-1], idx[1:])))
