"""The lab's truth at the joints ARKit freezes: the head, hands, feet and toes of the
reference take point where the source mocap's own bones (or End Sites) point.

The truth's side is read from the written take by forward kinematics and ARKit's
anatomy (the head's crown line ``arkit.head_top``, the hand's wrist-to-middle-fingertip
line, the foot's ankle-to-toes line); the source's side from the BVH's own joints and
End Sites. Neither goes through the retargeting's arithmetic."""

import functools

import numpy as np
import pytest

from armocap import arkit, read_bvh
from armocap.lab.reference import find_map
from armocap.resample import resample
from armocap.transforms import quat_apply
from conftest import mocap_files, retargeted

# ARKit joint -> the ARKit joint at the end of the anatomical line its source segment
# follows (None: the head's crown, which has no joint)
LEAF_LINES = {
    "head_joint": None,
    **{f"{s}_hand_joint": f"{s}_handMidEnd_joint" for s in arkit.SIDES},
    **{f"{s}_foot_joint": f"{s}_toes_joint" for s in arkit.SIDES},
    **{f"{s}_toes_joint": f"{s}_toesEnd_joint" for s in arkit.SIDES},
}


def _angle_deg(a, b):
    cos = np.sum(a * b, -1) / np.linalg.norm(a, axis=-1) / np.linalg.norm(b, axis=-1)
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def _source_line(ref, r_q, r_pos, start, end):
    """(F, 3) the source's segment from joint ``start`` to joint ``end`` (or its End Site,
    ``end == "end"``), world space. A zero-length piece (CMU's LeftHand -> LeftFingerBase,
    a Bandai End Site of 0 0 0) is no direction: the line goes on to the next joint, or
    along the joint's own bone."""
    sk = ref.skeleton
    a = sk.index(start)
    if end == "end":
        off = np.asarray(sk.end_sites.get(a, np.zeros(3)), float)
        if np.linalg.norm(off) < 1e-9:
            off = sk.offsets[a]  # the bone continued
        return quat_apply(r_q[:, a], off)
    b = sk.index(end)
    while np.linalg.norm(sk.offsets[b]) < 1e-9 and sk.children(b):
        b = sk.children(b)[0]
    return r_pos[:, b] - r_pos[:, a]


@functools.lru_cache(maxsize=None)  # the four tests below take every clip in turn
def _truth_and_source(path):
    if path.name.startswith("bvhio"):
        pytest.skip("a parser fixture, not a body")
    ref = read_bvh(path)
    truth = retargeted(path).truth
    ref = resample(ref, np.arange(ref.n_frames) / ref.fps, truth.fps)
    world = truth.anchors[:, None] @ truth.model_transforms()  # (F, J, 4, 4)
    n = min(len(world), ref.n_frames)
    r_q, r_pos = ref.world()
    return ref, r_q[:n], r_pos[:n], truth, world[:n]


def _turn_from_neutral(truth, world, name):
    """(F, 3, 3) the truth joint's world rotation relative to its T-pose orientation: it
    takes a T-pose direction (+Y up, +Z the character's forward) to where it is now."""
    j = truth.names.index(name)
    return world[:, j, :3, :3] @ truth.neutral_model()[j, :3, :3].T


@pytest.mark.parametrize("path", mocap_files())
def test_leaves_point_where_the_source_points(path):
    """Per clip and per frame, the angle between each leaf's ARKit line and the source's
    segment is below 0.05 degrees: the alignment is exact by construction, and what is
    left is the take's float32 matrices (1e-7 relative, some 1e-5 degrees) through FK.
    Where the source has only an End Site (Bandai's hands, toes and head; every head) the
    End Site's direction is the source's; a hand CMU defines by a zero-length joint is
    compared with the finger joint that follows it."""
    ref, r_q, r_pos, truth, world = _truth_and_source(path)
    chains = {c["arkit"][0]: c["ref"] for c in find_map(ref.skeleton.names).chains}
    worst = {}
    for name, tip in LEAF_LINES.items():
        src = _source_line(ref, r_q, r_pos, *chains[name][:2])
        have = _turn_from_neutral(truth, world, name) @ _neutral_line(truth, name, tip)
        worst[name] = float(_angle_deg(have, src).max())
    assert max(worst.values()) < 0.05, worst


def _neutral_line(truth, name, tip):
    """(3,) the ARKit line of joint ``name`` in the T-pose: to ``tip`` (the fingers, which
    curl, taken straight), or the crown for ``tip`` None."""
    if tip is None:
        return arkit.head_top()
    n_pos = truth.neutral_model()[:, :3, 3]
    return n_pos[truth.names.index(tip)] - n_pos[truth.names.index(name)]


def _frame_joint(ref, start, end):
    """The source joint whose rotation carries the segment ``start`` -> ``end``: ``start``,
    or the zero-length joint after it (CMU's LeftFingerBase) whose child the line reaches."""
    sk = ref.skeleton
    if end == "end":
        return sk.index(start)
    b = sk.index(end)
    while np.linalg.norm(sk.offsets[b]) < 1e-9 and sk.children(b):
        a, b = b, sk.children(b)[0]
        if np.linalg.norm(sk.offsets[b]) >= 1e-9:
            return a
    return sk.index(start)


@pytest.mark.parametrize("path", mocap_files())
def test_palms_face_where_the_source_thumb_says(path):
    """CMU names a thumb (an End Site off the hand, at 45 degrees between along the hand
    and the T-pose's forward): the truth's thumb side (wrist to thumb tip, taken straight)
    and the source's, both seen along the hand's bone, agree to the float32 margin. Bandai
    Namco's hand has no second joint: its palm is the ARKit neutral's relative to the
    forearm on average (tested by the wrist test below), which no source figure checks."""
    ref, r_q, r_pos, truth, world = _truth_and_source(path)
    m = find_map(ref.skeleton.names)
    sided = [c for c in m.chains if "side" in c]
    if not sided:
        pytest.skip(f"the {m.name} map names no thumb: the source says nothing of the palm")
    for c in sided:
        name = c["arkit"][0]
        axis = _source_line(ref, r_q, r_pos, *c["ref"][:2])
        axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
        thumb = ref.skeleton.index(c["side"]["ref"][0])
        src = quat_apply(r_q[:, _frame_joint(ref, *c["ref"][:2])], ref.skeleton.end_sites[thumb])
        have = _turn_from_neutral(truth, world, name) @ _neutral_line(truth, name, c["side"]["arkit"])
        have, src = (v - np.sum(v * axis, -1, keepdims=True) * axis for v in (have, src))  # seen along the hand
        assert _angle_deg(have, src).max() < FLOAT_MARGIN_DEG, name


@pytest.mark.parametrize("path", mocap_files())
def test_the_wrist_does_not_twist(path):
    """Pronation turns the forearm, not the wrist: the truth's hand, relative to its
    forearm, has no twist about the forearm's axis on any frame, so a hand ARKit freezes
    to its forearm is turned as the performer's is (before, CMU's palms sat 21-84
    degrees off the thumb's side, medians)."""
    from armocap import ConvertOptions, take_to_motion

    ref, r_q, r_pos, truth, world = _truth_and_source(path)
    m = take_to_motion(truth, ConvertOptions.as_captured())
    n_pos = truth.neutral_model()[:, :3, 3]
    for side in arkit.SIDES:
        hand, forearm = truth.names.index(f"{side}_hand_joint"), truth.names.index(f"{side}_forearm_joint")
        axis = (n_pos[hand] - n_pos[forearm]) / np.linalg.norm(n_pos[hand] - n_pos[forearm])
        q = m.rotations[:, hand]  # local, T-pose axes
        twist = 2 * np.arctan2(np.abs(q[:, :3] @ axis), np.abs(q[:, 3]))
        assert np.degrees(twist).max() < 1e-4, side


# Where the face looks: the truth's head turns the T-pose's forward (+Z); the source's
# head turns the forward of its own rest torso (its shoulder line crossed with its neck),
# as a BVH rest means (every local rotation zero: the head faces where the torso faces).
# The truth's forward is normal to its crown line, the source's End Site may lean from the
# normal of that forward (CMU's by 2.4-2.8 degrees, Bandai's by none): that lean, plus the
# float32 margin of the leaf test, is the tolerance, per clip.
FLOAT_MARGIN_DEG = 0.05


@pytest.mark.parametrize("path", mocap_files())
def test_the_face_looks_where_the_source_head_looks(path):
    """The regression of issue 27: the head turned ~72 degrees back from its neck (the
    nose put on the source's crown line), so the eyes looked up and backwards; and a head
    turned from the chest (Bandai's walk-left: 55 degrees) must stay turned, not be put
    back on the chest's forward."""
    ref, r_q, r_pos, truth, world = _truth_and_source(path)
    chains = {c["arkit"][0]: c["ref"] for c in find_map(ref.skeleton.names).chains}
    sk = ref.skeleton
    rest = sk.rest_positions()
    head = sk.index(chains["head_joint"][0])
    left = rest[sk.index(chains["left_arm_joint"][0])] - rest[sk.index(chains["right_arm_joint"][0])]
    forward = np.cross(left, rest[head] - rest[sk.index(chains["neck_1_joint"][0])])
    at_rest = np.tile([0.0, 0.0, 0.0, 1.0], (1, sk.n_joints, 1))  # every rotation zero
    crown = _source_line(ref, at_rest, rest[None], chains["head_joint"][0], "end")[0]
    lean = np.degrees(np.arcsin(abs(np.dot(forward, crown)) / np.linalg.norm(forward) / np.linalg.norm(crown)))
    src = quat_apply(r_q[:, head], forward)
    have = _turn_from_neutral(truth, world, "head_joint") @ np.array([0.0, 0.0, 1.0])
    assert _angle_deg(have, src).max() < lean + FLOAT_MARGIN_DEG
    # the eyes sit in front of the head, not above it: the left eye's elevation seen from
    # head_joint is the T-pose's (39.5 degrees) plus the head's pitch (medians 23-49 over
    # the clips; 51-76 before the fix)
    eye = world[:, truth.names.index("left_eye_joint"), :3, 3] - world[:, truth.names.index("head_joint"), :3, 3]
    elevation = np.degrees(np.arcsin(eye[:, 1] / np.linalg.norm(eye, axis=-1)))
    assert np.median(elevation) < 50.0
