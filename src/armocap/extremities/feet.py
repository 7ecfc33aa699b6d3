"""Ankles and toes with no camera evidence: the floor during contacts, the leg's swing
between them.

ARKit freezes the ankle to the shin and the toes to the foot, so its foot pitches with
every swing of the shin - through the floor while the foot stands on it. Here:

- **In contact** (the cleaning feet stage's contacts and floor: ``clean.feet``'s
  ``foot_contacts`` and ``fit_floor``, one definition) the foot lies flat on the fitted
  floor, keeping its heading (a turn about +Y only); where the ankle is above its
  planted height (the heel rising before toe-off) the foot pivots on the ball of the
  foot, pitched down just enough for the toes joint to stay on the floor, and the toes
  stay flat on it.
- **Between contacts** the foot keeps ARKit's rigid-to-the-shin pose (right at heel
  strike: the shin inclined forward pitches the toes up, the ankle about neutral, as
  gait studies find) plus a plantarflexion that grows as the shin swings behind the
  body (toe-off: the ankle pushes off, ``SWING_PLANTAR_GAIN`` of the shin's backward
  lean), blended smoothly into and out of the contacts.
- Everything within the ankle's and toes' limits (ANKLE_LIMITS_DEG, TOE_LIMITS_DEG).
- Only a frozen foot is solved: a side whose captured ankle or toes move (a source
  that measured them, a flawless capture) is left as it is (``is_frozen``).

The contact test and the heel's height read the ankles and toes averaged over
``ANKLE_SMOOTH_S`` (``smooth_frames``): ARKit's ankle wanders by centimetres from frame
to frame (the leg's rotation noise over its length), which over the contact test's tenth
of a second reads as more than its 0.6 m/s and as a heel that lifts; on the lab's
walks the raw test found 58 % of the truth's contact frames, the averaged one 81 %
(medians over 12 feet, tripod; docs/extremities.md).

The rows functions work on N frames at once: the offline solve gives them every frame,
the live one (``LiveFeet``) one frame, with a causal contact.
"""

from __future__ import annotations

import numpy as np

from ..clean.feet import (
    FeetParams,
    _blend,
    contact_candidates,
    fit_floor,
    foot_contacts,
    leg_joints,
    rest_ankle_height,
    speed_span,
)
from ..motion import Motion
from ..transforms import quat_apply, quat_between, quat_multiply
from .evidence import SOURCE_ARKIT, SOURCE_FLOOR, SOURCE_LEG, MovedSince, is_frozen

# The foot relative to the shin and the toes relative to the foot, degrees, intrinsic
# YXZ about the rest frame's axes: yaw about +Y (ab/adduction), pitch about +X
# (positive: toes down, plantarflexion; negative: dorsiflexion / toe extension), roll
# about +Z (inversion and eversion, taken alike for both feet). Ranges of motion as in
# clinical references (ankle ~20-30 dorsiflexion, ~50 plantarflexion; the big toe's MTP
# joint ~60-70 extension, ~30 flexion).
ANKLE_LIMITS_DEG = {"yaw": (-25.0, 25.0), "pitch": (-25.0, 50.0), "roll": (-25.0, 25.0)}
TOE_LIMITS_DEG = {"yaw": (-5.0, 5.0), "pitch": (-60.0, 30.0), "roll": (-5.0, 5.0)}
_ANKLE = np.radians([ANKLE_LIMITS_DEG[k] for k in ("yaw", "pitch", "roll")])
_TOE = np.radians([TOE_LIMITS_DEG[k] for k in ("yaw", "pitch", "roll")])
# Between contacts: extra plantarflexion per radian of the shin's lean behind the knee
# (at toe-off the shank leans back ~50 deg and the ankle is ~15 deg plantarflexed).
SWING_PLANTAR_GAIN = 0.3
# The heel counts as raised once the ankle is this far above its planted height (ARKit's
# ankle heights jitter by about a centimetre).
HEEL_DEAD_BAND_M = 0.01
# The span the ankles and toes are averaged over before the contact test and the heel's
# height (see the module's docstring): centred offline, the last frames live.
ANKLE_SMOOTH_S = 0.1
# Live, a side is solved once its captured foot has stayed frozen this long (nothing later
# is known: a foot that a source measures moves within it and is never touched).
FROZEN_WAIT_S = 0.1


def smooth_frames(fps: float) -> int:
    """Frames (odd) the ankles and toes are averaged over: ANKLE_SMOOTH_S at ``fps``."""
    return 2 * max(0, round(0.5 * ANKLE_SMOOTH_S * fps)) + 1


def smoothed(x: np.ndarray, fps: float) -> np.ndarray:
    """(F, ...) positions (metres) averaged over ``smooth_frames`` centred on each frame
    (the take's ends repeated): the offline side of LiveFeet's trailing mean."""
    from scipy.ndimage import uniform_filter1d  # here: see clean/smooth.py

    return uniform_filter1d(np.asarray(x, float), smooth_frames(fps), axis=0, mode="nearest")


def foot_rows(
    leg_world: np.ndarray,
    foot_q: np.ndarray,
    toes_q: np.ndarray,
    shin: np.ndarray,
    ankle_height: np.ndarray,
    weight: np.ndarray,
    planted_height: float,
    ball: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """The foot's and toes' local rotations on N frames (one compiled loop,
    frame_kernels._foot_rows, for the offline and the live solve alike).

    Args:
        leg_world: (N, 4) the shin's (``leg_joint``'s) world rotation.
        foot_q, toes_q: (N, 4) the captured local rotations of the foot and the toes.
        shin: (N, 3) knee to ankle, metres, world.
        ankle_height: (N,) the ankle above the fitted floor, metres.
        weight: (N,) in [0, 1], the contact's blend weight (1: in contact).
        planted_height: metres, the ankle above the floor when the foot is planted.
        ball: (3,) the toes joint from the ankle in the rest pose, metres.

    Returns:
        (N, 4) foot and (N, 4) toes local rotations, within the limits. Per row: the
        captured foot C = leg @ foot and its heading H (a turn about +Y); in contact
        H @ Rx(pivot), the pivot the plantarflexion that keeps the ball of the foot on
        the floor once the ankle is more than HEEL_DEAD_BAND_M above its planted
        height (0 below: flat); between contacts C @ Rx(SWING_PLANTAR_GAIN * the
        shin's lean behind the knee); SLERPed by ``weight``, made relative to the shin
        and clamped; the toes SLERPed by ``weight`` from their captured rotation to
        flat on the floor (H), clamped.
    """
    from ..frame_kernels import _foot_rows

    rows = [np.ascontiguousarray(a, dtype=np.float64) for a in (leg_world, foot_q, toes_q, shin, ankle_height, weight)]
    shape = np.array([planted_height, ball[1], ball[2], SWING_PLANTAR_GAIN, HEEL_DEAD_BAND_M], float)
    foot, toes = np.empty((len(rows[0]), 4)), np.empty((len(rows[0]), 4))
    _foot_rows(*rows, shape, _ANKLE.ravel(), _TOE.ravel(), foot, toes)
    return foot, toes


def foot_sources(contact: np.ndarray) -> np.ndarray:
    """(F,) int8: SOURCE_FLOOR on contact frames, SOURCE_LEG elsewhere."""
    return np.where(contact, SOURCE_FLOOR, SOURCE_LEG).astype(np.int8)


def ankle_floor(ankles: np.ndarray, planted: float) -> float:
    """The floor under planted ankles: ``fit_floor`` of the ankles' (F, 2, 3) positions
    (metres) less their planted height. Fitted on the toes (as foot locking does), the
    floor of a take with ARKit's frozen ankles lies low by however far the rigid foot's
    toes dip through it at push-off; the ankles stand at their planted height."""
    return fit_floor(ankles) - planted


def planted_floor(ankle_y: np.ndarray, contact: np.ndarray, planted: float, first_guess: float) -> float:
    """The floor where the ankles stand at their planted height on their contacts: the
    median of ``ankle_y`` (N, 2) metres over the ``contact`` (N, 2) frames less
    ``planted``; ``first_guess`` (the contacts' floor, ``ankle_floor``) without any.

    ``ankle_floor`` takes the lowest ankles of each second, and on a capture those are
    ARKit's glitches (a leg thrown down for a few frames) and the low side of its jitter:
    on the lab's captures the planted ankles stood 4-8 cm above it (bench/extremities.py),
    so every contact read as a heel raised and the foot pivoted 13-45 deg (median) on its
    toes. Found with that floor, the contacts say where the ankles stand."""
    on = np.asarray(ankle_y)[np.asarray(contact, bool)]
    return float(np.median(on)) - planted if len(on) else first_guess


def to_floor_frame(normal: np.ndarray | None) -> np.ndarray | None:
    """(4,) the rotation taking the world onto a frame whose +Y is the floor's unit
    ``normal`` (3,), the shortest turn; None for a level floor (None or +Y). A sloped
    floor is a level one in that frame: the feet are solved there (the joints' local
    rotations do not depend on the world's frame)."""
    if normal is None:
        return None
    n = np.asarray(normal, float)
    if n.shape != (3,) or not np.isfinite(n).all() or np.linalg.norm(n) < 1e-9:
        raise ValueError(f"a floor normal is a finite, non-zero 3-vector, not {normal!r}")
    n = n / np.linalg.norm(n)
    if n[1] > 1.0 - 1e-15:
        return None
    return quat_between(n, np.array([0.0, 1.0, 0.0]))


def solve_feet(motion: Motion, params: FeetParams | None = None, normal: np.ndarray | None = None) -> dict | None:
    """Solve the ankles and toes of ``motion`` in place (see the module's docstring).

    Args:
        motion: any world (metres, +Y up); ARKit's leg names (upLeg, leg, foot, toes).
        params: the cleaning feet stage's contact settings (clean.feet.FeetParams).
        normal: (3,) the floor's normal in the motion's world, None: level (+Y; ARKit's
            world is gravity-aligned). The floor's height is fitted along it.

    Returns:
        None without ARKit's leg names; else {"floor_m": the fitted floor's height
        (metres, the motion's world; along ``normal`` when given), "left"/"right": (F,) int8 source codes
        (SOURCE_FLOOR in contact, SOURCE_LEG between; SOURCE_ARKIT throughout on a
        side whose captured foot or toes move, which is left as it is),
        "contact_frames": per side, "moving": the sides left as they are}.
    """
    p = params or FeetParams()
    p.check()
    names = motion.skeleton.names
    legs = {s: leg_joints(names, s) for s in ("left", "right")}
    if any(v is None for v in legs.values()):
        return None
    world_q, pos = motion.world()
    turn = to_floor_frame(normal)
    if turn is not None:
        world_q = quat_multiply(np.broadcast_to(turn, world_q.shape), world_q)
        pos = quat_apply(turn, pos)
    rest = motion.skeleton.rest_positions()
    left, right = legs["left"], legs["right"]
    assert left is not None and right is not None
    # the ankles and toes the contacts and the heel read (see the module's docstring)
    feet = [left[2], right[2], left[3], right[3]]
    calm = pos.copy()
    calm[:, feet] = smoothed(pos[:, feet], motion.fps)
    planted = rest_ankle_height(rest, left[2], left[3])
    guess = ankle_floor(calm[:, [left[2], right[2]]], planted)
    first = [foot_contacts(calm[:, j[2]], calm[:, j[3]], motion.fps, guess, planted, p) for j in (left, right)]
    floor = planted_floor(calm[:, [left[2], right[2]], 1], np.stack(first, axis=1), planted, guess)
    q = motion.rotations
    out: dict = {"floor_m": floor, "contact_frames": {}, "moving": []}
    for side, joints in legs.items():
        assert joints is not None
        _hip, knee, ankle, toe = joints
        if not (is_frozen(q[:, ankle]) and is_frozen(q[:, toe])):
            out[side] = np.full(motion.n_frames, SOURCE_ARKIT, np.int8)
            out["contact_frames"][side] = 0
            out["moving"].append(side)
            continue
        planted = rest_ankle_height(rest, ankle, toe)
        contact = foot_contacts(calm[:, ankle], calm[:, toe], motion.fps, floor, planted, p)
        weight = _blend(contact, p.blend_frames)
        q[:, ankle], q[:, toe] = foot_rows(
            world_q[:, knee],
            q[:, ankle],
            q[:, toe],
            pos[:, ankle] - pos[:, knee],
            calm[:, ankle, 1] - floor,
            weight,
            planted,
            rest[toe] - rest[ankle],
        )
        out[side] = foot_sources(contact)
        out["contact_frames"][side] = int(contact.sum())
    return out


class _Ring:
    """The last ``size`` rows of shape ``row`` in a preallocated array (a deque of arrays
    costs a conversion each frame): ``push`` one, ``rows()`` the kept ones oldest first,
    ``last(k)`` the k-th newest (0: the newest)."""

    def __init__(self, size: int, row: tuple[int, ...]):
        self.a = np.zeros((size, *row))
        self.n = self.i = 0

    def push(self, x) -> None:
        self.a[self.i] = x
        self.i = (self.i + 1) % len(self.a)
        self.n = min(self.n + 1, len(self.a))

    def rows(self) -> np.ndarray:
        return self.a[: self.n] if self.n < len(self.a) else np.roll(self.a, -self.i, axis=0)

    def last(self, k: int = 0) -> np.ndarray:
        return self.a[(self.i - 1 - k) % len(self.a)]


class LiveFeet:
    """The ankles and toes a frame at a time, causally: the cleaning stage's raw contact
    test (``contact_candidates``) on each frame's ankles and toes averaged over the last
    ``smooth_frames`` (the trailing side of the offline ``smoothed``), the ankle's speed
    over the tenth of a second ending at the frame (not centred on it: nothing after it
    is known), a contact starting once the test has held for ``min_contact_s`` (the
    causal side of ``foot_contacts``' opening) and ending when it fails; the blend
    weight ramps in and out over ``blend_frames``; the floor is the one under the
    ankles of the last seconds (``_fit_floor``, refitted once a second). A side whose
    captured foot or toes move away from their first frame's (``is_frozen``) is left as
    it is from that frame on; none is solved before they have stayed frozen for
    FROZEN_WAIT_S."""

    def __init__(self, names: list[str], rest: np.ndarray, fps: float, params: FeetParams | None = None):
        self.p = params or FeetParams()
        self.fps = fps
        self.legs = {s: leg_joints(names, s) for s in ("left", "right")}
        self.ok = all(v is not None for v in self.legs.values())
        self.rest = rest
        self.span = 2 * speed_span(fps)
        self.raw = _Ring(smooth_frames(fps), (4, 3))  # ankles and toes of the last frames
        self._sum = np.zeros((4, 3))
        self.recent = _Ring(self.span + 1, (2, 3))  # averaged ankles of the last frames
        # the last seconds, for the floor: averaged ankles (2, 3), toes' heights (2), speeds (2)
        self.window = _Ring(int(4 * fps), (10,))
        self.need = max(1, int(self.p.min_contact_s * fps))
        self.held = {s: 0 for s in self.legs}
        self.weight = {s: 0.0 for s in self.legs}
        self._moved = MovedSince(4)  # the captured feet and toes against the first frame's
        self.moving: set[str] = set()
        self.floor: float | None = None
        self._since_fit = 0
        self._wait = max(1, round(FROZEN_WAIT_S * fps))  # frames a side must stay frozen first
        self._seen = 0
        if self.ok:
            left, right = self.legs["left"], self.legs["right"]
            assert left is not None and right is not None
            self.planted = rest_ankle_height(rest, left[2], left[3])
            self.ball = rest[left[3]] - rest[left[2]]
            self.knees, self.ank, self.toe = [left[1], right[1]], [left[2], right[2]], [left[3], right[3]]

    def step(self, q: np.ndarray, world_q: np.ndarray, pos: np.ndarray) -> dict[str, int]:
        """Solve one frame in place: ``q`` (J, 4) local rotations, ``world_q`` (J, 4) and
        ``pos`` (J, 3) the frame's world rotations and positions (metres; only the legs'
        rows are read). Returns each side's source code."""
        if not self.ok:
            return {}
        knees, ank, toe = self.knees, self.ank, self.toe
        sides = ("left", "right")
        if len(self.moving) < 2:  # is_frozen against the first frame, both sides at once
            moved = self._moved.update(q[ank + toe])
            for k, side in enumerate(sides):
                if moved[k] or moved[k + 2]:
                    self.moving.add(side)
        now_pos = pos[ank + toe]
        if self.raw.n == len(self.raw.a):  # the running sum of the kept rows
            self._sum -= self.raw.a[self.raw.i]
        self._sum += now_pos
        self.raw.push(now_pos)
        calm = self._sum / self.raw.n  # (4, 3): ankles, toes
        ankles = calm[:2]
        self.recent.push(ankles)
        span = self.recent.n - 1
        speed = np.zeros(2)
        if span:
            speed = np.linalg.norm(self.recent.last() - self.recent.last(span), axis=-1) * self.fps / span
        self.window.push(np.concatenate([ankles.ravel(), calm[2:, 1], speed]))
        self._since_fit += 1
        if self.floor is None or self._since_fit >= self.fps:  # it changes slowly
            self.floor = self._fit_floor()
            self._since_fit = 0
        raw = contact_candidates(ankles[:, 1], calm[2:, 1], speed, self.floor, self.planted, self.p)
        out = {}
        step = 1.0 / (self.p.blend_frames + 1)
        weights = np.empty(2)
        for k, side in enumerate(sides):
            self.held[side] = self.held[side] + 1 if raw[k] else 0
            contact = self.held[side] >= self.need
            weights[k] = self.weight[side] = min(max(self.weight[side] + (step if contact else -step), 0.0), 1.0)
            out[side] = SOURCE_FLOOR if contact else SOURCE_LEG
        # both feet in one call (the ball's y and z, all the kernel reads, are alike on both sides)
        foot, toes = foot_rows(
            world_q[knees],
            q[ank],
            q[toe],
            pos[ank] - pos[knees],
            ankles[:, 1] - self.floor,
            weights,
            self.planted,
            self.ball,
        )
        self._seen += 1
        for k, side in enumerate(sides):
            if side in self.moving or self._seen <= self._wait:
                out[side] = SOURCE_ARKIT
            else:
                q[ank[k]], q[toe[k]] = foot[k], toes[k]
        return out

    def _fit_floor(self) -> float:
        """``planted_floor`` of the last seconds: the raw contact test on the floor
        ``ankle_floor`` finds there, then the median of those frames' ankles."""
        rows = self.window.rows()
        ankles, toes_y, speed = rows[:, :6].reshape(-1, 2, 3), rows[:, 6:8], rows[:, 8:]
        guess = ankle_floor(ankles, self.planted)
        cand = contact_candidates(ankles[..., 1], toes_y, speed, guess, self.planted, self.p)
        return planted_floor(ankles[..., 1], cand, self.planted, guess)
