"""File-to-file operations: everything the command line does, callable from Python."""

from __future__ import annotations

import os
from typing import Callable

from .choices import MAX_SAMPLE_SECONDS
from .convert import ConvertOptions, motion_with_options, take_to_motion
from .errors import ArmocapError
from .io.formats import (
    MOTION_WRITERS,
    TAKE_STREAMS,
    TAKE_WRITERS,
    kind_of,
    load,
    loaded,
    open_take,
    save_motion,
    save_take,
)
from .io.take_chunks import TakeChunks
from .motion import Motion
from .progress import stage
from .sample import sample_take
from .summary import motion_summary, take_summary
from .take import Take
from .video import video_of, video_summary


def convert_file(
    input: str | os.PathLike | Take | Motion,
    output: str | os.PathLike,
    options: ConvertOptions | None = None,
    rotation_order: str | None = None,
    units: str | None = None,
    input_units: str | float | None = None,
    progress: Callable[[int, int], None] | None = None,
    rig: str | None = None,
    extremities=None,
    input_up: str | None = None,
) -> dict:
    """Convert ``input`` (a path, or a Take or Motion already loaded) to ``output``.

    Kinds come from the file endings: a take (.take.json, .take.jsonl, .take.bin,
    .tmocap) becomes a BVH with ``options`` or is rewritten in another take form;
    a BVH is rewritten with another rotation order or unit. The output is written
    atomically: nothing is left behind on error.

    Args:
        rotation_order: BVH Euler order (default ZXY for takes, the file's own for BVH).
        units: BVH output unit, "m", "cm", "mm", "in" or "cmu"; None: an input BVH's own, else "m".
        input_units: unit of an input BVH (default: guessed from its figure's height).
        input_up: up axis of an input BVH, "y" or "z" (default: guessed from its figure).
        progress: called with (done, total) frames while writing.
        rig: retarget onto this rig before writing (a preset name or a rig file; see
            armocap.rigs); None or "arkit" keeps ARKit's skeleton.
        extremities: the joints ARKit freezes (extremities.ExtremityOptions; None: "auto",
            solved only for a take with camera observations).

    Returns:
        The summary of what was written (see summary.py), with any ``warnings``.
    """
    options = options or ConvertOptions()
    options.check()
    check_paths(input, output)
    out_kind = kind_of(output)
    if out_kind in MOTION_WRITERS and isinstance(input, (str, os.PathLike)) and kind_of(input) in TAKE_STREAMS:
        # a long take converts in a streaming pass: memory holds the motion, not the take
        with stage(f"converting {os.path.basename(os.fspath(input))}"):
            motion = make_motion(open_take(input), options, rig=rig, extremities=extremities)
        write_motion(motion, output, rotation_order, units, progress)
        return dict(summary_of(motion), output=os.fspath(output))
    data = _read(input, input_units, input_up)
    if isinstance(data, Take) and out_kind in TAKE_WRITERS:
        save_take(data, output)
        summary = take_summary(data)
        summary["warnings"] = list(data.warnings)
    elif out_kind in MOTION_WRITERS:
        motion = make_motion(data, options, rig=rig, extremities=extremities)
        write_motion(motion, output, rotation_order, units, progress)
        summary = summary_of(motion)
    elif isinstance(data, Take):
        raise ArmocapError(f"cannot write {out_kind} from a take", os.fspath(output))
    else:
        raise ArmocapError(
            f"a BVH holds a motion, not a take: it can be written as {', '.join(MOTION_WRITERS)} only",
            os.fspath(output),
        )
    summary["output"] = os.fspath(output)
    return summary


def save(
    data: Take | Motion,
    path: str | os.PathLike,
    options: ConvertOptions | None = None,
    rotation_order: str | None = None,
    units: str | None = None,
    rig: str | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> dict:
    """Write a Take or Motion in the kind ``path``'s ending names, as ``armocap convert``
    writes it: a motion as BVH (in ``units``: None keeps a BVH's own, else metres;
    ``rotation_order``), glTF (.gltf, .glb), USD (.usda, .usdc, .usdz), FBX, CSV or
    Parquet; a take in a take form (.take.json, .take.jsonl, .take.bin) or, converted
    with ``options`` (see ConvertOptions), as any motion kind; on ``rig`` when given.
    Atomically, never a non-finite number. A Motion has no take form: ArmocapError.

    Returns the summary of what was written (see summary.py), with any ``warnings``.

    >>> import os, tempfile
    >>> from armocap import sample_take
    >>> folder = tempfile.mkdtemp()
    >>> save(sample_take(seconds=1.0), os.path.join(folder, "s.bvh"))["frames"]
    60
    """
    if not isinstance(data, (Take, Motion)):
        raise TypeError(f"save writes a Take or a Motion, not {type(data).__name__}: armocap.load reads a file")
    return convert_file(data, path, options, rotation_order, units, progress=progress, rig=rig)


def clean(
    data: str | os.PathLike | Take | Motion,
    clean_options=None,
    options: ConvertOptions | None = None,
    rig: str | None = None,
    input_units: str | float | None = None,
    input_up: str | None = None,
) -> Motion:
    """The motion ``armocap clean`` writes: ``data`` (a path, a Take or a Motion: metres,
    +Y up) converted with ``options`` (a take's; a BVH's placement, see
    ConvertOptions), cleaned with ``clean_options`` (clean.pipeline.CleanOptions;
    default offline cleaning), on ``rig`` when given. ``info["cleaning"]`` says what
    each stage did. Write it with ``save``.

    >>> from armocap import sample_take
    >>> motion = clean(sample_take(seconds=1.0))
    >>> motion.rotations.shape, motion.info["cleaning"]["preset"]
    ((60, 30, 4), 'offline')
    """
    from .clean.pipeline import CleanOptions

    options = options or ConvertOptions()
    options.check()
    return make_motion(loaded(data, input_units, input_up), options, clean_options or CleanOptions(), rig)


def check_paths(input, output) -> None:
    """ArmocapError when ``input`` is a folder (``armocap batch`` converts folders) or the
    same file as ``output`` (resolved paths, or one inode through a link): writing would
    replace the input while it is read."""
    if not isinstance(input, (str, os.PathLike)):
        return
    if os.path.isdir(input):
        raise ArmocapError(
            "is a folder: convert a folder's files with `armocap batch FOLDER -o OUTDIR`", os.fspath(input)
        )
    same = os.path.realpath(input) == os.path.realpath(output)
    if not same and os.path.exists(input) and os.path.exists(output):
        same = os.path.samefile(input, output)
    if same:
        raise ArmocapError("the output is the input file: give another output path", os.fspath(output))


def make_motion(
    data: Take | TakeChunks | Motion,
    options: ConvertOptions | None = None,
    clean_options=None,
    rig: str | None = None,
    extremities=None,
) -> Motion:
    """The motion ``convert`` (and with ``clean_options``, ``clean``) writes for a loaded
    take (or one opened in chunks: ``io.formats.open_take``) or BVH motion: converted
    (takes), cleaned, the joints ARKit freezes solved (``extremities``: an
    extremities.ExtremityOptions, None for its default "auto": only a take with camera
    observations), on the rig, at ``options.fps``. Its ``info["warnings"]`` holds the
    reading's and the conversion's warnings."""
    from .extremities import ExtremityOptions

    options = options or ConvertOptions()
    extremities = extremities or ExtremityOptions()
    extremities.check()
    if isinstance(data, TakeChunks):
        if clean_options is None:
            if extremities.enable != "on":
                motion = take_to_motion(data, options)
                if extremities.enable == "off" or not motion.info.get("vision_frames"):
                    return _on_rig(motion, rig)
            data = data.read()  # the solvers work on the whole take (and its observations)
        else:
            data = data.read()  # offline cleaning works on the whole take
    if isinstance(data, Motion) and data.n_frames == 0:
        raise ArmocapError(
            "the motion has no frames (a BVH of no frames is a skeleton: it serves as a --rig)", data.info.get("source")
        )
    if isinstance(data, Motion):  # a BVH's: placed (root, floor) and timed as a take would be
        data = motion_with_options(data, options)
    if clean_options is not None:
        from .clean.pipeline import clean, clean_take

        clean_options.check()
        with stage(f"cleaning ({clean_options.preset} preset)"):
            if isinstance(data, Take):
                motion = clean_take(
                    data, clean_options, options, extremities
                )  # keeps the conversion's info (gaps, ...)
            else:
                motion = clean(data, options=clean_options)
    elif isinstance(data, Take):
        with stage("converting"):
            motion = convert_take(data, options, extremities)
    else:
        motion = data
    return _on_rig(motion, rig)


def convert_take(take: Take, options: ConvertOptions, extremities) -> Motion:
    """A take converted with ``options`` and its frozen joints solved (``extremities``,
    an ExtremityOptions): where the stage runs, the take is converted as captured
    (ARKit's world, where the camera's pose applies), solved, then its root and floor
    placed as cleaning places them (clean.pipeline.place_motion); elsewhere exactly
    ``take_to_motion``."""
    if not extremities.wanted(take):
        return take_to_motion(take, options)
    from .clean.pipeline import place_motion
    from .extremities import solve_extremities
    from .take import lost_on_grid

    world = ConvertOptions.as_captured(options.joints, freeze_untracked=options.freeze_untracked, fps=options.fps)
    motion = solve_extremities(take_to_motion(take, world), take, extremities)
    return place_motion(motion, lost_on_grid(take, motion.fps, motion.n_frames), options)


def summary_of(motion: Motion) -> dict:
    """A written motion's summary: motion_summary, what cleaning did (``cleaning``, when
    it ran) and the ``warnings``."""
    summary = motion_summary(motion)
    if "cleaning" in motion.info:
        report = dict(motion.info["cleaning"])
        report.pop("confidence", None)
        summary["cleaning"] = report
    summary["warnings"] = list(motion.info.get("warnings", []))
    summary["guesses"] = list(motion.info.get("guesses", []))
    return summary


def _on_rig(motion: Motion, rig: str | None) -> Motion:
    if rig in (None, "arkit"):
        return motion
    from .rigs import retarget

    return retarget(motion, rig)


def _read(input, input_units, input_up):
    """``loaded``, said on the terminal (a long JSON Lines take takes a while)."""
    if isinstance(input, (Take, Motion)):
        return input
    with stage(f"reading {os.path.basename(os.fspath(input))}"):
        return loaded(input, input_units, input_up)


def write_motion(
    motion: Motion,
    output,
    rotation_order: str | None = None,
    units: str | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> None:
    """Write a motion (metres) in the kind its file name asks for: BVH (in ``units``, None:
    the unit of the BVH it was read from, else metres; ``rotation_order``), glTF, USD,
    FBX or a table; atomically. ``progress`` gets (frames written, total)."""
    total = motion.n_frames
    cb = (lambda done: progress(done, total)) if progress else None
    through = " through Blender" if kind_of(output) == "fbx" else ""
    try:
        with stage(f"writing {os.path.basename(os.fspath(output))}{through}"):
            save_motion(motion, output, rotation_order, units, cb)
    except OSError as e:
        raise ArmocapError(f"cannot write: {e.strerror}", os.fspath(output))


def info(input: str | os.PathLike, input_units: str | float | None = None, input_up: str | None = None) -> dict:
    """The summary of a take or BVH file (see summary.py); a BVH's with the figure's height
    and up axis and what the unit and axis were guessed from."""
    data = load(input, units=input_units, up=input_up)
    if isinstance(data, Take):
        s = take_summary(data)
        s["warnings"] = list(data.warnings)
        ref = video_of(data.source, os.fspath(input))
        if ref is not None:
            s["video"] = video_summary(ref, input)
        # and what converting it would warn of, so info and convert say the same
        try:
            converted = take_to_motion(data, ConvertOptions())
            s["warnings"] += [w for w in converted.info.get("warnings", []) if w not in s["warnings"]]
        except ArmocapError as e:
            s["warnings"].append(f"converting it stops: {e}")
    else:
        s = motion_summary(data)
        s["warnings"] = list(data.info.get("warnings", []))
    return s


def write_sample(output: str | os.PathLike, seconds: float = 8.0, seed: int = 7) -> dict:
    """Write the built-in synthetic sample take (any take form, or straight to BVH),
    ``seconds`` long (at most MAX_SAMPLE_SECONDS), its jitter drawn from ``seed``."""
    if not 0 < seconds <= MAX_SAMPLE_SECONDS:
        raise ArmocapError(f"--seconds must be in (0, {MAX_SAMPLE_SECONDS:g}], not {seconds}")
    return convert_file(sample_take(seconds=seconds, seed=seed), output)


def clean_file(
    input,
    output,
    clean_options=None,
    options: ConvertOptions | None = None,
    rotation_order=None,
    units: str | None = None,
    input_units=None,
    progress=None,
    rig: str | None = None,
    extremities=None,
    input_up: str | None = None,
) -> dict:
    """Clean a take (or a BVH) and write the result in the kind ``output`` names (BVH,
    glTF, USD, FBX or a table), atomically.

    Returns the summary with what cleaning did (``cleaning``)."""
    from .clean.pipeline import CleanOptions

    clean_options = clean_options or CleanOptions()
    options = options or ConvertOptions()
    options.check()
    check_paths(input, output)
    if kind_of(output) not in MOTION_WRITERS:
        raise ArmocapError(f"a cleaned motion is written as {', '.join(MOTION_WRITERS)}", os.fspath(output))
    data = _read(input, input_units, input_up)
    motion = make_motion(data, options, clean_options, rig, extremities)
    write_motion(motion, output, rotation_order, units, progress)
    summary = summary_of(motion)
    summary["output"] = os.fspath(output)
    return summary
