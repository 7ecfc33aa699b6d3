"""Shared pieces of the little-endian binary take forms (armocap's own and .tmocap)."""

from __future__ import annotations

import struct

import numpy as np

from ..errors import ArmocapError


class Cursor:
    """Reads little-endian values from a bytes object, with file-and-offset errors."""

    def __init__(self, data: bytes, path: str):
        self.data, self.path, self.pos = data, path, 0

    def unpack(self, fmt: str, what: str) -> tuple:
        size = struct.calcsize("<" + fmt)
        if self.pos + size > len(self.data):
            raise ArmocapError(f"file ends inside the header, reading {what}", self.path, f"byte {self.pos}")
        out = struct.unpack_from("<" + fmt, self.data, self.pos)
        self.pos += size
        return out

    def floats(self, n: int, what: str) -> np.ndarray:
        if self.pos + 4 * n > len(self.data):
            raise ArmocapError(f"file ends inside the header, reading {what}", self.path, f"byte {self.pos}")
        out = np.frombuffer(self.data, "<f4", n, self.pos).astype(np.float64)
        self.pos += 4 * n
        return out

    def joints(self, n: int) -> tuple[list[str], np.ndarray]:
        """n times: u16 name length, UTF-8 name, i16 parent."""
        names, parents = [], []
        for j in range(n):
            (length,) = self.unpack("H", f"the name length of joint {j}")
            if self.pos + length > len(self.data):
                raise ArmocapError(f"file ends inside the name of joint {j}", self.path, f"byte {self.pos}")
            try:
                names.append(self.data[self.pos : self.pos + length].decode("utf-8"))
            except UnicodeDecodeError:
                raise ArmocapError(f"joint {j}'s name is not UTF-8", self.path, f"byte {self.pos}")
            self.pos += length
            parents.append(self.unpack("h", f"the parent of joint {j}")[0])
        return names, np.array(parents, np.int64)


def pack_joints(names: list[str], parents: np.ndarray) -> bytes:
    out = bytearray()
    for name, p in zip(names, parents):
        b = name.encode("utf-8")
        out += struct.pack("<H", len(b)) + b + struct.pack("<h", int(p))
    return bytes(out)


def frame_records(
    data: bytes, start: int, dtype: np.dtype, path: str, expected: int | None = None
) -> tuple[np.ndarray, list[str]]:
    """Fixed-size frame records from ``start`` to the end; a cut-off last record is
    dropped with a warning (a recorder killed mid-write)."""
    size = dtype.itemsize
    n, rest = divmod(len(data) - start, size)
    warnings = []
    if rest:
        warnings.append(f"{path}: the file ends inside frame {n} ({rest} of {size} bytes); {n} whole frames kept")
    if expected is not None and expected != n:
        warnings.append(f"{path}: the header promises {expected} frames, the file holds {n} whole ones")
    return np.frombuffer(data, dtype, n, start), warnings
