"""Synthetic face observations at a known head rotation, for the head solver's tests:
the face angles Vision would report for a head whose world rotation is given, by the
inverse of ``vision.face_rotation`` (its round trip is vision's doctest). The face's
axes are the head's own, as vision.face_rotation and the world-aligned rest frames
define them (+X left, +Y up, +Z out of the face; a frontal face at rest is the neutral
head), written here rather than taken from the solver's calibration, so a wrong
calibration there fails the tests."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from armocap.vision import VisionObservations, face_angles

IMAGE = (1920.0, 1440.0)
K = np.array([[1400.0, 0.0, 960.0], [0.0, 1400.0, 720.0], [0.0, 0.0, 1.0]])


def face_observations(
    n_frames: int,
    frames: np.ndarray,
    times: np.ndarray,
    head_world: np.ndarray,
    cameras: np.ndarray,
    orientation: int = 1,
    own_camera: bool = False,
) -> VisionObservations:
    """Observations on take rows ``frames`` (N,) with image times ``times`` (N,) s of a
    head at world rotations ``head_world`` (N, 3, 3), seen by ``cameras`` (N, 4, 4)
    world from camera; ``own_camera`` writes the camera into the observation (else
    the take's frame camera is meant to be it)."""
    obs = VisionObservations.empty(n_frames)
    obs.present[frames] = True
    obs.time[frames] = times
    obs.image_size[frames] = IMAGE
    obs.orientation[frames] = orientation
    in_camera = np.swapaxes(cameras[:, :3, :3], -1, -2) @ head_world
    obs.face_angles[frames] = face_angles(in_camera, orientation)
    obs.face_box[frames] = (0.45, 0.6, 0.08, 0.1)
    obs.face_confidence[frames] = 0.9
    if own_camera:
        obs.camera[frames] = cameras
        obs.intrinsics[frames] = K
    return obs


def moving_cameras(n: int, seed: int = 3) -> np.ndarray:
    """(n, 4, 4) a hand-held phone near ARKit's origin: wandering a few centimetres and
    turning up to ~15 degrees (world from camera, looking along -Z)."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / 60.0
    rot = Rotation.from_euler(
        "YXZ", np.stack([0.25 * np.sin(0.7 * t), 0.15 * np.sin(1.1 * t + 1), 0.2 * np.sin(0.5 * t)], 1)
    )
    cam = np.tile(np.eye(4), (n, 1, 1))
    cam[:, :3, :3] = rot.as_matrix()
    cam[:, :3, 3] = 0.05 * np.sin(np.outer(t, [0.9, 1.3, 0.4]) + rng.uniform(0, 6, 3))
    return cam
