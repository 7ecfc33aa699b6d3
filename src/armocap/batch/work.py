"""One input of a batch, as a worker process runs it: read it, make the motion exactly
as ``armocap convert`` (or ``clean``) does, write every output atomically, and return
its record for the manifest (plain values)."""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import os
import shutil
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..convert import ConvertOptions
from . import storage
from .plan import Job, is_url


@dataclass(frozen=True)
class Settings:
    """What every input of the batch gets: output kinds ('.bvh', ...), the conversion's
    and (when cleaning) the cleaning's options, rig, BVH order and unit, the input BVH
    unit, whether to write report pages, the output folder and the input BVH up axis."""

    kinds: tuple[str, ...]
    convert: ConvertOptions
    clean: Any  # clean.pipeline.CleanOptions or None (imported lazily: a worker may not clean)
    rig: str | None
    rotation_order: str | None
    units: str | None
    input_units: str | float | None
    report: bool
    outdir: str
    input_up: str | None = None  # the input BVH's up axis (None: guessed from each figure)

    def key(self) -> str:
        """A digest of everything that changes the outputs: a re-run with other settings
        redoes every file."""
        doc = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name != "outdir"}
        doc["convert"] = dataclasses.asdict(self.convert)
        doc["clean"] = dataclasses.asdict(self.clean) if self.clean is not None else None
        return hashlib.sha256(json.dumps(doc, sort_keys=True, default=str).encode()).hexdigest()[:16]


def output_paths(job: Job, settings: Settings) -> list[str]:
    """The files ``job`` writes, relative to OUTDIR (POSIX)."""
    out = [job.stem + kind for kind in settings.kinds]
    if settings.report:
        out.append(job.stem + ".report.html")
    return out


@contextlib.contextmanager
def _local_copy(source: str):
    """A local path holding ``source`` (a URL is fetched to a temporary file with the
    same ending, so the reader is picked the same way)."""
    if not is_url(source):
        yield source
        return
    import fsspec

    name = source.rsplit("/", 1)[-1]
    folder = tempfile.mkdtemp(prefix="armocap-batch-")
    try:
        local = os.path.join(folder, name)
        with fsspec.open(source, "rb") as src, open(local, "wb") as dst:
            shutil.copyfileobj(src, dst, 1 << 20)
        yield local
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def process(task: tuple[Job, Settings]) -> dict:
    """Make every output of one job; returns its manifest record (status "ok"). Errors
    propagate (the engine turns them into the record's one-line error)."""
    from ..api import make_motion, summary_of, write_motion
    from ..io.formats import TAKE_STREAMS, kind_of, load, open_take
    from ..io.take_chunks import TakeChunks
    from ..motion import Motion
    from ..take import Take

    job, s = task
    t0 = time.perf_counter()
    remote = is_url(s.outdir)
    with (
        _local_copy(job.input) as local,
        tempfile.TemporaryDirectory(prefix="armocap-batch-") if remote else contextlib.nullcontext() as staging,
    ):
        data: Take | Motion | TakeChunks
        if s.clean is None and not s.report and kind_of(local) in TAKE_STREAMS:
            data = open_take(local)  # converted in a streaming pass: memory holds the motion, not the take
        else:  # cleaning and the report look at the whole take
            data = load(local, units=s.input_units, up=s.input_up)
        motion = make_motion(data, s.convert, s.clean, s.rig)
        timeline = None
        for rel in output_paths(job, s):
            # a URL's outputs are made locally (under their own names: glTF names its scene
            # after the file), then published; a folder's are written in place, atomically
            target = Path(str(staging)) / rel.rsplit("/", 1)[-1] if remote else Path(storage.join(s.outdir, rel))
            target.parent.mkdir(parents=True, exist_ok=True)
            if rel.endswith(".report.html"):
                timeline = _report(
                    data if isinstance(data, Take) else motion, motion if s.clean else None, target, job.input
                )
            else:
                write_motion(motion, target, s.rotation_order, s.units)
            if remote:
                storage.publish(str(target), s.outdir, rel)
    summary = summary_of(motion)
    cleaning = summary.get("cleaning", {})
    return {
        "input": job.input,
        "status": "ok",
        "error": None,
        "frames": summary["frames"],
        "duration_s": round(summary["duration_s"], 4),
        "fps": summary["fps"],
        "gaps": len(summary.get("gaps", [])),
        "lost_frames": summary.get("lost_frames", 0),
        "never_moving": list(summary.get("untracked", [])),
        "glitch_frames": cleaning.get("glitch_frames"),
        "warnings": summary["warnings"],
        "outputs": output_paths(job, s),
        "timeline": timeline,
        "seconds": round(time.perf_counter() - t0, 4),
        "size": job.size,
        "mtime_ns": job.mtime_ns,
        "settings": s.key(),
    }


def _report(raw, cleaned, target: Path, source: str) -> dict:
    """Write the take's report page; returns its timeline (seconds) for the index."""
    from ..lab.report import build_report_data, write_report

    data = build_report_data(raw, None, cleaned, title=f"armocap report: {source.rsplit('/', 1)[-1]}")
    write_report(data, target)  # atomically
    step_s = 1.0 / data["fps"]
    return {
        "length_s": data["frames"] * step_s,
        "lost": [[a * step_s, (b + 1) * step_s] for a, b in data["lost"]],
        "glitches": [[a * step_s, (b + 1) * step_s] for a, b in data["glitches"]],
    }
