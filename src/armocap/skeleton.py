"""Skeleton: joint names, parents and rest offsets; forward kinematics; tree checks.

A Skeleton's rest frames are world-aligned (the BVH convention): a joint's rest
offset is its position minus its parent's, in metres, in the world axes of the rest
pose (+Y up, character facing +Z, its left along +X). Joints are in topological
order: every parent comes before its children.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import compiled as _compiled
from .compiled import compiled
from .errors import ArmocapError
from .machine import cores, map_blocks, worker_pool
from .transforms import quat_apply, quat_multiply

_FK_CHUNK = 2048  # frames a thread takes at once: the temporaries stay in cache


@dataclass
class Skeleton:
    """names (J,), parents (J,) ints with -1 for the root, offsets (J, 3) metres.

    ``end_sites`` maps a joint index to the (3,) offset of its BVH End Site (the tip
    of a leaf bone), in the same world-aligned rest frame as ``offsets``.
    """

    names: list[str]
    parents: np.ndarray
    offsets: np.ndarray
    end_sites: dict[int, np.ndarray] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.names = list(self.names)
        self.parents = np.asarray(self.parents, dtype=np.int64)
        self.offsets = np.asarray(self.offsets, dtype=np.float64).reshape(-1, 3)

    @property
    def n_joints(self) -> int:
        return len(self.names)

    def index(self, name: str) -> int:
        return self.names.index(name)

    def children(self, j: int) -> list[int]:
        return [int(c) for c in np.flatnonzero(self.parents == j)]

    def leaves(self) -> list[int]:
        has_child = np.zeros(self.n_joints, bool)
        has_child[self.parents[self.parents >= 0]] = True
        return [int(j) for j in np.flatnonzero(~has_child)]

    def depth_levels(self) -> list[np.ndarray]:
        """Joint indices grouped by depth (root first), for level-wise batched FK."""
        return depth_levels(self.parents)

    def rest_positions(self) -> np.ndarray:
        """(J, 3) rest-pose joint positions in metres, root at the origin."""
        pos = np.zeros((self.n_joints, 3))
        for level in self.depth_levels()[1:]:
            pos[level] = pos[self.parents[level]] + self.offsets[level]
        return pos


def depth_levels(parents: np.ndarray) -> list[np.ndarray]:
    """(J,) parent indices in topological order -> joint indices grouped by depth."""
    parents = np.asarray(parents)
    depth = np.zeros(len(parents), np.int64)
    for j in range(len(parents)):  # J steps once per skeleton, not per frame
        if parents[j] >= 0:
            depth[j] = depth[parents[j]] + 1
    return [np.flatnonzero(depth == d) for d in range(depth.max() + 1)]


# More joints than any skeleton has (ARKit 91, a full-body rig with fingers and face a few
# hundred): a count beyond it is a damaged file, refused before it sizes any array.
MAX_JOINTS = 10_000


def validate_tree(names: list[str], parents: np.ndarray, file: str | None = None) -> None:
    """Raise ArmocapError unless names are unique and parents form one tree with the
    root first and every parent before its child, of at most MAX_JOINTS joints."""
    if len(names) == 0:
        raise ArmocapError("skeleton has no joints", file, "skeleton.joints")
    if len(names) > MAX_JOINTS:
        raise ArmocapError(f"{len(names)} joints; at most {MAX_JOINTS} are read", file, "skeleton.joints")
    if len(parents) != len(names):
        raise ArmocapError(
            f"skeleton has {len(names)} joint names but {len(parents)} parents", file, "skeleton.parents"
        )
    seen = set()
    for j, name in enumerate(names):
        if not isinstance(name, str) or not name:
            raise ArmocapError("joint name must be a non-empty string", file, f"skeleton.joints[{j}]")
        if name in seen:
            raise ArmocapError(f"joint name {name!r} appears twice", file, f"skeleton.joints[{j}]")
        seen.add(name)
    if parents[0] != -1:
        raise ArmocapError("the first joint must be the root (parent -1)", file, "skeleton.parents[0]")
    for j in range(1, len(parents)):
        p = parents[j]
        if not (0 <= p < j):
            raise ArmocapError(
                f"joint {names[j]} has parent {p}; every joint but the root needs a parent listed before it",
                file,
                f"skeleton.parents[{j}]",
            )


def forward_kinematics(
    parents: np.ndarray, rotations: np.ndarray, translations: np.ndarray, targets=None
) -> tuple[np.ndarray, np.ndarray]:
    """World rotations and positions of every joint (or of ``targets`` and their
    ancestors: the other joints' rows are NaN).

    Args:
        parents: (J,) parent indices, topological order, -1 for the root.
        rotations: (F, J, 4) local rotation quats (x, y, z, w) of each joint relative
            to its parent's frame.
        translations: (F, J, 3) each joint's position in its parent's frame, metres
            (the root's: in world).
        targets: joint indices whose world pose is wanted; None for all.

    Returns:
        (F, J, 4) world rotation quats and (F, J, 3) world positions in metres.

    >>> q = np.tile([0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4)], (1, 3, 1))  # 90 degrees about z
    >>> t = np.array([[[0.0, 0, 0], [1, 0, 0], [1, 0, 0]]])
    >>> forward_kinematics(np.array([-1, 0, 0]), q, t)[1].round(6).tolist()
    [[[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 1.0, 0.0]]]
    >>> bool(np.isnan(forward_kinematics(np.array([-1, 0, 0]), q, t, targets=[1])[1][0, 2]).all())
    True
    """
    parents = np.asarray(parents)
    n_frames, n_joints = rotations.shape[:2]
    world_q = np.empty((n_frames, n_joints, 4))
    world_p = np.empty((n_frames, n_joints, 3))
    levels = depth_levels(parents)
    need = np.ones(n_joints, bool) if targets is None else with_ancestors(parents, targets)
    levels = [level[need[level]] for level in levels]
    levels = [level for level in levels if len(level)]
    if n_frames > 1 and _compiled.worth(n_frames * n_joints):
        # one compiled loop over frames and joints, the frames split over the cores: the
        # numpy path's products and sums in the same order, so the same bits
        order = np.concatenate(levels).astype(np.int64)
        unused = np.flatnonzero(~need).astype(np.int64)
        rot = np.ascontiguousarray(rotations, dtype=np.float64)
        tr = np.ascontiguousarray(translations, dtype=np.float64)
        par = parents.astype(np.int64)
        map_blocks(lambda f: _fk_frames(rot[f], tr[f], par, order, unused, world_q[f], world_p[f]), n_frames)
        return world_q, world_p
    world_q[:, ~need] = np.nan
    world_p[:, ~need] = np.nan

    def run(f0: int) -> None:
        rows = slice(f0, f0 + _FK_CHUNK)
        wq, wp, rot, tr = world_q[rows], world_p[rows], rotations[rows], translations[rows]
        wq[:, levels[0]] = rot[:, levels[0]]
        wp[:, levels[0]] = tr[:, levels[0]]
        for level in levels[1:]:
            pq = wq[:, parents[level]]
            wp[:, level] = wp[:, parents[level]] + quat_apply(pq, tr[:, level])
            wq[:, level] = quat_multiply(pq, rot[:, level])

    starts = range(0, n_frames, _FK_CHUNK)
    if len(starts) > 1 and cores() > 1:  # frames are independent: chunks on every core
        with worker_pool() as pool:
            list(pool.map(run, starts))
    else:
        for f0 in starts:
            run(f0)
    return world_q, world_p


@compiled
def _fk_frames(rot, tr, parents, order, unused, wq, wp):
    """World rotations ``wq`` (F, J, 4) and positions ``wp`` (F, J, 3) of the joints in
    ``order`` (parents first) from local ``rot`` (F, J, 4) and ``tr`` (F, J, 3): the
    formulas of transforms.quat_apply and quat_multiply, term by term; the ``unused``
    joints' rows NaN."""
    for f in range(rot.shape[0]):
        for j in unused:
            for c in range(4):
                wq[f, j, c] = np.nan
            for c in range(3):
                wp[f, j, c] = np.nan
        for j in order:
            p = parents[j]
            if p < 0:
                for c in range(4):
                    wq[f, j, c] = rot[f, j, c]
                for c in range(3):
                    wp[f, j, c] = tr[f, j, c]
                continue
            ax, ay, az, aw = wq[f, p, 0], wq[f, p, 1], wq[f, p, 2], wq[f, p, 3]
            vx, vy, vz = tr[f, j, 0], tr[f, j, 1], tr[f, j, 2]
            tx, ty, tz = 2.0 * (ay * vz - az * vy), 2.0 * (az * vx - ax * vz), 2.0 * (ax * vy - ay * vx)
            wp[f, j, 0] = wp[f, p, 0] + (vx + aw * tx + (ay * tz - az * ty))
            wp[f, j, 1] = wp[f, p, 1] + (vy + aw * ty + (az * tx - ax * tz))
            wp[f, j, 2] = wp[f, p, 2] + (vz + aw * tz + (ax * ty - ay * tx))
            bx, by, bz, bw = rot[f, j, 0], rot[f, j, 1], rot[f, j, 2], rot[f, j, 3]
            wq[f, j, 0] = aw * bx + ax * bw + ay * bz - az * by
            wq[f, j, 1] = aw * by - ax * bz + ay * bw + az * bx
            wq[f, j, 2] = aw * bz + ax * by - ay * bx + az * bw
            wq[f, j, 3] = aw * bw - ax * bx - ay * by - az * bz


def with_ancestors(parents: np.ndarray, joints) -> np.ndarray:
    """(J,) bools: ``joints`` and every joint on their way to the root.

    >>> with_ancestors(np.array([-1, 0, 1, 0]), [2]).tolist()
    [True, True, True, False]
    """
    need = np.zeros(len(parents), bool)
    for j in joints:
        j = int(j)
        while j >= 0 and not need[j]:
            need[j] = True
            j = int(parents[j])
    return need


class FrameFK:
    """Forward kinematics of one frame over the joints that ``targets`` need (the
    targets and their ancestors): the live link's per-frame path. A frame's tree is a
    few dozen 3x3 products, where numpy's per-call overhead outweighs the arithmetic,
    so the chain runs as one compiled loop (armocap.frame_kernels).

    ``FrameFK(parents, offsets, targets)(q (J, 4), root (3,))`` returns world rotation
    matrices (J, 3, 3) and positions (J, 3), metres; rows of joints not needed are zero.
    """

    def __init__(self, parents: np.ndarray, offsets: np.ndarray, targets=None):
        parents = np.asarray(parents)
        need = with_ancestors(parents, range(len(parents)) if targets is None else targets)
        self.n = len(parents)
        self.joints = np.flatnonzero(need)
        index = {int(j): k for k, j in enumerate(self.joints)}
        self._parent = np.array([index.get(int(parents[j]), -1) for j in self.joints], np.int64)
        self._offset = np.ascontiguousarray(np.asarray(offsets, float)[self.joints])

    def __call__(self, q: np.ndarray, root: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        from .frame_kernels import frame_fk

        return frame_fk(q, self.joints, self._parent, self._offset, root, self.n)
