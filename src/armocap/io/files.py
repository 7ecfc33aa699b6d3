"""File access shared by the readers and writers: reading with a clear error, and
writing all at once (to a temporary file beside the target, renamed at the end, so a
failed run never leaves a half-written file nor touches what was there)."""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path
from typing import BinaryIO, Iterator

from ..errors import ArmocapError


def open_for_reading(path: str) -> BinaryIO:
    """The file opened for reading (binary); an unreadable one raises ArmocapError naming it."""
    try:
        return open(path, "rb")
    except OSError as e:
        raise ArmocapError(f"cannot read: {e.strerror}", path)


def read_bytes(path: str) -> bytes:
    """The whole file; an unreadable one raises ArmocapError naming it."""
    with open_for_reading(path) as f:
        try:
            return f.read()
        except OSError as e:
            raise ArmocapError(f"cannot read: {e.strerror}", path)


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike) -> Iterator[BinaryIO]:
    """Open a temporary binary file next to ``path``; on success rename it to ``path``,
    on any exception delete it and leave ``path`` as it was."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent or ".")
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; a normal file is what users expect
        with os.fdopen(fd, "wb") as f:
            yield f
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
