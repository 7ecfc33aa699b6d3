"""Reference motion onto ARKit's skeleton: real mocap clips become ground truth.

A name map (``maps/*.json``, documented in docs/accuracy-lab.md) lists *chains*:
runs of ARKit joints and the run of reference joints they follow. Along a chain,
each ARKit bone takes the world rotation of the reference segment at the same
fraction of the chain's length, times a constant rest alignment, so the ARKit bone
points exactly where that reference segment points and keeps the segment's twist.
The pelvis (ARKit's root) is oriented from the reference hips and spine positions,
which needs no assumption about the reference's rest pose (Bandai Namco's rests
with every bone along +X). The ARKit skeleton is scaled to the reference's leg.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from importlib import resources

import numpy as np

from .. import arkit
from ..choices import ARKIT_FPS
from ..errors import ArmocapError
from ..motion import Motion
from ..resample import resample
from ..synth import take_from_rotations
from ..take import Take, model_from_local
from ..transforms import quat_apply, quat_between, quat_from_matrix, quat_from_rotvec, quat_inverse, quat_multiply, unit
from . import fingers as fingers_mod


@dataclass
class NameMap:
    """A reference skeleton's map onto ARKit's (see the module doc)."""

    name: str
    pelvis: dict
    leg: list[str]
    chains: list[dict]

    def required(self) -> set[str]:
        names = {self.pelvis["left"], self.pelvis["right"], self.pelvis["up"], *self.leg}
        for c in self.chains:
            names |= {r for r in c["ref"] + c.get("side", {}).get("ref", []) if r != "end"}
        return names


def builtin_maps() -> list[NameMap]:
    """The maps shipped with armocap (CMU in two namings, Bandai Namco)."""
    folder = resources.files(__package__).joinpath("maps")
    out = []
    for entry in sorted(folder.iterdir(), key=lambda p: p.name):
        if entry.name.endswith(".json"):
            d = json.loads(entry.read_text())
            out.append(NameMap(d["name"], d["pelvis"], d["leg"], d["chains"]))
    return out


def find_map(names: list[str], path: str | None = None, skeleton=None) -> NameMap:
    """The built-in map whose reference joints all appear in ``names``; else, given the
    ``skeleton``, the one made from the naming convention that names its joints
    (lab.name_maps); else ArmocapError listing the joints that were needed."""
    have = set(names)
    maps = builtin_maps()
    for m in maps:
        if m.required() <= have:
            return m
    if skeleton is not None:
        from .name_maps import map_from_convention

        m, how = map_from_convention(skeleton, path)
        m.name = how
        return m
    closest = min(maps, key=lambda m: len(m.required() - have))
    lacking = sorted(closest.required() - have)
    raise ArmocapError(
        f"no name map fits this skeleton (known: {', '.join(m.name for m in maps)}; the closest, {closest.name},"
        f" needs {', '.join(lacking)}); give one with --map FILE",
        path,
    )


@dataclass
class Retargeted:
    """The truth on ARKit's skeleton and how well it follows the reference.

    truth: the take (60 Hz by default), model transforms.
    bone_error_deg: ARKit joint name -> mean angle between its bone and the reference
        segment it follows (0 up to rounding: the construction is exact).
    chain_error_deg: chain name -> mean angle between the whole ARKit chain (first
        joint to last bone's tip) and the whole reference chain.
    scale: ARKit neutral skeleton size factor used.
    """

    truth: Take
    bone_error_deg: dict[str, float]
    chain_error_deg: dict[str, float]
    scale: float
    map_name: str


def retarget_reference(
    ref: Motion,
    fps: float = ARKIT_FPS,
    name_map: NameMap | None = None,
    path: str | None = None,
    fingers: str = fingers_mod.DEFAULT_MODE,
    finger_seed: int = fingers_mod.DEFAULT_SEED,
) -> Retargeted:
    """Map a reference motion (metres, from read_bvh) onto ARKit's 91-joint skeleton.

    Args:
        ref: reference motion (F frames).
        fps: rate of the truth take (ARKit delivers about 60 Hz).
        name_map: the map to use; default the built-in one that fits.
        fingers: "procedural" (lab.fingers: open, fist, grasp and point poses blended
            over time, seeded by ``finger_seed``: the clips have no fingers, so this
            truth is made up, within human joint limits) or "none" (neutral, straight).

    Returns:
        Retargeted (see there). Joints outside the map (the face; the fingers with
        ``fingers="none"``) keep their neutral pose relative to their parent.
    """
    if fingers not in fingers_mod.MODES:
        raise ArmocapError(f"unknown finger mode {fingers!r} (known: {', '.join(fingers_mod.MODES)})", path)
    if not 0 <= finger_seed < 2**63:
        raise ArmocapError(f"finger seed {finger_seed}: it must be a whole number from 0 to 2**63 - 1", path)
    name_map = name_map or find_map(ref.skeleton.names, path, ref.skeleton)
    missing = sorted(name_map.required() - set(ref.skeleton.names))
    if missing:
        raise ArmocapError(f"the name map {name_map.name} needs joints the reference lacks: {', '.join(missing)}", path)
    if ref.fps != fps:
        ref = resample(ref, np.arange(ref.n_frames) / ref.fps, fps)
    r_names = ref.skeleton.names
    r_idx = {n: k for k, n in enumerate(r_names)}
    r_q, r_pos = ref.world()  # (F, R, 4), (F, R, 3)
    r_rest = ref.skeleton.rest_positions()

    names, parents = arkit.joint_names(), arkit.joint_parents()
    a_idx = {n: k for k, n in enumerate(names)}
    leg_ref = sum(
        np.linalg.norm(r_rest[r_idx[b]] - r_rest[r_idx[a]]) for a, b in zip(name_map.leg[:-1], name_map.leg[1:])
    )
    neutral1 = arkit.approximate_neutral_local()
    n_pos1 = model_from_local(parents, neutral1[None])[0][:, :3, 3]
    leg_ark = sum(
        np.linalg.norm(n_pos1[a_idx[f"left_{b}_joint"]] - n_pos1[a_idx[f"left_{a}_joint"]])
        for a, b in (("upLeg", "leg"), ("leg", "foot"))
    )
    scale = float(leg_ref / leg_ark)
    neutral = arkit.approximate_neutral_local(scale)
    n_pos = model_from_local(parents, neutral[None])[0][:, :3, 3]

    n_frames = ref.n_frames
    world = np.zeros((n_frames, len(names), 4))
    has_world = np.zeros(len(names), bool)
    # root: pelvis frame from positions (x to the left hip, y up the spine, z forward)
    p = name_map.pelvis
    x = r_pos[:, r_idx[p["left"]]] - r_pos[:, r_idx[p["right"]]]
    up = r_pos[:, r_idx[p["up"]]] - 0.5 * (r_pos[:, r_idx[p["left"]]] + r_pos[:, r_idx[p["right"]]])
    x /= np.linalg.norm(x, axis=-1, keepdims=True)
    y = up - np.sum(up * x, axis=-1, keepdims=True) * x
    y /= np.linalg.norm(y, axis=-1, keepdims=True)
    frame = np.stack([x, y, np.cross(x, y)], axis=-1)  # columns
    world[:, 0] = quat_from_matrix(frame)
    world[:, a_idx["hips_joint"]] = world[:, 0]
    has_world[[0, a_idx["hips_joint"]]] = True

    bone_err: dict[str, float] = {}
    chain_err: dict[str, float] = {}
    bones = _rest_bones(names, parents, n_pos, scale)
    from_rest: set[int] = set()  # joints whose turn about their bone the reference gives
    arkit_firsts = {c["arkit"][0] for c in name_map.chains}
    for chain in name_map.chains:
        ark = [a_idx[n] for n in chain["arkit"]]
        segs = _ref_segments(chain["ref"], ref, r_idx, r_rest, path)
        # ARKit bone of each chain joint: to the next chain joint, or its own bone (a leaf's
        # is the line its End Site follows: the head's crown, the hand's middle finger)
        u_bones = [n_pos[ark[i + 1]] - n_pos[j] if i + 1 < len(ark) else bones[j] for i, j in enumerate(ark)]
        a_len = np.linalg.norm(u_bones, axis=-1)
        a_mid = (np.cumsum(a_len) - 0.5 * a_len) / a_len.sum()
        r_len = np.array([np.linalg.norm(v) for _, _, v in segs])
        r_edges = np.cumsum(r_len) / r_len.sum()
        for j, u, s in zip(ark, u_bones, a_mid):
            i = int(min(np.searchsorted(r_edges, s), len(segs) - 1))
            start, _, v_rest = segs[i]
            if j == a_idx["head_joint"] and {"left_arm_joint", "right_arm_joint"} <= arkit_firsts:
                # the head's turn about its axis from the reference's rest: the face looks
                # where the rest torso faces (T-pose +Z), so a head turned from the chest stays turned
                align = _frame_between(u, _T_FORWARD, v_rest, _rest_forward(name_map, r_rest, r_idx))
                from_rest.add(j)
            elif "side" in chain and j == ark[0]:
                # a second reference segment off the bone (CMU's thumb) says how it is turned
                side_u = n_pos[a_idx[chain["side"]["arkit"]]] - n_pos[j]
                side_v = _ref_segments(chain["side"]["ref"], ref, r_idx, r_rest, path)[0][2]
                align = _frame_between(u, side_u, v_rest, side_v)
                from_rest.add(j)
            else:
                align = quat_between(u, v_rest)  # ARKit rest bone onto the reference rest segment
            world[:, j] = quat_multiply(r_q[:, start], align[None])
            has_world[j] = True
        # errors, measured on the reference's own positions
        for j, u, s in zip(ark, u_bones, a_mid):
            i = int(min(np.searchsorted(r_edges, s), len(segs) - 1))
            start, end, v_rest = segs[i]
            d_ref = (r_pos[:, end] - r_pos[:, start]) if end is not None else quat_apply(r_q[:, start], v_rest)
            d_ark = quat_apply(world[:, j], u)
            bone_err[names[j]] = _mean_angle_deg(d_ark, d_ref)
        if len(ark) > 1:
            first_start, last = segs[0][0], segs[-1]
            d_ref = (r_pos[:, last[1]] if last[1] is not None else r_pos[:, last[0]]) - r_pos[:, first_start]
            tip_pos = np.sum([quat_apply(world[:, j], u) for j, u in zip(ark, u_bones)], axis=0)
            chain_err["-".join([chain["arkit"][0], chain["arkit"][-1]])] = _mean_angle_deg(tip_pos, d_ref)

    bone_dirs = {j: unit(bones[j]) for j in range(len(names))}
    _fix_twists(world, has_world, parents, names, bone_dirs, name_map, r_pos, r_idx, n_pos, a_idx, from_rest)

    # unmapped joints keep their neutral pose relative to the parent (Q = identity)
    for j in range(1, len(names)):
        if not has_world[j]:
            world[:, j] = world[:, parents[j]]
    rotations = np.empty_like(world)
    rotations[:, 0] = world[:, 0]
    rotations[:, 1:] = quat_multiply(quat_inverse(world[:, parents[1:]]), world[:, 1:])
    if fingers == "procedural":
        joints, q = fingers_mod.finger_rotations(names, n_pos, fingers_mod.finger_angles(n_frames, fps, finger_seed))
        rotations[:, joints] = q
    root = r_pos[:, r_idx[p["left"]]] * 0.5 + r_pos[:, r_idx[p["right"]]] * 0.5
    # ARKit's root sits between its hip joints' parent; put its hips where the reference's are
    hip_mid = 0.5 * (n_pos[a_idx["left_upLeg_joint"]] + n_pos[a_idx["right_upLeg_joint"]])
    root = root - quat_apply(world[:, 0], hip_mid)
    times = np.arange(n_frames) / fps
    truth = take_from_rotations(names, parents, neutral, rotations, root, times, fps)
    truth.source = {
        "app": "armocap retarget-reference",
        "reference": ref.info.get("source"),
        "map": name_map.name,
        "scale": scale,
        "fingers": f"procedural, seed {finger_seed} (not from the reference)" if fingers == "procedural" else "none",
    }
    return Retargeted(truth, bone_err, chain_err, scale, name_map.name)


def _fix_twists(
    world, has_world, parents, names, bone_dirs, name_map, r_pos, r_idx, n_pos, a_idx, from_rest=frozenset()
) -> None:
    """Choose each mapped bone's twist about its own axis, in place; the bones' directions
    (so the joint positions along chains) are untouched.

    A segment's rest alignment fixes where a bone points, not how it is turned about
    itself; the reference's rest (Bandai Namco's: every bone along +X) makes that turn
    arbitrary, and a chest that follows the reference's neck turns the shoulders with
    the head. So: the chest (spine_7, which carries the shoulders) turns, frame by
    frame, to put the line between the shoulders where the reference's is; the
    spine's twist is spread evenly between the pelvis and the chest; a bone in
    ``from_rest`` keeps the turn the reference's rest gave it (the head; a hand whose
    map names the thumb); every other bone turns by the constant that makes its twist
    relative to its parent zero on average, as in ARKit's neutral pose, so a joint
    ARKit freezes (ankle) points the way the performer's does on average. Last, each
    hand's twist about the forearm goes into the forearm, frame by frame: the wrist
    does not twist (pronation turns the forearm), so a hand ARKit freezes relative to
    its forearm is turned as the performer's is.
    """
    chains = {c["arkit"][0]: c["ref"] for c in name_map.chains}
    chest = a_idx.get("spine_7_joint")
    spine = [a_idx[n] for n in names if n.startswith("spine_") and has_world[a_idx[n]]]
    arms = [chains.get(f"{s}_arm_joint") for s in ("left", "right")]
    if chest is not None and has_world[chest] and arms[0] and arms[1]:
        axis = quat_apply(world[:, chest], bone_dirs[chest])  # (F, 3)
        lateral_rest = n_pos[a_idx["left_arm_joint"]] - n_pos[a_idx["right_arm_joint"]]
        have = quat_apply(world[:, chest], lateral_rest)
        want = r_pos[:, r_idx[arms[0][0]]] - r_pos[:, r_idx[arms[1][0]]]
        angle = _angle_about(axis, have, want)
        world[:, chest] = quat_multiply(quat_from_rotvec(axis * angle[:, None]), world[:, chest])
    twist = {}
    for j in range(2, len(names)):
        if not has_world[j] or j == chest or j in from_rest:
            continue
        local = quat_multiply(quat_inverse(world[:, parents[j]]), world[:, j])
        t = _twist_angle(local, bone_dirs[j])
        if j in spine:  # the chest's turn is handled below
            twist[j] = t
            continue
        mean = float(np.angle(np.mean(np.exp(1j * t))))
        world[:, j] = quat_multiply(world[:, j], quat_from_rotvec(-mean * bone_dirs[j])[None])
    if chest in spine and len(spine) > 1:
        # the chest's twist relative to the pelvis, spread evenly down the spine: each
        # joint's world turn is the running sum of (even share - its own twist)
        local = quat_multiply(quat_inverse(world[:, parents[chest]]), world[:, chest])
        total = sum(twist[j] for j in spine[:-1]) + _twist_angle(local, bone_dirs[chest])
        running = np.zeros(len(world))
        for j in spine[:-1]:
            running += total / len(spine) - twist[j]
            world[:, j] = quat_multiply(world[:, j], quat_from_rotvec(running[:, None] * bone_dirs[j]))
    for side in arkit.SIDES:
        hand, forearm = a_idx[f"{side}_hand_joint"], a_idx[f"{side}_forearm_joint"]
        if has_world[hand] and has_world[forearm] and parents[hand] == forearm:
            axis = bone_dirs[forearm]
            t = _twist_angle(quat_multiply(quat_inverse(world[:, forearm]), world[:, hand]), axis)
            world[:, forearm] = quat_multiply(world[:, forearm], quat_from_rotvec(t[:, None] * axis))


_T_FORWARD = np.array([0.0, 0.0, 1.0])  # the character's forward in ARKit's T-pose model space


def _rest_forward(name_map: NameMap, r_rest: np.ndarray, r_idx: dict) -> np.ndarray:
    """(3,) where the reference's rest torso faces, its rest model space: the shoulder line
    (left arm's first joint minus the right's) crossed with the neck (the neck chain's first
    joint, or the spine's where a map has no neck, to the head's). Bandai Namco's rest is no
    pose, but its chest, neck and head share one frame there, which this reads; CMU's rest
    is a T-pose facing +Z, which it gives."""
    first = {c["arkit"][0]: c["ref"][0] for c in name_map.chains}
    left = r_rest[r_idx[first["left_arm_joint"]]] - r_rest[r_idx[first["right_arm_joint"]]]
    base = first.get("neck_1_joint", first.get("spine_1_joint", name_map.pelvis["up"]))
    up = r_rest[r_idx[first["head_joint"]]] - r_rest[r_idx[base]]
    return unit(np.cross(left, up))


def _frame_between(u: np.ndarray, fu: np.ndarray, v: np.ndarray, fv: np.ndarray) -> np.ndarray:
    """(4,) the rotation taking direction u (3,) onto v (3,) and the part of fu normal to u
    onto the part of fv normal to v: a whole rest frame onto another, twist included."""

    def frame(a, f):
        a = unit(a)
        f = unit(f - np.dot(f, a) * a)
        return np.stack([a, f, np.cross(a, f)], axis=-1)  # columns

    return quat_from_matrix(frame(v, fv) @ frame(u, fu).T)


def _twist_angle(q: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """(F,) angle (radians, in [-pi, pi], whatever the quaternions' signs) of the twist
    of rotations q (F, 4) about ``axis`` (3,)."""
    sign = np.where(q[:, 3] < 0, -1.0, 1.0)
    return 2.0 * np.arctan2(sign * (q[:, :3] @ axis), sign * q[:, 3])


def _angle_about(axis: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(F,) signed angle about unit ``axis`` (F, 3) from a to b (F, 3), each projected
    onto the plane normal to the axis."""
    a = a - np.sum(a * axis, axis=-1, keepdims=True) * axis
    b = b - np.sum(b * axis, axis=-1, keepdims=True) * axis
    return np.arctan2(np.sum(np.cross(a, b) * axis, axis=-1), np.sum(a * b, axis=-1))


def _ref_segments(chain_ref: list[str], ref: Motion, r_idx: dict, r_rest: np.ndarray, path):
    """[(start joint, end joint or None for an End Site, (3,) rest direction)].

    A segment of zero length (CMU's LeftHand -> LeftFingerBase) continues from its end
    joint to that joint's first child, so every segment has a direction."""
    sk = ref.skeleton
    segs = []
    for a, b in zip(chain_ref[:-1], chain_ref[1:]):
        ia = r_idx[a]
        ib = None if b == "end" else r_idx[b]
        if ib is not None and sk.parents[ib] != ia:
            raise ArmocapError(f"name map: {b} is not a child of {a}", path)
        for _ in range(len(sk.names)):
            if ib is None:
                end = sk.end_sites.get(ia)
                kids = sk.children(ia)
                if end is None or np.linalg.norm(end) < 1e-9:
                    end = sk.offsets[kids[0]] if kids else sk.offsets[ia]
                vec = np.asarray(end, float)
            else:
                vec = r_rest[ib] - r_rest[ia]
            if np.linalg.norm(vec) > 1e-6:
                break
            ia = ib if ib is not None else ia
            kids = sk.children(ia)
            ib = kids[0] if kids else None
        segs.append((ia, ib, vec))
    return segs


def _rest_bones(names: list[str], parents: np.ndarray, n_pos: np.ndarray, scale: float) -> np.ndarray:
    """(J, 3) each ARKit joint's bone in the neutral pose, metres, T-pose model space.

    A bone runs to its main child: for a leaf of the body (hand, toes) the child
    ``arkit.BODY_END_SITES`` names (the middle fingertip, the toes' end), as in a `body`
    BVH; for the head its crown (``arkit.head_top``: the head's other children, nose,
    eyes and jaw, sit off its axis, and aligning one of them with a reference's Head End
    Site, which continues the neck, turned the face up and back); for a midline joint
    its midline child (the chest to the neck, not to a shoulder); else its first child.
    A joint without children has a zero bone."""
    out = np.zeros((len(names), 3))
    for j, name in enumerate(names):
        kids = [k for k in range(len(names)) if parents[k] == j]
        midline = [k for k in kids if not names[k].startswith(("left_", "right_"))]
        if name == "head_joint":
            out[j] = arkit.head_top(scale)
            continue
        if name in arkit.BODY_END_SITES:
            tip = names.index(arkit.BODY_END_SITES[name])
        elif not name.startswith(("left_", "right_")) and len(midline) == 1:
            tip = midline[0]
        elif kids:
            tip = kids[0]
        else:
            continue
        out[j] = n_pos[tip] - n_pos[j]
    return out


def _mean_angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    cos = np.sum(a * b, axis=-1) / (np.linalg.norm(a, axis=-1) * np.linalg.norm(b, axis=-1) + 1e-300)
    return float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))).mean())
