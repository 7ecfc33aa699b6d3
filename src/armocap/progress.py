"""What a long command is doing, said on the terminal while it does it.

The library marks its stages (``with stage("cleaning: detecting glitches"):``); nothing
is said unless a command has turned reporting on (``with reporting(...)``), and then
only on a terminal: piped output, ``--json`` and the Python API stay silent. Each stage
shows as one line on stderr, overwritten by the next, with the seconds it has taken so
far once it passes a second; the line is cleared when the command ends, so what stays
on the screen is the command's own summary. Frame-by-frame bars (writing) are tqdm's.

>>> with stage("reading"):   # no reporter: nothing said, nothing slowed
...     pass
"""

from __future__ import annotations

import contextlib
import sys
import threading
import time
from contextvars import ContextVar
from typing import IO, Iterator

_current: ContextVar["Reporter | None"] = ContextVar("armocap_progress", default=None)
# the reporter a command turned on, for work a worker thread starts (thread pools do not
# carry context variables): the compiled kernels' first call (compiled.py)
_process: "Reporter | None" = None

TICK_S = 0.5  # how often a long stage's seconds are brought up to date


class Reporter:
    """Stage lines on ``stream`` (a terminal), a ticking clock for long stages."""

    def __init__(self, stream: IO[str]):
        self.stream = stream
        self.label: str | None = None
        self.started = 0.0
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._ticker = threading.Thread(target=self._tick, daemon=True)
        self._ticker.start()

    def _show(self) -> None:
        if self.label is None:
            return
        spent = time.perf_counter() - self.started
        clock = f" {spent:.0f} s" if spent >= 1.0 else ""
        self.stream.write(f"\r\033[K{self.label} ...{clock}")
        self.stream.flush()

    def _tick(self) -> None:
        while not self._stop.wait(TICK_S):
            with self._lock:
                self._show()

    def begin(self, label: str) -> str | None:
        with self._lock:
            before, self.label, self.started = self.label, label, time.perf_counter()
            self._show()
        return before

    def end(self, before: str | None) -> None:
        with self._lock:  # back to the enclosing stage, if any
            self.label = before
            if before is None:
                self.stream.write("\r\033[K")
                self.stream.flush()
            else:
                self._show()

    def close(self) -> None:
        self._stop.set()
        with self._lock:
            if self.label is not None:
                self.stream.write("\r\033[K")
                self.stream.flush()
            self.label = None


@contextlib.contextmanager
def stage(label: str, any_thread: bool = False) -> Iterator[None]:
    """Mark the work inside as the stage ``label`` ("reading walk.take.jsonl",
    "cleaning: smoothing"): shown on the terminal when reporting is on - in this
    thread's context, or (``any_thread``) anywhere in the process."""
    reporter = _current.get() or (_process if any_thread else None)
    if reporter is None:
        yield
        return
    before = reporter.begin(label)
    try:
        yield
    finally:
        reporter.end(before)


@contextlib.contextmanager
def reporting(enabled: bool = True, stream: IO[str] | None = None) -> Iterator[None]:
    """Say the stages of the work inside on ``stream`` (stderr), when ``enabled`` and the
    stream is a terminal."""
    stream = stream or sys.stderr
    if not enabled or not stream.isatty():
        yield
        return
    global _process
    reporter = Reporter(stream)
    token = _current.set(reporter)
    before, _process = _process, reporter
    try:
        yield
    finally:
        _current.reset(token)
        _process = before
        reporter.close()
