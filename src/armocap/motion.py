"""Motion: a skeleton with world-aligned rest frames and per-frame local rotations.

This is what every writer takes. Zero rotation on every joint is the rest pose
(for motions made from ARKit takes: the neutral T-pose).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .skeleton import Skeleton, forward_kinematics


@dataclass
class Motion:
    """A motion at a constant frame rate.

    Attributes:
        skeleton: joint names, parents, rest offsets (metres), End Sites.
        fps: frames per second.
        rotations: (F, J, 4) local rotation quats (x, y, z, w) of each joint relative to
            its parent, in world-aligned rest frames (BVH semantics).
        translations: (F, J, 3) each joint's position in its parent's frame in metres;
            the root's is its world position. Equal to ``skeleton.offsets`` except on
            joints with position channels.
        position_channels: (J,) bools, the joints that carry position channels in BVH
            (the root always; every joint in some files, e.g. Bandai Namco's).
        rotation_order: the Euler order the motion came in, if any (a BVH's, e.g.
            "ZYX"); writers use it when no order is asked for.
        info: facts about how the motion was made (gaps, untracked joints, ...).
    """

    skeleton: Skeleton
    fps: float
    rotations: np.ndarray
    translations: np.ndarray
    position_channels: np.ndarray | None = None
    rotation_order: str | None = None
    info: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.rotations = np.asarray(self.rotations, dtype=np.float64)
        self.translations = np.asarray(self.translations, dtype=np.float64)
        if self.position_channels is None:
            self.position_channels = np.zeros(self.skeleton.n_joints, bool)
            self.position_channels[0] = True
        self.position_channels = np.asarray(self.position_channels, bool)
        self.fps = float(self.fps)

    @property
    def n_frames(self) -> int:
        return self.rotations.shape[0]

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
