"""A take read a chunk of frames at a time, so a long take converts in flat memory.

A ``TakeChunks`` holds a take's header (a Take of no frames) and hands out its frames
in pieces - each a validated Take with rigid bases, as the whole-file readers give -
as often as asked (the converter reads twice: once for the take-wide facts, once to
convert). The streaming forms (``.take.bin``, ``.take.jsonl``) read from the file each
time; a take in memory is cut into views.

>>> from armocap import sample_take
>>> chunks = TakeChunks.of(sample_take(seconds=1.0))
>>> [(first, piece.n_frames) for first, piece in chunks.chunks(25)]
[(0, 25), (25, 25), (50, 10)]
>>> chunks.report.n_frames, chunks.read().n_frames
(60, 60)
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, Callable, Iterator

import numpy as np

from ..errors import ArmocapError
from ..take import (
    Take,
    check_span,
    distortion_warning,
    frame_label,
    lost_warning,
    merge_found_scale,
    remove_basis_scale,
    rigid_bases,
    rigid_neutral,
    validate_frames,
    validate_header,
    vision_warning,
)
from ..transforms import DISTORTION_WARN
from ..vision import VisionObservations

CHUNK = 4096  # frames a piece: 24 MB of float32 transforms at 91 joints (95 MB as float64)

# (size, warnings) -> the file's frames in pieces of at most ``size``, each with the
# labeller of its frames' places (global frame index -> "frame k", "line n (frame k)");
# the reader appends what it works around (a cut tail) to ``warnings``
Pieces = Callable[[int, list], Iterator[tuple[Take, Callable[[int], str]]]]

# the per-frame fields of a Take
_FRAME_ARRAYS = ("times", "anchors", "transforms", "tracked", "scale", "joint_tracked", "camera", "intrinsics")
_FRAME_LISTS = ("tracking_state", "tracking_reason")


@dataclass
class ChunkReport:
    """What a whole pass over the frames found: ``n_frames``, ``times`` (F,) seconds,
    ``warnings`` (the reader's and validation's, as the whole-file reader gives them)
    and ``basis_scale`` (as ``Take.basis_scale``)."""

    n_frames: int = 0
    times: np.ndarray = field(default_factory=lambda: np.zeros(0))
    warnings: list[str] = field(default_factory=list)
    basis_scale: dict | None = None


class TakeChunks:
    """A take's header and its frames in pieces.

    Attributes:
        head: the header as a Take of no frames (names, parents, the neutral pose with
            rigid bases, fps, space, source).
        path: the file, or None for a take in memory.
        report: what the last complete pass found (see ChunkReport); None before one.
    """

    def __init__(self, head: Take, pieces: Pieces, path: str | None, whole: Take | None = None):
        self.path = path
        self._pieces = pieces
        self._whole = whole  # a take in memory: its pieces are views, already checked
        self.head = head
        self._neutral_scale: tuple[float, float] | None = None
        self._neutral_distorted = 0
        if whole is None:
            validate_header(head, path)
            neutral, scale, distortion = rigid_neutral(head.parents, head.neutral_local)
            if (scale != 1).any():
                self._neutral_scale = (float(scale.min()), float(scale.max()))
                self._neutral_distorted = int((distortion > DISTORTION_WARN).sum())
                self.head = replace(head, neutral_local=neutral)
        self.report: ChunkReport | None = None

    @classmethod
    def of(cls, take: Take) -> "TakeChunks":
        """A take in memory as chunks: views of it, its bases made rigid once (what
        ``take_to_motion`` does with a take). Not validated again: a take made in code
        is taken as it is."""
        rigid = remove_basis_scale(take)

        def pieces(size: int, warnings: list) -> Iterator[tuple[Take, Callable[[int], str]]]:
            for f0 in range(0, rigid.n_frames, size):
                yield piece_of(rigid, slice(f0, f0 + size)), frame_label

        return cls(_head_of(rigid), pieces, None, whole=rigid)

    def chunks(self, size: int = CHUNK, frames: int | None = None) -> Iterator[tuple[int, Take]]:
        """Yield (first frame, piece) for consecutive pieces of at most ``size`` frames:
        validated (structure errors raise ArmocapError naming the file and frame; frames
        with non-finite numbers are marked lost) and with rigid bases. After the last
        piece, ``report`` holds what the pass found; a file with no frames, or time
        stamps spanning more than its frames can, raises ArmocapError then.

        ``frames``: the first ``frames`` frames exactly (what an earlier pass found: a
        recording may have grown since; one that holds fewer now is an ArmocapError)."""
        warnings: list[str] = []
        found: dict | None = None
        rigid_seen = False  # a piece without scale: scale 1 is among the take's
        distorted = 0
        lost: list[np.ndarray] = []
        times: list[np.ndarray] = []
        dropped: dict[str, int] = {}  # Vision observations dropped as garbage, by reason
        first, after = 0, -np.inf
        for piece, where in self._pieces(size, warnings):
            for w in piece.warnings:  # what the reader worked around in this piece, once
                if w not in warnings:
                    warnings.append(w)
            if frames is not None and first + piece.n_frames > frames:
                piece = piece_of(piece, slice(0, frames - first))  # frames appended since
                if piece.n_frames == 0:
                    break
            if self._whole is None:
                lost.append(validate_frames(piece, self.path, first, after, where))
                piece, piece_found, piece_distorted = rigid_bases(piece, with_neutral=False)
                if piece_found is None:
                    rigid_seen = True
                else:
                    found = piece_found if found is None else merge_found_scale(found, piece_found)
                distorted += piece_distorted
                piece.neutral_local = self.head.neutral_local
            if piece.vision is not None and self._whole is None:  # (a take in memory counted its own)
                for k, v in piece.vision.dropped.items():
                    dropped[k] = dropped.get(k, 0) + v
            if self.head.space != piece.space:
                self.head = replace(self.head, space=piece.space)
            times.append(piece.times)
            yield first, piece
            first += piece.n_frames
            after = float(piece.times[-1])
        if frames is not None and first < frames:
            raise ArmocapError(
                f"the file changed while it was read: {frames} frames, then {first}", self.path, f"frame {first}"
            )
        if first == 0:
            raise ArmocapError("the take has no frames", self.path, "frames")
        all_times = np.concatenate(times)
        report = ChunkReport(first, all_times, warnings)
        if self._whole is not None:
            report.basis_scale = self._whole.basis_scale
            report.warnings = list(self._whole.warnings)
        else:
            check_span(all_times, self.head.fps, self.path)
            lost_all = np.concatenate(lost)
            if len(lost_all):
                warnings.append(lost_warning(lost_all, self.path))
            if dropped:
                warnings.append(vision_warning(dropped, self.path))
            distorted += self._neutral_distorted
            if distorted:
                warnings.append(distortion_warning(distorted, self.path))
            if found is not None or self._neutral_scale is not None:
                one = {"anchor": (1.0, 1.0), "joints": (1.0, 1.0), "neutral": (1.0, 1.0)}
                found = one if found is None else merge_found_scale(found, one) if rigid_seen else found
                report.basis_scale = dict(found, neutral=self._neutral_scale or (1.0, 1.0))
        self.report = report

    def read(self, size: int = CHUNK) -> Take:
        """The whole take, joined from its pieces of ``size`` frames (a field some pieces lack is filled as
        the whole-file readers fill it: joints tracked, camera unknown). Each piece is
        freed once copied, and the joined arrays take memory as they fill: the peak is
        about one take, not two."""
        if self._whole is not None:
            return self._whole
        pieces = [piece for _, piece in self.chunks(size)]
        assert self.report is not None  # the pass above completed
        n, j = self.report.n_frames, self.head.n_joints
        shapes = {"times": (), "tracked": (), "scale": (), "anchors": (4, 4), "transforms": (j, 4, 4)}
        shapes.update(joint_tracked=(j,), camera=(4, 4), intrinsics=(3, 3))
        fill = {"joint_tracked": True, "camera": np.nan, "intrinsics": np.nan}
        arrays: dict[str, Any] = {}
        for name, shape in shapes.items():
            given = [getattr(p, name) for p in pieces if getattr(p, name) is not None]
            arrays[name] = np.empty((n,) + shape, given[0].dtype) if given else None
        lists: dict[str, Any] = {
            name: [] if any(getattr(p, name) is not None for p in pieces) else None for name in _FRAME_LISTS
        }
        vision: list[VisionObservations] | None = [] if any(p.vision is not None for p in pieces) else None
        f0 = 0
        while pieces:
            piece = pieces.pop(0)
            rows = slice(f0, f0 + piece.n_frames)
            for name, out in arrays.items():
                if out is not None:
                    value = getattr(piece, name)
                    out[rows] = fill[name] if value is None else value
            for name, listed in lists.items():
                if listed is not None:
                    value = getattr(piece, name)
                    listed.extend(value if value is not None else [""] * piece.n_frames)
            if vision is not None:
                vision.append(piece.vision if piece.vision is not None else VisionObservations.empty(piece.n_frames))
            f0 += piece.n_frames
            del piece
        return replace(
            self.head,
            **arrays,
            **lists,
            vision=None if vision is None else VisionObservations.concatenate(vision),
            warnings=list(self.report.warnings),
            basis_scale=self.report.basis_scale,
        )


def _head_of(take: Take) -> Take:
    """A take's header: a Take of no frames."""
    return head_take(take.names, take.parents, take.neutral_local, take.fps, take.space, take.source)


def piece_of(take: Take, rows: slice) -> Take:
    """Frames ``rows`` of a take, as a Take of views (lists and observations sliced)."""
    values: dict[str, Any] = {}
    for name in _FRAME_ARRAYS + _FRAME_LISTS:
        value = getattr(take, name)
        values[name] = None if value is None else value[rows]
    values["vision"] = None if take.vision is None else take.vision.rows(rows)
    return replace(take, **values, warnings=[])


def head_take(
    names: list[str], parents: np.ndarray, neutral_local: np.ndarray, fps: float, space: str, source: dict
) -> Take:
    """A header as a Take of no frames."""
    n = len(names)
    return Take(
        names=list(names),
        parents=np.asarray(parents, np.int64),
        neutral_local=neutral_local,
        fps=float(fps),
        times=np.zeros(0),
        anchors=np.zeros((0, 4, 4)),
        transforms=np.zeros((0, n, 4, 4)),
        space=space,
        source=source,
    )
