"""``armocap batch``: convert and clean many takes and BVH files, on all cores or on a
Dask cluster, resumable, with a manifest.

    from armocap.batch import run_batch, Settings
    result = run_batch(["day1/"], settings, jobs=2)

Data flows one way: ``plan`` (inputs -> jobs) -> ``engines.fan_out`` (jobs -> records,
``work.process`` in the workers) -> ``manifest`` (records -> files) -> ``index`` (the
report page).
"""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from .engines import default_jobs, fan_out
from .manifest import Manifest
from .plan import Job, is_url, output_kinds, plan
from .work import Settings, output_paths, process

__all__ = ["BatchResult", "Settings", "default_jobs", "output_kinds", "run_batch"]


@dataclass
class BatchResult:
    """What a run did: records of this run's inputs (status ok, failed or skipped), the
    wall time in seconds, and the index page's path when written."""

    records: list[dict]
    seconds: float
    index: str | None = None
    counts: dict = field(default_factory=dict)

    @property
    def failed(self) -> list[dict]:
        return [r for r in self.records if r["status"] == "failed"]


def default_state(outdir: str) -> str:
    """Where the manifest of a batch into ``outdir`` lives: the folder itself, or for a
    URL a local folder named after it (``./.armocap-batch/<digest>``)."""
    if not is_url(outdir):
        return outdir
    import hashlib

    return os.path.join(".armocap-batch", hashlib.sha256(outdir.encode()).hexdigest()[:16])


def run_batch(
    inputs: list[str],
    settings: Settings,
    jobs: int | None = None,
    scheduler: str | None = None,
    force: bool = False,
    progress: Callable[[int, int, dict], None] | None = None,
    state: str | None = None,
) -> BatchResult:
    """Run the batch: every input found in ``inputs`` whose outputs are not already done
    (same size, modification time and settings; ``force`` redoes all) is processed by
    the engine; every record goes to the manifest as it arrives.

    ``progress(done, total, record)`` is called after each input (skipped ones
    included). ``state``: where the manifest and lock live (default_state)."""
    t0 = time.perf_counter()
    jobs_found = plan(inputs, settings.outdir)
    manifest = Manifest(settings.outdir, state or default_state(settings.outdir)).open()
    key = settings.key()
    records: list[dict] = []
    with contextlib.ExitStack() as stack:
        stack.callback(manifest.close)
        todo: list[Job] = []
        for job in jobs_found:
            if not force and manifest.done(job, key, output_paths(job, settings)):
                records.append({**manifest.records[job.input], "status": "skipped"})
                if progress:
                    progress(len(records), len(jobs_found), records[-1])
            else:
                todo.append(job)
        tasks = [(job, settings) for job in todo]
        results = fan_out(process, tasks, jobs, scheduler)
        stack.callback(results.close)  # on Ctrl-C: stop the engine now (queued tasks cancelled)
        for i, record, error in results:
            job = todo[i]
            if error is not None:
                error = error if job.input in error else f"{job.input}: {error}"  # every line names its file
                record = {
                    "input": job.input,
                    "status": "failed",
                    "error": error,
                    "outputs": [],
                    "size": job.size,
                    "mtime_ns": job.mtime_ns,
                    "settings": key,
                }
            manifest.add(record)
            records.append(record)
            if progress:
                progress(len(records), len(jobs_found), record)
    index = None
    if settings.report:
        from .index import write_index

        wanted = {j.input for j in jobs_found}
        index = write_index(
            [r for k, r in sorted(manifest.records.items()) if k in wanted], settings.outdir, manifest.outdir
        )
    counts = {s: sum(r["status"] == s for r in records) for s in ("ok", "skipped", "failed")}
    return BatchResult(records, time.perf_counter() - t0, index, counts)
