"""File-to-file operations: everything the command line does, callable from Python."""

from __future__ import annotations

import os
from typing import Callable

from .convert import ConvertOptions, take_to_motion
from .errors import ArmocapError
from .io.bvh import write_bvh
from .io.formats import MOTION_KINDS, TAKE_WRITERS, kind_of, load, save_take
from .motion import Motion
from .resample import resample
from .sample import sample_take
from .summary import motion_summary, take_summary
from .take import Take

import numpy as np


def convert_file(
    input: str | os.PathLike | Take | Motion,
    output: str | os.PathLike,
    options: ConvertOptions | None = None,
    rotation_order: str | None = None,
    units: str = "m",
    input_units: str | float | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> dict:
    """Convert ``input`` (a path, or a Take or Motion already loaded) to ``output``.

    Kinds come from the file endings: a take (.take.json, .take.jsonl, .take.bin,
    .tmocap) becomes a BVH with ``options`` or is rewritten in another take form;
    a BVH is rewritten with another rotation order or unit. The output is written
    atomically: nothing is left behind on error.

    Args:
        rotation_order: BVH Euler order (default ZXY for takes, the file's own for BVH).
        units: BVH output unit, "m" or "cm" (also "mm", "in").
        input_units: unit of an input BVH (default: guessed from its size).
        progress: called with (done, total) frames while writing.

    Returns:
        The summary of what was written (see summary.py), with any ``warnings``.
    """
    options = options or ConvertOptions()
    options.check()
    out_kind = kind_of(output)
    data = input if isinstance(input, (Take, Motion)) else load(input, units=input_units)
    warnings = list(data.warnings) if isinstance(data, Take) else []
    if isinstance(data, Take):
        if out_kind in TAKE_WRITERS:
            save_take(data, output)
            summary = take_summary(data)
        elif out_kind in MOTION_KINDS:
            motion = take_to_motion(data, options)
            warnings = motion.info.get("warnings", warnings)
            _write_motion(motion, output, rotation_order, units, progress)
            summary = motion_summary(motion)
        else:
            raise ArmocapError(f"cannot write {out_kind} from a take", os.fspath(output))
    else:
        if out_kind not in MOTION_KINDS:
            raise ArmocapError(
                f"a BVH holds a motion, not a take: it can be written as {', '.join(MOTION_KINDS)} only",
                os.fspath(output),
            )
        motion = data
        if options.fps is not None and options.fps != motion.fps:
            motion = resample(motion, np.arange(motion.n_frames) / motion.fps, options.fps)
        _write_motion(motion, output, rotation_order, units, progress)
        summary = motion_summary(motion)
    summary["warnings"] = warnings
    summary["output"] = os.fspath(output)
    return summary


def _write_motion(motion: Motion, output, rotation_order, units, progress) -> None:
    total = motion.n_frames
    cb = (lambda done: progress(done, total)) if progress else None
    try:
        write_bvh(motion, output, rotation_order=rotation_order, units=units, progress=cb)
    except OSError as e:
        raise ArmocapError(f"cannot write: {e.strerror}", os.fspath(output))


def info(input: str | os.PathLike, input_units: str | float | None = None) -> dict:
    """The summary of a take or BVH file (see summary.py)."""
    data = load(input, units=input_units)
    if isinstance(data, Take):
        s = take_summary(data)
        s["warnings"] = list(data.warnings)
    else:
        s = motion_summary(data)
        s["warnings"] = []
    return s


def write_sample(output: str | os.PathLike) -> dict:
    """Write the built-in synthetic sample take (any take form, or straight to BVH)."""
    return convert_file(sample_take(), output)
