"""The head and neck from the face's angles (Vision's roll, yaw and pitch).

The face seen in an analysed image gives the head's rotation in the world:

    R_head,world = R_camera(analysed image) @ face_rotation(angles, orientation) @ FACE_TO_HEAD

``face_rotation`` (armocap.vision, the one home of the angle convention) is the face's
rotation in ARKit's camera frame, whose own axes are +X the performer's left, +Y up and
+Z out of the face; the motion's world-aligned rest frames put the neutral head the same
way (+X left, +Y up, facing +Z), so a frontal face at rest is the neutral head and the
calibration FACE_TO_HEAD is the identity (the rest pose is the calibration).

The faces are a track of the head in the WORLD: offline each frame between two images
(at most evidence.BRIDGE_S apart) takes the track fitted at the frame's own time, each
image counting at its own timestamp (which lags the frame carrying it); live an
alpha-beta filter carries the newest faces forward (``LiveHead``). Interpolating the
chain's LOCAL rotations instead would carry ARKit's frame-to-frame torso jitter into
the head between images: 7-12 degrees (median) of the head's error with exact faces,
where the world track leaves 0.3-2.

On each frame the tracked rotation is made relative to the chain's parent
(``spine_7_joint``, the motion's on that frame), clamped to human limits
(yaw, pitch, roll of the head relative to the torso, HEAD_LIMITS_DEG) and shared over
ARKit's neck joints: ARKit moves ``neck_1..4`` a little but never the head's own turn, so
the residual between the captured chain and the wanted one is split over the five
joints by NECK_WEIGHTS (the captured neck motion is kept, the residual added on top).

An observation is rejected (no head update) when there is no face, its confidence is
below MIN_FACE_CONFIDENCE, its implied gaze points away from the camera (a face cannot
be seen from behind), or it needs the head turned beyond the limits by more than
REJECT_BEYOND_DEG (a face that is not this performer's, or a body ARKit has turned
front-to-back). Missing evidence holds, then fades (``evidence.spread``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..frame_kernels import (
    quat_from_matrix_rows,
    quat_from_rotvec_rows,
    quat_inverse_rows,
    quat_multiply_rows,
    quat_to_rotvec_rows,
)
from ..motion import Motion
from ..take import Take
from ..vision import VisionObservations, face_rotation
from .evidence import BRIDGE_S, SOURCE_ARKIT, HoldFade, clamp_yxz, grid_index, image_cameras, spread

# The chain the head's rotation is shared over (parents first) and the joint above it.
NECK_CHAIN = ("neck_1_joint", "neck_2_joint", "neck_3_joint", "neck_4_joint", "head_joint")
CHAIN_PARENT = "spine_7_joint"
# The share of the residual each joint of NECK_CHAIN takes (summing to 1): the head's
# own joint (the atlanto-occipital and atlanto-axial joints, about half of the
# cervical spine's axial turn and much of its nod) the largest, the neck the rest.
NECK_WEIGHTS = (0.1, 0.1, 0.15, 0.15, 0.5)
# The head relative to the torso (spine_7), degrees, as intrinsic YXZ angles about the
# torso's axes: yaw about +Y (turning left positive), pitch about +X (looking down,
# flexion, positive), roll about +Z (tilting toward the right shoulder positive).
HEAD_LIMITS_DEG = {"yaw": (-80.0, 80.0), "pitch": (-60.0, 70.0), "roll": (-45.0, 45.0)}
_LIMITS_RAD = np.radians([HEAD_LIMITS_DEG["yaw"], HEAD_LIMITS_DEG["pitch"], HEAD_LIMITS_DEG["roll"]])
# An observation needing the head further than this beyond a limit is not evidence.
REJECT_BEYOND_DEG = 30.0
MIN_FACE_CONFIDENCE = 0.1
# The implied gaze must point at most this far from the direction to the camera.
MAX_GAZE_FROM_CAMERA_DEG = 90.0
# Offline, the head follows the faces' track in the world (``track_rotations``): a
# local fit of a steady turn to the faces within 3 sd of each frame, Gaussian-weighted
# with this sd in time (zero phase; no lag on a steady turn): Vision's face angles
# jitter by several degrees an image (docs/accuracy-lab.md). Measured on the lab's
# bench (bench/extremities.py, 18 clips, 8 s): sd 0.05 / 0.07 / 0.1 / 0.14 s gave head
# medians 6.6 / 5.9 / 5.3 / 4.9 deg (tripod, default observation model) against 0.4 /
# 0.6 / 1.0 / 1.4 with exact faces; a quadratic fit (TRACK_DEGREE 2) lies on the same
# curve (sd 0.2 s: 5.2 / 1.1).
HEAD_SMOOTH_S = 0.1
TRACK_DEGREE = 1
# Live (causal), an alpha-beta filter on the face's world rotation: each face corrects
# the predicted rotation by LIVE_ALPHA of the difference and the rate by LIVE_BETA of it
# (per the time since the last face): a steady turn is followed without lag, the faces'
# jitter (several degrees an image, docs/accuracy-lab.md) is cut down. Each frame shows
# the filtered face carried forward by its rate for at most LIVE_EXTRAPOLATE_S (Vision's
# results land one analysis cycle, about 1/15 s, after their image). Measured on the
# lab's bench (bench/extremities.py, 18 clips, 8 s, live head median tripod / hand-held):
# alpha 0.3, beta 0.03: 8.1 / 8.9 carried 0.067 s, 7.9 / 8.7 not carried; alpha 0.4,
# beta 0.01, not carried: 7.75 / 8.3 (0.35: 7.75 / 8.4; 0.5: 8.0 / 8.5; 0.2: 8.7 / 9.2):
# with these faces the rate's noise costs more than the delay it would make up (7.9 /
# 7.9 since a hold keeps the face's own torso, LiveHead._keep; 0.35 or 0.45, beta 0.02
# or carried 0.033 s: within 0.06 of it). A
# Kalman filter weighing each face by its box's size (the observation model's noise
# law) did worse (8.8 / 9.6 at its best).
LIVE_ALPHA = 0.4
LIVE_BETA = 0.01
LIVE_EXTRAPOLATE_S = 0.0
# The face's axes -> the head's rest frame (see the module's docstring).
FACE_TO_HEAD = np.eye(3)


@dataclass
class HeadRows:
    """The head solved on N observations: ``q`` (N, 5, 4) local rotations of
    NECK_CHAIN, ``ok`` (N,) the solution stands, ``clamped`` (N,) a limit was applied,
    ``rejected`` (N,) a face was there but was not evidence, ``world`` (N, 4) the
    head's world rotation each face gives (``observed_rows``)."""

    q: np.ndarray
    ok: np.ndarray
    clamped: np.ndarray
    rejected: np.ndarray
    world: np.ndarray


def head_world(angles: np.ndarray, orientation: np.ndarray, camera: np.ndarray) -> np.ndarray:
    """(N, 3, 3) the head's world rotation (world-aligned rest frames: the identity is
    the neutral head) from (N, 3) face angles (roll, yaw, pitch radians), (N,) EXIF
    orientations and (N, 4, 4) world-from-camera poses of the analysed images."""
    return np.asarray(camera, float)[:, :3, :3] @ face_rotation(angles, orientation) @ FACE_TO_HEAD


def share_over_chain(chain_q: np.ndarray, wanted: np.ndarray, weights=NECK_WEIGHTS) -> np.ndarray:
    """Local rotations of a chain whose product is ``wanted``.

    Args:
        chain_q: (N, K, 4) the captured local rotations of the chain (parents first).
        wanted: (N, 4) the chain's wanted total rotation, in the chain parent's frame.
        weights: (K,) the share of the residual each joint takes (sum 1).

    Returns:
        (N, K, 4): the residual D = wanted @ inverse(captured total), expressed in the
        parent's frame, split along its one axis into K turns (which commute), joint k
        taking ``weights[k]`` of it, conjugated into its own parent's frame: the
        product of the result is exactly ``wanted``. (One compiled loop,
        frame_kernels._share_rows: the live path solves a row every frame.)
    """
    from ..frame_kernels import _share_rows

    q = np.ascontiguousarray(chain_q, dtype=np.float64)
    w = np.ascontiguousarray(wanted, dtype=np.float64).reshape(-1, 4)
    return _share_rows(q, w, np.asarray(weights, dtype=np.float64), np.empty_like(q))


def observed_rows(
    parent_world: np.ndarray,
    head_pos: np.ndarray,
    camera: np.ndarray,
    angles: np.ndarray,
    orientation: np.ndarray,
    confidence: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """What each of N face observations says of the head, in the world.

    Args:
        parent_world: (N, 4) spine_7's world rotation at each image's time.
        head_pos: (N, 3) the head joint's world position then, metres.
        camera: (N, 4, 4) world from camera of the analysed image (ARKit's world).
        angles: (N, 3) roll, yaw, pitch radians (NaN: no face).
        orientation: (N,) EXIF orientation given to Vision.
        confidence: (N,) the face's confidence.

    Returns:
        (N, 4) the head's world rotation (world-aligned rest frames; the identity where
        there is no usable face), (N,) ``good`` (evidence: a face, facing the camera,
        within REJECT_BEYOND_DEG of the limits relative to ``parent_world``), (N,)
        ``clamped`` (good, and beyond a limit) and (N,) ``rejected`` (a face that is not
        evidence).
    """
    n = len(angles)
    angles = np.asarray(angles, float)
    conf = np.asarray(confidence)
    with np.errstate(invalid="ignore"):  # (garbage a reader missed is refused, not solved)
        have = (np.abs(angles) <= np.pi).all(axis=-1) & (conf >= MIN_FACE_CONFIDENCE) & (conf <= 1.0)
    have &= np.isfinite(camera).all(axis=(-1, -2)) & np.isfinite(parent_world).all(axis=-1)
    world_q = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
    good = np.zeros(n, bool)
    clamped = np.zeros(n, bool)
    rows = np.flatnonzero(have)
    if len(rows):
        world = head_world(angles[rows], np.asarray(orientation)[rows], camera[rows])
        gaze = world[:, :, 2]
        to_cam = camera[rows, :3, 3] - head_pos[rows]
        to_cam /= np.maximum(np.linalg.norm(to_cam, axis=-1, keepdims=True), 1e-9)
        facing = np.sum(gaze * to_cam, axis=-1) > np.cos(np.radians(MAX_GAZE_FROM_CAMERA_DEG))
        world_q[rows] = quat_from_matrix_rows(world)
        relative = quat_multiply_rows(quat_inverse_rows(parent_world[rows]), world_q[rows])
        _, beyond = clamp_yxz(relative, _LIMITS_RAD)
        good[rows] = facing & (beyond <= np.radians(REJECT_BEYOND_DEG))
        clamped[rows] = good[rows] & (beyond > 0)
    return world_q, good, clamped, have & ~good


def chain_from_world(
    parent_world: np.ndarray, chain_q: np.ndarray, world_q: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(N, 5, 4) NECK_CHAIN's local rotations putting the head at ``world_q`` (N, 4)
    (world rotations) under spine_7 at ``parent_world`` (N, 4): the head relative to
    spine_7, clamped to HEAD_LIMITS_DEG, shared over the captured chain ``chain_q``
    (N, 5, 4) by ``share_over_chain``; and (N,) ``sound``: the clamp took at most
    REJECT_BEYOND_DEG off (further, the torso there is not the one the face's head sits
    on - ARKit's heading flips and body jumps - and the frame is no solution)."""
    relative = quat_multiply_rows(quat_inverse_rows(parent_world), world_q)
    wanted, beyond = clamp_yxz(relative, _LIMITS_RAD)
    return share_over_chain(np.asarray(chain_q, float), wanted), beyond <= np.radians(REJECT_BEYOND_DEG)


def solve_head_rows(
    parent_world: np.ndarray,
    chain_q: np.ndarray,
    head_pos: np.ndarray,
    camera: np.ndarray,
    angles: np.ndarray,
    orientation: np.ndarray,
    confidence: np.ndarray,
) -> HeadRows:
    """The head and neck from N face observations, each on its own (no filter).

    Args:
        parent_world, head_pos, camera, angles, orientation, confidence: see
            ``observed_rows``.
        chain_q: (N, 5, 4) NECK_CHAIN's captured local rotations at each image's time.

    Returns: HeadRows (see there); rows that are not evidence keep ``chain_q``.
    """
    world_q, ok, clamped, rejected = observed_rows(parent_world, head_pos, camera, angles, orientation, confidence)
    q = np.array(chain_q, float)
    if ok.any():
        q[ok], _ = chain_from_world(parent_world[ok], q[ok], world_q[ok])
    return HeadRows(q, ok, clamped, rejected, world_q)


def track_rotations(
    t_obs: np.ndarray,
    q_obs: np.ndarray,
    t_eval: np.ndarray,
    sd_s: float,
    causal: bool = False,
    degree: int | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Rotations observed at some times, fitted at others: a local-linear fit in time.

    Around each evaluation time the observations within 3 sd (``causal``: only those
    at or before it) are weighted by a Gaussian of sd ``sd_s`` seconds and fitted by a
    rotation turning at a constant rate (least squares on their rotation vectors from a
    reference, the nearest observation, refined once). Unlike a weighted mean it does
    not lag a head that turns steadily, and it interpolates between observations and
    extrapolates a little past the last (where the times do not spread enough to fit a
    rate, the weighted mean).

    Args:
        t_obs: (N,) seconds, increasing.
        q_obs: (N, 4) unit quats (x, y, z, w), any signs.
        t_eval: (M,) seconds.
        sd_s: the Gaussian's sd, seconds.
        causal: use only the observations at or before each evaluation time.

    Returns:
        (M, 4) the fitted rotations and (M, 3) their rate (rad/s, a rotation vector
        in the fitted rotation's own frame); where no observation is in reach, the
        nearest one (before it, ``causal``) and a zero rate.

    >>> q = np.array([[0.0, np.sin(a / 2), 0.0, np.cos(a / 2)] for a in (0.0, 0.1, 0.2)])
    >>> out, rate = track_rotations(np.array([0.0, 0.1, 0.2]), q, np.array([0.05, 0.3]), 0.1)
    >>> np.degrees(2 * np.arcsin(out[:, 1])).round(4).tolist(), rate[:, 1].round(4).tolist()
    ([2.8648, 17.1887], [1.0, 1.0])
    """
    degree = TRACK_DEGREE if degree is None else degree
    t_obs = np.asarray(t_obs, float)
    t_eval = np.asarray(t_eval, float)
    q_obs = np.asarray(q_obs, float)
    m = len(t_eval)
    reach = 3.0 * sd_s
    lo = np.searchsorted(t_obs, t_eval - reach, "left")
    hi = np.searchsorted(t_obs, t_eval + (0.0 if causal else reach), "right")
    after = np.clip(np.searchsorted(t_obs, t_eval, "left"), 0, len(t_obs) - 1)
    before = np.clip(after - 1, 0, len(t_obs) - 1)
    if causal:
        nearest = np.where(t_obs[after] <= t_eval, after, before)
    else:
        nearest = np.where(np.abs(t_obs[before] - t_eval) < np.abs(t_obs[after] - t_eval), before, after)
    ref = q_obs[nearest].copy()
    rate = np.zeros((m, 3))
    width = int((hi - lo).max()) if m else 0
    if width < 1:
        return ref, rate
    mul, inv = quat_multiply_rows, quat_inverse_rows
    for _ in range(2):  # the second pass about the first's fit: the rotation vectors stay small
        mom = np.zeros((m, 2 * degree + 1))  # sums of w u^p, u = dt / sd
        rhs = np.zeros((m, degree + 1, 3))  # sums of w u^p v
        ref_inv = inv(ref)
        for k in range(width):
            j = lo + k
            jj = np.minimum(j, len(t_obs) - 1)
            u = (t_obs[jj] - t_eval) / sd_s
            w = np.where(j < hi, np.exp(-0.5 * u * u), 0.0)
            v = quat_to_rotvec_rows(mul(ref_inv, q_obs[jj]))  # (the short way: either sign)
            up = w[:, None] * u[:, None] ** np.arange(2 * degree + 1)
            mom += up
            rhs += up[:, : degree + 1, None] * v[:, None, :]
        # the highest degree the times support (a normal matrix far from singular), down to the mean
        a = np.zeros((m, 3))
        rate = np.zeros((m, 3))
        done = mom[:, 0] <= 0
        for d in range(degree, -1, -1):
            idx = np.arange(d + 1)
            mat = mom[:, idx[:, None] + idx[None, :]] / np.maximum(mom[:, :1, None], 1e-300)
            fit = ~done & ((np.linalg.det(mat) > 1e-3) if d else True)
            if fit.any():
                c = np.linalg.solve(mat[fit], rhs[fit, : d + 1] / mom[fit, :1, None])
                a[fit] = c[:, 0]
                rate[fit] = c[:, 1] / sd_s if d else 0.0
                done |= fit
        ref = mul(ref, quat_from_rotvec_rows(a))
    return ref, rate


def chain_indices(names: list[str]) -> tuple[int, np.ndarray] | None:
    """(spine_7's index, (5,) NECK_CHAIN's indices) in ``names``, or None when the
    skeleton lacks one of them."""
    if CHAIN_PARENT not in names or not all(j in names for j in NECK_CHAIN):
        return None
    return names.index(CHAIN_PARENT), np.array([names.index(j) for j in NECK_CHAIN])


def solve_head(motion: Motion, take: Take, obs: VisionObservations) -> tuple[np.ndarray, dict] | None:
    """Solve the head and neck of ``motion`` in place from the take's face observations.

    Args:
        motion: (F frames) in ARKit's world (``ConvertOptions.as_captured``: the camera's
            pose applies as recorded), made from ``take``.
        take: the take (its times place the observations on the motion's frames, its
            cameras stand in for an observation's own).
        obs: the take's observations (one row per take frame).

    Returns:
        (F,) int8 source codes of the head group (evidence.SOURCE_*) and a report
        (``observed``, ``solved``, ``rejected``, ``clamped`` counts), or None when the
        skeleton has no neck chain. Each observation is solved with the torso at its own
        time (the motion's frame nearest ``obs.time``) and lands on that frame.
    """
    found = chain_indices(motion.skeleton.names)
    if found is None:
        return None
    parent, chain = found
    n = motion.n_frames
    cams = image_cameras(take, obs)
    # the face needs the analysed image's pose only (no intrinsics: its angles are about the image's axes)
    cam_known = np.isfinite(cams.camera).all(axis=(-1, -2))
    rows = np.flatnonzero(obs.present & obs.face_present() & cam_known)
    t0 = float(take.times[0])
    frames = grid_index(obs.time[rows], t0, motion.fps, n)
    order = np.argsort(obs.time[rows], kind="stable")
    rows, frames = rows[order], frames[order]
    world_q, pos = motion.world()
    world, good, clamped, rejected = observed_rows(
        world_q[frames, parent],
        pos[frames, chain[-1]],
        cams.camera[rows],
        obs.face_angles[rows],
        obs.orientation[rows],
        obs.face_confidence[rows],
    )
    t_good, w_good, f_good = obs.time[rows][good], world[good], frames[good]
    # the frames the evidence covers: each good image's own, and every frame between two
    # of them at most BRIDGE_S apart; there the head follows the face's track in the world
    # (not the chain's local rotation: ARKit's torso jitters from frame to frame)
    cover = [f_good]
    for a, b, ta, tb in zip(f_good[:-1], f_good[1:], t_good[:-1], t_good[1:]):
        if tb - ta <= BRIDGE_S and b - a > 1:
            cover.append(np.arange(a + 1, b))
    cover_f = np.unique(np.concatenate(cover)) if len(f_good) else np.zeros(0, np.int64)
    if len(cover_f):
        fitted, _ = track_rotations(t_good, w_good, t0 + cover_f / motion.fps, HEAD_SMOOTH_S)
        solved, sound = chain_from_world(world_q[cover_f, parent], motion.rotations[cover_f][:, chain], fitted)
    else:
        solved, sound = np.zeros((0, len(chain), 4)), np.zeros(0, bool)
    captured = motion.rotations[:, chain]
    # (a frame whose torso the face's head cannot sit on holds the last sound one)
    q, src = spread(cover_f, solved, np.broadcast_to(sound[:, None], (len(cover_f), len(chain))), captured, motion.fps)
    motion.rotations[:, chain] = q
    report = {
        "observed": int(len(rows)),
        "solved": int(good.sum()),
        "rejected": int(rejected.sum()),
        "clamped": int(clamped.sum()),
    }
    return src[:, -1].astype(np.int8) if len(chain) else np.full(n, SOURCE_ARKIT, np.int8), report


class LiveHead:
    """The head and neck a frame at a time, causally (serve's path): each good face
    updates an alpha-beta filter of the head's world rotation and its rate (LIVE_ALPHA,
    LIVE_BETA) at its image's time; every frame while the newest face is at most
    evidence.BRIDGE_S old shows that rotation, carried forward by the rate for at most
    LIVE_EXTRAPOLATE_S, made relative to this frame's spine_7, clamped and shared over
    the chain (``chain_from_world``); after that the last solution is held, then fades
    (``evidence.HoldFade``). fps: the stream's nominal rate."""

    def __init__(self, fps: float):
        self.hold = HoldFade(len(NECK_CHAIN), fps)
        self.track: tuple[float, np.ndarray, np.ndarray] | None = None  # (image time s, quat, rate rad/s)
        self.kept = np.tile([0.0, 0.0, 0.0, 1.0], (len(NECK_CHAIN), 1))  # see _keep

    def add(self, t_obs, parent_q, chain_q, head_pos, camera, angles, orientation: int, confidence: float) -> bool:
        """A face seen at ``t_obs`` seconds: ``parent_q`` (4,) spine_7's world rotation,
        ``chain_q`` (5, 4) the captured chain and ``head_pos`` (3,) the head's position
        then (metres), ``camera`` (4, 4) the
        image's world from camera, ``angles`` (3,) roll, yaw, pitch radians. Returns
        whether it was evidence (see ``observed_rows``)."""
        world, good, _, _ = observed_rows(
            np.asarray(parent_q, float)[None],
            np.asarray(head_pos, float)[None],
            np.asarray(camera, float)[None],
            np.asarray(angles, float)[None],
            np.array([orientation]),
            np.array([confidence]),
        )
        if not good[0] or (self.track is not None and t_obs <= self.track[0]):
            return False  # (an image older than the newest one: the track only moves forward)
        z = world[0]
        if self.track is None or t_obs - self.track[0] > BRIDGE_S:
            self.track = (float(t_obs), z, np.zeros(3))  # a new track starts still, at the face
            self._keep(parent_q, chain_q)
            return True
        t_prev, q, rate = self.track
        dt = t_obs - t_prev
        # alpha-beta: predict with the rate, correct by a share of the innovation
        pred = quat_multiply_rows(q[None], quat_from_rotvec_rows(rate[None] * dt))
        innov = quat_to_rotvec_rows(quat_multiply_rows(quat_inverse_rows(pred), z[None]))[0]
        q = quat_multiply_rows(pred, quat_from_rotvec_rows(LIVE_ALPHA * innov[None]))[0]
        self.track = (float(t_obs), q, rate + LIVE_BETA * innov / dt)
        self._keep(parent_q, chain_q)
        return True

    def _keep(self, parent_q, chain_q) -> None:
        """What a hold keeps once the faces stop: the newest face's head on the torso of
        its own image (whose torso passed ``observed_rows``' check), not the last frame's,
        whose torso may be one of ARKit's heading flips."""
        assert self.track is not None
        q, _ = chain_from_world(
            np.asarray(parent_q, float)[None], np.asarray(chain_q, float)[None], self.track[1][None]
        )
        self.kept = q[0]

    def step(self, t: float, parent_q: np.ndarray, chain_q: np.ndarray) -> tuple[np.ndarray, int]:
        """This frame (``t`` seconds, spine_7's world rotation ``parent_q`` (4,), the
        captured chain ``chain_q`` (5, 4)) -> the chain's rotations and source code."""
        if self.track is not None and t - self.track[0] <= BRIDGE_S:
            t_face, q, rate = self.track
            ahead = min(max(t - t_face, 0.0), LIVE_EXTRAPOLATE_S)
            world = quat_multiply_rows(q[None], quat_from_rotvec_rows(rate[None] * ahead))
            q, sound = chain_from_world(np.asarray(parent_q, float)[None], np.asarray(chain_q)[None], world)
            if sound[0]:  # (else the last sound solution holds: see chain_from_world)
                self.hold.solved(q[0])
            shown = self.hold.step(chain_q)
            self.hold.q = self.kept
            return shown
        return self.hold.step(chain_q)
