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


def scaled_take(seed, n_joints=8, n_frames=5, space="model", fps=30.0):
    """random_take with scale in every basis, as ARKit's transforms carry it with
    automatic skeleton scale estimation: each frame's joint bases scaled by a uniform
    factor in 0.8-1.25 (per joint and frame; translations unchanged), the anchor's basis
    by one factor in that range (which scales the whole figure, as anchor @ model says),
    the neutral pose's bases as well.

    Returns (take, expected world joint positions (F, J, 3) = anchor @ model, with the
    scaled matrices)."""
    take, _ = random_take(seed, n_joints, n_frames, "model", fps)
    rng = np.random.default_rng(seed + 7919)

    def scales(shape):
        # never within 1 % of 1: a basis within SCALE_TOLERANCE (1e-4) of orthonormal is taken
        # as rigid by design (float32 noise), and such a scale left the joints up to 1e-4 of a
        # bone's length off, beyond this test's 0.01 mm (hypothesis drew 0.999954 once)
        s = rng.uniform(0.8, 1.25, shape)
        return np.where(np.abs(s - 1.0) < 0.01, s + 0.02, s)

    model = take.transforms.copy()
    model[..., :3, :3] *= scales((n_frames, n_joints))[..., None, None]
    anchors = take.anchors.copy()
    anchors[:, :3, :3] *= scales(())  # one scale: a changing one changes the bones' lengths
    neutral_model = model_from_local_ref(take.parents, take.neutral_local)
    neutral_model[:, :3, :3] *= scales(n_joints)[:, None, None]
    neutral_local = neutral_model.copy()
    for j in range(1, n_joints):
        neutral_local[j] = np.linalg.inv(neutral_model[take.parents[j]]) @ neutral_model[j]
    transforms = model
    if space == "local":
        transforms = model.copy()
        for j in range(1, n_joints):
            transforms[:, j] = np.linalg.inv(model[:, take.parents[j]]) @ model[:, j]
    scaled = Take(take.names, take.parents, neutral_local, fps, take.times, anchors, transforms, space)
    return scaled, (anchors[:, None] @ model)[..., :3, 3]


def model_from_local_ref(parents, local):
    """(J, 4, 4) locals -> models, by plain loops (full 4x4 products)."""
    model = np.empty_like(local)
    for j in range(len(parents)):
        model[j] = local[j] if parents[j] < 0 else model[parents[j]] @ local[j]
    return model
