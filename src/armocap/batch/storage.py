"""Where a batch's outputs go: a folder (local or shared), or an fsspec URL (``s3://``,
``gs://``, ``file://`` ...). One home for writing a finished local file to its place
atomically and for asking whether an output is there.

On a URL, a file is put beside its final name (``.NAME.part``) and then moved onto it:
on object stores the object appears whole or not at all; on a file system the move is
a rename.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

from .plan import is_url


def join(outdir: str, rel: str) -> str:
    """``outdir``/``rel`` for a folder or a URL (``rel`` has POSIX separators)."""
    return f"{outdir.rstrip('/')}/{rel}" if is_url(outdir) else os.path.join(outdir, *rel.split("/"))


def _fs(url: str):
    import fsspec

    fs, _, (path,) = fsspec.get_fs_token_paths(url)
    return fs, path


def publish(local: str, outdir: str, rel: str) -> None:
    """Move the finished file ``local`` to ``outdir``/``rel``, atomically."""
    if not is_url(outdir):
        target = Path(join(outdir, rel))
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.move(local, target)  # a rename within one file system
        return
    fs, path = _fs(join(outdir, rel))
    parent, name = path.rsplit("/", 1) if "/" in path else ("", path)
    part = f"{parent}/.{name}.part" if parent else f".{name}.part"
    if parent:
        fs.makedirs(parent, exist_ok=True)
    fs.put_file(local, part)
    fs.mv(part, path)


def exists(outdir: str, rel: str) -> bool:
    if not is_url(outdir):
        return os.path.exists(join(outdir, rel))
    fs, path = _fs(join(outdir, rel))
    return fs.exists(path)
