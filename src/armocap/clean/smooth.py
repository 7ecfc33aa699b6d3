"""Smoothing motions on rotations (never Euler channels) and root positions.

- ``moving_average``: the seed report's centred moving average, on sign-continuous
  quaternions (renormalised) - a baseline;
- ``butterworth``: zero-phase Butterworth low-pass in the tangent space: each
  joint's rotation is taken relative to a slowly moving base rotation (a one-second
  mean), the log map of the remainder is filtered forwards and backwards, and mapped
  back; positions are filtered directly;
- ``OneEuro``: the causal One Euro filter (Casiez et al., CHI 2012) on rotations and
  positions, fed a frame at a time (for live use), and ``one_euro`` over a motion.
"""

from __future__ import annotations

import numpy as np

# scipy.signal and scipy.ndimage cost 2-3 s to import on this machine (their docstrings
# are parsed at import): they are imported where a filter runs, not by every command
# that imports cleaning's settings (convert, for the extremities' feet settings).
from ..motion import Motion
from ..transforms import (
    compiled_rows,
    quat_continuous,
    quat_exp_after,
    quat_log_between,
    quat_slerp,
)

# The low-passes pass a constant unchanged. A signal that falls to exactly zero (the
# feet's corrections between contacts) leaves the filter's state decaying through
# subnormal numbers, which CPUs compute 10x slower or worse; this constant, added before
# and taken off after, keeps them normal, far below the last digit of any value above
# 1e-190 (those come out bit for bit as without it).
_DC_GUARD = 1e-200


def _zero_phase(sos: np.ndarray, x: np.ndarray, padlen: int) -> np.ndarray:
    """``sosfiltfilt`` along axis 0 of (F, ...) ``x``, odd padding, without subnormals."""
    from scipy.signal import sosfiltfilt

    y = sosfiltfilt(sos, x + _DC_GUARD, axis=0, padtype="odd", padlen=padlen)
    y -= _DC_GUARD  # in place: the filter's output is a new array
    return y


def _with(motion: Motion, rotations: np.ndarray, root: np.ndarray) -> Motion:
    translations = motion.translations.copy()
    translations[:, 0] = root
    return motion.replace(rotations, translations)


def moving_average(motion: Motion, window: int = 5) -> Motion:
    """Centred moving average over ``window`` frames of (F, J, 4) rotations (as
    sign-continuous quaternions, renormalised) and root positions."""
    from scipy.ndimage import uniform_filter1d

    q = quat_continuous(motion.rotations, axis=0)
    q = uniform_filter1d(q, window, axis=0, mode="nearest")
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    root = uniform_filter1d(motion.translations[:, 0], window, axis=0, mode="nearest")
    return _with(motion, q, root)


def tangent_residual(q: np.ndarray, fps: float) -> tuple[np.ndarray, np.ndarray]:
    """(F, J, 4) quats -> (base (F, J, 4), residual (F, J, 3) radians): each rotation
    relative to a slowly moving base (a one-second mean, far below any cut-off),
    through the log map; q = base * exp(residual)."""
    from scipy.ndimage import uniform_filter1d

    q = quat_continuous(q, axis=0)
    base = uniform_filter1d(q, max(3, int(fps)), axis=0, mode="nearest")
    if compiled_rows(q.size // 4):  # the steps below as one compiled loop
        from ..frame_kernels import _log_between

        residual = np.empty(q.shape[:-1] + (3,))
        _log_between(base.reshape(-1, 4), q.reshape(-1, 4), residual.reshape(-1, 3), True)
        return base, residual
    base /= np.linalg.norm(base, axis=-1, keepdims=True)
    return base, quat_log_between(base, q)


def smooth_tangent(
    base: np.ndarray, residual: np.ndarray, fps: float, cutoff_hz: np.ndarray | float, order: int = 2
) -> np.ndarray:
    """(F, J, 4) quats: the ``residual`` (F, J, 3) of ``tangent_residual`` low-passed at
    ``cutoff_hz`` (a number, or (J,) per joint) by a zero-phase Butterworth filter."""
    n = len(residual)
    if n < 3 * (order + 1) * 2:
        return quat_exp_after(base, residual)
    cut = np.broadcast_to(np.asarray(cutoff_hz, dtype=np.float64), (residual.shape[1],))
    out = np.empty_like(residual)
    padlen = min(3 * 2 * (order + 1), n - 1)
    groups = np.unique(cut)
    from scipy.signal import butter

    for c in groups:  # one filter per cut-off
        sos = butter(order, min(c / (fps / 2), 0.99), output="sos")
        if len(groups) == 1:  # every joint: no copies of the columns
            out = _zero_phase(sos, residual, padlen)
            break
        cols = np.flatnonzero(cut == c)
        out[:, cols] = _zero_phase(sos, np.take(residual, cols, axis=1), padlen)  # frames outermost
    return quat_exp_after(base, out)


def smooth_rotations_zero_phase(q: np.ndarray, fps: float, cutoff_hz: np.ndarray | float, order: int = 2) -> np.ndarray:
    """(F, J, 4) quats low-passed at ``cutoff_hz`` (a number, or (J,) per joint) with a
    zero-phase Butterworth filter in the tangent space of a slowly moving base."""
    return smooth_tangent(*tangent_residual(q, fps), fps, cutoff_hz, order)


def residual_noise_deg(residual: np.ndarray) -> np.ndarray:
    """(J,) robust estimate of each joint's frame-to-frame rotation noise, degrees, from
    the (F, J, 3) ``residual`` of ``tangent_residual``: the median absolute second
    difference (of a few thousand frames at most), scaled so that white noise of sd s per
    axis gives s. Human motion at 60 Hz hardly moves a second difference; noise does."""
    if len(residual) < 5:
        return np.zeros(residual.shape[1])
    step = max(1, (len(residual) - 2) // 4000)  # a few thousand frames are plenty
    d2 = (residual[2:] - 2 * residual[1:-1] + residual[:-2])[::step]
    mad = np.median(np.abs(d2 - np.median(d2, axis=0)), axis=0) / 0.6745 / np.sqrt(6.0)  # (J, 3)
    return np.degrees(np.sqrt(np.mean(mad**2, axis=-1)))


def smooth_positions_zero_phase(x: np.ndarray, fps: float, cutoff_hz: float, order: int = 2) -> np.ndarray:
    """(F, ...) positions low-passed with a zero-phase Butterworth filter."""
    if len(x) < 3 * (order + 1) * 2:
        return x.copy()
    from scipy.signal import butter

    sos = butter(order, min(cutoff_hz / (fps / 2), 0.99), output="sos")
    return _zero_phase(sos, x, min(3 * 2 * (order + 1), len(x) - 1))


def butterworth(motion: Motion, cutoff_hz: float = 6.0, order: int = 2) -> Motion:
    """Zero-phase Butterworth low-pass of every joint's rotation (tangent space) and of
    the root position."""
    q = smooth_rotations_zero_phase(motion.rotations, motion.fps, cutoff_hz, order)
    root = smooth_positions_zero_phase(motion.translations[:, 0], motion.fps, cutoff_hz, order)
    return _with(motion, q, root)


class OneEuro:
    """One Euro filter on J rotations and P positions, one frame at a time.

    Its cut-off rises with speed: ``min_cutoff`` Hz at rest (removes jitter),
    plus ``beta`` Hz per rad/s (or per m/s) so fast motion is not lagged.
    ``step(q (J, 4), p (P, 3))`` returns the filtered frame.
    """

    def __init__(
        self, fps: float, min_cutoff: float = 1.5, beta: float = 0.3, d_cutoff: float = 1.0, beta_position: float = 3.0
    ):
        self.dt = 1.0 / fps
        self.min_cutoff, self.beta, self.d_cutoff, self.beta_p = min_cutoff, beta, d_cutoff, beta_position
        # the filtered frame and its speeds; empty until the first frame
        self.started = False
        self.q = self.p = self.dq = self.dp = np.zeros(0)

    def _alpha(self, cutoff):
        tau = 1.0 / (2 * np.pi * cutoff)
        return 1.0 / (1.0 + tau / self.dt)

    def step(self, q: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        q = np.asarray(q, dtype=np.float64)
        p = np.asarray(p, dtype=np.float64)
        if not self.started:
            self.started = True
            self.q, self.p = q.copy(), p.copy()
            self.dq = np.zeros(q.shape[:-1])
            self.dp = np.zeros(p.shape[:-1])
            return self.q.copy(), self.p.copy()
        q = np.where(np.sum(q * self.q, axis=-1, keepdims=True) < 0, -q, q)
        speed = np.linalg.norm(quat_log_between(self.q, q), axis=-1) / self.dt
        a_d = self._alpha(self.d_cutoff)
        self.dq = self.dq + a_d * (speed - self.dq)
        alpha = self._alpha(self.min_cutoff + self.beta * self.dq)
        self.q = quat_slerp(self.q, q, alpha)
        v = np.linalg.norm(p - self.p, axis=-1) / self.dt
        self.dp = self.dp + a_d * (v - self.dp)
        alpha_p = self._alpha(self.min_cutoff + self.beta_p * self.dp)[..., None]
        self.p = self.p + alpha_p * (p - self.p)
        return self.q.copy(), self.p.copy()


def one_euro(motion: Motion, min_cutoff: float = 1.5, beta: float = 0.3) -> Motion:
    """The causal One Euro filter run over a motion (rotations and root position)."""
    f = OneEuro(motion.fps, min_cutoff, beta)
    q_out = np.empty_like(motion.rotations)
    p_out = np.empty((motion.n_frames, 3))
    rot, root = motion.rotations, motion.translations[:, 0]
    for t in range(motion.n_frames):  # causal by nature: the live path runs it the same way
        q_out[t], p = f.step(rot[t], root[t][None])
        p_out[t] = p[0]
    return _with(motion, q_out, p_out)
