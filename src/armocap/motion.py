"""Motion: a skeleton with world-aligned rest frames and per-frame local rotations.

This is what every writer takes. Zero rotation on every joint is the rest pose
(for motions made from ARKit takes: the neutral T-pose).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, TypedDict

import numpy as np

from .skeleton import Skeleton, forward_kinematics


class MotionInfo(TypedDict, total=False):
    """What ``Motion.info`` may hold: facts about how the motion was made. Every key is
    optional; the stage that knows a fact writes it, later stages read it.

    From a BVH file (io.bvh.read_bvh): ``units`` (the unit read, "cm", "cmu", ...),
    ``up`` (the file's up axis, "y" or "z"), ``figure_height_m``, ``frame_time``
    (seconds), ``source`` (the path), ``warnings``, ``guesses`` (what was guessed - unit,
    up axis, name map - and from what, one line each; retargeting adds its own).
    From a take (convert.take_to_motion): ``gaps`` ((first, last frame, start s, end s)
    of lost tracking in the take), ``lost_frames`` (count), ``untracked`` (joints that
    never move), ``frozen`` (written as zero rotation), ``floor_shift_m``,
    ``bone_length_spread_m``, ``joint_set`` ("body" or "all"), ``source_frames``,
    ``basis_scale`` (scale removed from the matrices' bases), ``warnings``.
    ``vision_frames`` (frames carrying camera observations; only when there are any).
    Cleaning (clean.pipeline.clean, clean.live_preset.run_live): ``cleaning`` (what each
    stage did). The extremities (extremities.solve_extremities): ``extremities``
    (per-group source codes per frame, the feet's floor, what each solver did).
    Retargeting (rigs.retarget): ``rig`` (name, rest pose, root scale).
    """

    units: str
    up: str
    figure_height_m: float
    guesses: list[str]
    frame_time: float
    source: str
    warnings: list[str]
    gaps: list[tuple[int, int, float, float]]
    lost_frames: int
    untracked: list[str]
    frozen: list[str]
    floor_shift_m: float
    bone_length_spread_m: float
    joint_set: str
    source_frames: int
    basis_scale: dict[str, tuple[float, float]] | None
    cleaning: dict[str, Any]
    rig: dict[str, Any]
    vision_frames: int
    extremities: dict[str, Any]


@dataclass
class EulerChannels:
    """Rotations as a BVH file holds them: (F, J, 3) degrees, each joint's three values
    in the order of ``orders[j]`` (e.g. "ZXY"; None for a joint without rotation
    channels, which does not rotate)."""

    angles: np.ndarray
    orders: list[str | None]


class Motion:
    """A motion at a constant frame rate.

    Attributes:
        skeleton: joint names, parents, rest offsets (metres), End Sites.
        fps: frames per second.
        rotations: (F, J, 4) local rotation quats (x, y, z, w) of each joint relative to
            its parent, in world-aligned rest frames (BVH semantics). A motion read from
            BVH keeps the file's Euler channels and makes the quats on first use (the
            Euler conversion is the costliest part of reading), and a BVH rewritten in
            its own order takes the channels as they were, bit for bit.
        translations: (F, J, 3) each joint's position in its parent's frame in metres;
            the root's is its world position. Equal to ``skeleton.offsets`` except on
            joints with position channels.
        position_channels: (J,) bools, the joints that carry position channels in BVH
            (the root always; every joint in some files, e.g. Bandai Namco's).
        rotation_order: the Euler order the motion came in, if one (a BVH's, e.g.
            "ZYX"); writers use it when no order is asked for.
        info: facts about how the motion was made (gaps, untracked joints, ...): see
            MotionInfo for every key.
    """

    def __init__(
        self,
        skeleton: Skeleton,
        fps: float,
        rotations: np.ndarray | None,
        translations: np.ndarray,
        position_channels: np.ndarray | None = None,
        rotation_order: str | None = None,
        info: MotionInfo | dict | None = None,
        euler: EulerChannels | None = None,
    ) -> None:
        if (rotations is None) == (euler is None):
            raise ValueError("give rotations or euler channels, one of the two")
        self.skeleton = skeleton
        self.fps = float(fps)
        self._rotations = None if rotations is None else np.asarray(rotations, dtype=np.float64)
        self._euler = euler
        self.translations = np.asarray(translations, dtype=np.float64)
        if position_channels is None:
            position_channels = np.zeros(skeleton.n_joints, bool)
            position_channels[0] = True
        self.position_channels = np.asarray(position_channels, bool)
        self.rotation_order = rotation_order
        self.info: MotionInfo = dict(info or {})  # type: ignore[assignment]

    @property
    def rotations(self) -> np.ndarray:
        if self._rotations is None:
            assert self._euler is not None  # a motion holds one of the two
            self._rotations = _quats_from_channels(self._euler)
            self._euler = None  # the quats may now be changed in place: they are the truth
        return self._rotations

    @rotations.setter
    def rotations(self, value: np.ndarray) -> None:
        self._rotations = np.asarray(value, dtype=np.float64)
        self._euler = None

    def replace(
        self,
        rotations: np.ndarray | None = None,
        translations: np.ndarray | None = None,
        fps: float | None = None,
        info: dict | None = None,
    ) -> "Motion":
        """A new motion on the same skeleton, position channels and rotation order, with
        the given (F, J, 4) rotations, (F, J, 3) translations (metres), fps or info in
        place of this one's (each defaults to this motion's; ``info`` to a copy).

        >>> from armocap.skeleton import Skeleton
        >>> m = Motion(Skeleton(["root"], np.array([-1]), np.zeros((1, 3))), 30.0, np.tile([0, 0, 0, 1.0], (2, 1, 1)),
        ...            np.zeros((2, 1, 3)))
        >>> m.replace(fps=60.0).fps, m.replace(fps=60.0).n_frames
        (60.0, 2)
        """
        return Motion(
            self.skeleton,
            self.fps if fps is None else fps,
            self.rotations if rotations is None else rotations,
            self.translations if translations is None else translations,
            self.position_channels,
            self.rotation_order,
            dict(self.info) if info is None else info,
        )

    @property
    def euler_channels(self) -> EulerChannels | None:
        """The BVH channels the motion was read from, while its quats are unmade."""
        return self._euler

    @property
    def n_frames(self) -> int:
        return self.translations.shape[0]

    @property
    def duration(self) -> float:
        """Seconds from the first to the last frame."""
        return (self.n_frames - 1) / self.fps if self.n_frames else 0.0

    def world(self) -> tuple[np.ndarray, np.ndarray]:
        """(F, J, 4) world rotation quats and (F, J, 3) world joint positions, metres."""
        return forward_kinematics(self.skeleton.parents, self.rotations, self.translations)

    def positions(self) -> np.ndarray:
        """(F, J, 3) world joint positions in metres."""
        return self.world()[1]


def _quats_from_channels(euler: EulerChannels) -> np.ndarray:
    from .euler import euler_to_quats

    n_frames, n_joints = euler.angles.shape[:2]
    if len(set(euler.orders)) == 1 and euler.orders[0]:  # one order for all: no gathers
        return euler_to_quats(euler.angles, euler.orders[0])
    q = np.zeros((n_frames, n_joints, 4))
    q[..., 3] = 1.0
    for order in set(o for o in euler.orders if o):
        cols = [j for j, o in enumerate(euler.orders) if o == order]
        q[:, cols] = euler_to_quats(euler.angles[:, cols], order)
    return q
