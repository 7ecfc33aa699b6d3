"""Resampling a motion sampled at irregular times to a constant frame rate."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np

from .machine import cores
from .motion import Motion
from .transforms import quat_slerp

_CHUNK = 2048  # output frames per chunk


def sample_times(times: np.ndarray, fps: float) -> np.ndarray:
    """(F,) increasing seconds -> (N,) seconds t0, t0 + 1/fps, ... up to the last time."""
    n = int(np.floor((times[-1] - times[0]) * fps + 1e-6)) + 1
    return times[0] + np.arange(n) / fps


def resample(motion: Motion, times: np.ndarray, fps: float) -> Motion:
    """Resample ``motion``, whose frame k was taken at ``times[k]`` seconds, to ``fps``.

    Rotations (F, J, 4) by SLERP between the two frames around each output time,
    translations (F, J, 3) linearly. Frames already on the grid (within a microsecond)
    are passed through unchanged.

    Returns a new Motion with N = floor((t_last - t_0) * fps) + 1 frames.
    """
    times = np.asarray(times, dtype=np.float64)
    out_t = sample_times(times, fps)
    if len(out_t) == len(times) and np.allclose(out_t, times, rtol=0.0, atol=1e-6):
        return motion.replace(fps=fps)
    if len(times) == 1:
        i0 = np.zeros(len(out_t), np.int64)
        i1, alpha = i0, np.zeros(len(out_t))
    else:
        i0 = np.clip(np.searchsorted(times, out_t, side="right") - 1, 0, len(times) - 2)
        i1 = i0 + 1
        alpha = np.clip((out_t - times[i0]) / (times[i1] - times[i0]), 0.0, 1.0)
    n_joints = motion.rotations.shape[1]
    rotations = np.empty((len(out_t), n_joints, 4))
    translations = np.empty((len(out_t), n_joints, 3))

    def resample_chunk(f0: int) -> None:
        rows = slice(f0, f0 + _CHUNK)
        a, b, w = i0[rows], i1[rows], alpha[rows]
        rotations[rows] = quat_slerp(motion.rotations[a], motion.rotations[b], w[:, None])
        translations[rows] = motion.translations[a] + w[:, None, None] * (
            motion.translations[b] - motion.translations[a]
        )

    # chunks keep temporaries in cache, and run on both cores (numpy releases the GIL)
    with ThreadPoolExecutor(max_workers=cores()) as pool:
        list(pool.map(resample_chunk, range(0, len(out_t), _CHUNK)))
    return motion.replace(rotations, translations, fps)
