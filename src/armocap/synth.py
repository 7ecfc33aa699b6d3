"""Synthetic takes: the inverse of the conversion, for the sample take and simulators.

Given BVH-space local rotations on a skeleton with a neutral pose, build what ARKit
would have recorded: the anchor (world transform of the root) and model transforms.
"""

from __future__ import annotations

import numpy as np

from .skeleton import forward_kinematics
from .take import Take, local_from_model, model_from_local
from .transforms import compose, quat_to_matrix, rigid_inverse


def take_from_rotations(
    names: list[str],
    parents: np.ndarray,
    neutral_local: np.ndarray,
    rotations: np.ndarray,
    root_positions: np.ndarray,
    times: np.ndarray,
    fps: float,
    space: str = "model",
) -> Take:
    """A take whose conversion gives back ``rotations`` and ``root_positions``.

    Args:
        names, parents: the skeleton (J joints).
        neutral_local: (J, 4, 4) neutral local transforms, metres.
        rotations: (F, J, 4) BVH-space local quats (world-aligned rest frames).
        root_positions: (F, 3) world position of the root, metres.
        times: (F,) seconds.
        fps: nominal rate.
        space: store "model" or "local" transforms in the take.
    """
    n_frames, n_joints = rotations.shape[:2]
    neutral_model = model_from_local(parents, neutral_local[None])[0]
    n_rot = neutral_model[:, :3, :3]
    n_pos = neutral_model[:, :3, 3]
    offsets = np.zeros((n_joints, 3))
    offsets[1:] = n_pos[1:] - n_pos[parents[1:]]
    translations = np.broadcast_to(offsets, (n_frames, n_joints, 3)).copy()
    translations[:, 0] = root_positions
    g_quat, positions = forward_kinematics(parents, rotations, translations)
    g = quat_to_matrix(g_quat)
    world = compose(g @ n_rot[None], positions)  # W_j = G_j N_j
    anchors = world[:, 0]
    model = rigid_inverse(anchors)[:, None] @ world
    transforms = model if space == "model" else local_from_model(parents, model)
    return Take(list(names), parents, neutral_local, fps, times, anchors, transforms, space)
