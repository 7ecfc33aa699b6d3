"""Wrists and fingers from Vision's hand points.

ARKit never moves the hands: their joints stay at the neutral pose, fingers straight
along the hand's bone. The phone's camera sees them. For each analysed image and each
of the performer's hands (``vision.assign_hands``: by ARKit's projected wrists):

- **the wrist**: the 3-DoF rotation of the hand relative to ARKit's forearm, fitted in
  perspective (the analysed image's camera pose and intrinsics, ARKit's pose at the
  image's own time) to the palm's points: the thumb's CMC and the four knuckles (MCP),
  or with tyrax-mocap's five points the three knuckles and the thumb's MP. The template
  is the performer's own hand (the Motion's rest offsets with the captured finger
  joints, scaled so its ratio to the forearm is the neutral skeleton's). ARKit's wrist
  is put on the observed wrist's ray at ARKit's depth: the wrist point fixes no rotation,
  but the offset between the two calibrates the rest; the depth along the ray is fitted
  too, pulled toward ARKit's. Angles in the hand's anatomical
  axes (twist about the bone, radial/ulnar deviation, flexion/extension) within human
  limits; a Cauchy loss on residuals in units of the hand's image size; a prior toward
  the previous solution; several starts for the palm-or-back ambiguity; a fit whose RMS
  residual stays high is rejected.
- **the fingers** (with 21 points only): given the solved wrist, a chain per finger -
  the MCP, PIP and DIP flexion of index to little, the thumb's CMC on two axes and its MP
  and IP flexion (across the palm) - fitted to the finger's points relative to its
  knuckle, each angle limited, a MAP estimate with the finger's filter across images
  as its prior (``fingers``: weighted by the points' noise on the hand's size, joints
  coupled, outliers gated; offline smoothed back). Five points: the fingers stay as
  captured.

Between observations ``evidence.spread`` holds and fades. ``solve_hands`` is the
offline form; ``LiveHands.step`` the causal per-frame one, running the same fit and
the same filter (without the smoothing back).

Frames: everything in ARKit's world (metres) on a Motion converted as captured; joint
rotations are local quats (x, y, z, w) in the Motion's world-aligned rest frames.
Image points: pixels of the sensor image (u right, v down) once ``vision.to_sensor``
has undone the orientation Vision was given.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..motion import Motion
from ..skeleton import FrameFK, Skeleton
from ..take import Take
from ..transforms import (
    quat_continuous,
    quat_from_matrix,
    quat_from_rotvec,
    quat_inverse,
    quat_multiply,
    quat_slerp,
    quat_to_matrix,
    quat_to_rotvec,
)
from ..vision import FINGER_POINTS, HAND_POINTS, VisionObservations, arkit_hand_joints, assign_hands, project, to_sensor
from . import evidence
from .arms import (
    ArmModel,
    ArmOptions,
    ArmSolution,
    arm_models,
    mirrored_elbow,
    solve_arm,
    split_twist,
    wrist_depth,
)
from .evidence import BRIDGE_S, FADE_S, HOLD_S, SOURCE_ARKIT, SOURCE_CAMERA, SOURCE_FADING, SOURCE_HELD
from .fingers import (
    CAUCHY_PER_SD,
    FINGER_COUPLING,
    FORGET_S,
    REJECT_PER_SD,
    THUMB_COUPLING,
    FingerTrack,
    measurement_var,
    noise_sd,
    point_sd,
    prior_weights,
)
from .fit import fit_chains

SIDES = ("left", "right")
GROUPS = ("left wrist", "right wrist", "left fingers", "right fingers", "left arm", "right arm")
FINGERS = tuple(FINGER_POINTS)  # thumb, index, middle, ring, little
_P = {name: k for k, name in enumerate(HAND_POINTS)}
# the palm's points the wrist is fitted to (rigid with the hand: the metacarpals' and the
# thumb's start joints stay as captured); with tyrax's five, the thumb's MP stands in
# for its CMC
PALM_POINTS = ("thumbCMC", "indexMCP", "middleMCP", "ringMCP", "littleMCP")
THUMB_STAND_IN = "thumbMP"

# Human limits (degrees), the hand relative to the forearm: twist about the hand's bone
# (what ARKit's forearm does not already carry of pronation and supination), radial
# (+) / ulnar (-) deviation, flexion (+, toward the palm) / extension (-). Norkin &
# White's ranges: flexion 80, extension 70, radial 20, ulnar 30; widened a little so a
# true pose at the limit is not clipped.
WRIST_LIMITS_DEG = ((-110.0, 110.0), (-40.0, 25.0), (-80.0, 85.0))
# Finger flexion (+ toward the palm), per joint of the chain: MCP, PIP, DIP (AAOS: MCP
# 90 with some 20 of active hyperextension, PIP 100 and none, DIP 90 and 5-10; widened a
# little). A straight finger's noise then cannot bend it backward, which the curl counts.
FINGER_LIMITS_DEG = ((-20.0, 95.0), (0.0, 110.0), (-5.0, 90.0))
# The thumb: CMC flexion across the palm (in its plane) and palmar abduction (out of
# it), MP flexion, IP flexion (AAOS's ranges: CMC flexion 15 / extension 20, palmar
# abduction 70, MP 50, IP 80 with 20 of hyperextension; widened a little).
THUMB_LIMITS_DEG = ((-20.0, 60.0), (-10.0, 75.0), (-10.0, 70.0), (-20.0, 90.0))
# A chain's four angles and the chain joint each turns: the thumb's CMC two (flexion,
# abduction), then its MP and IP; a finger's MCP, an unused one, its PIP and DIP.
CHAIN_ANGLE_JOINT = np.array([0, 0, 1, 2])


@dataclass
class HandOptions:
    """How hands are solved.

    prior_weight: how much the previous solution (within ``prior_s`` seconds; also how
        long a finger's filter links images, fingers.FingerTrack) counts
        in choosing among the starts' minima (per radian squared, against the sum of
        the points' log(1 + r^2 / cauchy^2)); rest_weight: the same toward the captured
        pose when there is no previous one. fit_weight: the pull of either inside the
        fit, only enough to keep directions the image cannot see from wandering.
    cauchy: the robust loss's scale, in hand sizes (the hand's length in the image).
    reject_rms: a wrist fit with an RMS residual above this (hand sizes) is rejected
        (a finger's above ``reject_rms_finger``).
    min_confidence: points below this confidence are not used.
    depth_weight, max_log_depth: the hand's depth along its wrist's ray is fitted too
        (ARKit's depth wobbles, and a hand drawn too large or small would be tilted to
        fit): its log relative to ARKit's, pulled toward 0 with this weight inside the
        fit, within +-max_log_depth.
    thumb_stand_in_weight: the thumb's MP's weight (times its confidence) when it
        stands in for the CMC in the wrist's fit (five points): it moves with the thumb,
        which the five points cannot solve.
    hand_scale: the template's scale; None: the Motion's hand scaled so its length over
        the forearm's is the neutral skeleton's.
    fingers: solve the fingers where 21 points are seen.
    smooth_fingers: offline, smooth each finger's filtered angles back over the images
        (fingers.FingerTrack.smoothed); False: the causal filter's, as live has them.
    hold_s, fade_s, bridge_s: see evidence.spread; finger_bridge_s: the fingers' bridge
        (offline), as long as their filter links images (fingers.FORGET_S): between two
        images that far apart the smoothed fingers are interpolated, not held.
    arms: also correct the arms (``arms.solve_arm``) so the wrist lands where the hand
        was seen; the wrist's fit is then free of ARKit's forearm (its limits apply to
        the corrected one). ``arm``: how (arms.ArmOptions).
    wrists: write the wrist's fitted rotation; False keeps the captured one (the wrist is
        still fitted: the fingers are fitted in the hand it finds, and the arms from it).
    """

    prior_weight: float = 0.1
    rest_weight: float = 0.01
    fit_weight: float = 1e-5
    prior_s: float = HOLD_S + FADE_S
    cauchy: float = 0.08
    reject_rms: float = 0.1
    reject_rms_finger: float = 0.15
    min_confidence: float = 0.2
    depth_weight: float = 0.005
    max_log_depth: float = 0.3
    thumb_stand_in_weight: float = 0.3
    hand_scale: float | None = None
    fingers: bool = True
    smooth_fingers: bool = True
    hold_s: float = HOLD_S
    fade_s: float = FADE_S
    bridge_s: float = BRIDGE_S
    finger_bridge_s: float = FORGET_S
    wrists: bool = True
    arms: bool = False
    arm: ArmOptions = field(default_factory=ArmOptions)


@dataclass
class HandSolution:
    """What ``solve_hands`` found.

    Attributes:
        names: (K,) the hand and finger joints solved (those present in the motion).
        joints: (K,) their indices in the motion's skeleton.
        rotations: (F, K, 4) their local rotation quats (x, y, z, w), world-aligned rest
            frames: the captured ones where no evidence reached.
        source: GROUPS -> (F,) int8 evidence.SOURCE_* codes per frame.
        stats: GROUPS -> {"accepted", "rejected", "no evidence"}: counts of analysed
            images (rows that carry one) per outcome; a finger group's row counts as
            accepted if any finger was.
        wrist_angles: side -> (N, 3) radians (twist, deviation, flexion) of each
            accepted wrist fit, and ``finger_angles`` side -> (N, 5, 4) radians
            (fingers: MCP, 0, PIP, DIP; thumb: CMC flexion, CMC abduction, MP, IP),
            NaN where a finger was not solved, with ``fit_frames`` side -> (N,) frames.
    """

    names: list[str]
    joints: np.ndarray
    rotations: np.ndarray
    source: dict[str, np.ndarray]
    stats: dict[str, dict[str, int]]
    wrist_angles: dict[str, np.ndarray] = field(default_factory=dict)
    finger_angles: dict[str, np.ndarray] = field(default_factory=dict)
    fit_frames: dict[str, np.ndarray] = field(default_factory=dict)

    def apply(self, motion: Motion) -> Motion:
        """The motion with these rotations in place of its own (a new Motion)."""
        rot = motion.rotations.copy()
        rot[:, self.joints] = self.rotations
        return motion.replace(rotations=rot)


# -- the hand's model: which joints, axes and limits ----------------------------------------------


@dataclass
class _Chain:
    """One finger's chain (joints of the motion), its angles' joint and axis."""

    joints: np.ndarray  # (3,) motion joints whose rotation is solved (MCP, PIP, DIP or thumb CMC, MP, IP)
    parent: int  # the motion joint above the chain (a metacarpal's start, or the hand for the thumb)
    points: np.ndarray  # (4,) HAND_POINTS indices: the base, then the three moving points
    tip: int  # the motion joint at the tip (its offset from the last chain joint)
    paxis: np.ndarray  # (4, 3) unit axes, rest frame
    lo: np.ndarray  # (4,) radians
    hi: np.ndarray


# Within a finger's chain: each joint's parent, and the joint each of its three points
# (the next two joints and the tip) hangs off.
_CHAIN_PARENT = np.array([-1, 0, 1])
_CHAIN_POINT_JOINT = np.array([1, 2, 2])


@dataclass
class _FingerBatch:
    """The chains of one hand as arrays for one batched fit (n fingers, FINGERS order):
    motion joints (n, 3), the joint above each (n,), HAND_POINTS indices (n, 4); offsets
    off and poff (n, 3, 3) metres (scaled); axes (n, 4, 3); limits lo, hi and a half-curl
    start (n, 4) radians; the unused angles (n, 4); levers (n, 4, 3) metres, each moving
    point's distance from the joint each angle turns (fingers.measurement_var); palm:
    metres, wrist to the middle knuckle (scaled; NaN without a middle finger)."""

    names: list[str]
    joints: np.ndarray
    parent: np.ndarray
    points: np.ndarray
    off: np.ndarray
    poff: np.ndarray
    paxis: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    half: np.ndarray
    unused: np.ndarray
    levers: np.ndarray
    palm: float

    @classmethod
    def of(cls, chains: dict[str, _Chain], offsets: np.ndarray, scale: float) -> "_FingerBatch":
        cs = list(chains.values())
        n = len(cs)
        off = np.zeros((n, 3, 3))
        poff = np.zeros((n, 3, 3))
        for b, c in enumerate(cs):
            off[b, 1], off[b, 2] = offsets[c.joints[1]] * scale, offsets[c.joints[2]] * scale
            poff[b, 2] = offsets[c.tip] * scale
        lo = np.array([c.lo for c in cs]).reshape(n, 4)
        hi = np.array([c.hi for c in cs]).reshape(n, 4)
        paxis = np.array([c.paxis for c in cs]).reshape(n, 4, 3)
        # the moving points (the next two joints, the tip) from each chain joint, at rest
        pts = np.cumsum(np.stack([off[:, 1], off[:, 2], poff[:, 2]], axis=1), axis=1)  # from the first joint
        joint_at = np.concatenate([np.zeros((n, 1, 3)), pts[:, :2]], axis=1)  # each chain joint
        reach = np.linalg.norm(pts[:, None, :] - joint_at[:, :, None], axis=-1)  # (n, joint, point)
        reach *= np.arange(3)[None, None, :] >= np.arange(3)[None, :, None]  # only points after the joint
        levers = reach[:, CHAIN_ANGLE_JOINT] * ~(paxis == 0).all(axis=-1)[..., None]
        mid = chains.get("middle")
        palm = np.linalg.norm(offsets[mid.parent] + offsets[mid.joints[0]]) * scale if mid else np.nan
        return cls(
            list(chains),
            np.array([c.joints for c in cs], np.int64).reshape(n, 3),
            np.array([c.parent for c in cs], np.int64),
            np.array([c.points for c in cs], np.int64).reshape(n, 4),
            off,
            poff,
            paxis,
            lo,
            hi,
            np.clip(np.radians(45.0), lo, hi),
            (paxis == 0).all(axis=-1),
            levers,
            float(palm),
        )


@dataclass
class HandModel:
    """One hand of a skeleton: joint indices, its anatomical axes and limits.

    Attributes:
        side: "left" or "right".
        forearm, hand: joint indices in the skeleton.
        point_joint: (21,) the joint at each HAND_POINTS point, -1 where the skeleton
            lacks it.
        basis: (3, 3) columns: the axes of the wrist's angles in the rest frame (the
            hand's bone, the palm's normal signed so + is radial deviation, the flexion
            axis).
        lo, hi: (3,) radians, the wrist's limits.
        chains: the fingers (FINGERS order) whose joints the skeleton has.
        scale: the template's scale.
        length: metres, the hand's length (wrist to middle tip, scaled): its image size.
    """

    side: str
    forearm: int
    hand: int
    point_joint: np.ndarray
    basis: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    chains: dict[str, _Chain]
    scale: float
    length: float
    batch: "_FingerBatch"
    arm_joints: list[int] = field(default_factory=list)  # the upper arm and forearm, when corrected

    @property
    def solved_joints(self) -> list[int]:
        """The hand joint, then each chain's three joints."""
        return [self.hand] + [int(j) for c in self.chains.values() for j in c.joints]


def hand_models(skeleton: Skeleton, take: Take | None = None, options: HandOptions | None = None) -> list[HandModel]:
    """The hands of ``skeleton`` (a Motion's, ARKit names) that can be solved: those
    whose hand, forearm and palm joints are all there. ``take`` (its neutral skeleton)
    sets the template's scale unless ``options.hand_scale`` does."""
    options = options or HandOptions()
    index = {n: k for k, n in enumerate(skeleton.names)}
    rest = _rest_positions(skeleton)
    models = []
    for side in SIDES:
        names = arkit_hand_joints(side)
        point_joint = np.array([index.get(n, -1) for n in names])
        hand, forearm = index.get(f"{side}_hand_joint"), index.get(f"{side}_forearm_joint")
        palm = [point_joint[_P[p]] for p in ("indexMCP", "middleMCP", "littleMCP")]
        if hand is None or forearm is None or min(palm) < 0:
            continue
        wrist = rest[hand]
        x = _unit(rest[point_joint[_P["middleMCP"]]] - wrist)
        radial = rest[point_joint[_P["indexMCP"]]] - rest[point_joint[_P["littleMCP"]]]
        z = _unit(radial - x * (radial @ x))
        sign = 1.0 if side == "left" else -1.0  # a left palm is x cross radial's side; a right, its mirror's
        palm_n = sign * np.cross(x, z)
        basis = np.stack([x, np.cross(x, z), np.cross(x, palm_n)], axis=1)
        lo, hi = np.radians(np.array(WRIST_LIMITS_DEG)).T
        scale = options.hand_scale if options.hand_scale is not None else _hand_scale(skeleton, take, side)
        tip = point_joint[_P["middleTip"]]
        length = float(np.linalg.norm(rest[tip] - wrist) if tip >= 0 else 2.0 * np.linalg.norm(rest[palm[1]] - wrist))
        chains = {}
        for finger, points in FINGER_POINTS.items():
            pj = [point_joint[_P[p]] for p in points]
            if min(pj) < 0:
                continue
            # Vision's chain points are at the joints after those turning: the base's
            # joint turns the next point (for the thumb the CMC, ARKit's ThumbStart)
            joints = np.array(pj[:3])
            bone = _unit(rest[pj[1]] - rest[pj[0]])
            flex = _unit(np.cross(bone, palm_n))
            # one layout of angles for all (CHAIN_ANGLE_JOINT): a finger's second is unused
            if finger == "thumb":
                # the thumb flexes (CMC, MP, IP) across the palm in the palm's plane, toward
                # the little finger, and abducts (CMC) out of it, palmward (lab.fingers'
                # definition): not about a finger's axis
                across = _unit(np.cross(bone, rest[point_joint[_P["littleMCP"]]] - rest[point_joint[_P["indexMCP"]]]))
                paxis = np.stack([across, flex, across, across])
                limits = THUMB_LIMITS_DEG
            else:
                paxis = np.stack([flex, np.zeros(3), flex, flex])
                limits = (FINGER_LIMITS_DEG[0], (0.0, 0.0)) + FINGER_LIMITS_DEG[1:]
            lo_f, hi_f = np.radians(np.array(limits)).T
            parent = int(skeleton.parents[joints[0]])
            chains[finger] = _Chain(joints, parent, np.array([_P[p] for p in points]), pj[3], paxis, lo_f, hi_f)
        batch = _FingerBatch.of(chains, skeleton.offsets, float(scale))
        models.append(
            HandModel(
                side, forearm, hand, point_joint, basis, lo, hi, chains, float(scale), length * float(scale), batch
            )
        )
    return models


def _rest_positions(skeleton: Skeleton) -> np.ndarray:
    """(J, 3) metres: the joints at rest (zero rotation everywhere: world-aligned rest
    frames, the neutral T-pose), root at the origin."""
    rest = skeleton.offsets.copy()
    rest[0] = 0.0
    for j in range(1, skeleton.n_joints):
        rest[j] = rest[skeleton.parents[j]] + skeleton.offsets[j]
    return rest


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def _hand_scale(skeleton: Skeleton, take: Take | None, side: str) -> float:
    """The template's scale: the Motion's hand (wrist to middle knuckle) made the
    neutral skeleton's fraction of the forearm. 1 when ARKit scaled both alike (or
    without a take to compare with)."""
    if take is None:
        return 1.0
    hand, knuckle = f"{side}_hand_joint", f"{side}_handMid_1_joint"
    names = skeleton.names
    if hand not in take.names or knuckle not in take.names or knuckle not in names:
        return 1.0
    neutral = take.neutral_model()[:, :3, 3]
    tn = {n: k for k, n in enumerate(take.names)}
    rest = _rest_positions(skeleton)
    sn = {n: k for k, n in enumerate(names)}
    n_fore = np.linalg.norm(neutral[tn[hand]] - neutral[take.parents[tn[hand]]])
    n_hand = np.linalg.norm(neutral[tn[knuckle]] - neutral[tn[hand]])
    m_fore = np.linalg.norm(skeleton.offsets[sn[hand]])
    m_hand = np.linalg.norm(rest[sn[knuckle]] - rest[sn[hand]])
    if min(n_fore, n_hand, m_fore, m_hand) < 1e-6:
        return 1.0
    return float((n_hand / n_fore) / (m_hand / m_fore))


# -- one hand in one image -------------------------------------------------------------------------


@dataclass
class _Fit:
    """One hand's fit in one image: the wrist's angles (3,) or None, each finger's (4,)
    or None, the outcome ("accepted", "rejected", "no evidence") of wrist and fingers."""

    wrist: np.ndarray | None
    fingers: dict[str, np.ndarray]
    wrist_outcome: str
    finger_outcome: str
    rms: float = np.nan
    finger_var: dict[str, np.ndarray] = field(default_factory=dict)  # each finger's (4,) fingers.measurement_var
    # the hand's pose in the image's camera: its world rotation (3, 3), the wrist's ray
    # (3,) from the camera's centre (3,) and its depth along it (metres, from the palm's
    # size in the image); with the arm corrected, its solution and the hand's local
    # rotation (3, 3) relative to the corrected forearm
    hand_world: np.ndarray | None = None
    ray: np.ndarray | None = None
    origin: np.ndarray | None = None
    depth: float = np.nan
    arm: ArmSolution | None = None
    hand_local: np.ndarray | None = None


_STARTS_DEG = np.array([[0.0, 0.0, 0.0], [90.0, 0.0, 0.0], [-90.0, 0.0, 0.0], [0.0, 0.0, 60.0], [0.0, 0.0, -60.0]])
_STARTS_DEG = np.concatenate([_STARTS_DEG, np.zeros((len(_STARTS_DEG), 1))], axis=1)  # at ARKit's depth
# the wrist's angles turn the hand (the chain's one joint); the fourth is its scale
_WRIST_ANGLE_JOINT = np.array([0, 0, 0, -1])
# A free fit's range of the hand's log depth relative to ARKit's (a mirrored arm puts
# ARKit's wrist up to twice the arm's length nearer or farther: e^1.2 = 3.3 times)
FREE_LOG_DEPTH = 1.2


def fit_hand(
    model: HandModel,
    world_r: np.ndarray,
    world_p: np.ndarray,
    local_r: np.ndarray,
    points_px: np.ndarray,
    confidence: np.ndarray,
    camera: np.ndarray,
    intrinsics: np.ndarray,
    prior: tuple[np.ndarray | None, dict[str, tuple[np.ndarray, np.ndarray]]],
    options: HandOptions,
    free: bool = False,
) -> _Fit:
    """Fit one hand to one image's points.

    Args:
        model: the hand.
        world_r: (J, 3, 3) captured world rotations at the image's time; world_p:
            (J, 3) world positions, metres (only the hand's joints and the forearm are read).
        local_r: (J, 3, 3) captured local rotations.
        points_px: (21, 2) sensor pixels (u right, v down) of HAND_POINTS, NaN where
            missing; confidence: (21,).
        camera: (4, 4) world from camera; intrinsics: (3, 3) pixels.
        prior: the previous wrist angles (3,) or None, and the fingers' predictions:
            finger -> (mean (4,), variance (4,)) radians (fingers.FingerTrack.predict).
        free: the hand's rotation free of ARKit's forearm (no limits: the arm is
            corrected after) and its depth along the wrist's ray free of ARKit's (no
            pull toward it, within the arm's reach's range ``FREE_LOG_DEPTH``).
    """
    pj = model.point_joint
    seen = np.isfinite(points_px).all(axis=1) & (confidence >= options.min_confidence)
    seen &= pj >= 0
    none = _Fit(None, {}, "no evidence", "no evidence")
    if not seen[0]:
        return none
    palm = [_P[p] for p in PALM_POINTS if seen[_P[p]]]
    if not seen[_P["thumbCMC"]] and seen[_P[THUMB_STAND_IN]]:
        palm.append(_P[THUMB_STAND_IN])
    if len(palm) < 3:
        return none
    weights = confidence[palm].astype(float)
    if palm[-1] == _P[THUMB_STAND_IN]:  # it moves with the thumb, which stays as captured: it counts less
        weights[-1] *= options.thumb_stand_in_weight
    cam_r, cam_t = camera[:3, :3], camera[:3, 3]
    hand_r = world_r[model.hand]
    wrist_w = world_p[model.hand]
    loc = cam_r.T @ (wrist_w - cam_t)
    depth = -loc[2]
    if not depth > 0.05:
        return none
    fx, fy, cx, cy = intrinsics[0, 0], intrinsics[1, 1], intrinsics[0, 2], intrinsics[1, 2]
    if not (fx > 0 and fy > 0 and np.isfinite(camera).all() and np.isfinite(intrinsics).all()):
        return none
    u0, v0 = points_px[0]
    # ARKit's wrist moved onto the observed wrist's ray at its own depth
    base = cam_r @ (np.array([(u0 - cx) / fx, -(v0 - cy) / fy, -1.0]) * depth) + cam_t
    size = 0.5 * (fx + fy) * model.length / depth
    template = (world_p[pj[palm]] - wrist_w) @ hand_r * model.scale  # hand frame
    fore_r = world_r[model.forearm]
    prev_w, prev_f = prior
    # the three angles, then the log of the hand's scale in the image (its depth along
    # the wrist's ray: ARKit's depth is a start and a prior, not a given)
    pw = np.array([options.fit_weight] * 3 + [options.depth_weight])
    choose = options.prior_weight if prev_w is not None else options.rest_weight
    prior_w = np.zeros(4)
    if prev_w is not None:
        prior_w[:3] = prev_w
    starts = np.concatenate([prior_w[None], np.radians(_STARTS_DEG)])
    lo, hi = np.append(model.lo, -options.max_log_depth), np.append(model.hi, options.max_log_depth)
    if free:
        lo, hi = np.array([-np.pi] * 3 + [-FREE_LOG_DEPTH]), np.array([np.pi] * 3 + [FREE_LOG_DEPTH])
        pw[3] = 0.0
    theta, stats = _run(
        fore_r[None],
        base[None],
        np.eye(3)[None, None],
        np.zeros((1, 1, 3)),
        np.array([-1]),
        _WRIST_ANGLE_JOINT,
        np.concatenate([model.basis.T, np.zeros((1, 3))])[None],
        np.zeros(len(palm), np.int64),
        template[None],
        (points_px[palm] - points_px[0])[None],
        weights[None],
        cam_r,
        cam_t,
        intrinsics,
        np.array([size]),
        options.cauchy,
        lo[None],
        hi[None],
        starts[None],
        prior_w[None],
        pw[None],
        np.array([choose]),
        3,
    )
    rms = float(stats[0, 1])
    if not rms <= options.reject_rms:
        return _Fit(None, {}, "rejected", "no evidence", rms)
    wrist, grow = theta[0, :3], float(np.exp(theta[0, 3]))
    fingers: dict[str, np.ndarray] = {}
    finger_var: dict[str, np.ndarray] = {}
    finger_outcome = "no evidence"
    hand_solved = fore_r @ _rotvec_matrix(model.basis @ wrist)
    if options.fingers and model.chains:
        fingers, finger_outcome, finger_var = _fit_fingers(
            model, hand_solved, hand_r, base, wrist_w, world_r, world_p, local_r, points_px, confidence, seen,
            cam_r, cam_t, intrinsics, size, grow, prev_f, options, (rms**2 * len(palm), 2 * len(palm) - 4),
        )  # fmt: skip
    # the offsets grown by ``grow`` about the base are, in the image, the hand at its size
    # 1 / grow as far from the camera
    ray = base - cam_t
    along = float(np.linalg.norm(ray))
    return _Fit(
        wrist,
        fingers,
        "accepted",
        finger_outcome,
        rms,
        finger_var=finger_var,
        hand_world=hand_solved,
        ray=ray / along,
        origin=cam_t,
        depth=along / grow,
    )


def _fit_fingers(
    model, hand_solved, hand_r, base, wrist_w, world_r, world_p, local_r, points_px, confidence, seen,
    cam_r, cam_t, intrinsics, size, grow, prev, options, palm_fit,
) -> tuple[dict[str, np.ndarray], str, dict[str, np.ndarray]]:  # fmt: skip
    """Every finger with its four points seen, given the solved wrist (``hand_solved``,
    (3, 3) world, its template grown by ``grow``) placed at ``base``: one batched fit
    (the chains' fixed arrays made once, in ``model.batch``). ``prev``: finger -> its
    track's prediction (mean (4,), variance (4,), radians), the fit's prior with the
    weight the points' noise on this hand's size gives (fingers.prior_weights).
    ``palm_fit``: the palm's fit's residual (hand sizes squared, summed) and its degrees
    of freedom, pooled with the fingers' into this image's noise (fingers.noise_sd).

    Returns the accepted fingers' angles (4,), the outcome, and each accepted finger's
    measurement variance (4,) (fingers.measurement_var: what this image alone says)."""
    fb = model.batch
    sel = np.flatnonzero(seen[fb.points].all(axis=1))
    if not len(sel):
        return {}, "no evidence", {}
    names = [fb.names[b] for b in sel]
    n = len(sel)
    to_solved = hand_solved @ hand_r.T  # captured world -> solved world, about the wrist
    wpar = to_solved @ world_r[fb.parent[sel]]
    bases = base + ((world_p[fb.joints[sel, 0]] - wrist_w) * (model.scale * grow)) @ to_solved.T
    pts = fb.points[sel]
    obs = points_px[pts[:, 1:]] - points_px[pts[:, :1]]
    palm = fb.palm if np.isfinite(fb.palm) else 0.45 * model.length
    sd = float(point_sd(size * grow * palm / model.length, size))
    prior = np.zeros((n, 4))
    prior_var = np.full((n, 4), np.inf)
    choose = np.full(n, options.rest_weight)
    for b, f in enumerate(names):
        old = prev.get(f)
        if old is not None and np.isfinite(old[1]).any():
            prior[b], prior_var[b], choose[b] = old[0], old[1], options.prior_weight
    # the prediction's MAP weight, at least the pull that keeps unseen directions still;
    # a finger's unused angle: held at zero
    pw = np.maximum(prior_weights(prior_var, sd), options.fit_weight)
    pw = np.where(fb.unused[sel], 1.0, pw)
    # starts: the prior and straight, or without one straight and half curled
    other = np.where((choose == options.prior_weight)[:, None], 0.0, fb.half[sel])
    starts = np.stack([prior, other, fb.half[sel]], axis=1)
    cauchy = max(options.cauchy, CAUCHY_PER_SD * sd)
    theta, stats = _run(
        wpar, bases, local_r[fb.joints[sel]], fb.off[sel] * grow, _CHAIN_PARENT, CHAIN_ANGLE_JOINT, fb.paxis[sel],
        _CHAIN_POINT_JOINT, fb.poff[sel] * grow, obs, confidence[pts[:, 1:]], cam_r, cam_t, intrinsics,
        np.full(n, size), cauchy, fb.lo[sel], fb.hi[sel], starts, prior, pw, choose, -1,
    )  # fmt: skip
    # what this image alone says: the noise its residuals show (3 points, 3 angles a finger)
    fit_sd = noise_sd(sd, palm_fit[0] + float(np.sum(3 * stats[:, 1] ** 2)), palm_fit[1] + 3 * n)
    mvar = measurement_var(fb.levers[sel] * grow, model.length, fit_sd, confidence[pts[:, 1:]])
    reject = max(options.reject_rms_finger, REJECT_PER_SD * sd)
    ok = [b for b in range(n) if stats[b, 1] <= reject]
    out = {names[b]: theta[b] for b in ok}
    return out, ("accepted" if out else "rejected"), {names[b]: mvar[b] for b in ok}


def _run(*args) -> tuple[np.ndarray, np.ndarray]:
    """fit_chains on contiguous float arrays; returns angles (B, P) and stats (B, 3)."""
    lo = args[16]
    theta = np.zeros(lo.shape)
    stats = np.zeros((lo.shape[0], 3))
    fit_chains(*(_contiguous(a) for a in args), theta, stats)
    return theta, stats


def _contiguous(a):
    if isinstance(a, (int, np.integer)):
        return int(a)
    if not isinstance(a, np.ndarray):
        return float(a)
    return np.ascontiguousarray(a, np.int64 if a.dtype.kind in "iu" else np.float64)


def _rotvec_matrix(v: np.ndarray) -> np.ndarray:
    """(3,) rotation vector -> (3, 3)."""
    return quat_to_matrix(quat_from_rotvec(np.asarray(v, float)))


def wrist_quat(model: HandModel, angles: np.ndarray) -> np.ndarray:
    """(..., 3) wrist angles (twist, deviation, flexion; radians) -> (..., 4) the hand's
    local rotation relative to the forearm (world-aligned rest frames)."""
    return quat_from_rotvec(np.asarray(angles, float) @ model.basis.T)


def fit_quats(model: HandModel, fit: _Fit, captured: np.ndarray, wrist: bool = True) -> tuple[list[int], np.ndarray]:
    """An accepted fit's local rotations: the joints (the hand, then each solved
    finger's three, then the corrected arm's two) and their (n, 4) quats, given the
    captured local quats (J, 4) of the frame. A finger joint's is its captured rotation,
    then its turn (CHAIN_ANGLE_JOINT). ``wrist`` False: the hand's own rotation is left
    out (it stays as captured)."""
    joints, quats = _fit_quats(model, fit, captured)
    if wrist:
        return joints, quats
    return joints[1:], quats[1:]


def _fit_quats(model: HandModel, fit: _Fit, captured: np.ndarray) -> tuple[list[int], np.ndarray]:
    assert fit.wrist is not None
    joints = [model.hand]
    vec = np.zeros((1 + 3 * len(fit.fingers), 3))
    vec[0] = model.basis @ fit.wrist
    base = np.tile([0.0, 0.0, 0.0, 1.0], (len(vec), 1))
    for k, (f, angles) in enumerate(fit.fingers.items()):
        c = model.chains[f]
        rows = 1 + 3 * k + CHAIN_ANGLE_JOINT
        np.add.at(vec, rows, angles[:, None] * c.paxis)
        joints.extend(int(j) for j in c.joints)
        base[1 + 3 * k : 4 + 3 * k] = captured[c.joints]
    quats = quat_multiply(base, quat_from_rotvec(vec))
    if fit.arm is None or fit.hand_local is None:
        return joints, quats
    # the corrected arm: the upper arm and forearm, the hand relative to the new forearm
    quats[0] = quat_from_matrix(fit.hand_local)
    arm = quat_from_matrix(np.stack([fit.arm.arm_local, fit.arm.forearm_local]))
    return joints + [int(j) for j in model.arm_joints], np.concatenate([quats, arm])


# -- the per-image solver both forms share ----------------------------------------------------------


class _Solver:
    """Both hands of each analysed image in turn, in time order, remembering the last
    solutions for the prior: offline and live feed it the same images the same way."""

    def __init__(self, models: list[HandModel], options: HandOptions, arms: dict[str, ArmModel] | None = None):
        self.models = models
        self.arms = arms or {}
        self._hands = np.array([m.hand for m in models], np.int64)
        self._sides = np.array([SIDES.index(m.side) for m in models], np.int64)
        self.options = options
        self.prev: dict[str, tuple[float, np.ndarray]] = {}  # key -> (time, angles)
        # each finger's state across images ("side finger" -> fingers.FingerTrack)
        self.tracks = {
            f"{m.side} {f}": FingerTrack(THUMB_COUPLING if f == "thumb" else FINGER_COUPLING, options.prior_s)
            for m in models
            for f in m.chains
        }

    def _prior(self, key: str, t: float) -> np.ndarray | None:
        got = self.prev.get(key)
        if got is None or not (0.0 <= t - got[0] <= self.options.prior_s):
            return None
        return got[1]

    def image(
        self,
        t: float,
        world_r: np.ndarray,
        world_p: np.ndarray,
        local_r: np.ndarray,
        sensor: np.ndarray,
        confidence: np.ndarray,
        camera: np.ndarray,
        intrinsics: np.ndarray,
        image_size: np.ndarray,
        key=None,
    ) -> dict[str, _Fit]:
        """One analysed image at time ``t`` (seconds): ``sensor`` (MAX_HANDS, 21, 2) its
        hands' points, sensor-normalized; ``confidence`` (MAX_HANDS, 21); world_r (J, 3,
        3), world_p (J, 3), local_r (J, 3, 3) the captured pose at ``t``. Returns each
        modelled side's fit, its fingers' angles the tracks' filtered ones (the updates
        tagged ``key`` for ``smoothed_fingers``)."""
        out: dict[str, _Fit] = {}
        if not (np.isfinite(image_size).all() and (image_size > 0).all()):
            return {m.side: _Fit(None, {}, "no evidence", "no evidence") for m in self.models}
        wrists = np.full((1, 2, 2), np.nan)
        with np.errstate(invalid="ignore", divide="ignore"):  # garbage points: NaN, then no hand
            wrists[0, self._sides] = project(world_p[self._hands], camera, intrinsics, image_size)[0]
            slots = assign_hands(sensor[None, :, 0], wrists)[0]
            px = np.stack([sensor[..., 0] * image_size[0], (1.0 - sensor[..., 1]) * image_size[1]], axis=-1)
        for m in self.models:
            slot = slots[SIDES.index(m.side)]
            if slot < 0:
                out[m.side] = _Fit(None, {}, "no evidence", "no evidence")
                continue
            fingers = {f: self.tracks[f"{m.side} {f}"].predict(t) for f in m.chains}
            arm = self.arms.get(m.side)
            prior = self._prior(m.side, t)
            if arm is not None and prior is not None:  # the last hand's world rotation, on ARKit's forearm
                rel = world_r[m.forearm].T @ _rotvec_matrix(prior)
                prior = m.basis.T @ quat_to_rotvec(quat_from_matrix(rel))
            fit = fit_hand(
                m, world_r, world_p, local_r, px[slot], confidence[slot], camera, intrinsics,
                (prior, fingers), self.options, free=arm is not None,
            )  # fmt: skip
            if arm is not None and fit.wrist is not None:
                assert fit.hand_world is not None
                self.prev[m.side] = (t, quat_to_rotvec(quat_from_matrix(fit.hand_world)))
                _correct_arm(arm, m, fit, world_r, world_p, self.options)
            elif fit.wrist is not None:
                self.prev[m.side] = (t, fit.wrist)
            for f, a in fit.fingers.items():
                fit.fingers[f] = self.tracks[f"{m.side} {f}"].update(t, a, fit.finger_var[f], key)
            out[m.side] = fit
        return out

    def smoothed_fingers(self) -> dict[str, dict]:
        """Offline: "side finger" -> {key: (4,) radians}, each track smoothed back over
        its updates (fingers.FingerTrack.smoothed), within the chain's limits."""
        out = {}
        for m in self.models:
            for f, c in m.chains.items():
                got = self.tracks[f"{m.side} {f}"].smoothed()
                out[f"{m.side} {f}"] = {k: np.clip(a, c.lo, c.hi) for k, a in got.items()}
        return out


def _correct_arm(
    arm: ArmModel, model: HandModel, fit: _Fit, world_r: np.ndarray, world_p: np.ndarray, options: HandOptions
) -> None:
    """Set ``fit.arm`` and ``fit.hand_local``: the arm turned so the wrist lands where the
    free fit saw it (at the depth ``arms.wrist_depth`` decides), the hand's twist moved to
    the forearm. world_r (J, 3, 3), world_p (J, 3): ARKit's pose at the image's time."""
    assert fit.ray is not None and fit.origin is not None and fit.hand_world is not None
    shoulder = world_p[arm.arm]
    palm_sd = options.arm.depth_sd_per_rms * fit.rms
    depth, mirrored, ambiguous = wrist_depth(
        fit.origin, fit.ray, shoulder, world_p[arm.hand], arm.upper + arm.lower, fit.depth, palm_sd, options.arm
    )
    to_shoulder = shoulder - fit.origin
    ray = to_shoulder / np.linalg.norm(to_shoulder)
    wrist = fit.origin + depth * fit.ray
    mirrored = mirrored_elbow(arm, world_p, wrist, ray, options.arm.ambiguity * palm_sd * depth)
    sol = solve_arm(arm, world_r, world_p, wrist, mirrored, ray)
    fore_w, hand_local = split_twist(
        sol.forearm_world, sol.forearm_world.T @ fit.hand_world, arm.axis, np.radians(options.arm.twist_deg)
    )
    sol.forearm_local = sol.arm_local.T @ world_r[arm.clavicle].T @ fore_w
    sol.forearm_world, sol.ambiguous = fore_w, ambiguous
    fit.arm, fit.hand_local = sol, hand_local
    # the wrist's angles relative to the corrected forearm (the prior of the next image)
    fit.wrist = model.basis.T @ quat_to_rotvec(quat_from_matrix(hand_local))


def _sensor_points(obs: VisionObservations, rows: np.ndarray) -> np.ndarray:
    """(N, MAX_HANDS, 21, 2) the rows' hand points on the sensor image (normalized)."""
    return to_sensor(obs.hands[rows], obs.orientation[rows][:, None, None])


def _columns(models: list[HandModel], arms: dict[str, ArmModel]) -> tuple[list[int], dict[str, list[int]]]:
    """The solved joints in order and, per GROUPS entry, their columns; each corrected
    arm's upper arm and forearm after its hand's."""
    joints: list[int] = []
    groups: dict[str, list[int]] = {g: [] for g in GROUPS}
    for m in models:
        groups[f"{m.side} wrist"].append(len(joints))
        joints.append(m.hand)
        for c in m.chains.values():
            groups[f"{m.side} fingers"].extend(range(len(joints), len(joints) + 3))
            joints.extend(int(j) for j in c.joints)
        if m.side in arms:
            groups[f"{m.side} arm"].extend(range(len(joints), len(joints) + 2))
            joints.extend(m.arm_joints)
    return joints, groups


def _arm_models(skeleton: Skeleton, models: list[HandModel], options: HandOptions) -> dict[str, ArmModel]:
    """The arms to correct (``options.arms``) of the modelled hands, each one's
    ``HandModel.arm_joints`` set."""
    if not options.arms:
        return {}
    arms = {
        s: a for s, a in arm_models(skeleton).items() if any(m.side == s and m.forearm == a.forearm for m in models)
    }
    for m in models:
        if m.side in arms:
            m.arm_joints = arms[m.side].joints
    return arms


def group_source(src: np.ndarray, columns: list[int] | np.ndarray) -> np.ndarray:
    """(F,) one code for a group from its columns' (F, K) codes: camera if any column's
    is, else held, else fading, else ARKit."""
    if not len(columns):
        return np.zeros(len(src), np.int8)
    return _BY_RANK[_RANK[src[:, columns]].max(axis=1)]


_IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])


def arm_correction(captured: np.ndarray, solved: np.ndarray) -> np.ndarray:
    """(..., 4) the local turn taking ``captured`` (..., 4) onto ``solved`` (..., 4):
    captured * correction = solved. An arm's solution is held and faded as this
    correction on ARKit's moving arm (the arm keeps ARKit's motion meanwhile), where a
    hand's rotation is held as it was (ARKit's hands do not move); between two images
    (a bridge) the solutions themselves are interpolated (ARKit's frame-to-frame jitter
    is not carried in)."""
    return quat_multiply(quat_inverse(captured), solved)


def smooth_over_images(times: np.ndarray, q: np.ndarray, ok: np.ndarray, sigma_s: np.ndarray) -> np.ndarray:
    """(N, K, 4) each column's solutions at ``times`` (N,) seconds (increasing) averaged
    with their neighbours' by a Gaussian of ``sigma_s`` (N, K) seconds, each solution's
    own width (within 2.5 of it; only ``ok`` (N, K) ones count; 0: kept as it is),
    signs made to agree, normalized; others as they were."""
    out = np.array(q, float)
    for k in range(q.shape[1]):
        idx = np.flatnonzero(ok[:, k])
        if len(idx) < 2:
            continue
        qk = quat_continuous(q[idx, k])
        dt = times[idx][:, None] - times[idx][None, :]
        sd = np.maximum(sigma_s[idx, k], 1e-9)[:, None]
        w = np.exp(-0.5 * (dt / sd) ** 2) * (np.abs(dt) <= 2.5 * sd)
        avg = w @ qk
        out[idx, k] = avg / np.linalg.norm(avg, axis=-1, keepdims=True)
    return out


def smooth_quats(q: np.ndarray, sigma: float) -> np.ndarray:
    """(F, K, 4) unit quats smoothed over frames by a Gaussian of ``sigma`` frames (their
    components, made continuous, then normalized); ``q`` itself when sigma is 0."""
    if sigma <= 0 or len(q) < 2:
        return q
    from scipy.ndimage import gaussian_filter1d  # imported where it runs (module import cost)

    out = gaussian_filter1d(quat_continuous(np.asarray(q, float)), sigma, axis=0, mode="nearest")
    return out / np.linalg.norm(out, axis=-1, keepdims=True)


def _count_arm(counts: dict[str, int], fit: _Fit) -> None:
    """One image's arm outcome into ``counts`` (the hand's, and how its depth went)."""
    counts[fit.wrist_outcome] += 1
    if fit.arm is not None:
        counts["mirrored"] += int(fit.arm.mirrored)
        counts["ambiguous"] += int(fit.arm.ambiguous)


# the order of precedence of the hands' source codes, and back
_RANK = np.zeros(max(SOURCE_ARKIT, SOURCE_CAMERA, SOURCE_HELD, SOURCE_FADING) + 1, np.int8)
_RANK[[SOURCE_ARKIT, SOURCE_FADING, SOURCE_HELD, SOURCE_CAMERA]] = [0, 1, 2, 3]
_BY_RANK = np.array([SOURCE_ARKIT, SOURCE_FADING, SOURCE_HELD, SOURCE_CAMERA], np.int8)


def solve_hands(motion: Motion, take: Take, options: HandOptions | None = None) -> HandSolution:
    """Wrists and fingers of a whole take from its Vision observations (offline).

    Args:
        motion: in ARKit's world (``ConvertOptions.as_captured("all")``), on a grid
            from ``take.times[0]`` at ``motion.fps``; rotations local quats in
            world-aligned rest frames.
        take: the capture, with ``take.vision`` (VisionObservations, one row per take
            frame; anything else counts as no observations), ``take.camera`` and
            ``take.intrinsics`` for images that do not carry their own.
        options: see HandOptions.

    Returns:
        HandSolution: (F, K, 4) local rotations of the hand and finger joints present
        (the captured ones where no evidence reached), per-group source codes, counts.
        Each image is fitted against the motion's frame nearest its own time.
    """
    options = options or HandOptions()
    models = hand_models(motion.skeleton, take, options)
    arms = _arm_models(motion.skeleton, models, options)
    joints, groups = _columns(models, arms)
    n = motion.n_frames
    rotations = motion.rotations[:, joints].copy()
    counted = [g for g in GROUPS if not g.endswith(" arm") or groups[g]]  # an arm only when corrected
    stats = {g: {"accepted": 0, "rejected": 0, "no evidence": 0} for g in counted}
    for side in arms:
        stats[f"{side} arm"].update(mirrored=0, ambiguous=0)
    solution = HandSolution(
        [motion.skeleton.names[j] for j in joints],
        np.array(joints, np.int64),
        rotations,
        {g: np.zeros(n, np.int8) for g in GROUPS},
        stats,
    )
    obs = take.vision
    if not isinstance(obs, VisionObservations) or not models or not n:
        return solution
    rows = np.flatnonzero(obs.present[: take.n_frames])
    rows = rows[np.argsort(obs.time[rows], kind="stable")]
    cams = evidence.image_cameras(take, obs)
    frames = evidence.grid_index(obs.time[rows], float(take.times[0]), motion.fps, n)
    world_q, world_p = motion.world()
    need = np.unique(frames)
    at = np.searchsorted(need, frames)
    world_r = quat_to_matrix(world_q[need])
    local_r = quat_to_matrix(motion.rotations[need])
    world_p = world_p[need]
    sensor = _sensor_points(obs, rows)
    solver = _Solver(models, options, arms)
    col = {j: k for k, j in enumerate(joints)}
    found: list[tuple[int, int, np.ndarray]] = []  # (row order, column, quat)
    fit_rms = np.zeros((len(rows), len(joints)))  # each solution's hand fit's RMS residual
    angles: dict[str, list] = {m.side: [] for m in models}
    known = cams.known() & np.isfinite(obs.time)
    accepted: list[tuple[int, HandModel, _Fit]] = []  # (row order, hand, fit)
    for i, k in enumerate(rows):
        if not known[k]:
            for m in models:
                for g in ("wrist", "fingers", "arm"):
                    if f"{m.side} {g}" in stats:
                        stats[f"{m.side} {g}"]["no evidence"] += 1
            continue
        a = at[i]
        fits = solver.image(
            float(obs.time[k]), world_r[a], world_p[a], local_r[a], sensor[i], obs.hand_confidence[k],
            cams.camera[k], cams.intrinsics[k], cams.image_size[k], i,
        )  # fmt: skip
        for m in models:
            fit = fits[m.side]
            stats[f"{m.side} wrist"][fit.wrist_outcome] += 1
            stats[f"{m.side} fingers"][fit.finger_outcome] += 1
            if m.side in arms:
                _count_arm(stats[f"{m.side} arm"], fit)
            if fit.wrist is not None:
                accepted.append((i, m, fit))
    # the fingers smoothed back over the images (offline only: live keeps the filtered)
    smooth = solver.smoothed_fingers() if options.smooth_fingers else {}
    for i, m, fit in accepted:
        for f in fit.fingers if smooth else ():
            fit.fingers[f] = smooth[f"{m.side} {f}"][i]
        fj, fq = fit_quats(m, fit, motion.rotations[frames[i]], options.wrists)
        found.extend((i, col[j], q) for j, q in zip(fj, fq))
        fit_rms[i, [col[j] for j in fj]] = fit.rms
        fa = np.full((len(FINGERS), 4), np.nan)
        for f, th in fit.fingers.items():
            fa[FINGERS.index(f)] = th
        angles[m.side].append((frames[i], fit.wrist, fa))
    if found:
        order = np.array([f[0] for f in found])
        solved = np.zeros((len(rows), len(joints), 4))
        solved[..., 3] = 1.0
        ok = np.zeros((len(rows), len(joints)), bool)
        for i, c, q in found:
            solved[i, c], ok[i, c] = q, True
        keep = np.unique(order)
        if arms and options.arm.images_s_per_rms > 0:  # the wrists' and arms' solutions smoothed over images
            cols = [c for side in arms for g in ("wrist", "arm") for c in groups[f"{side} {g}"]]
            sel = np.ix_(keep, np.array(cols, np.int64))
            sigma = options.arm.images_s_per_rms * fit_rms[sel]
            solved[sel] = smooth_over_images(frames[keep] / motion.fps, solved[sel], ok[sel], sigma)
        rot, src = evidence.spread(
            frames[keep], solved[keep], ok[keep], rotations, motion.fps, options.hold_s, options.fade_s,
            options.bridge_s,
        )  # fmt: skip
        # the fingers bridge longer gaps: their filter links images up to FORGET_S apart
        fcols = [c for g, cs in groups.items() if g.endswith("fingers") for c in cs]
        if fcols and options.finger_bridge_s != options.bridge_s:
            rot[:, fcols], src[:, fcols] = evidence.spread(
                frames[keep], solved[keep][:, fcols], ok[keep][:, fcols], rotations[:, fcols], motion.fps,
                options.hold_s, options.fade_s, options.finger_bridge_s,
            )  # fmt: skip
        arm_cols = [c for side in arms for c in groups[f"{side} arm"]]
        if arm_cols:  # an arm's correction is spread, not its rotation
            steady = smooth_quats(rotations[:, arm_cols], options.arm.smooth_s * motion.fps)
            fix = arm_correction(steady[frames[keep]], solved[keep][:, arm_cols])
            eye = np.broadcast_to(_IDENTITY, (n, len(arm_cols), 4))
            delta, _ = evidence.spread(
                frames[keep], fix, ok[keep][:, arm_cols], eye, motion.fps, options.hold_s, options.fade_s,
                options.bridge_s,
            )  # fmt: skip
            moved = quat_multiply(steady, delta)
            rot[:, arm_cols] = np.where((src[:, arm_cols] != SOURCE_ARKIT)[..., None], moved, rot[:, arm_cols])
        solution.rotations = rot
        for g, cols in groups.items():
            solution.source[g] = group_source(src, cols)
    for side, items in angles.items():
        if items:
            solution.fit_frames[side] = np.array([x[0] for x in items])
            solution.wrist_angles[side] = np.array([x[1] for x in items])
            solution.finger_angles[side] = np.array([x[2] for x in items])
    return solution


class LiveHands:
    """The causal form: one frame at a time, as serve receives them.

    ``step`` takes the captured pose of a frame and the observation row that arrived
    with it (or None) and returns the hand and finger joints' local rotations for it.
    It runs the same fit as ``solve_hands`` (the same prior, from the same images in the
    same order) and holds then fades as ``evidence.spread`` does; what it cannot do is
    look ahead: offline SLERPs between two images at most ``bridge_s`` apart, here the
    last one is held until the next arrives (offline with ``bridge_s=0`` is this
    exactly, when images are not late: a late image's solution shows here on the frame
    it arrives with, offline on the frame of its own time).

    Attributes:
        names, joints: (K,) the joints solved; source: GROUPS -> the last step's code.
    """

    def __init__(
        self, skeleton: Skeleton, fps: float, take: Take | None = None, options: HandOptions | None = None,
        t0: float | None = None,
    ):  # fmt: skip
        self.options = options or HandOptions()
        self.models = hand_models(skeleton, take, self.options)
        self.arms = _arm_models(skeleton, self.models, self.options)
        joints, self._groups = _columns(self.models, self.arms)
        self.joints = np.array(joints, np.int64)
        self.names = [skeleton.names[j] for j in joints]
        self.fps = float(fps)
        self.t0 = t0
        self._solver = _Solver(self.models, self.options, self.arms)
        need = joints + [m.forearm for m in self.models] + [a.clavicle for a in self.arms.values()]
        need += [int(j) for m in self.models for j in m.point_joint if j >= 0]
        self._fk = FrameFK(skeleton.parents, skeleton.offsets, need)
        k = len(joints)
        self._q = np.tile([0.0, 0.0, 0.0, 1.0], (k, 1))
        self._at = np.full(k, np.iinfo(np.int64).min // 2)  # the frame of each column's last solution
        self._hold = int(round(self.options.hold_s * self.fps))
        self._fade = int(round(self.options.fade_s * self.fps))
        self.source = {g: SOURCE_ARKIT for g in GROUPS}
        self._steady: np.ndarray | None = None  # ARKit's arm averaged (``_settle``)
        # the arms' columns: their entries of ``_q`` are corrections of ARKit's arm
        self._arm_cols = np.zeros(k, bool)
        self._arm_cols[[c for g, cols in self._groups.items() if g.endswith(" arm") for c in cols]] = True
        self._wrist_or_arm = self._arm_cols.copy()
        self._wrist_or_arm[[c for g, cols in self._groups.items() if g.endswith(" wrist") for c in cols]] = True

    def step(
        self,
        t: float,
        rotations: np.ndarray,
        root: np.ndarray,
        observation: VisionObservations | None = None,
        camera: np.ndarray | None = None,
        intrinsics: np.ndarray | None = None,
    ) -> np.ndarray:
        """One frame.

        Args:
            t: seconds, the frame's time on the take's clock.
            rotations: (J, 4) the captured local rotation quats (world-aligned rest
                frames, ARKit's world); root: (3,) the root's position, metres.
            observation: the one row (VisionObservations of 1 frame) that came with
                this frame, or None; its time may be earlier than ``t`` (it is fitted
                against ``rotations`` all the same: the live path keeps no history).
            camera: (4, 4) this frame's camera (world from camera) or None (the
                identity); intrinsics: (3, 3) pixels or None.

        Returns:
            (K, 4) local quats of ``names``: solved, held, fading or the captured ones.
        """
        if self.t0 is None:
            self.t0 = float(t)
        frame = int(np.rint((t - self.t0) * self.fps))
        captured = np.asarray(rotations, float)[self.joints]
        # copies: the caller writes this step's result into its own array afterwards
        steady = self._settle(captured)
        if observation is not None and observation.present[0] and self.models:
            q, r = np.asarray(rotations, float), np.asarray(root, float)
            self._observe(frame, q, r, steady, observation, camera, intrinsics)
        age = frame - self._at
        out = captured.copy()
        src = np.zeros(len(self.joints), np.int8)
        now = age == 0
        held = (age > 0) & (age <= self._hold)
        fading = (age > self._hold) & (age <= self._hold + self._fade)
        shown = self._q
        if self._arm_cols.any():  # an arm's correction rides on ARKit's arm of this frame
            shown = self._q.copy()
            shown[self._arm_cols] = quat_multiply(steady[self._arm_cols], self._q[self._arm_cols])
        out[now | held] = shown[now | held]
        src[now], src[held] = SOURCE_CAMERA, SOURCE_HELD
        if fading.any():
            alpha = (age[fading] - self._hold) / (self._fade + 1)
            out[fading] = quat_slerp(shown[fading], captured[fading], alpha)
            src[fading] = SOURCE_FADING
        for g, cols in self._groups.items():
            self.source[g] = int(group_source(src[None], cols)[0])
        return out

    def _settle(self, captured: np.ndarray) -> np.ndarray:
        """ARKit's arm of this frame (``captured`` (K, 4), the solved joints' rotations)
        into its exponential average over ``arm.smooth_s`` seconds (the causal
        counterpart of offline's smoothing), what an arm's correction rides on;
        returns it (K, 4), the other joints as captured."""
        if self._steady is None or self.options.arm.smooth_s <= 0 or not self._arm_cols.any():
            self._steady = captured.copy()
            return self._steady
        gain = 1.0 - np.exp(-1.0 / (self.fps * self.options.arm.smooth_s))
        cols = self._arm_cols
        self._steady[~cols] = captured[~cols]
        self._steady[cols] = quat_slerp(self._steady[cols], captured[cols], np.full(int(cols.sum()), gain))
        return self._steady

    def _observe(self, frame, q, root, steady, obs, camera, intrinsics) -> None:
        cam, k = evidence.resolve_camera(obs.camera[0], obs.intrinsics[0], camera, intrinsics)
        size = obs.image_size[0]
        if not (np.isfinite(cam).all() and np.isfinite(k).all() and np.isfinite(size).all()):
            return
        t_obs = float(obs.time[0])
        if not np.isfinite(t_obs):
            return
        # the image's own frame, never after this one (a late image lands earlier; a
        # stamp from the future or a damaged one is taken as now)
        t_frame = frame / self.fps
        at = frame - int(np.clip(np.rint((t_frame - (t_obs - (self.t0 or 0.0))) * self.fps), 0, 1e6))
        # fitted against this frame's captured pose, not the image's own frame's: the
        # correction is then ARKit's arm of now (the lab's wave, exact points: live
        # MPJPE 97-107 mm against 122-130 fitted on the image frame's pose, whose arm
        # error had changed by the time the image arrived)
        world_r, world_p = self._fk(q, root)
        local_r = quat_to_matrix(q)
        fits = self._solver.image(
            t_obs, world_r, world_p, local_r, _sensor_points(obs, np.array([0]))[0], obs.hand_confidence[0],
            cam, k, size,
        )  # fmt: skip
        col = {int(j): c for c, j in enumerate(self.joints)}
        for m in self.models:
            fit = fits[m.side]
            if fit.wrist is None:
                continue
            fj, fq = fit_quats(m, fit, q, self.options.wrists)
            if not fj:  # the wrist alone, and the wrist not written
                continue
            cols = np.array([col[j] for j in fj], np.int64)
            is_arm = self._arm_cols[cols]
            fq[is_arm] = arm_correction(steady[cols[is_arm]], fq[is_arm])  # kept as the correction
            if m.side in self.arms:  # the causal counterpart of offline's averaging over images
                fq = self._average(cols, fq, at, fit.rms)
            self._q[cols], self._at[cols] = fq, at

    def _average(self, cols: np.ndarray, fq: np.ndarray, at: int, rms: float) -> np.ndarray:
        """A side's new solutions (the wrist's and the arm's; ``fq`` (n, 4) for ``cols``)
        moved from the last ones (when they are under ``bridge_s`` old) by an exponential
        average whose time constant is offline's Gaussian width (images_s_per_rms times
        the fit's RMS residual): exact points replace, noisy ones count for a share."""
        tau = self.options.arm.images_s_per_rms * rms
        age = (at - self._at[cols]) / self.fps
        blend = self._wrist_or_arm[cols] & (age > 0) & (age <= self.options.bridge_s) & (tau > 0)
        if not blend.any():
            return fq
        gain = 1.0 - np.exp(-age[blend] / max(tau, 1e-12))
        out = fq.copy()
        out[blend] = quat_slerp(self._q[cols[blend]], fq[blend], gain)
        return out
