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
    warnings = list(data.warnings) if isinstance(data, Take) else list(data.info.get("warnings", []))
    if isinstance(data, Take):
        if out_kind in TAKE_WRITERS:
            save_take(data, output)
            summary = take_summary(data)
        elif out_kind in MOTION_KINDS + WRITE_ONLY_KINDS:
            motion = _on_rig(take_to_motion(data, options), rig)
            warnings = motion.info.get("warnings", warnings)
            _write_motion(motion, output, rotation_order, units, progress)
            summary = motion_summary(motion)
        else:
            raise ArmocapError(f"cannot write {out_kind} from a take", os.fspath(output))
    else:
        if out_kind not in MOTION_KINDS + WRITE_ONLY_KINDS:
            raise ArmocapError(
                f"a BVH holds a motion, not a take: it can be written as {', '.join(MOTION_KINDS + WRITE_ONLY_KINDS)} only",
                os.fspath(output),
            )
        motion = _on_rig(data, rig)
        if options.fps is not None and options.fps != motion.fps:
            motion = resample(motion, np.arange(motion.n_frames) / motion.fps, options.fps)
        _write_motion(motion, output, rotation_order, units, progress)
        summary = motion_summary(motion)
    summary["warnings"] = warnings
    summary["output"] = os.fspath(output)
    return summary


def _on_rig(motion: Motion, rig: str | None) -> Motion:
    if rig in (None, "arkit"):
        return motion
    from .rigs import retarget

    return retarget(motion, rig)


def _write_motion(motion: Motion, output, rotation_order, units, progress) -> None:
    """Write a motion in the kind its file name asks for (BVH or a table)."""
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
    return {**take_summary(truth), "map": result.map_name, "scale": result.scale,
            "bone_error_deg_max": max(result.bone_error_deg.values()),
            "bone_error_deg": result.bone_error_deg, "chain_error_deg": result.chain_error_deg,
            "warnings": [], "output": os.fspath(output)}


def labels_path_for(output) -> str:
    """capture.take.json -> capture.labels.json"""
    name = os.fspath(output)
    for ext in (".take.json", ".take.jsonl", ".take.bin", ".json", ".jsonl"):
        if name.endswith(ext):
            return name[: -len(ext)] + ".labels.json"
    return name + ".labels.json"


def simulate_file(reference, output, truth_output=None, labels_output=None, seed: int = 0,
                  params=None, input_units=None) -> dict:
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
    return {**take_summary(capture), "labels": os.fspath(labels_output), "labelled_frames": counts,
            "glitch_frames": int(labels.glitch_frames().sum()), "warnings": [], "output": os.fspath(output)}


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

    title = f"armocap report: {os.path.basename(os.fspath(input))}" if not isinstance(input, (Take, Motion)) else "armocap report"
    data = build_report_data(get(input), get(reference), get(cleaned), title=title)
    write_report(data, output)
    pngs = write_pngs(data, png) if png else []
    return {"output": os.fspath(output), "png": pngs, "metrics": data["metrics"], "frames": data["frames"],
            "glitch_stretches": len(data["glitches"]), "lost_gaps": len(data["lost"])}


def clean_file(input, output, clean_options=None, options: ConvertOptions | None = None, rotation_order=None,
               units: str = "m", input_units=None, progress=None, rig: str | None = None) -> dict:
    """Clean a take (or a BVH) and write the result (BVH), atomically.

    Returns the summary with what cleaning did (``cleaning``)."""
    from .clean.pipeline import CleanOptions, clean, clean_take

    clean_options = clean_options or CleanOptions()
    clean_options.check()
    options = options or ConvertOptions()
    options.check()
    if kind_of(output) not in MOTION_KINDS + WRITE_ONLY_KINDS:
        raise ArmocapError("cleaned motion is written as BVH (.bvh) or a table (.csv, .parquet)", os.fspath(output))
    data = input if isinstance(input, (Take, Motion)) else load(input, units=input_units)
    if isinstance(data, Take):
        motion = clean_take(data, clean_options, options)  # keeps the conversion's info (gaps, ...)
    else:
        motion = clean(data, options=clean_options)
    motion = _on_rig(motion, rig)
    _write_motion(motion, output, rotation_order, units, progress)
    summary = motion_summary(motion)
    report = dict(motion.info.get("cleaning", {}))
    report.pop("confidence", None)
    summary["cleaning"] = report
    summary["warnings"] = list(motion.info.get("warnings", []))
    summary["output"] = os.fspath(output)
    return summary
