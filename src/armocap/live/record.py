"""The recording: every received frame, raw (before cleaning), appended to a
``.take.jsonl`` as it arrives (docs/take-format.md; the header line first).

Each frame's line is written with one ``write`` on an unbuffered file, so it is in the
operating system's hands at once: a crash or ``kill -9`` of the server loses nothing
already received (a power cut: what the OS had not yet written; ``close`` fsyncs). The
file reads with ``armocap convert`` at any moment; a line cut off by a crash is dropped
by the reader. Frames keep what the protocol sent beyond the take's fields (``seq``,
``camera``, intrinsics, tracking state), and Vision's observations as the take format's
``vision`` (tyrax's keys become the same: see live.tyrax.vision_of).
"""

from __future__ import annotations

import json
import os
import re
import time
from pathlib import Path

import numpy as np

from ..clean.live_frame import LiveFrame, LiveHeader, take_of_header
from ..io.take_json import frame_object, take_header
from ..io.take_vision import vision_object
from ..transforms import to_column_major


class TakeRecorder:
    """Appends frames to ``folder/<date>-<time>-<name>.take.jsonl``."""

    def __init__(self, folder: str | os.PathLike, header: LiveHeader, name: str = "take"):
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        stem = time.strftime("%Y%m%d-%H%M%S") + "-" + (re.sub(r"[^A-Za-z0-9_-]+", "-", name).strip("-")[:40] or "take")
        path = folder / f"{stem}.take.jsonl"
        k = 1
        while path.exists():  # two connections in one second get two files
            k += 1
            path = folder / f"{stem}-{k}.take.jsonl"
        self.path = path
        self.fd: int | None = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        self.space = header.space
        self.frames = 0
        source = dict(
            header.source, recorder="armocap serve", live_protocol=header.source.get("live_protocol") or header.protocol
        )
        header_take = take_of_header(header)
        header_take.source = source
        self._write(take_header(header_take))

    def _write(self, obj: dict) -> None:
        if self.fd is None:
            raise ValueError(f"{self.path} is closed")
        data = (json.dumps(obj, separators=(",", ":")) + "\n").encode()
        while data:  # os.write may write less than asked
            data = data[os.write(self.fd, data) :]

    def append(self, frame: LiveFrame) -> None:
        extra = dict(frame.extras)
        if frame.seq is not None:
            extra["seq"] = frame.seq
        if frame.camera is not None:
            extra["camera"] = np.round(to_column_major(frame.camera), 8).tolist()
        vision = None if frame.vision is None else vision_object(frame.vision, 0)  # garbage-free: decoded
        if vision is not None:
            extra["vision"] = vision
        self._write(
            frame_object(
                frame.t,
                frame.anchor,
                frame.transforms,
                self.space,
                frame.tracked,
                frame.scale,
                frame.joint_tracked,
                **extra,
            )
        )
        self.frames += 1

    def close(self) -> None:
        if self.fd is not None:
            os.fsync(self.fd)
            os.close(self.fd)
            self.fd = None
