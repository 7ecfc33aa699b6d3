"""Synthetic hand scenes for the hand solver's tests and bench: a posed motion's hands
projected through a camera (vision.project, vision.from_sensor) into Vision-like
observations, made independently of the solver (extremities.hands)."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from armocap.transforms import quat_angle
from armocap.vision import HAND_POINTS, VisionObservations, arkit_hand_joints, from_sensor, project

FPS = 30.0
K = np.array([[1500.0, 0.0, 960.0], [0.0, 1500.0, 720.0], [0.0, 0.0, 1.0]])
SIZE = np.array([1920.0, 1440.0])


def look_at(eye, target) -> np.ndarray:
    """(4, 4) world from camera at ``eye`` looking at ``target`` (its -Z), +Y up."""
    z = np.asarray(eye, float) - target
    z /= np.linalg.norm(z)
    x = np.cross([0.0, 1.0, 0.0], z)
    x /= np.linalg.norm(x)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = x, np.cross(z, x), z, eye
    return m


def joint(motion, name: str) -> int:
    return motion.skeleton.names.index(name)


# Wrist rotations (degrees, intrinsic xyz in the world-aligned rest frame: about the
# bone of a T-pose hand, the vertical, the forward axis), within human limits.
WRIST_POSES = [(30.0, -15.0, 40.0), (-60.0, 10.0, -30.0), (75.0, 0.0, 20.0), (0.0, -15.0, 55.0), (-20.0, 12.0, -50.0)]


def posed(motion, frames, wrists: dict, fingers: dict | None = None):
    """The motion with the hands turned: ``wrists`` side -> (len(frames), 4) local quats;
    ``fingers``: joint name -> (len(frames), 4). Returns the posed rotations."""
    rot = motion.rotations.copy()
    for side, q in wrists.items():
        rot[frames, joint(motion, f"{side}_hand_joint")] = q
    for name, q in (fingers or {}).items():
        rot[frames, joint(motion, name)] = q
    return rot


def observe(
    take,
    motion,
    truth_rot,
    frames,
    cameras,
    orientation=1,
    noise_px=0.0,
    points=HAND_POINTS,
    swap=False,
    seed=0,
    lag_frames=0,
):
    """VisionObservations of the take: at each of ``frames`` (motion frames) the posed
    hands projected through ``cameras[i]`` (4, 4), pixel noise, in the oriented image;
    carried by the take frame ``lag_frames`` later than the image's own time."""
    rng = np.random.default_rng(seed)
    obs = VisionObservations.empty(take.n_frames)
    world = motion.replace(rotations=truth_rot).world()[1]
    for i, f in enumerate(frames):
        k = min(f + lag_frames, take.n_frames - 1)
        cam = cameras[i]
        for s, side in enumerate(("left", "right")):
            slot = 1 - s if swap else s
            idx = [joint(motion, n) for n in arkit_hand_joints(side)]
            p, depth = project(world[f, idx], cam, K, SIZE)
            p = p + rng.normal(0.0, noise_px, p.shape) / SIZE
            use = np.array([n in points for n in HAND_POINTS])
            obs.hands[k, slot, use] = from_sensor(p[use], orientation)
            obs.hand_confidence[k, slot, use] = 0.9
            obs.chirality[k, slot] = 1 - s if swap else s  # as an image swap would make it lie
        obs.present[k] = True
        obs.time[k] = take.times[0] + f / motion.fps
        obs.image_size[k] = SIZE
        obs.orientation[k] = orientation
        obs.camera[k] = cam
        obs.intrinsics[k] = K
    take.vision = obs
    return obs


def wrist_error(solution, motion, truth_rot, frames, side: str) -> np.ndarray:
    """(n,) degrees between the solved and the true local hand rotation."""
    c = list(solution.joints).index(joint(motion, f"{side}_hand_joint"))
    return np.degrees(quat_angle(solution.rotations[frames, c], truth_rot[frames, joint(motion, f"{side}_hand_joint")]))


def quats(euler_deg) -> np.ndarray:
    return Rotation.from_euler("xyz", np.atleast_2d(euler_deg), degrees=True).as_quat()


def front_camera(motion, f, offset=(0.0, 0.3, 2.2), aim_shift=(0.0, 0.0, 0.0)):
    """A camera in front of the performer (ARKit's -Z is toward the phone) looking at
    the hands' midpoint (shifted by ``aim_shift``, metres, to move the hands in the image)."""
    p = motion.world()[1][f]
    mid = 0.5 * (p[joint(motion, "left_hand_joint")] + p[joint(motion, "right_hand_joint")])
    return look_at(mid + np.array(offset), mid + np.array(aim_shift))


FINGER_CURLS = {  # degrees: MCP, PIP, DIP per finger
    "Index": (20.0, 45.0, 30.0),
    "Mid": (40.0, 60.0, 35.0),
    "Ring": (55.0, 70.0, 40.0),
    "Pinky": (10.0, 30.0, 15.0),
}


def curled(motion, side: str, curls: dict, thumb=(25.0, 30.0, 20.0)) -> dict:
    """Local finger rotations: each joint turned toward the palm about the hand's
    lateral axis (rest frame: from the little finger's knuckle to the index's, signed
    so that the tip goes palmward, -Y in ARKit's T-pose)."""
    sk = motion.skeleton
    rest = sk.offsets.copy()
    for j in range(1, sk.n_joints):
        rest[j] = rest[sk.parents[j]] + sk.offsets[j]
    lateral = rest[joint(motion, f"{side}_handIndex_1_joint")] - rest[joint(motion, f"{side}_handPinky_1_joint")]
    lateral /= np.linalg.norm(lateral)
    bone = rest[joint(motion, f"{side}_handMid_1_joint")] - rest[joint(motion, f"{side}_hand_joint")]
    axis = lateral if np.cross(lateral, bone)[1] < 0 else -lateral  # turning the bone toward -Y
    out = {}
    for finger, angles in curls.items():
        for k, a in zip((1, 2, 3), angles):
            out[f"{side}_hand{finger}_{k}_joint"] = Rotation.from_rotvec(axis * np.radians(a)).as_quat()[None]
    # the thumb: its CMC abducted palmward (about its bone x the palm's normal, -Y), its
    # MP and IP flexed across the palm in the palm's plane (about its bone x the line from
    # the index's knuckle to the little finger's: the tip toward the little finger)
    start = rest[joint(motion, f"{side}_handThumbStart_joint")]
    t_bone = rest[joint(motion, f"{side}_handThumb_1_joint")] - start
    abduct = np.cross(t_bone, [0.0, -1.0, 0.0])
    across = np.cross(t_bone, -lateral)
    for name, a, ax in zip(("ThumbStart", "Thumb_1", "Thumb_2"), thumb, (abduct, across, across)):
        out[f"{side}_hand{name}_joint"] = Rotation.from_rotvec(ax / np.linalg.norm(ax) * np.radians(a)).as_quat()[None]
    return out


def step_live(live, take, motion, obs) -> np.ndarray:
    """(F, K, 4) what ``live`` (hands.LiveHands) returns frame by frame on the motion's
    captured pose, each frame's observation row passed with it."""
    return np.stack([
        live.step(float(take.times[0] + k / FPS), motion.rotations[k], motion.translations[k, 0],
                  obs.rows(slice(k, k + 1)) if obs.present[k] else None)
        for k in range(motion.n_frames)
    ])  # fmt: skip
