"""An ARKit-like capture of a ground-truth take, with ARKit's failures, labelled.

Every failure mode is a parameter of ``SimParams`` with a default, drawn from one
seeded generator, and every frame and joint it touched is labelled (``Labels``),
so detectors can be scored. The failures follow what the seed report and ARKit
users describe (docs/accuracy-lab.md has the sources):

- bias: a slowly varying per-joint rotation error (ARKit's body model is not the
  performer's; this is most of the published joint-angle error);
- jitter: white rotation noise on the solved joints, stronger down the chain, and
  on the root position;
- frozen: wrists, ankles, toes, fingers and head fixed relative to their parent;
- depth: a limb pointing along the camera's ray is mirrored in depth;
- occlusion: a limb behind the torso (seen from the camera) jumps to a wrong pose
  for several frames;
- heading flips (facing sideways for a few frames) and sudden 20-30 degree body
  rotations;
- root drift backwards while the hips drop or the torso bends, and root jumps;
- lost tracking (tracked false, the data frozen or garbage);
- lag: fast motions arrive 2-4 frames late;
- the camera: distance, height and azimuth decide what is occluded or ambiguous.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from .. import arkit
from ..convert import ConvertOptions, take_to_motion
from ..errors import ArmocapError, check_ranges
from ..intervals import true_runs
from ..skeleton import forward_kinematics
from ..synth import take_from_rotations
from ..take import Take
from ..transforms import (
    quat_apply,
    quat_between,
    quat_from_rotvec,
    quat_multiply,
    quat_step_angles,
    turn_in_world,
    unit,
)

GLITCH_KINDS = ("depth", "occlusion", "heading_flip", "body_jump", "root_jump", "lost")
ALL_KINDS = GLITCH_KINDS + ("lag", "root_drift", "frozen")

FROZEN = [n for n in arkit.joint_names() if n not in arkit.SOLVED_JOINTS and n != "hips_joint"]


# every failure off: a capture that is the truth, in ARKit's world (the phone at the origin)
FLAWLESS: dict[str, Any] = dict(
    bias_deg=0,
    jitter_deg=0,
    root_jitter_m=0,
    depth_prob=0,
    occlusion_prob=0,
    heading_flip_rate=0,
    body_jump_rate=0,
    root_drift_m=0,
    root_jump_rate=0,
    lost_rate=0,
    lag_speed=1e9,
    freeze=False,
    time_jitter_s=0,
)


# each failure by itself: the SimParams fields that switch it on (at their default
# strength, the rest as FLAWLESS); ``only(kind)`` builds the parameters
FAILURES: dict[str, tuple[str, ...]] = {
    "bias": ("bias_deg",),
    "jitter": ("jitter_deg", "root_jitter_m"),
    "depth": ("depth_prob",),
    "occlusion": ("occlusion_prob",),
    "heading_flip": ("heading_flip_rate",),
    "body_jump": ("body_jump_rate",),
    "root_drift": ("root_drift_m",),
    "root_jump": ("root_jump_rate",),
    "lost": ("lost_rate",),
    "lag": ("lag_speed",),
    "frozen": ("freeze",),
    "time_jitter": ("time_jitter_s",),
}


@dataclass
class SimParams:
    """Failure strengths. Angles in degrees, distances in metres, rates per minute,
    durations in frames at the take's rate. Set a rate or a strength to 0 to turn
    a failure off."""

    bias_deg: float = 3.5  # per-axis sd of each solved joint's slow rotation error
    bias_hz: float = 0.3  # how fast the bias wanders
    jitter_deg: float = 2.0  # per-axis sd of white rotation noise at the chain's root ...
    jitter_distal: float = 0.15  # ... growing by this fraction per joint down the chain
    root_jitter_m: float = 0.006
    jitter_frames: float = 0.5  # correlation time of the noise (ARKit solves each frame anew: nearly white)
    depth_cos: float = 0.75  # a limb within acos(0.75) = 41 degrees of the camera ray is ambiguous
    depth_prob: float = 0.9  # chance an ambiguous stretch is mirrored
    occlusion_prob: float = 1.0  # chance an occluded stretch gets a jump
    occlusion_deg: tuple[float, float] = (40.0, 90.0)
    occlusion_frames: tuple[int, int] = (6, 20)
    heading_flip_rate: float = 2.0
    heading_flip_frames: tuple[int, int] = (3, 9)
    body_jump_rate: float = 4.0
    body_jump_deg: tuple[float, float] = (20.0, 30.0)
    body_jump_frames: tuple[int, int] = (6, 20)
    root_drift_m: float = 0.35  # backwards per metre the hips drop, and per radian of bend
    root_jump_rate: float = 2.0
    root_jump_m: tuple[float, float] = (0.10, 0.25)
    root_jump_frames: tuple[int, int] = (3, 10)
    lost_rate: float = 1.0
    lost_frames: tuple[int, int] = (10, 45)
    lag_speed: float = 5.0  # rad/s above which a joint's motion lags ...
    lag_frames: tuple[int, int] = (2, 4)  # ... by this many frames
    freeze: bool = True
    camera_distance: float = 3.0
    camera_height: float = 1.0
    camera_azimuth_deg: float = 0.0  # 0: in front of the performer's first-frame facing
    time_jitter_s: float = 0.001
    handheld: bool = False  # a phone in the hand: it walks and sways round the performer
    handheld_arc_deg: float = 50.0  # how far round the performer it wanders (peak, either way)
    handheld_distance_m: float = 0.5  # nearer and farther by up to this
    handheld_sway_m: float = 0.04  # the hand's sway and the walk's bob
    portrait: bool = False  # the phone held upright: the sensor image lies sideways, Vision gets ``right``
    # Vision-like camera evidence (lab/observe.py; docs/accuracy-lab.md has the sources)
    vision: bool = True  # make the observations at all
    vision_hz: float = 15.0  # analysed images a second (a queue that skips frames while busy)
    vision_busy_sd: float = 0.25  # relative sd of each analysis's duration (so of its delay)
    vision_hand_noise: float = 0.10  # per-axis sd of a hand point, as a fraction of the palm's size ...
    vision_hand_resolution_px: float = 40.0  # ... of at least this many pixels (small hands: a floor)
    vision_hand_half_px: float = 20.0  # a palm this many pixels long is missed half the time
    vision_hand_miss: float = 0.04  # misses of a hand whatever its size
    vision_chirality_error: float = 0.05  # a found hand's chirality wrong
    vision_swap_prob: float = 0.02  # both hands' chiralities exchanged (per image with two hands)
    vision_face_yaw_deg: float = 80.0  # a face turned further from the phone is not found ...
    vision_face_pitch_deg: float = 60.0  # ... nor one pitched further
    vision_face_noise_deg: float = 4.7  # per-angle sd of roll, yaw and pitch for a large face ...
    vision_face_resolution_px: float = 64.0  # ... growing for faces smaller than this
    vision_face_box_noise: float = 0.05  # sd of the face box's centre and size, relative to its side
    vision_face_half_px: float = 24.0  # a face box this many pixels wide is missed half the time
    vision_face_miss: float = 0.02  # misses of a face whatever its size
    vision_garbage_prob: float = 0.01  # an image with one garbage observation

    def check(self) -> None:
        POS, NONNEG, UNIT, PIXELS = (("gt", 0.0), None), (0.0, None), (0.0, 1.0), (0.0, 500.0)
        check_ranges(
            "simulate",
            self,
            {
                "bias_deg": NONNEG,
                "bias_hz": POS,
                "jitter_deg": NONNEG,
                "jitter_distal": NONNEG,
                "root_jitter_m": NONNEG,
                "jitter_frames": NONNEG,
                "depth_cos": UNIT,
                "depth_prob": UNIT,
                "occlusion_prob": UNIT,
                "occlusion_deg": (0.0, 180.0),
                "occlusion_frames": (1, None),
                "heading_flip_rate": NONNEG,
                "heading_flip_frames": (1, None),
                "body_jump_rate": NONNEG,
                "body_jump_deg": (0.0, 180.0),
                "body_jump_frames": (1, None),
                "root_drift_m": NONNEG,
                "root_jump_rate": NONNEG,
                "root_jump_m": NONNEG,
                "root_jump_frames": (1, None),
                "lost_rate": NONNEG,
                "lost_frames": (1, None),
                "lag_speed": POS,
                "lag_frames": (0, None),
                "camera_distance": (("gt", 0.5), None),
                "camera_height": (0.0, 3.0),
                "camera_azimuth_deg": (-360.0, 360.0),
                "time_jitter_s": (0.0, 0.01),
                "handheld_arc_deg": (0.0, 180.0),
                "handheld_distance_m": NONNEG,
                "handheld_sway_m": (0.0, 0.5),
                "vision_hz": (5.0, 60.0),
                "vision_busy_sd": UNIT,
                "vision_hand_noise": UNIT,
                "vision_hand_resolution_px": PIXELS,
                "vision_hand_half_px": PIXELS,
                "vision_hand_miss": UNIT,
                "vision_chirality_error": UNIT,
                "vision_swap_prob": UNIT,
                "vision_face_yaw_deg": (0.0, 180.0),
                "vision_face_pitch_deg": (0.0, 90.0),
                "vision_face_noise_deg": (0.0, 45.0),
                "vision_face_resolution_px": PIXELS,
                "vision_face_box_noise": UNIT,
                "vision_face_half_px": PIXELS,
                "vision_face_miss": UNIT,
                "vision_garbage_prob": UNIT,
            },
        )

    def scaled(self, strength: float) -> "SimParams":
        """All of ARKit's failure strengths and rates times ``strength`` (the camera and the
        Vision observation model unchanged)."""
        if not (isinstance(strength, (int, float)) and strength >= 0):
            raise ArmocapError(f"--strength must be zero or more, not {strength}")
        d = asdict(self)
        for k in (
            "bias_deg",
            "jitter_deg",
            "root_jitter_m",
            "depth_prob",
            "occlusion_prob",
            "heading_flip_rate",
            "body_jump_rate",
            "root_drift_m",
            "root_jump_rate",
            "lost_rate",
        ):
            d[k] = d[k] * strength
        d["depth_prob"] = min(d["depth_prob"], 1.0)
        d["occlusion_prob"] = min(d["occlusion_prob"], 1.0)
        return SimParams(**d)


def only(kind: str) -> SimParams:
    """The parameters of a capture with failure ``kind`` (a FAILURES key) alone, at its
    default strength; ``"none"`` for the flawless capture."""
    if kind != "none" and kind not in FAILURES:
        raise ArmocapError(f"unknown failure {kind!r}: one of none, {', '.join(FAILURES)}")
    defaults = asdict(SimParams())
    return SimParams(**{**FLAWLESS, **{k: defaults[k] for k in FAILURES.get(kind, ())}})


@dataclass
class Labels:
    """What the simulator did: ``masks[kind]`` is an (F, J) bool array over the
    capture's frames and joints (joint order of the take); the observation model's
    kinds (observe.VISION_KINDS) are on the frames carrying an analysed image's
    results. ``vision`` is the analysis's per-frame record (observe.observe):
    ``image_frame`` (F,) int, ``delay_s`` (F,) seconds, ``hand_slot`` (F, 2) int;
    empty when the capture has no observations."""

    joints: list[str]
    masks: dict[str, np.ndarray]
    params: dict = field(default_factory=dict)
    seed: int = 0
    vision: dict[str, np.ndarray] = field(default_factory=dict)

    def glitch_frames(self) -> np.ndarray:
        """(F,) frames touched by any glitch (GLITCH_KINDS)."""
        return np.any([self.masks[k].any(axis=1) for k in GLITCH_KINDS], axis=0)

    def to_json(self) -> dict:
        """Runs of frames per kind and joint: {"kind": [[joint, first, last], ...]}."""
        out: dict = {
            "format": "armocap.labels",
            "version": 1,
            "seed": self.seed,
            "params": self.params,
            "frames": int(next(iter(self.masks.values())).shape[0]),
            "joints": self.joints,
            "events": {},
        }
        for kind, mask in self.masks.items():
            events = []
            for j in np.flatnonzero(mask.any(axis=0)):
                events += [[self.joints[j], a, b - 1] for a, b in true_runs(mask[:, j])]
            out["events"][kind] = events
        if self.vision:
            # one row per frame carrying results: [frame, image frame, delay s, left slot, right slot]
            v = self.vision
            rows = np.flatnonzero(v["image_frame"] >= 0)
            out["vision"] = [
                [int(k), int(v["image_frame"][k]), round(float(v["delay_s"][k]), 6), *map(int, v["hand_slot"][k])]
                for k in rows
            ]
        return out

    @classmethod
    def from_json(cls, doc: dict) -> "Labels":
        n, joints = doc["frames"], doc["joints"]
        masks = {}
        for kind, events in doc["events"].items():
            m = np.zeros((n, len(joints)), bool)
            for name, a, b in events:
                m[a : b + 1, joints.index(name)] = True
            masks[kind] = m
        vision: dict[str, np.ndarray] = {}
        if "vision" in doc:
            vision = {
                "image_frame": np.full(n, -1, np.int64),
                "delay_s": np.full(n, np.nan),
                "hand_slot": np.full((n, 2), -1, np.int64),
            }
            for k, image, delay, left, right in doc["vision"]:
                vision["image_frame"][k], vision["delay_s"][k] = image, delay
                vision["hand_slot"][k] = (left, right)
        return cls(joints, masks, doc.get("params", {}), doc.get("seed", 0), vision)


def simulate(truth: Take, params: SimParams | None = None, seed: int = 0) -> tuple[Take, Labels]:
    """An ARKit-like capture of ``truth`` (a take on ARKit's skeleton) and its labels.

    The capture keeps the truth's skeleton, neutral pose and frame times (jittered by
    ``time_jitter_s``), in ARKit's world frame: the origin at the phone, which
    looks along -Z. Deterministic for a given seed.
    """
    p = params or SimParams()
    p.check()
    rng = np.random.default_rng(seed)
    motion = take_to_motion(truth, ConvertOptions.as_captured())
    if motion.n_frames != truth.n_frames:
        raise ValueError("simulate needs a truth take on a constant frame grid")
    names, parents = motion.skeleton.names, motion.skeleton.parents
    j_of = {n: k for k, n in enumerate(names)}
    fps = motion.fps
    n_frames, n_joints = motion.n_frames, len(names)
    q = motion.rotations.copy()
    root = motion.translations[:, 0].copy()
    masks = {k: np.zeros((n_frames, n_joints), bool) for k in ALL_KINDS}
    solved = np.array([j_of[n] for n in arkit.SOLVED_JOINTS if n in j_of and n != "root"])

    world_q, pos = forward_kinematics(parents, q, motion.translations)
    cam = _camera(p, root, world_q[:, 0])  # (3,) on a tripod ...
    if p.handheld:
        cam = _handheld(p, cam, root, fps, rng)  # ... (F, 3) in the hand
    speed = quat_step_angles(q) * fps  # rad/s, from the frame before

    # lag of fast motions (first, on the truth: later glitches are
    # not smeared by it): a fast joint shows the
    # rotation of k frames before
    for j in solved:
        for a, b in true_runs(speed[:, j] > p.lag_speed):
            k = int(rng.integers(*p.lag_frames, endpoint=True))
            rows = np.arange(a, min(n_frames, b + k))
            q[rows, j] = q[np.maximum(rows - k, 0), j]
            masks["lag"][rows, j] = True

    # --- geometry-driven failures, decided on the truth's pose ---------------------
    # depth ambiguity: a bone along the camera's ray comes out reflected in depth,
    # d' = d - 2 (d . v) v; parents first, each aimed at the reflection of its true
    # direction (a whole arm along the ray has both bones reflected)
    true_pos = pos
    for name in arkit.LIMB_JOINTS:
        j = j_of[name]
        tip = j_of[_child(names, parents, name)]
        d = true_pos[:, tip] - true_pos[:, j]
        d /= np.linalg.norm(d, axis=-1, keepdims=True)
        ray = true_pos[:, j] - cam
        ray /= np.linalg.norm(ray, axis=-1, keepdims=True)
        along = np.sum(d * ray, axis=-1)
        runs = [(a, b) for a, b in true_runs(np.abs(along) > p.depth_cos) if b - a >= 3 and rng.random() < p.depth_prob]
        if not runs:
            continue
        now_q, now_pos = forward_kinematics(parents, q, motion.translations)
        for a, b in runs:
            mirrored = d[a:b] - 2 * along[a:b, None] * ray[a:b]
            current = now_pos[a:b, tip] - now_pos[a:b, j]
            current /= np.linalg.norm(current, axis=-1, keepdims=True)
            _rotate_world(q, now_q, parents, j, slice(a, b), quat_between(current, mirrored))
            masks["depth"][a:b, j] = True
    world_q, pos = forward_kinematics(parents, q, motion.translations)
    hidden = occluded(pos, cam, j_of)
    # the joint whose rotation carries an occluded limb's wrong pose, and the tip that hides
    for name, tip_name in arkit.LIMB_TIPS.items():
        j = j_of[name]
        for a, b in true_runs(hidden[:, j_of[tip_name]]):
            if b - a >= 3 and rng.random() < p.occlusion_prob:
                n = int(rng.integers(*p.occlusion_frames, endpoint=True))
                s = int(rng.integers(a, max(a + 1, b - n + 1)))
                e = min(n_frames, s + n)
                angle = np.radians(rng.uniform(*p.occlusion_deg))
                delta = quat_from_rotvec(unit(rng.normal(size=3)) * angle)
                _rotate_world(q, world_q, parents, j, slice(s, e), delta[None])
                masks["occlusion"][s:e, j] = True
    # root drift backwards while the hips drop or the torso bends
    hip_h = pos[:, 0, 1]
    drop = np.clip(np.percentile(hip_h, 90) - hip_h, 0, None)
    torso = pos[:, j_of["neck_1_joint"]] - pos[:, j_of["hips_joint"]]
    tilt = np.arccos(np.clip(torso[:, 1] / np.linalg.norm(torso, axis=-1), -1, 1))
    bend = tilt - np.percentile(tilt, 10)  # relative to the performer's upright posture
    facing = quat_apply(world_q[:, 0], [0.0, 0.0, 1.0]) * np.array([1.0, 0.0, 1.0])
    facing /= np.linalg.norm(facing, axis=-1, keepdims=True) + 1e-12
    drift = p.root_drift_m * (drop + np.clip(bend - 0.35, 0, None))
    root -= facing * drift[:, None]
    masks["root_drift"][drift > 0.02, 0] = True

    # --- ARKit's systematic and random errors --------------------------------------
    if p.freeze:
        frozen = np.array([j_of[n] for n in FROZEN if n in j_of])
        q[:, frozen] = [0.0, 0.0, 0.0, 1.0]
        masks["frozen"][:, frozen] = True
    depth = np.zeros(n_joints)
    for j in range(1, n_joints):
        depth[j] = depth[parents[j]] + 1
    bias = _slow_noise(rng, n_frames, len(solved), fps, p.bias_hz) * np.radians(p.bias_deg)
    bias += rng.normal(0, np.radians(p.bias_deg) * 0.5, (1, len(solved), 3))
    # the spine and neck bend as one: their joints share one error, split between them
    for chain in ("spine_", "neck_"):
        cols = [i for i, j in enumerate(solved) if names[j].startswith(chain)]
        if cols:
            bias[:, cols] = bias[:, cols[:1]] / len(cols)
    jit_scale = np.radians(p.jitter_deg) * (1 + p.jitter_distal * np.clip(depth[solved] - 2, 0, None))
    jitter = _colored_noise(rng, n_frames, len(solved), p.jitter_frames) * jit_scale[None, :, None]
    for chain in ("spine_", "neck_"):  # as for the bias: one noise, split along the chain
        cols = [i for i, j in enumerate(solved) if names[j].startswith(chain)]
        if cols:
            jitter[:, cols] = jitter[:, cols[:1]] / np.sqrt(len(cols))
    q[:, solved] = quat_multiply(q[:, solved], quat_from_rotvec(bias + jitter))
    root += _colored_noise(rng, n_frames, 1, p.jitter_frames)[:, 0] * p.root_jitter_m

    # --- whole-body events ----------------------------------------------------------
    for s, e in _events(rng, n_frames, fps, p.heading_flip_rate, p.heading_flip_frames):
        yaw = np.radians(90.0) * rng.choice([-1.0, 1.0])
        q[s:e, 0] = quat_multiply(quat_from_rotvec(np.array([0.0, yaw, 0.0]))[None], q[s:e, 0])
        masks["heading_flip"][s:e, 0] = True
    for s, e in _events(rng, n_frames, fps, p.body_jump_rate, p.body_jump_frames):
        angle = np.radians(rng.uniform(*p.body_jump_deg)) * rng.choice([-1.0, 1.0])
        axis = unit(np.array([rng.normal(0, 0.3), 1.0, rng.normal(0, 0.3)]))
        q[s:e, 0] = quat_multiply(quat_from_rotvec(axis * angle)[None], q[s:e, 0])
        masks["body_jump"][s:e, 0] = True
    for s, e in _events(rng, n_frames, fps, p.root_jump_rate, p.root_jump_frames):
        offset = unit(np.array([rng.normal(), 0.2 * rng.normal(), rng.normal()])) * rng.uniform(*p.root_jump_m)
        root[s:e] += offset
        masks["root_jump"][s:e, 0] = True

    capture = take_from_rotations(names, parents, truth.neutral_local, q, root, truth.times.copy(), truth.fps)
    # ARKit's world: the phone at the origin, looking along -Z at the session's start
    cams = np.broadcast_to(cam, (n_frames, 3))
    to_phone = _phone_frame(cams[0], pos[0, 0])
    capture.anchors = to_phone[None] @ capture.anchors
    capture.camera = to_phone[None] @ _camera_poses(cams, true_pos[:, 0])  # ARFrame.camera.transform
    tracked = np.ones(n_frames, bool)
    for s, e in _events(rng, n_frames, fps, p.lost_rate, p.lost_frames):
        tracked[s:e] = False
        masks["lost"][s:e, :] = True
        if rng.random() < 0.5:  # ARKit keeps stale data ...
            capture.anchors[s:e] = capture.anchors[max(s - 1, 0)]
            capture.transforms[s:e] = capture.transforms[max(s - 1, 0)]
        else:  # ... or sends garbage
            capture.anchors[s:e, :3, 3] += rng.normal(0, 0.5, (e - s, 3))
    capture.tracked = tracked
    capture.tracking_state = ["normal"] * n_frames
    capture.times = truth.times + rng.uniform(-p.time_jitter_s, p.time_jitter_s, n_frames)
    capture.times[0] = truth.times[0]
    capture.times = np.maximum.accumulate(capture.times + np.arange(n_frames) * 1e-9)
    capture.source = {"app": "armocap simulate", "seed": seed, "truth": truth.source}
    labels = Labels(names, masks, _jsonable(asdict(p)), seed)
    _observe(capture, truth, to_phone, p, seed, labels)
    return capture, labels


def _observe(capture: Take, truth: Take, to_phone: np.ndarray, p: SimParams, seed: int, labels: Labels) -> None:
    """The phone's camera as a recorder writes it (held upright when ``portrait``, the
    intrinsics of observe.INTRINSICS) and, unless ``vision`` is off, Vision-like
    observations of the truth through it (``capture.vision``; their masks and record go
    into ``labels``). Only the camera and the observations change: not the body."""
    from .observe import INTRINSICS, PORTRAIT_ROLL, observe

    camera = capture.camera
    assert camera is not None  # simulate always places the phone
    if p.portrait:
        camera = capture.camera = camera @ PORTRAIT_ROLL
    capture.intrinsics = np.tile(INTRINSICS, (capture.n_frames, 1, 1))
    if not p.vision:
        return
    if truth.names != labels.joints:
        raise ValueError("simulate: the truth's joints are not in the capture's order")
    world = truth.anchors[:, None] @ truth.model_transforms()  # (F, J, 4, 4): one copy of the take's size
    np.matmul(to_phone, world, out=world)
    obs, masks, record = observe(world, truth.neutral_model(), truth.names, camera, capture.times, truth.fps, p, seed)
    capture.vision = obs
    labels.masks.update(masks)
    labels.vision = record


def _camera(p: SimParams, root: np.ndarray, root_q: np.ndarray) -> np.ndarray:
    """(3,) camera position: ``distance`` from the performer's mean position, in the
    direction of their first facing turned by the azimuth, at ``height``."""
    fwd = quat_apply(root_q[0], [0.0, 0.0, 1.0]) * np.array([1.0, 0.0, 1.0])
    fwd /= np.linalg.norm(fwd)
    az = np.radians(p.camera_azimuth_deg)
    c, s = np.cos(az), np.sin(az)
    direction = np.array([c * fwd[0] + s * fwd[2], 0.0, -s * fwd[0] + c * fwd[2]])
    centre = root.mean(axis=0) * [1, 0, 1]
    floor = 0.0
    return centre + direction * p.camera_distance + [0.0, floor + p.camera_height, 0.0]


def _handheld(p: SimParams, start: np.ndarray, root: np.ndarray, fps: float, rng) -> np.ndarray:
    """(F, 3) a hand-held phone's path from ``start``: it wanders round the performer's
    mean position (slow random arcs of up to ``handheld_arc_deg``), nearer and farther,
    with the walk's bob (about 1.8 Hz) and the hand's sway and tremor."""
    n = len(root)
    t = np.arange(n) / fps
    centre = root.mean(axis=0) * [1, 0, 1]
    rel = (start - centre) * [1, 0, 1]
    base_az, base_r = np.arctan2(rel[0], rel[2]), np.linalg.norm(rel)

    def wander(scale: float, hz: float) -> np.ndarray:  # smooth, zero at the start
        phases = rng.uniform(0, 2 * np.pi, 3)
        freqs = hz * np.array([1.0, 1.7, 2.9])
        w = sum(np.sin(2 * np.pi * f * t + ph) - np.sin(ph) for f, ph in zip(freqs, phases)) / 3.0
        return scale * w

    az = base_az + np.radians(p.handheld_arc_deg) * wander(1.0, 0.05)
    r = np.maximum(base_r + wander(p.handheld_distance_m, 0.08), 1.2)
    path = centre + np.stack([np.sin(az) * r, np.zeros(n), np.cos(az) * r], axis=1)
    path[:, 1] = start[1] + p.handheld_sway_m * (np.sin(2 * np.pi * 1.8 * t) + wander(1.0, 0.3))
    path[:, [0, 2]] += wander(p.handheld_sway_m, 0.5)[:, None] * [1.0, -1.0]
    path += rng.normal(0, 0.002, path.shape)  # tremor
    return path - (path[0] - start)


def _camera_poses(cams: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """(F, 4, 4) camera-to-world transforms at ``cams`` (F, 3) looking at ``targets``
    (F, 3) along their -Z, +Y up (ARKit's camera convention)."""
    back = cams - targets
    back /= np.linalg.norm(back, axis=-1, keepdims=True)  # +Z points away from what it looks at
    right = np.cross([0.0, 1.0, 0.0], back)
    right /= np.linalg.norm(right, axis=-1, keepdims=True)
    up = np.cross(back, right)
    m = np.tile(np.eye(4), (len(cams), 1, 1))
    m[:, :3, 0], m[:, :3, 1], m[:, :3, 2], m[:, :3, 3] = right, up, back, cams
    return m


def _phone_frame(cam: np.ndarray, target: np.ndarray) -> np.ndarray:
    """(4, 4) world -> ARKit world whose origin is the camera, looking along -Z."""
    look = (target - cam) * [1, 0, 1]
    look /= np.linalg.norm(look)
    yaw = np.arctan2(-look[0], -look[2])  # the yaw that turns -Z onto look
    c, s = np.cos(yaw), np.sin(yaw)
    r = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])  # rotation about Y by yaw
    m = np.eye(4)
    m[:3, :3] = r.T
    m[:3, 3] = -r.T @ cam
    return m


def occluded(pos: np.ndarray, cam: np.ndarray, j_of: dict) -> np.ndarray:
    """(F, J) True where a joint is behind the torso as seen from the camera: farther
    than the torso and within its silhouette (a 0.2 m wide band along hips-neck)."""
    hips, neck = pos[:, j_of["hips_joint"]], pos[:, j_of["neck_1_joint"]]
    mid = 0.5 * (hips + neck)
    cam = np.broadcast_to(cam, mid.shape)[:, None]  # (F, 1, 3): a tripod's or a hand's
    to_mid = mid - cam[:, 0]
    dist_mid = np.linalg.norm(to_mid, axis=-1)
    ray = to_mid / dist_mid[:, None]
    rel = pos - cam
    depth = np.sum(rel * ray[:, None], axis=-1)
    # the joint's projection onto the torso's plane, relative to the torso's axis
    scale = dist_mid[:, None] / np.maximum(depth, 1e-6)
    proj = cam + rel * scale[..., None]
    axis = neck - hips
    axis_len = np.linalg.norm(axis, axis=-1, keepdims=True)
    axis_u = axis / axis_len
    off = proj - hips[:, None]
    t = np.sum(off * axis_u[:, None], axis=-1)
    lateral = np.linalg.norm(off - t[..., None] * axis_u[:, None], axis=-1)
    return (depth > dist_mid[:, None] + 0.05) & (lateral < 0.2) & (t > -0.1) & (t < axis_len + 0.1)


def _rotate_world(q, world_q, parents, j, rows, delta) -> None:
    """Turn joint j (and so its subtree) by world rotation ``delta`` (n, 4) on ``rows``:
    Q_j' = G_p^-1 delta G_p Q_j."""
    gp = world_q[rows, parents[j]]
    q[rows, j] = turn_in_world(q[rows, j], delta, gp)


def _events(rng, n_frames: int, fps: float, rate_per_min: float, frames: tuple[int, int]):
    """Poisson-timed events: half-open (start, end) frame ranges."""
    count = rng.poisson(rate_per_min * n_frames / fps / 60.0) if rate_per_min > 0 else 0
    out = []
    for _ in range(count):
        n = int(rng.integers(frames[0], frames[1], endpoint=True))
        s = int(rng.integers(0, max(1, n_frames - n)))
        out.append((s, min(n_frames, s + n)))
    return out


def _slow_noise(rng, n_frames: int, n: int, fps: float, hz: float) -> np.ndarray:
    """(F, n, 3) zero-mean noise of unit sd varying at about ``hz``."""
    from scipy.ndimage import gaussian_filter1d

    sigma = max(1.0, fps / (2 * np.pi * max(hz, 1e-3)))
    x = gaussian_filter1d(rng.normal(size=(n_frames, n, 3)), sigma, axis=0, mode="reflect")
    return x / (x.std() + 1e-12)


def _colored_noise(rng, n_frames: int, n: int, frames: float) -> np.ndarray:
    """(F, n, 3) noise of unit sd, correlated over about ``frames`` frames."""
    from scipy.ndimage import gaussian_filter1d

    x = rng.normal(size=(n_frames, n, 3))
    if frames > 0:
        x = gaussian_filter1d(x, frames, axis=0, mode="reflect")
    return x / (x.std() + 1e-12)


def _child(names, parents, name) -> str:
    j = names.index(name)
    return names[int(np.flatnonzero(parents == j)[0])]


def _jsonable(d: dict) -> dict:
    return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}
