"""Import of ``.tmocap`` files, the format of the open-source iOS recorder tyrax-mocap
(its PROTOCOL.md). Little-endian, no padding:

    4s magic "TMCP", u32 version (1), u32 flags, f32 fps, u32 joint count J,
    u32 frame count, f32 duration;
    J x (u16 name length, UTF-8 name, i16 parent (-1 root));
    J x 16 f32 rest pose, LOCAL 4x4, column-major;
    per frame: f32 t, 16 f32 anchor WORLD 4x4, J x 16 f32 LOCAL 4x4 (column-major).
"""

from __future__ import annotations

import os

import numpy as np

from ..errors import ArmocapError
from ..skeleton import MAX_JOINTS
from ..take import Take, validate_take
from ..transforms import from_column_major
from .binary import Cursor, frame_records
from .files import read_bytes


def read_tmocap(path: str | os.PathLike) -> Take:
    """Read a ``.tmocap`` file into a validated Take (local transforms)."""
    path = os.fspath(path)
    data = read_bytes(path)
    cur = Cursor(data, path)
    (magic,) = cur.unpack("4s", "the magic")
    if magic != b"TMCP":
        raise ArmocapError("not a .tmocap file (bad magic)", path, "byte 0")
    version, _flags, fps, n_joints, n_frames, _duration = cur.unpack("IIfIIf", "the header")
    if version != 1:
        raise ArmocapError(f"unsupported .tmocap version {version}", path, "byte 4")
    if n_joints == 0 or n_joints > MAX_JOINTS:
        raise ArmocapError(f"implausible joint count {n_joints}", path, "byte 16")
    names, parents = cur.joints(n_joints)
    rest = from_column_major(cur.floats(16 * n_joints, "the rest pose").reshape(n_joints, 16))
    dtype = np.dtype([("t", "<f4"), ("anchor", "<f4", 16), ("joints", "<f4", (n_joints, 16))])
    records, warnings = frame_records(data, cur.pos, dtype, path, expected=n_frames)
    if len(records) == 0:
        raise ArmocapError("the file holds no frames", path, f"byte {cur.pos}")
    take = Take(
        names=names,
        parents=parents,
        neutral_local=rest,
        fps=float(fps),
        times=records["t"].astype(np.float64),
        anchors=from_column_major(records["anchor"]),
        transforms=from_column_major(records["joints"]),
        space="local",
        source={"format": "tmocap", "flags": int(_flags)},
        warnings=warnings,
    )
    return validate_take(take, path)
