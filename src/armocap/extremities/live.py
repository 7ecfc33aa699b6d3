"""The extremities a frame at a time, causally: what ``armocap serve`` and ``--preset
live`` add to each pose. The same solvers as offline on one row: the head from each
face observation as it arrives (checked with the torso at the image's own time, from a
short history of the poses shown) into a causal track of the head in the world that
each frame follows, held then faded once the faces stop (``head.LiveHead``); the feet by
``feet.LiveFeet``; the hands by the hand helper's per-frame class when it is there.

``mode`` "auto" stays inactive - the pose passes untouched - until the first frame that
carries an observation; "on" solves the feet from the first frame; "off" never runs.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from ..frame_kernels import FRAME_OPS
from ..skeleton import FrameFK, Skeleton
from ..vision import VisionObservations
from .evidence import MovedSince, resolve_camera
from .feet import LiveFeet
from .head import LiveHead, chain_indices

# How far back the torso's poses are kept for observations that lag their frame
# (Vision's 12-30 Hz queue: up to a few frames).
HISTORY_S = 0.5


def _live_hands(skeleton: Skeleton, fps: float, run: frozenset[str]):
    """The hand helper's per-frame solver (``hands.LiveHands``) for this skeleton and the
    hand solvers in ``run`` (extremities.hand_options), or None while that module is not there."""
    try:
        from .hands import LiveHands
    except ImportError:
        return None
    from . import hand_options

    return LiveHands(skeleton, fps, options=hand_options(run))


class LiveExtremities:
    """skeleton: the live pipeline's; fps: the stream's nominal rate; mode: see the
    module's docstring; solvers: the mode's solvers narrowed to these (the switches of
    ExtremityOptions.solvers), None: all of the mode's."""

    def __init__(self, skeleton: Skeleton, fps: float, mode: str = "auto", solvers: frozenset[str] | None = None):
        self.mode = mode
        self.active = mode == "on"
        names = skeleton.names
        self.fps = fps
        from . import solvers_for

        run = solvers_for(mode) if solvers is None else solvers_for(mode) & solvers
        self.chain = chain_indices(names) if "head" in run else None
        self.feet = LiveFeet(names, skeleton.rest_positions(), fps)
        need = [j for leg in self.feet.legs.values() if leg for j in leg]
        if self.chain is not None:
            need += [self.chain[0], *self.chain[1].tolist()]
        self.fk = FrameFK(skeleton.parents, skeleton.offsets, need or [0])
        self.head = LiveHead(fps)
        from . import HAND_SOLVERS

        self.hands = _live_hands(skeleton, fps, run) if HAND_SOLVERS & run else None
        from . import HAND_GROUPS, joint_group

        # the hand solver's wrist and finger columns (not the arms, which ARKit solves) and
        # which of them the stream has moved (then left as captured from that frame on)
        cols = self.hands.joints if self.hands is not None else np.zeros(0, np.int64)
        self._guarded = np.array([joint_group(names[j]) in HAND_GROUPS for j in cols], bool)
        self._hands_moved = MovedSince(len(cols))
        self._head = names.index("head_joint") if "head_joint" in names else None
        self._head_moved = MovedSince(1)
        self.solve_feet = "feet" in run
        self._obs: VisionObservations | None = None  # this frame's row, for the hands
        self._camera: np.ndarray | None = None
        self.history: deque = deque(maxlen=max(2, int(HISTORY_S * fps)))
        self.pending: deque = deque(maxlen=8)

    def _head_moves(self, q: np.ndarray) -> bool:
        """Whether the captured head_joint (q (K, 4)) has turned from its first frame's."""
        return self._head is not None and bool(self._head_moved.update(q[[self._head]])[0])

    def observe(self, obs: VisionObservations, camera: np.ndarray | None) -> None:
        """One frame's observations (a one-row VisionObservations), as it arrives;
        ``camera`` (4, 4) the carrying frame's world-from-camera pose or None (a tripod
        at ARKit's origin). Garbage is dropped; a face waits for its pose."""
        if self.mode == "off" or not obs.present[0]:
            return
        self.active = True
        self._obs, self._camera = obs, camera
        # (garbage was dropped and counted where the frame was read; what is left of it
        # the head solver's own checks refuse: non-finite, beyond pi, confidence above 1)
        if not obs.face_present()[0]:
            return
        cam, _ = resolve_camera(obs.camera[0], obs.intrinsics[0], camera, None)
        self.pending.append(
            (
                float(obs.time[0]),
                obs.face_angles[0],
                int(obs.orientation[0]),
                float(obs.face_confidence[0]),
                cam,
            )
        )

    def step(self, t: float, q: np.ndarray, root: np.ndarray) -> tuple[np.ndarray, dict[str, int]]:
        """One pose: ``t`` seconds, ``q`` (K, 4) local rotations and ``root`` (3,)
        metres in ARKit's world. Returns the pose's rotations (``q`` itself while
        inactive) and each solved group's source code."""
        if not self.active:
            return q, {}
        q = q.copy()
        rot, pos = self.fk(q, root)
        sources: dict[str, int] = {}
        if self.chain is not None and self._head_moves(q):
            self.chain = None  # ARKit never turns the head on its neck: a stream that does measured it
        if self.chain is not None:
            parent, chain = self.chain
            self.history.append(
                (t, FRAME_OPS.from_matrix(rot[parent][None])[0], q[chain].copy(), pos[chain[-1]].copy())
            )
            while self.pending and self.pending[0][0] <= t + 0.5 / self.fps:
                self._solve(*self.pending.popleft())
            # (the legs' FK does not depend on the neck)
            q[chain], sources["head"] = self.head.step(t, self.history[-1][1], q[chain])
        if self.hands is not None:
            own_k = self._obs.intrinsics[0] if self._obs is not None else None
            k = own_k if own_k is not None and np.isfinite(own_k).all() else None
            captured = q[self.hands.joints]
            q[self.hands.joints] = self.hands.step(t, q, root, self._obs, self._camera, k)
            # wrists and fingers the stream measures (they move) are left as captured
            measured = self._guarded & self._hands_moved.update(captured)
            q[self.hands.joints[measured]] = captured[measured]
            sources.update({g: int(c) for g, c in self.hands.source.items()})
            self._obs = None
        if self.feet.ok and self.solve_feet:
            legs = [j for leg in self.feet.legs.values() if leg for j in leg]
            world_q = np.zeros((len(q), 4))
            world_q[legs] = FRAME_OPS.from_matrix(rot[legs])
            feet = self.feet.step(q, world_q, pos)
            sources["left foot"], sources["right foot"] = feet["left"], feet["right"]
        return q, sources

    def _solve(self, t_obs: float, angles, orientation: int, confidence: float, camera: np.ndarray) -> None:
        """A face seen at ``t_obs``: checked with the torso of the pose nearest that time."""
        times = np.array([h[0] for h in self.history])
        k = int(np.argmin(np.abs(times - t_obs)))
        _, parent_q, chain_q, head_pos = self.history[k]
        self.head.add(t_obs, parent_q, chain_q, head_pos, camera, angles, orientation, confidence)
