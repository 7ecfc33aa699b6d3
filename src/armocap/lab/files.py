"""The accuracy lab's file commands (``armocap retarget-reference``, ``simulate``,
``evaluate``, ``report``): paths or loaded takes and motions in, files and summaries out."""

from __future__ import annotations

import os

from ..choices import ARKIT_FPS
from ..errors import ArmocapError
from ..io.formats import loaded, save_take
from ..motion import Motion
from ..summary import take_summary
from ..take import Take
from ..video import video_file, video_of
from .fingers import DEFAULT_MODE, DEFAULT_SEED


def _truth_from(
    reference,
    input_units,
    fps: float = ARKIT_FPS,
    name_map=None,
    fingers: str = DEFAULT_MODE,
    finger_seed: int = DEFAULT_SEED,
):
    """A reference BVH retargeted onto ARKit's skeleton (with ``name_map``: a map file's
    path, or None for the one that fits; ``fingers`` and ``finger_seed`` as
    retarget_reference takes them), or a take used as it is."""
    from .reference import retarget_reference

    data = loaded(reference, input_units)
    if isinstance(data, Take):
        return data, None
    path = None if isinstance(reference, (Take, Motion)) else os.fspath(reference)
    if isinstance(name_map, (str, os.PathLike)):
        from .name_maps import load_map

        name_map = load_map(name_map)
    result = retarget_reference(data, fps=fps, name_map=name_map, path=path, fingers=fingers, finger_seed=finger_seed)
    return result.truth, result


def retarget_reference_file(
    reference,
    output,
    fps: float = ARKIT_FPS,
    input_units=None,
    name_map=None,
    fingers: str = DEFAULT_MODE,
    finger_seed: int = DEFAULT_SEED,
) -> dict:
    """Map a reference BVH onto ARKit's skeleton; write the truth take. ``name_map``: a
    map file (docs/accuracy-lab.md) or None: a built-in dataset map (CMU, Bandai Namco)
    or one made from the joints' naming convention (armocap.naming). ``fingers``:
    "procedural" (made-up finger motion, lab.fingers, seeded) or "none".

    Returns a summary with the bone-direction errors of the mapping (degrees)."""
    truth, result = _truth_from(reference, input_units, fps, name_map, fingers, finger_seed)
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
        "fingers": truth.source["fingers"],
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


def read_labels(path):
    """The simulator's labels from a ``.labels.json`` file (``Labels``); one line naming
    the file when it is not one."""
    import json

    from .simulate import Labels

    path = os.fspath(path)
    try:
        with open(path, encoding="utf-8") as f:
            doc = json.load(f)
        if doc.get("format") != "armocap.labels":
            raise ValueError("not an armocap labels file")
        return Labels.from_json(doc)
    except OSError as e:
        raise ArmocapError(f"cannot read the labels: {e.strerror}", path)
    except (ValueError, KeyError, TypeError, AttributeError) as e:
        raise ArmocapError(f"not a labels file the simulator wrote ({e})", path)


def simulate_file(
    reference, output, truth_output=None, labels_output=None, seed: int = 0, params=None, input_units=None
) -> dict:
    """An ARKit-like capture of a reference BVH (or of a truth take): writes the capture,
    the truth on the same skeleton (``truth_output``) and the labels (JSON)."""
    import json
    from dataclasses import replace

    from ..io import take_json
    from ..io.files import atomic_write
    from .simulate import simulate

    truth, _ = _truth_from(reference, input_units)
    capture, labels = simulate(truth, params, seed=seed)
    labels_output = labels_output or labels_path_for(output)
    warnings = []
    if capture.vision is not None and take_json.VERSION < 3:
        # the take files carry observations from format 3 on (issue 27, part 1): until
        # then the capture is written without them, and the labels still record them
        warnings.append(
            f"the Vision observations are not written: take format {take_json.VERSION} has no place for them"
        )
        capture = replace(capture, vision=None)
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
        "warnings": warnings,
        "output": os.fspath(output),
    }


def evaluate_files(candidate, reference, input_units=None) -> dict:
    """Metrics of ``candidate`` against ``reference`` (takes or BVH files)."""
    from .evaluate import evaluate

    return evaluate(loaded(candidate, input_units), loaded(reference, input_units)).to_json()


def report_file(input, output, reference=None, cleaned=None, png=None, input_units=None, labels=None) -> dict:
    """Write the HTML report of ``input`` (with a truth and a cleaned version if given)
    and, with ``png``, its plots as PNG files in that folder. ``labels``: the
    simulator's labels file of ``input``; by default the one beside it
    (``capture.labels.json`` for ``capture.take.json``), when there is one."""
    from .report import build_report_data, write_pngs, write_report

    def get(x):
        return None if x is None else loaded(x, input_units)

    title = (
        f"armocap report: {os.path.basename(os.fspath(input))}"
        if not isinstance(input, (Take, Motion))
        else "armocap report"
    )
    if labels is None and not isinstance(input, (Take, Motion)):
        beside = labels_path_for(input)
        labels = beside if os.path.exists(beside) else None
    sim_labels = read_labels(labels) if labels is not None else None
    raw = get(input)
    video = None
    if isinstance(raw, Take) and not isinstance(input, (Take, Motion)):
        ref = video_of(raw.source, os.fspath(input))
        if ref is not None and os.path.isfile(video_file(ref, input)):
            # the page plays the movie from beside the take, by a path relative to the page
            rel = os.path.relpath(video_file(ref, input), os.path.dirname(os.path.abspath(os.fspath(output))))
            video = {"src": rel.replace(os.sep, "/"), "start": ref.start}
    data = build_report_data(raw, get(reference), get(cleaned), title=title, labels=sim_labels, video=video)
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
