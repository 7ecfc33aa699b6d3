"""File-to-file operations: everything the command line does, callable from Python."""

from __future__ import annotations

import os
from typing import Callable

from .convert import ConvertOptions, take_to_motion
from .errors import ArmocapError
from .io.bvh import write_bvh
from .io.formats import MOTION_KINDS, WRITE_ONLY_KINDS, TAKE_WRITERS, kind_of, load, save_take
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
    rig: str | None = None,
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
        rig: retarget onto this rig before writing (a preset name or a rig file; see
            armocap.rigs); None or "arkit" keeps ARKit's skeleton.

    Returns:
        The summary of what was written (see summary.py), with any ``warnings``.
    """
    options = options or ConvertOptions()
    options.check()
    out_kind = kind_of(output)
    data = input if isinstance(input, (Take, Motion)) else load(input, units=input_units)
    if isinstance(data, Take) and out_kind in TAKE_WRITERS:
        save_take(data, output)
        summary = take_summary(data)
        summary["warnings"] = list(data.warnings)
    elif out_kind in MOTION_KINDS + WRITE_ONLY_KINDS:
        motion = make_motion(data, options, rig=rig)
        write_motion(motion, output, rotation_order, units, progress)
        summary = summary_of(motion)
    elif isinstance(data, Take):
        raise ArmocapError(f"cannot write {out_kind} from a take", os.fspath(output))
    else:
        raise ArmocapError(
            f"a BVH holds a motion, not a take: it can be written as {', '.join(MOTION_KINDS + WRITE_ONLY_KINDS)} only",
            os.fspath(output),
        )
    summary["output"] = os.fspath(output)
    return summary


def make_motion(
    data: Take | Motion, options: ConvertOptions | None = None, clean_options=None, rig: str | None = None
) -> Motion:
    """The motion ``convert`` (and with ``clean_options``, ``clean``) writes for a loaded
    take or BVH motion: converted (takes), cleaned, on the rig, at ``options.fps``.
    Its ``info["warnings"]`` holds the reading's and the conversion's warnings."""
    options = options or ConvertOptions()
    if isinstance(data, Motion) and data.n_frames == 0:
        raise ArmocapError(
            "the motion has no frames (a BVH of no frames is a skeleton: it serves as a --rig)", data.info.get("source")
        )
    if clean_options is not None:
        from .clean.pipeline import clean, clean_take

        clean_options.check()
        if isinstance(data, Take):
            motion = clean_take(data, clean_options, options)  # keeps the conversion's info (gaps, ...)
        else:
            motion = clean(data, options=clean_options)
    elif isinstance(data, Take):
        motion = take_to_motion(data, options)
    else:
        motion = data
        if options.fps is not None and options.fps != motion.fps:
            motion = resample(motion, np.arange(motion.n_frames) / motion.fps, options.fps)
    return _on_rig(motion, rig)


def summary_of(motion: Motion) -> dict:
    """A written motion's summary: motion_summary, what cleaning did (``cleaning``, when
    it ran) and the ``warnings``."""
    summary = motion_summary(motion)
    if "cleaning" in motion.info:
        report = dict(motion.info["cleaning"])
        report.pop("confidence", None)
        summary["cleaning"] = report
    summary["warnings"] = list(motion.info.get("warnings", []))
    return summary


def _on_rig(motion: Motion, rig: str | None) -> Motion:
    if rig in (None, "arkit"):
        return motion
    from .rigs import retarget

    return retarget(motion, rig)


def write_motion(
    motion: Motion,
    output,
    rotation_order: str | None = None,
    units: str = "m",
    progress: Callable[[int, int], None] | None = None,
) -> None:
    """Write a motion (metres) in the kind its file name asks for: BVH (in ``units``,
    ``rotation_order``), glTF, USD, FBX or a table; atomically."""
    from .io.gltf import write_gltf
    from .io.tables import write_csv, write_parquet

    total = motion.n_frames
    cb = (lambda done: progress(done, total)) if progress else None
    kind = kind_of(output)
    try:
        if kind == ".csv":
            write_csv(motion, output)
        elif kind == ".parquet":
            write_parquet(motion, output)
        elif kind in (".gltf", ".glb"):
            write_gltf(motion, output)
        elif kind in (".usda", ".usdc", ".usdz"):
            from .io.usd import write_usd

            write_usd(motion, output)
        elif kind == ".fbx":
            from .io.fbx import write_fbx

            write_fbx(motion, output)
        else:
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


# --- the accuracy lab ---------------------------------------------------------------


def _truth_from(reference, input_units, fps: float = 60.0):
    """A reference BVH retargeted onto ARKit's skeleton, or a take used as it is."""
    from .lab.reference import retarget_reference

    data = reference if isinstance(reference, (Take, Motion)) else load(reference, units=input_units)
    if isinstance(data, Take):
        return data, None
    path = None if isinstance(reference, (Take, Motion)) else os.fspath(reference)
    result = retarget_reference(data, fps=fps, path=path)
    return result.truth, result


def retarget_reference_file(reference, output, fps: float = 60.0, input_units=None) -> dict:
    """Map a reference BVH (CMU, Bandai Namco) onto ARKit's skeleton; write the truth take.

    Returns a summary with the bone-direction errors of the mapping (degrees)."""
    truth, result = _truth_from(reference, input_units, fps)
    if result is None:
        raise ArmocapError("retarget-reference needs a BVH reference, not a take", os.fspath(reference))
    save_take(truth, output)
    return {
        **take_summary(truth),
        "map": result.map_name,
        "scale": result.scale,
        "bone_error_deg_max": max(result.bone_error_deg.values()),
        "bone_error_deg": result.bone_error_deg,
        "chain_error_deg": result.chain_error_deg,
        "warnings": [],
        "output": os.fspath(output),
    }


def labels_path_for(output) -> str:
    """capture.take.json -> capture.labels.json"""
    name = os.fspath(output)
    for ext in (".take.json", ".take.jsonl", ".take.bin", ".json", ".jsonl"):
        if name.endswith(ext):
            return name[: -len(ext)] + ".labels.json"
    return name + ".labels.json"


def simulate_file(
    reference, output, truth_output=None, labels_output=None, seed: int = 0, params=None, input_units=None
) -> dict:
    """An ARKit-like capture of a reference BVH (or of a truth take): writes the capture,
    the truth on the same skeleton (``truth_output``) and the labels (JSON)."""
    import json

    from .io.files import atomic_write
    from .lab.simulate import simulate

    truth, _ = _truth_from(reference, input_units)
    capture, labels = simulate(truth, params, seed=seed)
    labels_output = labels_output or labels_path_for(output)
    save_take(capture, output)
    if truth_output:
        save_take(truth, truth_output)
    with atomic_write(labels_output) as f:
        f.write(json.dumps(labels.to_json()).encode())
    counts = {k: int(v.any(axis=1).sum()) for k, v in labels.masks.items()}
    return {
        **take_summary(capture),
        "labels": os.fspath(labels_output),
        "labelled_frames": counts,
        "glitch_frames": int(labels.glitch_frames().sum()),
        "warnings": [],
        "output": os.fspath(output),
    }


def evaluate_files(candidate, reference, input_units=None) -> dict:
    """Metrics of ``candidate`` against ``reference`` (takes or BVH files)."""
    from .lab.evaluate import evaluate

    cand = candidate if isinstance(candidate, (Take, Motion)) else load(candidate, units=input_units)
    ref = reference if isinstance(reference, (Take, Motion)) else load(reference, units=input_units)
    return evaluate(cand, ref).to_json()


def report_file(input, output, reference=None, cleaned=None, png=None, input_units=None) -> dict:
    """Write the HTML report of ``input`` (with a truth and a cleaned version if given)
    and, with ``png``, its plots as PNG files in that folder."""
    from .lab.report import build_report_data, write_pngs, write_report

    def get(x):
        return None if x is None else (x if isinstance(x, (Take, Motion)) else load(x, units=input_units))

    title = (
        f"armocap report: {os.path.basename(os.fspath(input))}"
        if not isinstance(input, (Take, Motion))
        else "armocap report"
    )
    data = build_report_data(get(input), get(reference), get(cleaned), title=title)
    write_report(data, output)
    pngs = write_pngs(data, png) if png else []
    return {
        "output": os.fspath(output),
        "png": pngs,
        "metrics": data["metrics"],
        "frames": data["frames"],
        "glitch_stretches": len(data["glitches"]),
        "lost_gaps": len(data["lost"]),
    }


def clean_file(
    input,
    output,
    clean_options=None,
    options: ConvertOptions | None = None,
    rotation_order=None,
    units: str = "m",
    input_units=None,
    progress=None,
    rig: str | None = None,
) -> dict:
    """Clean a take (or a BVH) and write the result in the kind ``output`` names (BVH,
    glTF, USD, FBX or a table), atomically.

    Returns the summary with what cleaning did (``cleaning``)."""
    from .clean.pipeline import CleanOptions

    clean_options = clean_options or CleanOptions()
    options = options or ConvertOptions()
    options.check()
    if kind_of(output) not in MOTION_KINDS + WRITE_ONLY_KINDS:
        raise ArmocapError(
            f"a cleaned motion is written as {', '.join(MOTION_KINDS + WRITE_ONLY_KINDS)}", os.fspath(output)
        )
    data = input if isinstance(input, (Take, Motion)) else load(input, units=input_units)
    motion = make_motion(data, options, clean_options, rig)
    write_motion(motion, output, rotation_order, units, progress)
    summary = summary_of(motion)
    summary["output"] = os.fspath(output)
    return summary
