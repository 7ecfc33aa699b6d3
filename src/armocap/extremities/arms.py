"""The arms from the hand the camera saw: where the wrist is, and the forearm's twist.

ARKit's arms carry most of its error at the hands (a slow bias down the chain, lag, and
a limb along the camera's ray mirrored in depth: a wrist tens of centimetres off). The
hand fit (``hands.fit_hand``) finds the hand's pose in the analysed image's camera: its
world rotation and the wrist on the ray of the wrist point seen, at a depth from the
palm's size in the image. Here, for one image and one side:

- **the wrist's depth along its ray**: a mirrored arm projects almost where the true
  one does, so the ray meets the sphere of ARKit's shoulder-to-wrist distance twice,
  once for ARKit's reading and once for its mirror image; the mirror image is taken when
  the palm's scale puts the wrist on its side of the shoulder, the two far enough apart
  for the palm's error to tell (else ARKit's is kept and the image counted as
  ambiguous), then the palm's depth refines it in
  proportion to how well the palm's points fitted, within the arm's reach;
- **the arm's two bones** (``two_bone``): the elbow where the upper arm and forearm,
  their lengths kept, join the shoulder (ARKit's) to that wrist, on the side of ARKit's
  elbow (mirrored with the arm when the mirror image was chosen): the elbow's swivel
  is ARKit's; each bone turned the shortest way onto its new direction;
- **the twist** (``split_twist``): the hand's rotation relative to the corrected
  forearm, its twist about the forearm's bone beyond ``WRIST_TWIST_DEG`` moved to the
  forearm (pronation and supination turn the radius about the ulna; the carpus barely
  turns about the forearm's axis).

Frames: ARKit's world, metres; rotations (3, 3) world or local (relative to the parent
joint's world rotation) in the Motion's world-aligned rest frames, so a bone's world
direction is its joint's world rotation times its child's rest offset.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..skeleton import Skeleton
from ..transforms import quat_between, quat_from_rotvec, quat_to_matrix

SIDES = ("left", "right")

# The hand's twist about the forearm's bone allowed in the wrist joint (degrees); the rest
# goes to the forearm. The distal radio-ulnar joint carries pronation and supination; the
# radiocarpal joint has no axial rotation to speak of (its two axes are flexion and
# deviation), and ARKit's skeleton, like the lab's retargeted truth, carries the twist in
# the forearm joint (the truth's hand twist measures 0 on every clip of ../shared/mocap).
WRIST_TWIST_DEG = 0.0
# A mirror image is only taken for a limb along the camera's ray: its (or both readings'
# wrists') depth along the ray at least this fraction of its length (depth ambiguity
# concerns limbs within 40-60 degrees of the ray; across it, a bend of the elbow moves
# the wrist from one side of the shoulder to the other)
MIRROR_ALONG = 0.5
# The wrist is never put farther from the shoulder than the arm's length (a straight
# arm's elbow is then on the line, its swivel still ARKit's).
MAX_REACH = 1.0


@dataclass
class ArmOptions:
    """How the arm follows the seen hand.

    depth_sd_per_rms: the palm's depth's relative error per unit of the hand fit's RMS
        residual (hand sizes): how much its depth counts against the arm's (measured in
        the lab: ``bench/extremities.py``).
    arm_depth_sd: the relative depth error of ARKit's arm reading once the mirror image
        is resolved (its elbow bend: a few centimetres at a few metres).
    ambiguity: the two readings (ARKit's and its mirror image) are told apart only when
        their log depths differ by this many of the palm's depth errors.
    twist_deg: see WRIST_TWIST_DEG.
    smooth_s: offline, the correction rides on ARKit's arm smoothed by a Gaussian this
        wide (seconds): between and after images the arm keeps ARKit's motion without
        its frame-to-frame jitter (0: ARKit's arm as captured, as live does).
    images_s_per_rms: offline, each image's wrist and arm solution averaged with the
        neighbouring images' within a Gaussian this many seconds wide per unit of its hand
        fit's RMS residual (hand sizes): noisy points are averaged over more images,
        exact ones not at all (0: none). 2: 0.12 s for a typical 0.06 (lab, default model).
    """

    depth_sd_per_rms: float = 3.0
    arm_depth_sd: float = 0.02
    ambiguity: float = 3.0
    twist_deg: float = WRIST_TWIST_DEG
    smooth_s: float = 0.05
    images_s_per_rms: float = 2.0


@dataclass
class ArmModel:
    """One arm of a skeleton: joint indices (the clavicle ``shoulder_1``, the upper arm
    ``arm``, the ``forearm``, the ``hand``), the bones' lengths (metres, upper and
    lower) and the forearm's bone axis (3,) in its rest frame (unit)."""

    side: str
    clavicle: int
    arm: int
    forearm: int
    hand: int
    upper: float
    lower: float
    axis: np.ndarray

    @property
    def joints(self) -> list[int]:
        """The joints whose local rotation the arm solution sets: arm, forearm."""
        return [self.arm, self.forearm]


def arm_models(skeleton: Skeleton) -> dict[str, ArmModel]:
    """side -> ArmModel for the sides whose four ARKit arm joints ``skeleton`` has (each
    the next's parent)."""
    index = {n: k for k, n in enumerate(skeleton.names)}
    out = {}
    for side in SIDES:
        names = [f"{side}_{j}_joint" for j in ("shoulder_1", "arm", "forearm", "hand")]
        if not all(n in index for n in names):
            continue
        c, a, f, h = (index[n] for n in names)
        if not (skeleton.parents[a] == c and skeleton.parents[f] == a and skeleton.parents[h] == f):
            continue
        upper, lower = float(np.linalg.norm(skeleton.offsets[f])), float(np.linalg.norm(skeleton.offsets[h]))
        if min(upper, lower) < 1e-6:
            continue
        out[side] = ArmModel(side, c, a, f, h, upper, lower, skeleton.offsets[h] / lower)
    return out


def ray_sphere(origin: np.ndarray, ray: np.ndarray, centre: np.ndarray, radius: float) -> tuple[float, float] | None:
    """The distances (near, far) along the unit ``ray`` (3,) from ``origin`` (3,) where it
    meets the sphere (``centre`` (3,), ``radius``; metres), None when it passes outside.

    >>> ray_sphere(np.zeros(3), np.array([0.0, 0.0, -1.0]), np.array([0.0, 0.0, -3.0]), 0.5)
    (2.5, 3.5)
    """
    along = float(ray @ (centre - origin))
    miss2 = float(np.sum((centre - origin - along * ray) ** 2))
    if miss2 > radius * radius:
        return None
    half = float(np.sqrt(radius * radius - miss2))
    return along - half, along + half


def wrist_depth(
    origin: np.ndarray,
    ray: np.ndarray,
    shoulder: np.ndarray,
    arkit_wrist: np.ndarray,
    reach: float,
    palm_depth: float,
    palm_sd: float,
    options: ArmOptions,
) -> tuple[float, bool, bool]:
    """The wrist's distance along its ray (metres from the camera), whether it is the
    mirror image of ARKit's reading, and whether the two readings were ambiguous.

    Args:
        origin, ray: (3,) the camera's centre and the unit ray of the wrist seen (world).
        shoulder, arkit_wrist: (3,) ARKit's shoulder (the arm joint) and wrist, metres.
        reach: metres, the arm's length (upper plus lower).
        palm_depth: metres along the ray, the palm's own depth (from its size in the image).
        palm_sd: its relative error (log units).
    """
    radius = min(float(np.linalg.norm(arkit_wrist - shoulder)), MAX_REACH * reach)
    hits = ray_sphere(origin, ray, shoulder, radius)
    mirrored = ambiguous = False
    if hits is None:  # the ray passes beyond ARKit's reading: its point nearest the shoulder
        pick = max(float(ray @ (shoulder - origin)), 1e-3)
    else:
        along = float(ray @ (arkit_wrist - origin))
        near, far = (max(h, 1e-3) for h in hits)
        mine, other = (near, far) if abs(near - along) <= abs(far - along) else (far, near)
        ambiguous = abs(np.log(other / mine)) < options.ambiguity * palm_sd
        # mirrored: the palm puts the wrist on the other side of the shoulder in depth (a
        # bend changes how far, not the side), far enough for its error to tell
        mid = 0.5 * (near + far)  # the ray's point nearest the shoulder
        along_min = MIRROR_ALONG * radius
        mirrored = (
            not ambiguous
            and (palm_depth - mid) * (mine - mid) < 0
            and min(abs(palm_depth - mid), abs(mine - mid)) > along_min
            and abs(np.log(palm_depth / mid)) > options.ambiguity * palm_sd
        )
        pick = other if mirrored else mine
    # the two depths weighed by their errors (log units), within the arm's reach
    w_palm, w_arm = 1.0 / max(palm_sd, 1e-6) ** 2, 1.0 / options.arm_depth_sd**2
    depth = float(np.exp((w_palm * np.log(palm_depth) + w_arm * np.log(pick)) / (w_palm + w_arm)))
    full = ray_sphere(origin, ray, shoulder, MAX_REACH * reach)
    if full is not None:
        depth = float(np.clip(depth, max(full[0], 1e-3), full[1]))
    return depth, mirrored, ambiguous


def mirror(v: np.ndarray, ray: np.ndarray) -> np.ndarray:
    """(3,) ``v`` mirrored in depth along the unit ``ray`` (3,): v - 2 (v . ray) ray."""
    return v - 2.0 * float(v @ ray) * ray


def mirrored_elbow(model: ArmModel, world_p: np.ndarray, wrist: np.ndarray, ray: np.ndarray, tol: float) -> bool:
    """Whether ARKit's upper arm is the mirror image in depth of the true one: it lies
    along the camera's ``ray`` (3,) to the shoulder (within acos(MIRROR_ALONG)) and its
    mirror image's elbow is clearly (by ``tol`` metres, the wrist's uncertainty) nearer
    the forearm's length from the ``wrist`` (3,) seen than ARKit's elbow is. world_p (J, 3)
    ARKit's joint positions, metres."""
    s, e0 = world_p[model.arm], world_p[model.forearm]
    up = e0 - s
    if abs(float(up @ ray)) < MIRROR_ALONG * model.upper:
        return False
    em = s + mirror(up, ray)
    miss0 = abs(float(np.linalg.norm(wrist - e0)) - model.lower)
    miss_m = abs(float(np.linalg.norm(wrist - em)) - model.lower)
    return miss_m + tol < miss0


def two_bone(shoulder: np.ndarray, elbow: np.ndarray, wrist: np.ndarray, upper: float, lower: float) -> np.ndarray:
    """(3,) the elbow joining ``shoulder`` to ``wrist`` (3,) with bones ``upper`` and
    ``lower`` long (metres), on the side of the given ``elbow`` (3,) about the
    shoulder-wrist line (its swivel kept). The wrist is taken within reach.

    >>> e = two_bone(np.zeros(3), np.array([0.3, 0.3, 0.0]), np.array([0.5, 0.0, 0.0]), 0.3, 0.3)
    >>> [round(float(x), 4) for x in e]
    [0.25, 0.1658, 0.0]
    """
    d = wrist - shoulder
    dist = float(np.linalg.norm(d))
    axis = d / max(dist, 1e-9)
    dist = float(np.clip(dist, abs(upper - lower) + 1e-9, (upper + lower) * MAX_REACH))
    # the elbow's distance along the axis and off it (the law of cosines)
    a = (upper * upper - lower * lower + dist * dist) / (2.0 * dist)
    h = float(np.sqrt(max(upper * upper - a * a, 0.0)))
    off = elbow - shoulder
    pole = off - axis * float(off @ axis)
    if np.linalg.norm(pole) < 1e-9:  # ARKit's elbow on the line: any side
        pole = np.cross(axis, [0.0, 1.0, 0.0] if abs(axis[1]) < 0.9 else [1.0, 0.0, 0.0])
    return shoulder + a * axis + h * pole / np.linalg.norm(pole)


def swing(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(3, 3) the shortest rotation taking the direction of ``u`` (3,) to that of ``v``
    (transforms.quat_between's, opposite directions included)."""
    return quat_to_matrix(quat_between(u, v))


def axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    """(3, 3) the rotation by ``angle`` radians about the unit ``axis`` (3,)."""
    return quat_to_matrix(quat_from_rotvec(np.asarray(axis, float) * angle))


def twist_angle(rot: np.ndarray, axis: np.ndarray) -> float:
    """The twist (radians, in (-pi, pi]) of ``rot`` (3, 3) about the unit ``axis`` (3,):
    the swing-twist decomposition's (rot = swing @ twist, the swing's axis
    perpendicular to ``axis``)."""
    w = 0.5 * np.sqrt(max(1.0 + np.trace(rot), 0.0))
    v = 0.5 * np.array([rot[2, 1] - rot[1, 2], rot[0, 2] - rot[2, 0], rot[1, 0] - rot[0, 1]])
    # the quaternion's vector part is sin(angle / 2) axis; 2 w v = sin(angle) axis
    if w < 1e-6:  # a half turn: the vector part from the matrix's diagonal
        vec = np.sqrt(np.clip((np.diag(rot) + 1.0) / 2.0, 0.0, None))
        vec *= np.sign(vec @ axis) or 1.0
        return float(np.pi if abs(vec @ axis) > 1e-9 else 0.0)
    along = float((v / (2.0 * w)) @ axis) if w > 0 else 0.0
    return float(2.0 * np.arctan2(along, w))


def split_twist(forearm_w: np.ndarray, hand_local: np.ndarray, axis: np.ndarray, limit: float):
    """Move the hand's twist about the forearm's ``axis`` (3,) beyond ``limit`` radians to
    the forearm. ``forearm_w`` (3, 3) world, ``hand_local`` (3, 3) relative to it; returns
    both, the hand's world rotation (their product) unchanged."""
    t = twist_angle(hand_local, axis)
    excess = t - float(np.clip(t, -limit, limit))
    if excess == 0.0:
        return forearm_w, hand_local
    turn = axis_angle(axis, excess)
    return forearm_w @ turn, turn.T @ hand_local


@dataclass
class ArmSolution:
    """One arm in one image: the local rotations (3, 3) of the upper arm and forearm, the
    forearm's world rotation (3, 3), the wrist (3,) metres where the arm now puts it,
    and how its depth was decided."""

    arm_local: np.ndarray
    forearm_local: np.ndarray
    forearm_world: np.ndarray
    wrist: np.ndarray
    mirrored: bool
    ambiguous: bool


def solve_arm(
    model: ArmModel,
    world_r: np.ndarray,
    world_p: np.ndarray,
    wrist: np.ndarray,
    mirrored: bool,
    ray: np.ndarray,
) -> ArmSolution:
    """The arm turned so its wrist lands on ``wrist`` (3,), metres (ARKit's world).

    Args:
        model: the arm.
        world_r: (J, 3, 3) ARKit's world rotations at the image's time; world_p: (J, 3)
            its joint positions, metres (the clavicle's, arm's, forearm's and hand's read).
        wrist: (3,) where the wrist was seen (``wrist_depth`` along its ray).
        mirrored: the wrist is the mirror image of ARKit's reading: ARKit's elbow is
            mirrored in depth (along ``ray`` (3,), the unit ray to the shoulder) before it
            sets the swivel.
        ray: (3,) unit, the camera's ray to the shoulder.

    Returns: ArmSolution (the forearm's twist still ARKit's: ``split_twist`` next).
    """
    s, e0 = world_p[model.arm], world_p[model.forearm]
    pole = s + mirror(e0 - s, ray) if mirrored else e0
    elbow = two_bone(s, pole, wrist, model.upper, model.lower)
    arm_w = swing(e0 - s, elbow - s) @ world_r[model.arm]
    # the forearm carried with the upper arm, then turned onto the wrist
    carried = arm_w @ world_r[model.arm].T @ world_r[model.forearm]
    w_carried = elbow + carried @ (model.axis * model.lower)
    fore_w = swing(w_carried - elbow, wrist - elbow) @ carried
    arm_local = world_r[model.clavicle].T @ arm_w
    return ArmSolution(
        arm_local, arm_w.T @ fore_w, fore_w, elbow + fore_w @ (model.axis * model.lower), mirrored, False
    )
