"""The batch's memory: ``OUTDIR/armocap-batch.json`` (and ``.csv`` for spreadsheets),
one record per input (status, error, frames, duration, gaps, never-moving joints,
glitch frames, outputs, seconds, the input's size and modification time, the
settings' digest).

While a batch runs, each finished record is appended to ``armocap-batch.jsonl`` and
flushed at once, so a batch killed at any moment keeps every record it had; the next
run reads both files (the journal's lines win), writes the JSON and CSV, and removes
the journal. ``armocap-batch.lock`` keeps two batches out of one folder.
"""

from __future__ import annotations

import csv
import io
import json
import os
import shutil
from pathlib import Path
from typing import IO

from ..errors import ArmocapError
from ..io.files import atomic_write
from . import storage
from .plan import is_url

NAME = "armocap-batch"
FORMAT = "armocap.batch"
VERSION = 1
CSV_COLUMNS = (
    "input",
    "status",
    "error",
    "frames",
    "duration_s",
    "fps",
    "gaps",
    "lost_frames",
    "never_moving",
    "glitch_frames",
    "warnings",
    "outputs",
    "seconds",
    "size",
    "mtime_ns",
)


def display_names(inputs: list[str]) -> list[str]:
    """Each input (a path or URL) as the table and the index page show it: relative to the
    folder all of them share, so subfolders stay in sight and one name is told from
    another.

    >>> display_names(["/d/day1/a/t1.take.bin", "/d/day1/b/c/t2.bvh"])
    ['a/t1.take.bin', 'b/c/t2.bvh']
    >>> display_names(["/d/only.bvh"])
    ['only.bvh']
    """
    parts = [s.replace("\\", "/").split("/") for s in inputs]
    if not parts:
        return []
    common = 0
    shortest = min(len(p) for p in parts) - 1  # the file's own name always stays
    while common < shortest and all(p[common] == parts[0][common] for p in parts):
        common += 1
    return ["/".join(p[common:]) for p in parts]


class Manifest:
    """The records of one OUTDIR, keyed by input (path or URL). They live in ``state``
    (OUTDIR itself for a folder; a local folder for an OUTDIR that is a URL, whose
    JSON and CSV are then published beside the outputs as well)."""

    def __init__(self, outdir: str | os.PathLike, state: str | os.PathLike | None = None):
        self.target = os.fspath(outdir)
        self.outdir = Path(state if state is not None else outdir)  # the folder the files are in
        self.records: dict[str, dict] = {}
        self._journal: IO[str] | None = None
        self._lock: IO[str] | None = None

    @property
    def json_path(self) -> Path:
        return self.outdir / f"{NAME}.json"

    @property
    def journal_path(self) -> Path:
        return self.outdir / f"{NAME}.jsonl"

    def open(self) -> "Manifest":
        """Lock the folder, read what earlier runs left, start the journal."""
        import fcntl

        self.outdir.mkdir(parents=True, exist_ok=True)
        self._lock = open(self.outdir / f"{NAME}.lock", "w")
        try:
            # a POSIX record lock: unlike flock's, it is not inherited by forked workers,
            # so a killed batch's stray workers cannot keep the folder locked
            fcntl.lockf(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            raise ArmocapError("another armocap batch is writing to this folder", str(self.outdir))
        if self.json_path.exists():
            try:
                doc = json.loads(self.json_path.read_text(encoding="utf-8"))
                self.records = {r["input"]: r for r in doc["files"]}
            except (ValueError, KeyError, TypeError):
                raise ArmocapError("the batch manifest is damaged; move it away to start afresh", str(self.json_path))
        if self.journal_path.exists():
            for line in self.journal_path.read_text(encoding="utf-8").splitlines():
                try:
                    record = json.loads(line)
                    self.records[record["input"]] = record
                except (ValueError, KeyError, TypeError):
                    continue  # the line being written when the batch was killed
        if not is_url(self.target):
            self._remove_partial_outputs()
        self.save()  # folds the journal in
        self._journal = open(self.journal_path, "a", encoding="utf-8")
        return self

    def _remove_partial_outputs(self) -> None:
        """Temporaries of a killed run (atomic writes' ``.NAME.*.part``): this run owns
        the folder (the lock), so none belongs to a live writer."""
        for p in self.outdir.rglob(".*.part"):
            p.unlink(missing_ok=True)

    def add(self, record: dict) -> None:
        self.records[record["input"]] = record
        assert self._journal is not None, "Manifest.open() first"
        self._journal.write(json.dumps(record, default=str) + "\n")
        self._journal.flush()

    def save(self) -> None:
        """Write the JSON and CSV atomically; the journal is then redundant."""
        files = [self.records[k] for k in sorted(self.records)]
        with atomic_write(self.json_path) as f:
            f.write(
                json.dumps({"format": FORMAT, "version": VERSION, "files": files}, indent=1, default=str).encode(
                    "utf-8"
                )
            )
        text = io.StringIO()
        w = csv.writer(text)
        w.writerow(CSV_COLUMNS)
        for r in files:
            w.writerow(
                [
                    ";".join(map(str, v)) if isinstance(v, list) else ("" if v is None else v)
                    for v in (r.get(c) for c in CSV_COLUMNS)
                ]
            )
        with atomic_write(self.outdir / f"{NAME}.csv") as f:
            f.write(text.getvalue().encode("utf-8"))
        if is_url(self.target):  # beside the outputs too
            for name in (f"{NAME}.json", f"{NAME}.csv"):
                copy = self.outdir / f".{name}.upload"
                shutil.copyfile(self.outdir / name, copy)
                storage.publish(str(copy), self.target, name)
        if self._journal is not None:
            self._journal.close()
            self._journal = open(self.journal_path, "w", encoding="utf-8")
        else:
            self.journal_path.unlink(missing_ok=True)

    def close(self) -> None:
        self.save()
        if self._journal is not None:
            self._journal.close()
            self._journal = None
        self.journal_path.unlink(missing_ok=True)
        if self._lock is not None:
            self._lock.close()
            self._lock = None

    def done(self, job, settings_key: str, outputs: list[str]) -> bool:
        """Whether ``job`` finished before, unchanged since, with these settings, and its
        outputs are all there."""
        r = self.records.get(job.input)
        return (
            r is not None
            and r.get("status") == "ok"
            and r.get("size") == job.size
            and r.get("mtime_ns") == job.mtime_ns
            and r.get("settings") == settings_key
            and all(storage.exists(self.target, o) for o in outputs)
        )
