"""What the live protocols carry, decoded, and the live preset takes: a skeleton header
and frames (here, below the live link, so that ``clean.live_preset`` needs nothing of it).

Both are plain values the server hands on: the header becomes a take's header (and the
first line of the recording), a frame one row of a take.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..take import Take
from ..vision import VisionObservations


@dataclass
class LiveHeader:
    """names (J,), parents (J,) (-1 root), neutral_local (J, 4, 4) row-major metres (the
    T-pose relative to each parent), nominal fps, space of the frames' transforms
    ("local" or "model"), source facts (device, app), the protocol's name."""

    names: list[str]
    parents: np.ndarray
    neutral_local: np.ndarray
    fps: float
    space: str
    source: dict = field(default_factory=dict)
    protocol: str = ""


@dataclass
class LiveFrame:
    """One body frame: t seconds (the phone's clock), anchor (4, 4) world transform of
    the root, transforms (J, 4, 4) in the header's space, tracked, per-joint tracked
    flags (J,) or None, estimatedScaleFactor, sequence number (None: the protocol has
    none), camera (4, 4) world transform or None, vision: what Vision saw for this
    frame as one row of observations (armocap.vision.VisionObservations, garbage
    already dropped and counted in its ``dropped``) or None, extras the recording keeps
    as they came (intrinsics, tracking state)."""

    t: float
    anchor: np.ndarray
    transforms: np.ndarray
    tracked: bool = True
    joint_tracked: np.ndarray | None = None
    scale: float = 1.0
    seq: int | None = None
    camera: np.ndarray | None = None
    extras: dict = field(default_factory=dict)
    vision: VisionObservations | None = None


def take_of_header(header: LiveHeader) -> Take:
    """A one-frame take (identity transforms, writable) carrying the header: what the
    take's functions (header line, conversion of one frame) are given."""
    n = len(header.names)
    return Take(
        list(header.names),
        header.parents,
        header.neutral_local,
        header.fps,
        np.zeros(1),
        np.eye(4)[None],
        np.broadcast_to(np.eye(4), (1, n, 4, 4)).copy(),
        header.space,
        source=dict(header.source),
    )
