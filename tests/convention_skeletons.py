"""Small BVH skeletons named as each public convention names its joints (written here by
hand from each convention's documented joint names and hierarchy), in a T-pose, +Y up,
centimetres: the inputs the naming, rig and retarget-reference tests read."""

from __future__ import annotations

import numpy as np

# per convention: the names of hips, spine joints (pelvis up), neck joints, head, and per
# side (a format with {Side} Left/Right, {S} L/R, {s} l/r) collar, arm, forearm, hand,
# upleg, leg, foot, toe; "hip_extra": a joint between the hips and the thigh; "twist":
# joints right after a slot that share its bone
SKELETONS = {
    "biovision": dict(
        hips="Hips",
        spine=["Chest"],
        neck=["Neck"],
        head="Head",
        collar="{Side}Collar",
        arm="{Side}Shoulder",
        forearm="{Side}Elbow",
        hand="{Side}Wrist",
        upleg="{Side}Hip",
        leg="{Side}Knee",
        foot="{Side}Ankle",
        toe="{Side}Toe",
    ),
    "biovision-original": dict(
        hips="Hips",
        spine=["Chest"],
        neck=["Neck"],
        head="Head",
        collar="{Side}Collar",
        arm="{Side}UpArm",
        forearm="{Side}LowArm",
        hand="{Side}Hand",
        upleg="{Side}UpLeg",
        leg="{Side}LowLeg",
        foot="{Side}Foot",
        toe=None,
    ),
    "xsens": dict(
        hips="Hips",
        spine=["Chest", "Chest2", "Chest3", "Chest4"],
        neck=["Neck"],
        head="Head",
        collar="{Side}Collar",
        arm="{Side}Shoulder",
        forearm="{Side}Elbow",
        hand="{Side}Wrist",
        upleg="{Side}Hip",
        leg="{Side}Knee",
        foot="{Side}Ankle",
        toe="{Side}Toe",
    ),
    "xsens-segments": dict(
        hips="Pelvis",
        spine=["L5", "L3", "T12", "T8"],
        neck=["Neck"],
        head="Head",
        collar="{Side}Shoulder",
        arm="{Side}UpperArm",
        forearm="{Side}ForeArm",
        hand="{Side}Hand",
        upleg="{Side}UpperLeg",
        leg="{Side}LowerLeg",
        foot="{Side}Foot",
        toe="{Side}Toe",
    ),
    "cmu": dict(
        hips="Hips",
        spine=["LowerBack", "Spine", "Spine1"],
        neck=["Neck", "Neck1"],
        head="Head",
        collar="{Side}Shoulder",
        arm="{Side}Arm",
        forearm="{Side}ForeArm",
        hand="{Side}Hand",
        upleg="{Side}UpLeg",
        leg="{Side}Leg",
        foot="{Side}Foot",
        toe="{Side}ToeBase",
        hip_extra="{S}HipJoint",
    ),
    "mixamo": dict(
        hips="mixamorig:Hips",
        spine=["mixamorig:Spine", "mixamorig:Spine1", "mixamorig:Spine2"],
        neck=["mixamorig:Neck"],
        head="mixamorig:Head",
        collar="mixamorig:{Side}Shoulder",
        arm="mixamorig:{Side}Arm",
        forearm="mixamorig:{Side}ForeArm",
        hand="mixamorig:{Side}Hand",
        upleg="mixamorig:{Side}UpLeg",
        leg="mixamorig:{Side}Leg",
        foot="mixamorig:{Side}Foot",
        toe="mixamorig:{Side}ToeBase",
    ),
    "neuron": dict(
        hips="Hips",
        spine=["Spine", "Spine1", "Spine2", "Spine3"],
        neck=["Neck", "Neck1"],
        head="Head",
        collar="{Side}Shoulder",
        arm="{Side}Arm",
        forearm="{Side}ForeArm",
        hand="{Side}Hand",
        upleg="{Side}UpLeg",
        leg="{Side}Leg",
        foot="{Side}Foot",
        toe=None,
    ),
    "perfume": dict(
        hips="Hips",
        spine=["Chest", "Chest2", "Chest3", "Chest4"],
        neck=["Neck"],
        head="Head",
        collar="{Side}Collar",
        arm="{Side}Shoulder",
        forearm="{Side}Elbow",
        hand="{Side}Wrist",
        upleg="{Side}Hip",
        leg="{Side}Knee",
        foot="{Side}Ankle",
        toe="{Side}Toe",
    ),
    "motionbuilder": dict(
        hips="Hips",
        spine=["Spine", "Spine1", "Spine2", "Spine3"],
        neck=["Neck"],
        head="Head",
        collar="{Side}Shoulder",
        arm="{Side}Arm",
        forearm="{Side}ForeArm",
        hand="{Side}Hand",
        upleg="{Side}UpLeg",
        leg="{Side}Leg",
        foot="{Side}Foot",
        toe="{Side}ToeBase",
        twist={"arm": "{Side}ArmRoll", "forearm": "{Side}ForeArmRoll"},
    ),
    "daz-poser": dict(
        hips="hip",
        spine=["abdomen", "chest"],
        neck=["neck"],
        head="head",
        collar="{s}Collar",
        arm="{s}Shldr",
        forearm="{s}ForeArm",
        hand="{s}Hand",
        upleg="{s}Thigh",
        leg="{s}Shin",
        foot="{s}Foot",
        toe="{s}Toe",
        hip_extra="{s}Buttock",
    ),
    "daz-genesis": dict(
        hips="hip",
        spine=["abdomenLower", "abdomenUpper", "chestLower", "chestUpper"],
        neck=["neckLower", "neckUpper"],
        head="head",
        collar="{s}Collar",
        arm="{s}ShldrBend",
        forearm="{s}ForearmBend",
        hand="{s}Hand",
        upleg="{s}ThighBend",
        leg="{s}Shin",
        foot="{s}Foot",
        toe="{s}Toe",
        hip_extra="pelvis",
        twist={"arm": "{s}ShldrTwist", "forearm": "{s}ForearmTwist", "upleg": "{s}ThighTwist"},
    ),
}

# where each slot sits (cm, T-pose, +Y up, facing +Z; left along +X), relative to its parent slot
_LAYOUT = {
    "upleg": (9.0, -6.0, 0.0),
    "leg": (0.0, -42.0, 0.0),
    "foot": (0.0, -40.0, 0.0),
    "toe": (0.0, -6.0, 12.0),
    "collar": (3.0, 6.0, 0.0),
    "arm": (14.0, 0.0, 0.0),
    "forearm": (27.0, 0.0, 0.0),
    "hand": (24.0, 0.0, 0.0),
}
HIPS_HEIGHT_CM = 95.0
SPINE_CM, NECK_CM = 48.0, 10.0


def _side(template: str, side: str) -> str:
    return template.format(Side=side.capitalize(), S=side[0].upper(), s=side[0])


def skeleton(convention: str) -> tuple[list[str], list[int], np.ndarray, dict[str, str]]:
    """(names, parents, offsets (J, 3) cm, slot of each name ("left arm", "spine 0", ...))."""
    d = SKELETONS[convention]
    names: list[str] = []
    parents: list[int] = []
    offsets: list[tuple[float, float, float]] = []
    slots: dict[str, str] = {}

    def add(name, parent, offset, slot):
        names.append(name)
        parents.append(parent)
        offsets.append(tuple(offset))
        slots[name] = slot
        return len(names) - 1

    hips = add(d["hips"], -1, (0.0, HIPS_HEIGHT_CM, 0.0), "hips")
    top = hips
    for i, n in enumerate(d["spine"]):
        top = add(n, top, (0.0, SPINE_CM / len(d["spine"]), 0.0), f"spine {i}")
    chest = top
    for i, n in enumerate(d["neck"]):
        top = add(n, top, (0.0, NECK_CM / len(d["neck"]), 0.0), f"neck {i}")
    add(d["head"], top, (0.0, 4.0, 0.0), "head")
    twist = d.get("twist", {})
    for side, sign in (("left", 1.0), ("right", -1.0)):
        for chain, root in ((("upleg", "leg", "foot", "toe"), hips), (("collar", "arm", "forearm", "hand"), chest)):
            parent = root
            if chain[0] == "upleg" and d.get("hip_extra"):
                extra = _side(d["hip_extra"], side)
                if extra not in slots:  # "pelvis": one joint for both sides
                    # Genesis's pelvis carries both thighs: it shares the hips' rotation
                    parent = add(extra, parent, (0.0, 0.0, 0.0), "hips" if extra == "pelvis" else "rest")
                else:
                    parent = names.index(extra)
            for slot in chain:
                if d.get(slot) is None:
                    continue
                x, y, z = _LAYOUT[slot]
                offset = (sign * x, y, z)
                if slot in twist:  # the bone in two: bend then twist, each half the length
                    half = tuple(v * 0.5 for v in offset)
                    parent = add(_side(d[slot], side), parent, offset, f"{side} {slot}")
                    parent = add(_side(twist[slot], side), parent, half, f"{side} {slot} twist")
                    continue
                parent = add(_side(d[slot], side), parent, offset, f"{side} {slot}")
    return names, parents, np.array(offsets), slots


def bvh_text(convention: str, frames: np.ndarray | None = None, scale: float = 1.0, fps: float = 30.0) -> str:
    """The skeleton as a BVH (offsets times ``scale``), every joint ``CHANNELS 3 Zrotation
    Xrotation Yrotation`` and the root 6; ``frames`` (F, 3 + 3 J) channel values (root
    position in file units, then degrees), default one rest frame."""
    names, parents, offsets, _ = skeleton(convention)
    children = {k: [c for c, p in enumerate(parents) if p == k] for k in range(len(names))}
    lines = ["HIERARCHY"]

    def emit(k: int, depth: int) -> None:
        ind = "  " * depth
        lines.append(f"{ind}{'ROOT' if parents[k] < 0 else 'JOINT'} {names[k]}")
        lines.append(ind + "{")
        off = offsets[k] * scale if parents[k] >= 0 else np.zeros(3)
        lines.append(f"{ind}  OFFSET {off[0]:.6f} {off[1]:.6f} {off[2]:.6f}")
        pos = "Xposition Yposition Zposition " if parents[k] < 0 else ""
        lines.append(f"{ind}  CHANNELS {6 if parents[k] < 0 else 3} {pos}Zrotation Xrotation Yrotation")
        for c in children[k]:
            emit(c, depth + 1)
        if not children[k]:
            lines.extend([f"{ind}  End Site", f"{ind}  {{", f"{ind}    OFFSET 0 {3.0 * scale:.6f} 0", f"{ind}  }}"])
        lines.append(ind + "}")

    emit(0, 0)
    if frames is None:
        frames = np.zeros((1, 3 + 3 * len(names)))
        frames[0, 1] = HIPS_HEIGHT_CM * scale
    # channel order is the file's joint order (depth first): reorder the columns from index order
    order: list[int] = []

    def walk(k):
        order.append(k)
        for c in children[k]:
            walk(c)

    walk(0)
    cols = [frames[:, :3]] + [frames[:, 3 + 3 * k : 6 + 3 * k] for k in order]
    # the root's rotation comes right after its position
    body = np.concatenate([cols[0], cols[1]] + cols[2:], axis=1)
    lines += ["MOTION", f"Frames: {len(frames)}", f"Frame Time: {1.0 / fps:.8f}"]
    lines += [" ".join(f"{v:.6f}" for v in row) for row in body]
    return "\n".join(lines) + "\n"
