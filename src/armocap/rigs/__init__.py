"""Target rigs and retargeting onto them (``--rig``).

A rig file (``presets/*.json``, format in docs/exports.md, "Rigs") lists joints with their
parent, their rest position (metres, +Y up, facing +Z) and the ARKit joint each one
follows (``source``; none: it moves with its parent). Rotations are transferred
relative to each rig's own rest pose: a target bone takes the world rotation of
its source joint times a constant alignment of the rig's rest bone onto ARKit's
rest (T-pose) bone, so a rig resting in an A-pose gets horizontal arms from a
T-pose and the same bone directions as the capture in every frame. ARKit joints
the rig lacks fold into the ones it has (a rig bone spanning several is turned each
frame to point along their chord); the root's travel is scaled by the ratio
of leg lengths so feet neither float nor sink.
"""

from __future__ import annotations

import json
import os
from collections import deque
from dataclasses import dataclass
from importlib import resources
from typing import cast

import numpy as np

from ..choices import RIG_PRESETS
from ..errors import ArmocapError
from ..finite import check_motion
from ..motion import Motion
from ..naming import CONVENTIONS, guess_names
from ..skeleton import Skeleton
from ..transforms import NUMPY_OPS, QuatOps, quat_between

PRESETS = RIG_PRESETS


@dataclass
class Rig:
    """names (J,), parents (J,) (-1 root), rest positions (J, 3) metres, sources (J,)
    ARKit joint names or None, rest pose name ("T-pose", "A-pose"); ``notes``: how the
    sources were found when they were guessed from the names (one line each)."""

    name: str
    names: list[str]
    parents: np.ndarray
    positions: np.ndarray
    sources: list[str | None]
    rest: str = "T-pose"
    notes: tuple[str, ...] = ()
    optional: list[bool] | None = None  # (J,) joints kept only on request (``without_optional``)

    def without_optional(self) -> "Rig":
        """The rig without its optional joints (the finger bones of ``unity-humanoid``:
        a motion's fingers go onto them only where the extremities stage solved them,
        so every other output keeps the bones it always had). Optional joints are
        leaves or chains of them: no kept joint hangs below one."""
        if not self.optional or not any(self.optional):
            return self
        keep = [k for k, o in enumerate(self.optional) if not o]
        remap = {k: i for i, k in enumerate(keep)}
        parents = np.array([-1 if self.parents[k] < 0 else remap[int(self.parents[k])] for k in keep])
        return Rig(
            self.name,
            [self.names[k] for k in keep],
            parents,
            self.positions[keep],
            [self.sources[k] for k in keep],
            self.rest,
            notes=self.notes,
        )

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
        return _from_json(
            json.loads(resources.files(__package__).joinpath("presets", f"{spec}.json").read_text()), spec
        )
    if spec.lower().endswith(".json"):
        from ..io.files import read_bytes

        data = read_bytes(spec)
        try:
            doc = json.loads(data.decode("utf-8"))
        except UnicodeDecodeError as e:
            raise ArmocapError("not UTF-8 text", spec, f"byte {e.start}")
        except json.JSONDecodeError as e:
            raise ArmocapError(f"not valid JSON: {e.msg}", spec, f"line {e.lineno}")
        except RecursionError:
            raise ArmocapError("not valid JSON: nested too deeply", spec)
        return _from_json(doc, spec)
    if spec.lower().endswith(".bvh"):
        return _from_bvh(spec)
    if spec.lower().endswith((".glb", ".gltf")):
        return _from_gltf(spec)
    raise ArmocapError(f"unknown rig {spec!r}: use one of {', '.join(PRESETS)}, or a .json, .bvh or .glb rig file")


def _checked(rig: Rig, where: str) -> Rig:
    """The rig, if its names are unique strings, its positions finite and each source
    an ARKit joint name or None; else ArmocapError naming the joint."""
    from .. import arkit

    arkit_names = set(arkit.joint_names())
    seen = set()
    for k, name in enumerate(rig.names):
        if not isinstance(name, str) or not name or name in seen:
            raise ArmocapError(f"joint names must be unique, non-empty strings, not {name!r}", where, f"joints[{k}]")
        seen.add(name)
        source = rig.sources[k]
        if source is not None and source not in arkit_names:
            raise ArmocapError(f"joint {name}'s source {source!r} is not an ARKit joint", where, f"joints[{k}]")
    bad = np.flatnonzero(~np.isfinite(rig.positions).all(axis=1))
    if len(bad):
        raise ArmocapError("a position is not a finite number", where, f"joints[{bad[0]}]")
    return rig


def _from_json(doc, where: str) -> Rig:
    if not isinstance(doc, dict) or doc.get("format") != "armocap.rig":
        raise ArmocapError("not an armocap rig file ('format' must be 'armocap.rig')", where, "format")
    joints = doc.get("joints")
    if not isinstance(joints, list) or not joints or not all(isinstance(j, dict) for j in joints):
        raise ArmocapError("a rig needs a list of joints (objects)", where, "joints")
    names = [j.get("name") for j in joints]
    index = {n: k for k, n in enumerate(names) if isinstance(n, str)}
    parents = []
    for k, j in enumerate(joints):
        p = j.get("parent")
        if p is None and k == 0:
            parents.append(-1)
        elif not isinstance(p, str) or p not in index or index[p] >= k:
            raise ArmocapError(
                f"joint {names[k]}'s parent {p!r} must be a joint listed before it"
                + (" (only the first joint is the root)" if p is None else ""),
                where,
                f"joints[{k}]",
            )
        else:
            parents.append(index[p])
    try:
        positions = np.array([j["position"] for j in joints], dtype=float).reshape(len(joints), 3)
    except (KeyError, ValueError, TypeError, OverflowError):
        raise ArmocapError("every joint needs a 'position' of 3 numbers", where, "joints")
    sources = [j.get("source") for j in joints]
    optional = [j.get("optional", False) is True for j in joints]
    for k, o in enumerate(optional):
        if not o and parents[k] >= 0 and optional[parents[k]]:
            raise ArmocapError(
                f"joint {names[k]} hangs below an optional joint: make it optional too", where, f"joints[{k}]"
            )
    name = doc.get("name", where)
    rest = doc.get("rest", "T-pose")
    return _checked(
        Rig(
            name if isinstance(name, str) else where,
            names,
            np.array(parents),
            positions,
            sources,
            rest if isinstance(rest, str) else "T-pose",
            optional=optional if any(optional) else None,
        ),
        where,
    )


def guess_sources(names: list[str], convention: str | None = None) -> list[str | None]:
    """The ARKit joint each named bone follows, by name, read in one naming convention
    (``armocap.naming``: ARKit's own, Biovision, CMU, Mixamo, Xsens, Neuron,
    MotionBuilder, Daz/Poser, Unity's humanoid and VRM, Unreal's mannequin, SMPL): the
    one that names most of them, or ``convention``; None where it names nothing.

    >>> guess_sources(["mixamorig1:LeftForeArm", "mixamorig1:LeftShoulder", "left_hand_joint", "Tail"])
    ['left_forearm_joint', 'left_shoulder_1_joint', None, None]
    >>> guess_sources(["Hips", "LeftCollar", "LeftShoulder", "LeftElbow"])  # Biovision: the upper arm
    ['hips_joint', 'left_shoulder_1_joint', 'left_arm_joint', 'left_forearm_joint']
    """
    return guess_names(names, convention).sources


# the joints a rig needs to follow the body: the root, the spine, the head and each limb
NEEDED = ["hips_joint", "head_joint"] + [
    f"{s}_{j}_joint" for s in ("left", "right") for j in ("arm", "forearm", "hand", "upLeg", "leg", "foot")
]


def _sources_by_name(names: list[str], path: str, convention: str | None = None) -> tuple[list[str | None], str]:
    """The ARKit joint each named joint follows (``guess_names``) and the line that says
    how they were read; ArmocapError listing what is missing when the names cannot drive
    a body."""
    guess = guess_names(names, convention)
    found = set(s for s in guess.sources if s)
    missing = [n for n in NEEDED if n not in found]
    if len(missing) > len(NEEDED) // 2 or any(
        n in missing for n in ("hips_joint", "left_upLeg_joint", "left_leg_joint", "left_foot_joint")
    ):
        raise ArmocapError(
            f"the joint names match no naming convention well enough: {guess.describe()}, which leaves no"
            f" joint for {', '.join(missing)}: name the joints as one of the"
            f" conventions in armocap.naming ({', '.join(c.name for c in CONVENTIONS)}) or ARKit's, or write a"
            " .json rig with each joint's source",
            path,
        )
    return guess.sources, guess.describe()


def _from_bvh(path: str) -> Rig:
    from ..io.bvh import read_bvh

    m = read_bvh(path)
    names = m.skeleton.names
    sources, note = _sources_by_name(names, path)
    return _checked(
        Rig(
            os.path.basename(path),
            names,
            m.skeleton.parents,
            m.skeleton.rest_positions(),
            sources,
            "BVH rest",
            (f"rig {path}: {note}",),
        ),
        path,
    )


def _from_gltf(path: str) -> Rig:
    """The first skin of a glTF/GLB file, in the pose its nodes are in (the rest pose):
    joint positions relative to the skin's root joint, metres (glTF's unit, +Y up)."""
    doc, world, parent_of = gltf_nodes(path)
    nodes = doc["nodes"]
    try:
        joints = doc["skins"][0]["joints"]
    except (KeyError, IndexError, TypeError):
        raise ArmocapError("not a glTF file with a skin", path)
    if not isinstance(joints, list) or not joints or not all(_is_index(k, len(nodes)) for k in joints):
        raise ArmocapError("the skin's joints must be node indices", path, "skins[0].joints")
    if len(set(joints)) != len(joints):
        raise ArmocapError("the skin lists a joint twice", path, "skins[0].joints")
    # each joint's parent: its nearest ancestor that is a joint; parents before children
    in_skin = set(joints)
    depth: dict[int, int] = {}
    parent: dict[int, int | None] = {}
    for k in joints:
        a = parent_of.get(k)
        while a is not None and a not in in_skin:
            a = parent_of.get(a)
        parent[k] = a
    for k in joints:  # depth by walking up joints (the node tree has no cycles: see _node_worlds)
        chain, a = [], k
        while a is not None and a not in depth:
            chain.append(a)
            a = parent[a]
        base = -1 if a is None else depth[a]
        for i, c in enumerate(reversed(chain)):
            depth[c] = base + 1 + i
    order = sorted(joints, key=lambda k: (depth[k], joints.index(k)))
    if sum(parent[k] is None for k in order) != 1:
        raise ArmocapError("the skin's joints do not form one tree", path)
    position = {k: i for i, k in enumerate(order)}
    names = [str(nodes[k].get("name", f"joint{k}")) for k in order]
    parents = np.array([-1 if parent[k] is None else position[parent[k]] for k in order])
    positions = np.array([world[k][:3, 3] for k in order])
    positions -= positions[0]
    sources, note = _sources_by_name(names, path)
    return _checked(
        Rig(os.path.basename(path), names, parents, positions, sources, "glTF rest", (f"rig {path}: {note}",)), path
    )


def gltf_nodes(path: str) -> tuple[dict, list[np.ndarray], dict[int, int]]:
    """A glTF (.gltf JSON) or binary glTF (.glb, .vrm: the 12-byte header, then the JSON
    chunk) file's JSON, every node's (4, 4) world transform in the pose its nodes are in
    (metres, glTF's right-handed +Y up) and each child node's parent index; ArmocapError
    naming the file and the field for anything malformed."""
    import struct

    from ..io.files import read_bytes

    data = read_bytes(path)
    try:
        if data[:4] == b"glTF":
            (length,) = struct.unpack_from("<I", data, 12)
            doc = json.loads(data[20 : 20 + length].decode("utf-8"))
        else:
            doc = json.loads(data.decode("utf-8"))
        nodes = doc["nodes"]
    except (ValueError, KeyError, IndexError, TypeError, struct.error, RecursionError):
        raise ArmocapError("not a glTF file (JSON, or a .glb's JSON chunk, with 'nodes')", path)
    if not isinstance(nodes, list) or not all(isinstance(n, dict) for n in nodes):
        raise ArmocapError("'nodes' must be a list of objects", path, "nodes")
    parent_of: dict[int, int] = {}
    for k, n in enumerate(nodes):
        children = n.get("children", [])
        if not isinstance(children, list) or not all(_is_index(c, len(nodes)) for c in children):
            raise ArmocapError("children must be node indices", path, f"nodes[{k}].children")
        for c in children:
            if c in parent_of or c == k:
                raise ArmocapError(f"node {c} has more than one parent", path, f"nodes[{k}].children")
            parent_of[c] = k
    return doc, _node_worlds(nodes, parent_of, path), parent_of


def _is_index(k, n: int) -> bool:
    return isinstance(k, int) and not isinstance(k, bool) and 0 <= k < n


def _node_worlds(nodes: list, parent_of: dict, path: str) -> list[np.ndarray]:
    """Every node's (4, 4) world transform, each composed once from its parent's
    (iteratively: a deep chain must not exhaust Python's stack); a cycle is an
    ArmocapError."""
    world: list[np.ndarray | None] = [None] * len(nodes)
    for k in range(len(nodes)):
        chain: list[int] = []
        on_chain: set[int] = set()
        a: int | None = k
        while a is not None and world[a] is None:
            if a in on_chain:
                raise ArmocapError("the node hierarchy has a cycle", path, f"nodes[{a}]")
            on_chain.add(a)
            chain.append(a)
            a = parent_of.get(a)
        m = np.eye(4) if a is None else world[a]
        for c in reversed(chain):
            m = world[c] = m @ _node_local(nodes[c], c, path)
    return cast("list[np.ndarray]", world)  # every node is placed by the loop


def _node_local(node: dict, k: int, path: str) -> np.ndarray:
    """A glTF node's local (4, 4) transform: its ``matrix`` (column-major), or T R S."""
    from ..transforms import from_column_major, quat_to_matrix

    def numbers(key: str, n: int, default: list[float]) -> np.ndarray:
        v = node.get(key, default)
        try:
            a = np.array(v, dtype=float)
        except (ValueError, TypeError, OverflowError):
            a = np.zeros(0)
        if a.shape != (n,) or not np.isfinite(a).all():
            raise ArmocapError(f"'{key}' must be {n} finite numbers", path, f"nodes[{k}].{key}")
        return a

    if "matrix" in node:
        return from_column_major(numbers("matrix", 16, []))
    q = numbers("rotation", 4, [0.0, 0.0, 0.0, 1.0])
    norm = np.linalg.norm(q)
    if not norm > 1e-6:
        raise ArmocapError("'rotation' must be a unit quaternion", path, f"nodes[{k}].rotation")
    m = np.eye(4)
    m[:3, :3] = quat_to_matrix(q / norm) * numbers("scale", 3, [1.0, 1.0, 1.0])  # R S: scale columns
    m[:3, 3] = numbers("translation", 3, [0.0, 0.0, 0.0])
    return m


def retarget(motion: Motion, rig: Rig | str) -> Motion:
    """``motion`` (on ARKit's skeleton, world-aligned rest frames) on the rig's skeleton.

    Returns a Motion whose zero rotations are the rig's rest pose. The rig's optional
    joints (its finger bones) are kept when the motion's extremities were solved
    (``info["extremities"]``) and it has their sources.

    >>> from armocap import sample_take, take_to_motion
    >>> on_rig = retarget(take_to_motion(sample_take(seconds=1.0)), "unity-humanoid")
    >>> on_rig.skeleton.names[:3], on_rig.n_frames
    (['Hips', 'Spine', 'Chest'], 60)
    """
    rig_map = RigMap(rig, motion.skeleton, optional="extremities" in motion.info)
    world_q, positions = motion.world()
    local, root = rig_map.apply(world_q, positions)
    sk = rig_map.skeleton
    translations = np.broadcast_to(sk.offsets, (motion.n_frames, len(sk.names), 3)).copy()
    translations[:, 0] = root
    out = Motion(sk, motion.fps, local, translations, None, motion.rotation_order, dict(motion.info))
    out.info["rig"] = {"name": rig_map.rig.name, "rest": rig_map.rig.rest, "root_scale": rig_map.scale}
    out.info["guesses"] = list(motion.info.get("guesses", [])) + rig_map.notes
    return check_motion(out, f"retargeting onto the rig {rig_map.rig.name}")


class RigMap:
    """How a source skeleton (ARKit joint names, world-aligned rest frames) drives a
    rig: each rig bone's source joint, the constant alignment of the rig's rest bone
    onto the source's rest bone, and the root's scale (ratio of leg lengths). Built once,
    applied to any number of frames (the live link applies it a frame at a time)."""

    def __init__(self, rig: Rig | str, source: Skeleton, optional: bool = False):
        rig = load_rig(rig) if isinstance(rig, str) else rig
        src = {n: k for k, n in enumerate(source.names)}
        if rig.optional and not (optional and all(s in src for s, o in zip(rig.sources, rig.optional) if o and s)):
            rig = rig.without_optional()  # asked for, and every one's source there: kept; else none
        # an optional joint's alignment never changes its parent's (whose bones stay as without it)
        required = [not o for o in rig.optional] if rig.optional else [True] * len(rig.names)
        optional_ones = {k for k, r in enumerate(required) if not r}
        missing = sorted({s for s in rig.sources if s and s not in src})
        if missing:
            from .. import arkit

            if not set(source.names) & set(arkit.joint_names()):
                raise ArmocapError(
                    f"--rig retargets motion on ARKit's skeleton (converted from a take), and this motion's"
                    f" skeleton is not ARKit's (its joints: {', '.join(source.names[:4])} ...): map it onto"
                    " ARKit's first with `armocap retarget-reference FILE -o FILE.take.json`, then convert that"
                    " take with --rig"
                )
            raise ArmocapError(
                f"the motion lacks joints the rig {rig.name} follows: {', '.join(missing[:4])}"
                " (convert with --joints body or all)"
            )
        s_rest = source.rest_positions()
        n = len(rig.names)
        children = [[c for c in range(n) if rig.parents[c] == j] for j in range(n)]
        aligns = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
        self.notes = list(rig.notes) + _shared_sources_note(rig)
        chords: list[tuple[int, np.ndarray, int, int]] = []
        for t in range(n):
            s = rig.sources[t]
            if s is None:
                continue
            bone = _bone_towards(t, children, rig, s_rest, src, optional_ones if required[t] else set())
            if bone is not None:
                u, v, sc = bone  # the rig's rest bone, the bone it follows in ARKit's T-pose, its end's source
                aligns[t] = quat_between(u, v)
                if source.parents[src[sc]] != src[s]:  # the rig's bone spans several of the source's
                    chords.append((t, u, src[s], src[sc]))
            elif rig.parents[t] >= 0:  # a leaf keeps its parent's alignment
                aligns[t] = aligns[rig.parents[t]]
        self.rig, self.skeleton, self.aligns = rig, rig.skeleton(), aligns
        # (R,) the rig's optional bones kept (VMC sends them only on solved frames)
        self.optional = np.array(rig.optional if rig.optional else [False] * n, bool)
        self.sources = [src[s] if s else -1 for s in rig.sources]
        # the bones a source drives (and by which), and the others: found once, applied per frame
        sources = np.asarray(self.sources)
        self._driven = np.flatnonzero(sources >= 0)
        self._driving = sources[self._driven]
        self._free = np.flatnonzero(sources < 0).tolist()
        # bones spanning several source joints (the spine's, the neck's): turned each frame to
        # point along the source's chord, as their rest bone does at rest (the joints between
        # bend the chord away from the first one's rotation: 2.2 deg on the spine of a walk)
        self._chords = [c[0] for c in chords]
        self._chord_rest = np.array([c[1] for c in chords]).reshape(-1, 3)
        self._chord_ends = np.array([c[2:] for c in chords], int).reshape(-1, 2)
        self.root_source = src[rig.sources[0]] if rig.sources[0] else 0
        source_leg = _leg_length(source.names, source.parents, s_rest, source.names)
        if not source_leg > 1e-6:  # metres: a skeleton collapsed to a point (a live frame of zeros)
            raise ArmocapError(f"the skeleton's left leg has no length ({source_leg:g} m): cannot scale the root")
        self.scale = _leg_length(rig.names, rig.parents, rig.positions, rig.sources) / source_leg

    def apply(
        self, world_q: np.ndarray, positions: np.ndarray, ops: QuatOps = NUMPY_OPS
    ) -> tuple[np.ndarray, np.ndarray]:
        """Source world rotations (F, S, 4) and joint positions (F, S, 3) metres -> the
        rig's local rotations (F, R, 4) (relative to its rest, world-aligned rest frames)
        and its root's position (F, 3) metres (the source root's, scaled). ``ops``: the
        quaternion kernels (the live path's per-frame ones for one frame)."""
        parents = self.rig.parents
        driven = self._driven
        g = np.empty(world_q.shape[:1] + (len(parents), 4))
        g[:, driven] = ops.multiply(world_q[:, self._driving], self.aligns[driven][None])
        if self._chords:
            g[:, self._chords] = _along_chords(
                g[:, self._chords],
                self._chord_rest,
                positions[:, self._chord_ends[:, 1]] - positions[:, self._chord_ends[:, 0]],
                ops,
            )
        for t in self._free:  # moves with its parent, in its rest relation to it
            g[:, t] = g[:, parents[t]] if parents[t] >= 0 else [0.0, 0.0, 0.0, 1.0]
        local = g.copy()
        local[:, 1:] = ops.multiply(ops.inverse(g[:, parents[1:]]), g[:, 1:])
        return local, positions[:, self.root_source] * self.scale


def _along_chords(g: np.ndarray, rest: np.ndarray, chord: np.ndarray, ops: QuatOps) -> np.ndarray:
    """(F, C, 4) bone world rotations turned by the smallest rotation that takes each rest
    bone (C, 3) as they place it onto its source chord (F, C, 3), metres; a chord of no
    length leaves its bone as it was. ``ops``: the quaternion kernels."""
    b = ops.apply(g, np.broadcast_to(rest, chord.shape))
    c = chord
    # the half-way quaternion (b x c, |b||c| + b.c), normalized: no trigonometry, and
    # written out by component (numpy's cross costs 50 us on a frame's few rows)
    turn = np.empty(g.shape)
    turn[..., 0] = b[..., 1] * c[..., 2] - b[..., 2] * c[..., 1]
    turn[..., 1] = b[..., 2] * c[..., 0] - b[..., 0] * c[..., 2]
    turn[..., 2] = b[..., 0] * c[..., 1] - b[..., 1] * c[..., 0]
    lengths = np.sqrt((b * b).sum(-1) * (c * c).sum(-1))
    turn[..., 3] = lengths + (b * c).sum(-1)
    norm = np.sqrt((turn * turn).sum(-1))
    bad = ~(norm > 1e-9 * lengths)  # no chord, or one opposite its bone: the bone left as it was
    turn[bad] = [0.0, 0.0, 0.0, 1.0]
    norm[bad] = 1.0
    return ops.multiply(turn / norm[..., None], g)


def _bone_towards(t: int, children: list[list[int]], rig: Rig, s_rest: np.ndarray, src: dict, skip=frozenset()):
    """The rest bone rig joint ``t`` aligns with its source's: ((3,) the rig's bone, (3,)
    the same bone in the source's rest, the source joint at its end), to the first joint down the rig's chain that
    follows another source joint at a distance in both skeletons (children first, in
    order, then theirs), or None. Joints between that follow the same source (or none) are passed
    over, so two rig joints on one source bone (Biovision's LeftWrist and LeftHand, Daz's
    bend and twist bones) both point along it, and a rig bone of zero length takes the
    direction of the bone after it: no direction is ever made from a zero vector. Joints in
    ``skip`` (optional ones, below a required joint) are not followed."""
    s = rig.sources[t]
    queue = deque(c for c in children[t] if c not in skip)
    while queue:
        c = queue.popleft()
        sc = rig.sources[c]
        u = rig.positions[c] - rig.positions[t]
        if sc is not None and sc != s and np.linalg.norm(u) > _MIN_BONE_M:
            v = s_rest[src[sc]] - s_rest[src[s]]
            if np.linalg.norm(v) > _MIN_BONE_M:
                return u, v, sc
        queue.extend(children[c])
    return None


_MIN_BONE_M = 1e-6  # shorter is no direction (a joint placed on its parent)


def _shared_sources_note(rig: Rig) -> list[str]:
    """A line for each ARKit joint that several rig joints follow: they share its rotation
    (each points along its bone; the ones after the first rest relative to it)."""
    by_source: dict[str, list[str]] = {}
    for name, s in zip(rig.names, rig.sources):
        if s is not None:
            by_source.setdefault(s, []).append(name)
    return [
        f"rig {rig.name}: {' and '.join(names)} all follow {s}: they share its rotation"
        for s, names in by_source.items()
        if len(names) > 1
    ]


def _leg_length(names, parents, positions, sources) -> float:
    """Rest distance hip -> knee -> ankle of the left leg (by ARKit source names)."""
    want = ["left_upLeg_joint", "left_leg_joint", "left_foot_joint"]
    idx = []
    for w in want:
        k = next((i for i, s in enumerate(sources) if s == w), None)
        if k is None:
            raise ArmocapError(f"the rig has no joint following {w}: cannot scale the root")
        idx.append(k)
    length = float(sum(np.linalg.norm(positions[b] - positions[a]) for a, b in zip(idx[:-1], idx[1:])))
    if not length > _MIN_BONE_M:
        raise ArmocapError("the rig's left leg (hip to knee to ankle) has no length: cannot scale the root")
    return length
