"""Frames the pipeline cannot use, found before it sees them: the protocols let a phone
send any float32 matrix, and a basis that is not a rotation (all zero, flattened,
mirrored) makes no quaternion - it would put NaN into the cleaner's state for good.
Such a frame is dropped and counted (``degenerate`` in the server's status), as a
malformed message is; the connection goes on.

>>> import numpy as np
>>> from armocap.clean.live_frame import LiveFrame
>>> frame_fault(LiveFrame(0.0, np.eye(4), np.zeros((3, 4, 4))))
'joint 0: a basis that is not a scaled rotation (scale 0, volume 0)'
"""

from __future__ import annotations

import numpy as np

from ..clean.live_frame import LiveFrame
from ..errors import DegenerateFrame  # raised here and by the live preset (imported from here too)

# ARKit's bases carry the body's scale (estimatedScaleFactor, about 1); these bounds keep
# every basis the conversion can make a rotation of (a polar decomposition), far from both
MIN_SCALE, MAX_SCALE = 1e-2, 1e2
# det / scale^3: 1 for a scaled rotation, 0 for a flattened basis, negative for a mirrored one
MIN_VOLUME = 0.5


def frame_fault(frame: LiveFrame) -> str | None:
    """What makes ``frame`` unusable - a number that is not finite, an anchor or joint
    basis (the 3x3 part of its (4, 4) transforms, metres) that is not a rotation times a
    scale in [MIN_SCALE, MAX_SCALE] - or None for a usable frame. Frames marked not
    tracked are usable as they are (the pipeline holds the last pose)."""
    if not frame.tracked:
        return None
    m = np.concatenate([frame.anchor[None], frame.transforms])
    if not np.isfinite(m).all():
        return "a number that is not finite"
    a = m[:, :3, :3]
    s2 = np.einsum("kij,kij->k", a, a) / 3.0  # the mean squared scale of the basis' rows
    volume = np.linalg.det(a) / np.maximum(s2, 1e-30) ** 1.5  # (a zero basis: volume 0)
    bad = ~((s2 >= MIN_SCALE**2) & (s2 <= MAX_SCALE**2) & (volume >= MIN_VOLUME))
    if not bad.any():
        return None
    k = int(np.flatnonzero(bad)[0])
    what = "the anchor" if k == 0 else f"joint {k - 1}"
    return f"{what}: a basis that is not a scaled rotation (scale {np.sqrt(s2[k]):.3g}, volume {volume[k]:.3g})"


def check_frame(frame: LiveFrame) -> None:
    """DegenerateFrame naming the fault of an unusable frame (see ``frame_fault``)."""
    fault = frame_fault(frame)
    if fault is not None:
        raise DegenerateFrame(fault)
