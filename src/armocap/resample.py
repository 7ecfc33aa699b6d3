"""Resampling a motion sampled at irregular times to a constant frame rate."""

from __future__ import annotations

import numpy as np

from .machine import worker_pool
from .motion import Motion
from .transforms import compiled_rows, quat_slerp

_CHUNK = 2048  # output frames per chunk


def sample_times(times: np.ndarray, fps: float) -> np.ndarray:
    """(F,) increasing seconds -> (N,) seconds t0, t0 + 1/fps, ... up to the last time."""
    n = int(np.floor((times[-1] - times[0]) * fps + 1e-6)) + 1
    return times[0] + np.arange(n) / fps


def camera_clock(times: np.ndarray, fps: float, follow: float = 0.05, tolerance: float = 0.25) -> np.ndarray:
    """(F,) increasing frame stamps (seconds) -> (F,) the times on the camera's clock.

    A phone's camera delivers frames on a fixed clock (``fps``), but a recorder may
    stamp a frame off it (tyrax-mocap's headless path takes another frame's time):
    resampling by such stamps moves a limb by its speed times the stamp's error, every
    frame - it shakes. Each stamp within ``tolerance`` of a period of a slot of the
    clock is moved onto that slot, the clock following the stamps by ``follow`` of
    each difference (so a camera a little off its nominal rate is tracked); dropped
    frames skip slots; a stamp further off (a stall) restarts the clock on it. A stamp
    too early for the next slot is another frame's: it takes the next slot, unless the
    frame before skipped one - then that frame had the later frame's stamp, and goes
    back into the slot it skipped.

    >>> t = np.array([0.0, 1.0, 2.1, 2.9, 5.0]) / 60  # a frame dropped before the last
    >>> (camera_clock(t, 60.0) * 60).round(3).tolist()
    [0.0, 1.0, 2.005, 3.0, 5.0]
    """
    times = np.asarray(times, dtype=np.float64)
    out = times.copy()
    period = 1.0 / fps
    stamps = times.tolist()  # plain floats: one short step a frame
    clock = stamps[0]
    for k in range(1, len(stamps)):
        slots = round((stamps[k] - clock) * fps)
        if slots < 1:
            if k >= 2 and out[k - 1] - out[k - 2] > 1.5 * period:
                out[k - 1] -= period  # this stamp is the frame before's: the clock stays
            else:
                clock += period
        else:
            error = stamps[k] - clock - slots * period
            clock = clock + slots * period + follow * error if abs(error) <= tolerance * period else stamps[k]
        out[k] = clock
    return out


def resample(motion: Motion, times: np.ndarray, fps: float, grid: np.ndarray | None = None) -> Motion:
    """Resample ``motion``, whose frame k was taken at ``times[k]`` seconds, to ``fps``
    (see ``resample_arrays``; ``grid`` its output times).

    Returns a new Motion with N = floor((t_last - t_0) * fps) + 1 frames (``len(grid)``).
    """
    rotations, translations = resample_arrays(times, fps, motion.rotations, motion.translations, grid)
    return motion.replace(rotations, translations, fps)


def resample_arrays(
    times: np.ndarray, fps: float, rotations: np.ndarray, positions: np.ndarray, grid: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Frames taken at (F,) ``times`` (seconds) resampled to ``fps``: (F, J, 4) rotation
    quats by SLERP between the two frames around each output time, (F, P, 3) positions
    linearly. Frames already on the grid (within a microsecond) are passed through: the
    same arrays come back.

    Returns (N, J, 4) and (N, P, 3), N = floor((t_last - t_0) * fps) + 1; or at the (N,)
    seconds ``grid`` instead (``sample_times`` of other stamps: another path's grid), a
    time outside ``times`` holding the frame at that end.

    >>> q = np.array([[[0, 0, 0, 1.0]], [[0, 0, 1.0, 0]]])  # a half turn about z
    >>> r, p = resample_arrays(np.array([0.0, 1.0]), 2.0, q, np.array([[[0, 0, 0.0]], [[1.0, 0, 0]]]))
    >>> r[1].round(4).tolist(), p[1].tolist()
    ([[0.0, 0.0, 0.7071, 0.7071]], [[0.5, 0.0, 0.0]])
    """
    times = np.asarray(times, dtype=np.float64)
    out_t = sample_times(times, fps) if grid is None else np.asarray(grid, dtype=np.float64)
    if len(out_t) == len(times) and np.allclose(out_t, times, rtol=0.0, atol=1e-6):
        return rotations, positions
    if len(times) == 1:
        i0 = np.zeros(len(out_t), np.int64)
        i1, alpha = i0, np.zeros(len(out_t))
    else:
        i0 = np.clip(np.searchsorted(times, out_t, side="right") - 1, 0, len(times) - 2)
        i1 = i0 + 1
        alpha = np.clip((out_t - times[i0]) / (times[i1] - times[i0]), 0.0, 1.0)
    rot_out = np.empty((len(out_t),) + rotations.shape[1:])
    pos_out = np.empty((len(out_t),) + positions.shape[1:])

    fused = compiled_rows(len(out_t) * int(np.prod(rotations.shape[1:-1])))
    if fused:  # the SLERP below as one compiled loop, reading the frames in place
        from .frame_kernels import _resample_frames

        rotations = np.ascontiguousarray(rotations, dtype=np.float64)

    def resample_chunk(f0: int) -> None:
        rows = slice(f0, f0 + _CHUNK)
        a, b, w = i0[rows], i1[rows], alpha[rows]
        if fused:
            _resample_frames(rotations, a, b, w, rot_out[rows])
        else:
            rot_out[rows] = quat_slerp(rotations[a], rotations[b], w[:, None])
        pos_out[rows] = positions[a] + w[:, None, None] * (positions[b] - positions[a])

    # chunks keep temporaries in cache, and run on both cores (numpy releases the GIL)
    with worker_pool() as pool:
        list(pool.map(resample_chunk, range(0, len(out_t), _CHUNK)))
    return rot_out, pos_out
