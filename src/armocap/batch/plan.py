"""What a batch does: the inputs found, and the output files each one writes.

Inputs are files, folders (searched recursively) and glob patterns, local or fsspec
URLs (``s3://bucket/takes/``, ``file:///data/day1``). Outputs mirror the input tree:
``day1/alice/walk.take.jsonl`` given as part of the folder ``day1`` writes
``OUTDIR/alice/walk.bvh`` (and ``.glb`` ...); a file given by itself writes at the top of
OUTDIR. Two inputs that would write the same names (``walk.take.json`` beside
``walk.bvh``) keep their kind in the name: ``walk.take-json.bvh``, ``walk.bvh.bvh``.
"""

from __future__ import annotations

import glob
import os
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

from ..errors import ArmocapError
from ..io.formats import MOTION_KINDS, MOTION_WRITERS, TAKE_READERS

READABLE = tuple(TAKE_READERS) + tuple(MOTION_KINDS)  # what a batch picks up in a folder
OUTPUT_KINDS = {
    "bvh": ".bvh",
    "glb": ".glb",
    "gltf": ".gltf",
    "usdz": ".usdz",
    "usda": ".usda",
    "usdc": ".usdc",
    "fbx": ".fbx",
    "csv": ".csv",
    "parquet": ".parquet",
}


@dataclass(frozen=True)
class Job:
    """One input: where it is (a path or URL), the name its outputs take relative to
    OUTDIR without an ending (POSIX separators), its size in bytes and its modification
    time in nanoseconds (what a re-run compares)."""

    input: str
    stem: str
    size: int
    mtime_ns: int


def is_url(s: str) -> bool:
    return "://" in s and not os.path.exists(s)


def _kind(name: str) -> str | None:
    low = name.lower()
    return next((k for k in sorted(READABLE, key=len, reverse=True) if low.endswith(k)), None)


def output_kinds(to: str) -> list[str]:
    """``--to bvh,glb`` -> ['.bvh', '.glb'], in the order given, without repeats."""
    kinds = []
    for part in (p.strip().lower().lstrip(".") for p in to.split(",")):
        if part not in OUTPUT_KINDS:
            raise ArmocapError(f"--to: unknown output kind {part!r}; use {', '.join(OUTPUT_KINDS)}")
        if OUTPUT_KINDS[part] not in kinds:
            kinds.append(OUTPUT_KINDS[part])
    if not kinds:
        raise ArmocapError("--to needs at least one output kind")
    assert all(k in MOTION_WRITERS for k in kinds)
    return kinds


def _local(arg: str, outdir: Path) -> list[tuple[str, str]]:
    """(path, name relative to the argument's base) for a local file, folder or glob."""
    out = []
    outdir = outdir.resolve()
    if _is_glob(arg):
        base = _glob_base(arg)
        matches = sorted(glob.glob(arg, recursive=True))
        paths = [Path(m) for m in matches if os.path.isfile(m)]
    elif os.path.isdir(arg):
        base = Path(arg)
        paths = sorted(p for p in Path(arg).rglob("*") if p.is_file())
    elif os.path.isfile(arg):
        return [(arg, Path(arg).name)] if _kind(arg) else []
    else:
        raise ArmocapError("no such file or folder", arg)
    for p in paths:
        resolved = p.resolve()
        if resolved == outdir or outdir in resolved.parents:
            continue  # never pick up the batch's own outputs
        if _kind(p.name):
            out.append((str(p), p.relative_to(base).as_posix()))
    return out


def _is_glob(s: str) -> bool:
    return any(c in s for c in "*?[")


def _glob_base(pattern: str) -> Path:
    """The folder a glob pattern's matches are named relative to: its part before the
    first wildcard."""
    parts = Path(pattern).parts
    fixed = []
    for part in parts:
        if _is_glob(part):
            break
        fixed.append(part)
    return Path(*fixed) if fixed else Path(".")


def _remote(arg: str) -> list[tuple[str, str]]:
    try:
        import fsspec
    except ImportError:
        raise ArmocapError("URLs need fsspec: pip install 'armocap[dask]'", arg)
    fs, _, paths = fsspec.get_fs_token_paths(arg)  # a glob is expanded here
    protocol, rest = arg.split("://", 1)
    if _is_glob(arg):
        found, base = paths, PurePosixPath(_glob_base(rest).as_posix())
    elif paths and fs.isdir(paths[0]):
        found, base = sorted(fs.find(paths[0])), PurePosixPath(paths[0])
    else:  # one file
        found, base = [p for p in paths[:1] if fs.exists(p)], None
    out = []
    if not found:
        raise ArmocapError("no such file or folder", arg)
    for p in found:
        if _kind(p):
            rel = PurePosixPath(p).relative_to(base).as_posix() if base else PurePosixPath(p).name
            out.append((f"{protocol}://{p}", rel))
    return out


def plan(inputs: list[str], outdir: str | os.PathLike) -> list[Job]:
    """The jobs for ``inputs`` (files, folders, globs, URLs), in a stable order, with
    output stems unique within OUTDIR."""
    found: list[tuple[str, str]] = []
    for arg in inputs:
        found += _remote(arg) if is_url(arg) else _local(arg, Path(outdir))
    seen, unique = set(), []
    for path, rel in found:
        key = path if is_url(path) else str(Path(path).resolve())
        if key not in seen:
            seen.add(key)
            unique.append((path, rel))
    stems: dict[str, list] = {}
    for path, rel in unique:
        kind = _kind(rel)
        assert kind is not None  # found only files of the readable kinds
        stems.setdefault(rel[: len(rel) - len(kind)], []).append((path, rel, kind))
    jobs = []
    for stem, group in stems.items():
        for path, _rel, kind in group:
            name = stem if len(group) == 1 else stem + "." + kind.strip(".").replace(".", "-")
            size, mtime = _stat(path)
            jobs.append(Job(path, name, size, mtime))
    return sorted(jobs, key=lambda j: j.stem)


def _stat(path: str) -> tuple[int, int]:
    if is_url(path):
        import fsspec

        fs, _, (p,) = fsspec.get_fs_token_paths(path)
        info = fs.info(p)
        mtime = info.get("mtime") or info.get("LastModified") or info.get("created") or 0
        mtime = mtime.timestamp() if hasattr(mtime, "timestamp") else float(mtime)
        return int(info.get("size") or 0), int(mtime * 1e9)
    st = os.stat(path)
    return st.st_size, st.st_mtime_ns
