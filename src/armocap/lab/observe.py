"""Vision-like camera evidence of a simulated capture: the truth's hands and face seen
through the phone's camera, with the observation model's failures, labelled.

The simulator (``simulate``) calls ``observe`` with the truth's joints in ARKit's world
and the phone's camera as it placed it; what comes back is what a recorder running
``VNDetectHumanHandPoseRequest`` and ``VNDetectFaceRectanglesRequest`` (revision 3) on
``ARFrame.capturedImage`` would have written into the take (``vision.VisionObservations``),
and masks saying what the model did to each observation, so the lab can score the
solvers and their detection of bad evidence. docs/accuracy-lab.md gives the model's
figures and their sources.

The model, per analysed image (one every 1/``vision_hz`` seconds or so):

- the analysis takes time: the image's results land on a later frame (``delay``), and
  frames that arrive while the analysis is busy are not analysed;
- hands: the truth's 21 hand points per side, projected; missed more often as the hand
  gets smaller in the image (and now and then whatever its size); hidden behind the
  torso or outside the image (not found); each point displaced by noise whose size,
  relative to the hand's, grows as the hand shrinks; a confidence each, lower for
  small hands; the image order random; the chirality sometimes wrong, and now and then
  both hands' chiralities exchanged (a swap);
- the face: the head's turn relative to the camera as Vision's roll, yaw and pitch
  (``vision.face_angles``); found only when turned toward the phone (yaw and pitch
  limits) and big enough; noisy angles (more for small faces) and box;
- a few garbage observations (a NaN point, a point outside the image, a confidence
  above 1, a box outside the image, an angle beyond pi) that readers must drop
  (``vision.drop_garbage``).

Everything is drawn from its own generator, seeded by the simulation's seed, so turning
observations on or off (or changing them) never changes the simulated body.
"""

from __future__ import annotations

import numpy as np

from .. import vision
from ..arkit import SIDES  # side 0 and 1; also Vision's chirality codes (0 left, 1 right)
from ..vision import N_HAND_POINTS, ORIENTATION_OF, VisionObservations, arkit_hand_joints
from .simulate import SimParams, occluded

# What the observation model did, labelled on the frame that carries the analysed
# image's results (Labels.masks), on the hand's wrist joint (left_hand_joint,
# right_hand_joint) or, for the face, on head_joint.
VISION_KINDS = (
    "vision_missed",  # in view and not hidden, but not found (small, or a plain miss)
    "vision_occluded",  # a hand behind the torso, as seen from the phone
    "vision_outside",  # outside the image (or behind the camera)
    "vision_away",  # a face turned away from the phone beyond the yaw or pitch limit
    "vision_chirality",  # a hand found with the wrong chirality (on its own)
    "vision_swapped",  # both hands found with their chiralities exchanged
    "vision_garbage",  # an observation made garbage (drop_garbage must drop it)
)

# The sensor image ARKit's body tracking analyses (ARConfiguration.VideoFormat on the
# back wide camera: 1920 x 1440 at 60 Hz) and its intrinsics (pixels, principal point
# from the top-left corner) as an iPhone's ARFrame.camera.intrinsics reported them
# (docs/accuracy-lab.md: 1569 px is a 26 mm-equivalent lens's field of view, slightly
# cropped; iPhone X 1665 px, iPhone 11 1515 px).
IMAGE_SIZE = np.array([1920.0, 1440.0])
INTRINSICS = np.array([[1569.25, 0.0, 931.36], [0.0, 1569.25, 723.33], [0.0, 0.0, 1.0]])

# A phone held upright (portrait, its top up): the sensor's width (+X of ARKit's camera)
# points down the world and its +Y along the scene's right; Vision is then given the
# ``right`` orientation. camera_portrait = camera_landscape @ PORTRAIT_ROLL.
PORTRAIT_ROLL = np.array([[0.0, 1.0, 0.0, 0.0], [-1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]])

# The face box: centred between the eyes' midpoint and the chin, its side this many
# times their distance (about forehead to chin, as face detectors' boxes are).
FACE_BOX_SCALE = 1.8
NEAR_M = 0.1  # points nearer the camera than this (or behind it) are not in the image

# The observation model's own random stream (``default_rng([seed, VISION_STREAM])``).
VISION_STREAM = 27

# Every observation failure off: each analysed image's exact projections (the rate and
# its delay stay as set) - for solver tests with known answers.
EXACT: dict = dict(
    vision_busy_sd=0.0,
    vision_hand_noise=0.0,
    vision_hand_half_px=0.0,
    vision_hand_miss=0.0,
    vision_chirality_error=0.0,
    vision_swap_prob=0.0,
    vision_face_noise_deg=0.0,
    vision_face_box_noise=0.0,
    vision_face_half_px=0.0,
    vision_face_miss=0.0,
    vision_face_yaw_deg=180.0,
    vision_face_pitch_deg=90.0,
    vision_garbage_prob=0.0,
)


def analysis_schedule(
    times: np.ndarray, fps: float, hz: float, busy_sd: float, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """Which frames' images Vision analyses and which frames carry the results.

    One analysis at a time (a recorder's Vision queue skips frames while busy): the
    image of frame ``i`` takes a busy time d (log-normal, mean 1/hz less half a frame,
    relative sd ``busy_sd``); its results ride on the first frame at or after
    t_i + d, whose image is the next one analysed. The mean cycle is then 1/hz (the
    half frame is the wait for the next frame).

    Args:
        times: (F,) seconds, increasing (the take's frame times).
        fps: the take's nominal rate (frames per second).
        hz: the analysis rate asked for (images per second).
        busy_sd: relative sd of the busy time (0: always the mean).
        rng: the generator to draw from.

    Returns:
        (N,) image frames and (N,) carrying frames (each later than its image's).
    """
    mean = max(1.0 / hz - 0.5 / fps, 0.25 / fps)
    n = len(times)
    images, carriers = [], []
    i = 0
    while n:
        d = mean * (np.exp(busy_sd * rng.normal() - 0.5 * busy_sd**2) if busy_sd > 0 else 1.0)
        k = max(int(np.searchsorted(times, times[i] + d, side="left")), i + 1)
        if k >= n:
            break
        images.append(i)
        carriers.append(k)
        i = k
    return np.array(images, np.int64), np.array(carriers, np.int64)


def _seen(size_px: np.ndarray, half_px: float) -> np.ndarray:
    """Chance a detector finds an object ``size_px`` big (pixels): a logistic in the
    size, 1/2 at ``half_px``, from about 0.1 to 0.9 between 0.6 and 1.4 times it (1
    everywhere when ``half_px`` is 0)."""
    if half_px <= 0:
        return np.ones_like(size_px)
    with np.errstate(over="ignore"):
        return 1.0 / (1.0 + np.exp(-(size_px - half_px) / (0.18 * half_px)))


def observe(
    world: np.ndarray,
    neutral_model: np.ndarray,
    names: list[str],
    camera: np.ndarray,
    times: np.ndarray,
    fps: float,
    params: SimParams,
    seed: int,
) -> tuple[VisionObservations, dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Vision's observations of a capture, made from its truth.

    Args:
        world: (F, J, 4, 4) the truth's joint transforms in the capture's ARKit world
            (metres), joints in ``names`` order (ARKit's skeleton).
        neutral_model: (J, 4, 4) the skeleton's neutral pose relative to its root
            (Take.neutral_model: the face looks along +Z, +X its left, when the head
            is at its neutral rotation).
        names: (J,) joint names.
        camera: (F, 4, 4) the phone's camera per frame (world from camera, ARKit's
            convention: looking along its -Z), as the capture records it.
        times: (F,) seconds, the capture's frame times.
        fps: the capture's nominal rate.
        params: the simulation's parameters (the ``vision_*`` fields, ``portrait``).
        seed: the simulation's seed (the observations draw from a stream of their own).

    Returns:
        The observations (one row per frame, ``vision.VisionObservations``: points in
        Vision's normalized coordinates of the image as oriented), the masks of
        VISION_KINDS ((F, J) bool each, on the carrying frames) and the per-frame
        record of the analysis: ``image_frame`` (F,) the frame whose image a row's
        results come from (-1: none), ``delay_s`` (F,) seconds from that image to the
        carrying frame (NaN: none), ``hand_slot`` (F, 2) the slot holding the
        performer's left and right hand (-1: not observed; garbage included).
    """
    p = params
    rng = np.random.default_rng([seed, VISION_STREAM])
    n_frames, n_joints = len(times), len(names)
    j_of = {n: k for k, n in enumerate(names)}
    orientation = ORIENTATION_OF["right" if p.portrait else "up"]
    mirrored = int(orientation in vision.MIRRORED)
    obs = VisionObservations.empty(n_frames)
    masks = {k: np.zeros((n_frames, n_joints), bool) for k in VISION_KINDS}
    record = {
        "image_frame": np.full(n_frames, -1, np.int64),
        "delay_s": np.full(n_frames, np.nan),
        "hand_slot": np.full((n_frames, 2), -1, np.int64),
    }
    img, car = analysis_schedule(np.asarray(times, float), fps, p.vision_hz, p.vision_busy_sd, rng)
    m = len(img)
    if not m:
        return obs, masks, record
    cam = np.asarray(camera, float)[img]  # (M, 4, 4) each analysed image's camera
    k_mat = np.broadcast_to(INTRINSICS, (m, 3, 3))
    fx = INTRINSICS[0, 0]
    obs.present[car] = True
    obs.time[car] = times[img]
    obs.image_size[car] = IMAGE_SIZE
    obs.orientation[car] = orientation
    obs.camera[car] = cam  # the image's own camera (an earlier frame's than the carrier's)
    obs.intrinsics[car] = INTRINSICS
    record["image_frame"][car] = img
    record["delay_s"][car] = times[car] - times[img]

    # --- hands --------------------------------------------------------------------
    hand_j = np.array([[j_of[n] for n in arkit_hand_joints(s)] for s in SIDES])  # (2, 21)
    wrist_col = [j_of[f"{s}_hand_joint"] for s in SIDES]
    at = world[img]  # (M, J, 4, 4) the truth at each analysed image
    wpos = at[..., :3, 3]
    pts = wpos[:, hand_j]  # (M, 2, 21, 3)
    sensor, depth = vision.project(pts, cam[:, None, None], k_mat[:, None, None], IMAGE_SIZE)
    mcp = vision.HAND_POINTS.index("middleMCP")
    palm_m = np.linalg.norm(pts[:, :, mcp] - pts[:, :, 0], axis=-1)
    palm_px = fx * palm_m / np.maximum(depth[:, :, 0], NEAR_M)  # (M, 2) the palm's size in the image
    with np.errstate(invalid="ignore"):
        outside = np.asarray((depth < NEAR_M).any(-1) | ~((sensor >= 0) & (sensor <= 1)).all(axis=(-1, -2)))
    torso = wpos[:, [j_of["hips_joint"], j_of["neck_1_joint"]]]
    probe = np.concatenate([torso, pts.mean(axis=2)], axis=1)  # hips, neck, each hand's centre
    hidden = occluded(probe, cam[:, :3, 3], {"hips_joint": 0, "neck_1_joint": 1})[:, 2:] & ~outside
    in_view = ~outside & ~hidden
    size_chance = _seen(palm_px, p.vision_hand_half_px)
    found = in_view & (rng.random((m, 2)) < (1.0 - p.vision_hand_miss) * size_chance)
    # noise: a fraction of the palm's size, levelling off at a floor for small hands
    sigma_px = p.vision_hand_noise * np.sqrt(palm_px**2 + p.vision_hand_resolution_px**2)
    noise = rng.normal(size=(m, 2, N_HAND_POINTS, 2)) * sigma_px[..., None, None] / IMAGE_SIZE
    seen_pts = vision.from_sensor(np.clip(np.nan_to_num(sensor) + noise, 0.0, 1.0), orientation)
    conf = np.clip(0.3 + 0.65 * size_chance[..., None] + rng.normal(0, 0.05, (m, 2, N_HAND_POINTS)), 0.01, 1.0)
    reverse = rng.random(m) < 0.5  # image order is not the side
    chir_err = found & (rng.random((m, 2)) < p.vision_chirality_error)
    both = np.asarray(found.all(axis=1))
    swapped = both & (rng.random(m) < p.vision_swap_prob)
    chirality = (np.arange(2)[None] ^ mirrored ^ chir_err ^ swapped[:, None]).astype(np.int8)
    slot = np.full((m, 2), -1, np.int64)
    slot[both, 0] = reverse[both].astype(np.int64)
    slot[both, 1] = 1 - slot[both, 0]
    alone = found & ~both[:, None]
    slot[alone] = 0
    for s in range(2):
        sel = slot[:, s] >= 0
        rows, slots = car[sel], slot[sel, s]
        obs.hands[rows, slots] = seen_pts[sel, s]
        obs.hand_confidence[rows, slots] = conf[sel, s]
        obs.chirality[rows, slots] = chirality[sel, s]
        col = wrist_col[s]
        masks["vision_missed"][car, col] = in_view[:, s] & ~found[:, s]
        masks["vision_occluded"][car, col] = hidden[:, s]
        masks["vision_outside"][car, col] = outside[:, s]
        masks["vision_chirality"][car, col] = chir_err[:, s]
        masks["vision_swapped"][car, col] = swapped
    record["hand_slot"][car] = slot

    # --- the face -----------------------------------------------------------------
    head = j_of["head_joint"]
    eyes = 0.5 * (wpos[:, j_of["left_eye_joint"]] + wpos[:, j_of["right_eye_joint"]])
    chin = wpos[:, j_of["chin_joint"]]
    centre, c_depth = vision.project(0.5 * (eyes + chin), cam, k_mat, IMAGE_SIZE)
    side_px = fx * FACE_BOX_SCALE * np.linalg.norm(eyes - chin, axis=-1) / np.maximum(c_depth, NEAR_M)
    # the face's own axes in the world: the head's rotation relative to its neutral one
    face_world = at[:, head, :3, :3] @ neutral_model[head, :3, :3].T
    face_cam = np.swapaxes(cam[:, :3, :3], -1, -2) @ face_world
    angles = vision.face_angles(face_cam, orientation)  # (M, 3) roll, yaw, pitch
    away = (np.abs(angles[:, 1]) > np.radians(p.vision_face_yaw_deg)) | (
        np.abs(angles[:, 2]) > np.radians(p.vision_face_pitch_deg)
    )
    half = 0.5 * side_px[:, None] / IMAGE_SIZE  # (M, 2) half the box, sensor-normalized
    with np.errstate(invalid="ignore"):
        f_out = (c_depth < NEAR_M) | ~((centre - half >= 0) & (centre + half <= 1)).all(axis=-1)
    f_view = ~f_out & ~away
    f_chance = _seen(side_px, p.vision_face_half_px)
    f_found = f_view & (rng.random(m) < (1.0 - p.vision_face_miss) * f_chance)
    f_sigma = np.radians(p.vision_face_noise_deg) * np.sqrt(
        1.0 + (p.vision_face_resolution_px / np.maximum(side_px, 1e-6)) ** 2
    )
    noisy = angles + rng.normal(size=(m, 3)) * f_sigma[:, None]
    noisy = (noisy + np.pi) % (2 * np.pi) - np.pi
    # the box: its centre and its size jitter by vision_face_box_noise of its side
    c_noisy = np.nan_to_num(centre) + rng.normal(0, 1, (m, 2)) * p.vision_face_box_noise * side_px[:, None] / IMAGE_SIZE
    h_noisy = half * np.exp(rng.normal(0, 1, (m, 1)) * p.vision_face_box_noise)
    corners = c_noisy[:, None] + h_noisy[:, None] * np.array([[-1, -1], [-1, 1], [1, -1], [1, 1]])
    corners = vision.from_sensor(np.clip(corners, 0.0, 1.0), orientation)  # the box in the image as oriented
    lo, hi = corners.min(axis=1), corners.max(axis=1)
    f_conf = np.clip(0.5 + 0.5 * f_chance + rng.normal(0, 0.03, m), 0.01, 1.0)
    rows = car[f_found]
    obs.face_box[rows] = np.concatenate([lo, hi - lo], axis=-1)[f_found]
    obs.face_angles[rows] = noisy[f_found]
    obs.face_confidence[rows] = f_conf[f_found]
    masks["vision_missed"][car, head] = f_view & ~f_found
    masks["vision_outside"][car, head] = f_out
    masks["vision_away"][car, head] = away & ~f_out

    # --- garbage: one observation of an image made unusable, as a reader must expect --
    garbage = np.flatnonzero(rng.random(m) < p.vision_garbage_prob)
    for n in garbage:
        k = car[n]
        targets = [("hand", s) for s in range(2) if slot[n, s] >= 0] + ([("face", -1)] if f_found[n] else [])
        if not targets:
            continue
        what, s = targets[int(rng.integers(len(targets)))]
        kind = int(rng.integers(3 if what == "hand" else 2))
        if what == "hand":
            point = int(rng.integers(N_HAND_POINTS))
            if kind == 0:
                obs.hands[k, slot[n, s], point] = np.nan
            elif kind == 1:
                obs.hands[k, slot[n, s], point] = (1.5, 0.5)  # far outside the image
            else:
                obs.hand_confidence[k, slot[n, s], point] = 1.5
            masks["vision_garbage"][k, wrist_col[s]] = True
        else:
            if kind == 0:
                obs.face_box[k, 0] = 1.5  # a box beyond the image's right edge
            else:
                obs.face_angles[k, 1] = 7.0  # a yaw beyond pi
            masks["vision_garbage"][k, head] = True
    return obs, masks, record
