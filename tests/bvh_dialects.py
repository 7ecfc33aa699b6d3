"""A hypothesis strategy for BVH text in the dialects found in the wild: CRLF and mixed
line endings, tabs, trailing spaces, scientific notation with three-digit exponents,
``-0.000000``, frame times such as ``.0083333``, rotation channels before position
channels, six channels on every joint, a rotation order per joint, zero-length bones,
leaves without End Site, no final newline, blank lines.

A drawn file is ``(text, names)``: the BVH text and its joint names in file order."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

ORDERS = ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")
FRAME_TIMES = (".0083333", "0.016666666666666666", "0.0333333", "1.0E-02", "0.04", "8.333333e-003")


def _number(v: float, style: str) -> str:
    """``v`` as text in one of the number styles exporters use."""
    if style == "fixed":
        return f"{v:.6f}"
    if style == "exp3":  # C runtimes on Windows write three exponent digits
        mantissa, exp = f"{v:.6e}".split("e")
        return f"{mantissa}e{exp[0]}{int(exp[1:]):03d}"
    if style == "short":
        return repr(float(v))
    return f"{v:.4f}"


@st.composite
def bvh_files(draw, max_joints: int = 7, max_frames: int = 4):
    n = draw(st.integers(1, max_joints))
    parents = [-1] + [draw(st.integers(0, k - 1)) for k in range(1, n)]
    six_everywhere = draw(st.booleans())
    per_joint_order = draw(st.booleans())
    common = draw(st.sampled_from(ORDERS))
    joints = []
    for k in range(n):
        order = draw(st.sampled_from(ORDERS)) if per_joint_order else common
        rot = [f"{a}rotation" for a in order]
        pos = [f"{a}position" for a in "XYZ"]
        if k == 0 or (six_everywhere and draw(st.booleans())):
            channels = rot + pos if draw(st.booleans()) and k > 0 else pos + rot  # rotations first, sometimes
        else:
            channels = rot
        zero = draw(st.integers(0, 5)) == 0 and k > 0
        offset = (
            [0.0, 0.0, 0.0]
            if zero
            else draw(st.lists(st.floats(-30, 30, allow_nan=False, width=32), min_size=3, max_size=3))
        )
        joints.append(
            {
                "name": f"J{k}_{draw(st.sampled_from(['a', 'Hips', 'mixamorig:Arm', 'x.L']))}",
                "parent": parents[k],
                "offset": offset,
                "channels": channels,
            }
        )
    n_frames = draw(st.integers(1, max_frames))
    n_channels = sum(len(j["channels"]) for j in joints)
    angle = st.floats(-179.0, 179.0, allow_nan=False, width=32)
    values = np.array(
        draw(st.lists(angle, min_size=n_frames * n_channels, max_size=n_frames * n_channels)), float
    ).reshape(n_frames, n_channels)
    values[values == 0] = -0.0  # written "-0.000000"
    style = draw(st.sampled_from(["fixed", "exp3", "short", "four"]))
    indent = draw(st.sampled_from(["\t", "  ", "    ", " \t"]))
    sep = draw(st.sampled_from([" ", "\t", "  "]))
    trailing = draw(st.sampled_from(["", " ", "\t", "  "]))
    end_sites = [draw(st.booleans()) for _ in range(n)]

    lines = ["HIERARCHY"]
    children = {k: [c for c in range(n) if parents[c] == k] for k in range(n)}

    def emit(k: int, depth: int) -> None:
        ind = indent * depth
        j = joints[k]
        lines.append(f"{ind}{'ROOT' if k == 0 else 'JOINT'} {j['name']}")
        lines.append(ind + "{")
        lines.append(f"{ind}{indent}OFFSET{sep}" + sep.join(_number(v, style) for v in j["offset"]))
        lines.append(f"{ind}{indent}CHANNELS {len(j['channels'])} " + sep.join(j["channels"]))
        for c in children[k]:
            emit(c, depth + 1)
        if not children[k] and end_sites[k]:
            lines.extend(
                [
                    f"{ind}{indent}End Site",
                    f"{ind}{indent}{{",
                    f"{ind}{indent}{indent}OFFSET 0.0 1.5 0.0",
                    f"{ind}{indent}}}",
                ]
            )
        lines.append(ind + "}")

    emit(0, 0)
    # the file lists joints depth-first: the channel values follow that order
    file_order: list[int] = []

    def walk(k: int) -> None:
        file_order.append(k)
        for c in children[k]:
            walk(c)

    walk(0)
    lines += ["MOTION", f"Frames: {n_frames}", f"Frame Time: {draw(st.sampled_from(FRAME_TIMES))}"]
    for f in range(n_frames):
        lines.append(sep.join(_number(v, style) for v in values[f]))
    if draw(st.booleans()):
        lines.insert(draw(st.integers(len(lines) - n_frames, len(lines))), "")  # a blank line among the frames
    lines = [ln + trailing if ln else ln for ln in lines]
    ending = draw(st.sampled_from(["\n", "\r\n", "mixed"]))
    if ending == "mixed":
        text = "".join(ln + ("\r\n" if i % 2 else "\n") for i, ln in enumerate(lines))
    else:
        text = ending.join(lines) + ending
    if draw(st.booleans()):
        text = text.rstrip("\r\n")  # no newline after the last frame
    if draw(st.booleans()):
        text += "\n\n"  # blank lines at the end
    return text, [joints[k]["name"] for k in file_order]
