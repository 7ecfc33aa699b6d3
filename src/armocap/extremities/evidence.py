"""What every extremity solver shares: where its rotation came from, the camera of each
analysed image, the frame an observation lands on, and what happens between
observations (held, then faded back to the captured pose).

The solvers (wrists and fingers, head and neck, ankles and toes) work on a Motion in
ARKit's world (``ConvertOptions.as_captured``: the root where ARKit put it) so the
camera's pose applies as recorded; the root and floor options are applied after them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..take import Take
from ..transforms import quat_continuous, quat_slerp
from ..vision import VisionObservations

# Where a joint group's rotation came from on a frame (the report's timeline, the
# Motion's ``info["extremities"]["source"]``): one code each.
SOURCE_ARKIT = 0  # the captured pose (no evidence, or none needed)
SOURCE_CAMERA = 1  # solved from a camera observation on or next to this frame
SOURCE_HELD = 2  # the last solved rotation, held while evidence is missing
SOURCE_FADING = 3  # fading from the held rotation back to the captured one
SOURCE_FLOOR = 4  # the foot flat on the fitted floor during a contact
SOURCE_LEG = 5  # heel-strike and toe-off pitch from the leg's motion between contacts
SOURCE_NAMES = ("arkit", "camera", "held", "fading", "floor", "leg")

# Missing evidence: hold the last solved rotation this long, then fade to the captured
# pose over FADE_S (a hand lost for a moment keeps its pose; one gone for good goes
# back to ARKit's rather than freezing wherever it was last seen).
HOLD_S = 0.5
FADE_S = 0.5
# Two observations this close in time are interpolated between (the analysis rate is
# 12-30 Hz: consecutive results are 33-83 ms apart).
BRIDGE_S = 0.25

# A captured joint (a foot, a finger) whose local rotation stays within this of its first frame's over the
# take is frozen (ARKit's: "not a single float bit" in the device's own numbers; float32
# model transforms made local again leave ~1e-5 deg).
FROZEN_TOLERANCE_DEG = 0.01


@dataclass
class ImageCameras:
    """The camera of each analysed image, on the take's frames (F rows).

    Attributes:
        camera: (F, 4, 4) world from camera (ARKit's world, metres), NaN where unknown.
        intrinsics: (F, 3, 3) pixels, NaN where unknown.
        image_size: (F, 2) pixels (W, H) the intrinsics refer to, NaN where unknown.
    """

    camera: np.ndarray
    intrinsics: np.ndarray
    image_size: np.ndarray

    def known(self) -> np.ndarray:
        """(F,) bool: camera, intrinsics and image size all known."""
        return (
            np.isfinite(self.camera).all(axis=(-1, -2))
            & np.isfinite(self.intrinsics).all(axis=(-1, -2))
            & np.isfinite(self.image_size).all(axis=-1)
        )


def image_cameras(take: Take, obs: VisionObservations) -> ImageCameras:
    """Each analysed image's camera: its own pose and intrinsics where the observation
    gives them, else those of the frame that carries it; a take with no camera at all is
    a tripod at ARKit's origin (the identity pose: looking along -Z), as cleaning
    assumes. Intrinsics that neither gives stay unknown (the image cannot be used)."""
    n = obs.n_frames
    cam, k = resolve_camera(obs.camera, obs.intrinsics, take.camera, take.intrinsics)
    return ImageCameras(cam[:n], k[:n], obs.image_size[:n].copy())


def resolve_camera(
    own_camera: np.ndarray,
    own_intrinsics: np.ndarray,
    frame_camera: np.ndarray | None,
    frame_intrinsics: np.ndarray | None,
) -> tuple[np.ndarray, np.ndarray]:
    """The rule of ``image_cameras`` on (..., 4, 4) / (..., 3, 3) arrays (one row for the
    live path): the image's own camera and intrinsics where finite, else the frame's
    (``frame_camera`` None: the identity pose; ``frame_intrinsics`` None: unknown, NaN).

    >>> cam, k = resolve_camera(np.full((4, 4), np.nan), np.full((3, 3), np.nan), None, np.eye(3))
    >>> cam.tolist() == np.eye(4).tolist(), k.tolist() == np.eye(3).tolist()
    (True, True)
    """
    cam = np.array(own_camera, float)
    own = np.isfinite(cam).all(axis=(-1, -2))
    if frame_camera is not None:
        cam[~own] = np.asarray(frame_camera, float)[~own]
    else:
        cam[~own] = np.eye(4)
    k = np.array(own_intrinsics, float)
    own_k = np.isfinite(k).all(axis=(-1, -2))
    if frame_intrinsics is not None:
        k[~own_k] = np.asarray(frame_intrinsics, float)[~own_k]
    return cam, k


def grid_index(times: np.ndarray, t0: float, fps: float, n_frames: int) -> np.ndarray:
    """(N,) the motion frame (a grid of ``n_frames`` at ``fps`` from ``t0`` seconds)
    nearest each of ``times`` (N,) seconds, clipped to the grid.

    >>> grid_index(np.array([0.0, 0.024, 0.026, 9.0]), 0.0, 20.0, 10).tolist()
    [0, 0, 1, 9]
    """
    k = np.rint((np.asarray(times, float) - t0) * fps)
    return np.clip(np.nan_to_num(k, nan=0.0), 0, n_frames - 1).astype(np.int64)


def spread(
    frames: np.ndarray,
    solved: np.ndarray,
    ok: np.ndarray,
    captured: np.ndarray,
    fps: float,
    hold_s: float = HOLD_S,
    fade_s: float = FADE_S,
    bridge_s: float = BRIDGE_S,
) -> tuple[np.ndarray, np.ndarray]:
    """Solved rotations at some frames -> a rotation on every frame.

    Args:
        frames: (N,) increasing motion frames the solutions belong to.
        solved: (N, K, 4) local rotation quats solved there for K joints.
        ok: (N, K) bool, which solutions stand (a rejected fit is not evidence).
        captured: (F, K, 4) the captured local rotations, the fallback.
        fps: frames per second of the motion.
        hold_s, fade_s, bridge_s: see HOLD_S, FADE_S, BRIDGE_S.

    Returns:
        (F, K, 4) rotations and (F, K) int8 source codes: on a solved frame the
        solution (SOURCE_CAMERA); between two solutions at most ``bridge_s`` apart
        their SLERP (SOURCE_CAMERA); after a solution without a next one near, the
        solution held for ``hold_s`` (SOURCE_HELD), then SLERPed to the captured pose
        over ``fade_s`` (SOURCE_FADING); elsewhere the captured pose (SOURCE_ARKIT).
        Causal: a frame depends on solutions at or before it, and on the next one only
        inside a bridge (the live path, which has no next one, holds instead).

    >>> cap = np.tile([0.0, 0.0, 0.0, 1.0], (10, 1, 1))
    >>> s = np.array([[[0.0, 0.0, np.sin(0.5), np.cos(0.5)]]])
    >>> q, src = spread(np.array([2]), s, np.array([[True]]), cap, fps=10.0, hold_s=0.2, fade_s=0.2, bridge_s=0.1)
    >>> src[:, 0].tolist()
    [0, 0, 1, 2, 2, 3, 3, 0, 0, 0]
    """
    captured = np.asarray(captured, float)
    n, k = captured.shape[:2]
    out = captured.copy()
    src = np.zeros((n, k), np.int8)
    hold, fade, bridge = int(round(hold_s * fps)), int(round(fade_s * fps)), bridge_s * fps
    for j in range(k):
        idx = np.flatnonzero(ok[:, j])
        if not len(idx):
            continue
        at = np.asarray(frames)[idx]
        q = quat_continuous(np.asarray(solved, float)[idx, j])
        for i, f in enumerate(at):
            nxt = at[i + 1] if i + 1 < len(at) else None
            if nxt is not None and nxt == f:
                continue  # the later of two on one frame stands
            out[f, j], src[f, j] = q[i], 1
            if nxt is not None and nxt - f <= bridge:
                span = np.arange(f + 1, nxt)
                alpha = (span - f) / (nxt - f)
                out[span, j] = quat_slerp(
                    np.broadcast_to(q[i], (len(span), 4)), np.broadcast_to(q[i + 1], (len(span), 4)), alpha
                )
                src[span, j] = 1
                continue
            end = n if nxt is None else nxt
            held = np.arange(f + 1, min(f + 1 + hold, end))
            out[held, j], src[held, j] = q[i], 2
            fading = np.arange(f + 1 + hold, min(f + 1 + hold + fade, end))
            if len(fading):
                alpha = (fading - f - hold) / (fade + 1)
                out[fading, j] = quat_slerp(np.broadcast_to(q[i], (len(fading), 4)), captured[fading, j], alpha)
                src[fading, j] = 3
    return out, src


def clamp_yxz(q: np.ndarray, limits: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotations clamped to joint limits (one compiled loop: frame_kernels._clamp_rows).

    Args:
        q: (N, 4) unit rotation quats (x, y, z, w), relative to the frame the limits
            refer to.
        limits: (3, 2) radians, (low, high) of the intrinsic YXZ angles (scipy's
            "YXZ": yaw about +Y, then pitch about the new +X, roll about the new +Z).

    Returns:
        (N, 4) the rotations with each angle clipped to its range, and (N,) radians by
        which the farthest angle lay beyond its range (0 inside).

    >>> q = np.array([[0.0, np.sin(np.radians(50)), 0.0, np.cos(np.radians(50))]])  # 100 deg about +Y
    >>> out, beyond = clamp_yxz(q, np.radians([[-80, 80], [-60, 70], [-45, 45]]))
    >>> round(float(np.degrees(2 * np.arccos(out[0, 3]))), 6), round(float(np.degrees(beyond[0])), 6)
    (80.0, 20.0)
    """
    from ..frame_kernels import _clamp_rows

    q = np.ascontiguousarray(q, dtype=np.float64).reshape(-1, 4)
    out, beyond = np.empty_like(q), np.empty(len(q))
    _clamp_rows(q, np.ascontiguousarray(limits, dtype=np.float64).ravel(), out, beyond)
    return out, beyond


def observations_of(take: Take) -> VisionObservations | None:
    """The take's camera evidence as ``VisionObservations`` with at least one analysed
    image, or None (no observations, or a take read before they were interpreted: its
    ``vision`` then holds the raw JSON values)."""
    obs = getattr(take, "vision", None)
    if isinstance(obs, VisionObservations) and obs.present.any():
        return obs
    return None


class HoldFade:
    """``spread``'s hold-then-fade a frame at a time, causally (the live path): K
    joints' solved local rotations held for ``hold_s`` after the last solution, then
    SLERPed back to the captured pose over ``fade_s`` (no bridge: the next solution is
    not known yet)."""

    def __init__(self, k: int, fps: float, hold_s: float = HOLD_S, fade_s: float = FADE_S):
        self.hold, self.fade = int(round(hold_s * fps)), int(round(fade_s * fps))
        self.q = np.zeros((k, 4))
        self.age = -1  # frames since the last solution; -1: none yet

    def solved(self, q: np.ndarray) -> None:
        """A solution (K, 4) for the frame about to be stepped."""
        self.q, self.age = np.array(q, float), 0

    def step(self, captured: np.ndarray) -> tuple[np.ndarray, int]:
        """(K, 4) captured rotations of this frame -> the rotations to show and the
        source code (SOURCE_CAMERA on the solution's frame, then HELD, FADING, ARKIT)."""
        age = self.age
        if age < 0 or age > self.hold + self.fade:
            return captured, SOURCE_ARKIT
        self.age += 1
        if age == 0:
            return self.q, SOURCE_CAMERA
        if age <= self.hold:
            return self.q, SOURCE_HELD
        alpha = (age - self.hold) / (self.fade + 1)
        return quat_slerp(self.q, captured, np.full(len(captured), alpha)), SOURCE_FADING


def is_frozen(q: np.ndarray, first: np.ndarray | None = None) -> bool:
    """Whether the (F, 4) local rotations stay within FROZEN_TOLERANCE_DEG of ``first``
    ((4,), default the first row), either sign of each quaternion."""
    q = np.asarray(q, float)
    if not len(q):
        return True
    ref = q[0] if first is None else np.asarray(first, float)
    cos_half = np.abs(q @ ref) / (np.linalg.norm(q, axis=-1) * np.linalg.norm(ref))
    return bool(np.all(cos_half >= np.cos(np.radians(FROZEN_TOLERANCE_DEG) / 2)))


def moving_columns(q: np.ndarray) -> np.ndarray:
    """(F, K, 4) local rotations -> (K,) True where a column moves (is_frozen false):
    a joint the capture measured, which a solver of frozen joints leaves as it is (ARKit
    never moves the wrists and fingers by a bit; a source that does measured them)."""
    return np.array([not is_frozen(q[:, k]) for k in range(q.shape[1])], bool)


class MovedSince:
    """The live form of is_frozen: which of K columns of unit local quats have turned by
    more than FROZEN_TOLERANCE_DEG from the first frame given, on any frame so far."""

    def __init__(self, k: int):
        self.first: np.ndarray | None = None  # (K, 4)
        self.moved = np.zeros(k, bool)
        self._cos = np.cos(np.radians(FROZEN_TOLERANCE_DEG) / 2)

    def update(self, q: np.ndarray) -> np.ndarray:
        """``q`` (K, 4) this frame's columns -> (K,) moved so far (unit quaternions: no norms)."""
        if self.first is None:
            self.first = np.array(q, float)
        self.moved |= np.abs(np.einsum("ij,ij->i", q, self.first)) < self._cos
        return self.moved
