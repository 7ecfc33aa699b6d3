"""Random takes for property tests, built with plain matrix products (no armocap code)."""

import numpy as np
from scipy.spatial.transform import Rotation

from armocap import Take


def rigid(rot, trans):
    m = np.zeros(rot.shape[:-2] + (4, 4))
    m[..., :3, :3] = rot
    m[..., :3, 3] = trans
    m[..., 3, 3] = 1.0
    return m


def random_take(seed, n_joints=8, n_frames=5, space="model", fps=30.0):
    """A take on a random tree with random (non-identity) neutral orientations, random
    local rotations every frame, constant bone vectors, a random anchor path.

    Returns (take, expected world joint positions (F, J, 3) = anchor @ model)."""
    rng = np.random.default_rng(seed)
    parents = np.array([-1] + [int(rng.integers(0, j)) for j in range(1, n_joints)])
    names = [f"j{k}" for k in range(n_joints)]
    n_rot = Rotation.random(n_joints, random_state=rng).as_matrix()
    n_rot[0] = np.eye(3)  # ARKit's root: model space is relative to it
    n_t = rng.normal(0, 0.25, (n_joints, 3))
    n_t[0] = 0
    neutral_local = rigid(n_rot, n_t)
    rots = Rotation.random(n_frames * n_joints, random_state=rng).as_matrix().reshape(n_frames, n_joints, 3, 3)
    rots[:, 0] = np.eye(3)
    local = rigid(rots, np.broadcast_to(n_t, (n_frames, n_joints, 3)))
    model = np.empty_like(local)
    for f in range(n_frames):
        for j in range(n_joints):
            model[f, j] = local[f, j] if parents[j] < 0 else model[f, parents[j]] @ local[f, j]
    anchors = rigid(Rotation.random(n_frames, random_state=rng).as_matrix(), rng.normal(0, 2, (n_frames, 3)))
    world = anchors[:, None] @ model
    times = np.arange(n_frames) / fps
    take = Take(names, parents, neutral_local, fps, times, anchors, model if space == "model" else local, space)
    return take, world[..., :3, 3]
