"""The per-take report: one self-contained HTML file (opens offline) and PNG plots.

The page holds a 3D skeleton playback (raw, cleaned and truth side by side when given:
turn, pan, zoom, play at a speed, step frames, from the mouse and the keyboard), the
timeline of lost tracking and detected glitches per body part - beside the simulator's
own failure labels when the take comes from it, hits, misses and false alarms marked -
and of where each extremity's rotation came from, and charts with time axes, units and
legends: angles per joint, the error per joint against a reference (a bar per joint and
over time), speed and jitter. The charts are plotly's, whose JavaScript the page carries
inside (from the plotly package: no network); the 3D view is plain canvas.
"""

from __future__ import annotations

import html
import json
import os
from importlib import resources

import numpy as np

from .. import arkit
from ..clean.detect import detect
from ..convert import ConvertOptions, take_to_motion
from ..errors import ArmocapError
from ..intervals import true_runs
from ..io.files import atomic_write
from ..motion import Motion
from ..take import Take, grid_frames, lost_on_grid
from ..transforms import quat_to_rotvec
from .evaluate import evaluate
from .simulate import GLITCH_KINDS, Labels

MAX_FRAMES = 6000  # frames shown; longer takes are shown at a lower rate
SERIES_COLOURS = {"raw": "#d9534f", "cleaned": "#2b7bd6", "truth": "#3a9d5d"}
# A joint is joined to its parent by a drawn bone only where the two keep their distance
# (a bone): a root joint left at the origin while the hips travel (Bandai Namco's
# ``joint_Root``) is no bone, and its line would cross the room.
BONE_MAX_M = 1.0
BONE_LENGTH_SPREAD = 0.05  # of the bone's median length


def build_report_data(
    raw: Take | Motion,
    reference: Take | Motion | None = None,
    cleaned: Take | Motion | None = None,
    title: str = "armocap report",
    labels: Labels | None = None,
    video: dict | None = None,
) -> dict:
    """Everything the page and the PNGs show, as plain JSON-able values.

    Args:
        raw: the capture (a take, or a motion read from BVH).
        reference: the truth, for the metrics and the error charts.
        cleaned: a cleaned version shown beside the raw one.
        labels: the simulator's labels of ``raw`` (lab captures), shown against the
            detections on the timeline.
        video: ``{"src": path relative to the page, "start": take time (s) of the
            movie's first frame}`` of the reference video, or None.

    Positions are millimetres, +Y up, in each motion's world; angles degrees; time on
    the page is seconds from the first frame.
    """
    series = {"raw": raw}
    if cleaned is not None:
        series["cleaned"] = cleaned
    if reference is not None:
        series["truth"] = reference
    motions = {k: _display_motion(v) for k, v in series.items()}
    base = motions["raw"]
    names = base.skeleton.names
    fps = base.fps
    n = min(m.n_frames for m in motions.values())
    step = max(1, int(np.ceil(n / MAX_FRAMES)))
    frames = np.arange(0, n, step)

    lost = np.zeros(base.n_frames, bool)
    detect_on, camera = base, None
    if isinstance(raw, Take):
        lost = lost_on_grid(raw, base.fps, base.n_frames)  # as the cleaner fills them
        on_grid = grid_frames(raw, base.fps, base.n_frames)[0]
        # as the cleaner does: in ARKit's world, where the phone (its pose per frame, or
        # the origin) tells limbs reflected in depth from real motion
        detect_on = take_to_motion(raw, ConvertOptions.as_captured("body"))
        cameras = raw.camera_positions()
        camera = np.zeros(3) if cameras is None else cameras[on_grid]
    detection = detect(detect_on, lost=lost, camera=camera)
    never = base.info.get("untracked", [])
    detected = _part_masks(detection.glitch, detect_on.skeleton.names)

    positions = {k: m.positions() for k, m in motions.items()}
    data: dict = {
        "title": title,
        "fps": fps / step,
        "source_fps": fps,
        "frames": int(len(frames)),
        "joints": names,
        "parents": [int(p) for p in base.skeleton.parents],
        "bones": _bones(positions["raw"], base.skeleton.parents),
        "series": {},
        "colours": {k: SERIES_COLOURS[k] for k in motions},
        "lost": _runs(lost[:n][frames]),
        "glitches": _runs(detection.glitch_frames()[:n][frames]),
        "glitch_joints": sorted({detect_on.skeleton.names[j] for j in np.flatnonzero(detection.glitch.any(axis=0))}),
        "parts": list(arkit.BODY_PART_NAMES),
        "glitch_groups": {part: _runs(m[:n][frames]) for part, m in detected.items()},
        "truth_labels": None,
        "sources": None,
        "never_moving": never,
        "angles": {},
        "speed": {},
        "jitter": {},
        "angle_joints": [j for j in names if j in arkit.SOLVED_JOINTS and j != "root"] or names[1:],
        "metrics": None,
        "errors": None,
        "video": video,
    }
    if labels is not None:
        data["truth_labels"] = _scored_labels(labels, detected, lost, n, frames)
    solved = base.info.get("extremities")
    sources = solved.get("source") if isinstance(solved, dict) else None
    if sources:
        from ..extremities.evidence import SOURCE_NAMES

        data["sources"] = {
            "names": list(SOURCE_NAMES),
            "groups": {g: _coded_runs(np.asarray(codes)[:n][frames]) for g, codes in sources.items()},
        }
    shown = data["angle_joints"]
    for key, m in motions.items():
        idx = [m.skeleton.names.index(j) for j in names]
        pos = positions[key][:n][:, idx]
        data["series"][key] = np.round(pos[frames] * 1000).astype(int).ravel().tolist()  # millimetres
        angles = np.degrees(np.linalg.norm(quat_to_rotvec(m.rotations[frames][:, idx]), axis=-1))
        data["angles"][key] = {j: np.round(angles[:, names.index(j)], 2).tolist() for j in shown}
        # speed (m/s) of each joint relative to the root, and its jitter (mean jerk, m/s^3:
        # evaluate's definition per joint)
        rel = pos - pos[:, :1]
        vel = np.linalg.norm(np.diff(rel, axis=0), axis=-1) * fps
        vel = np.concatenate([vel[:1], vel]) if len(vel) else np.zeros((len(rel), len(names)))
        data["speed"][key] = {j: np.round(vel[frames, names.index(j)], 3).tolist() for j in shown}
        jerk = np.linalg.norm(np.diff(rel, 3, axis=0), axis=-1) * fps**3 if len(rel) > 3 else np.zeros((1, len(names)))
        data["jitter"][key] = {j: round(float(jerk[:, names.index(j)].mean()), 2) for j in shown}
    if reference is not None:
        scored = {"raw": evaluate(raw, reference)}  # once each: the table and the charts share it
        if cleaned is not None:
            scored["cleaned"] = evaluate(cleaned, reference)
        data["metrics"] = {k: m.values for k, m in scored.items()}
        data["errors"] = {k: _errors(m, frames, shown) for k, m in scored.items()}
    return data


def _runs(mask: np.ndarray) -> list[list[int]]:
    """(first, last) frames of each run of True in (F,) ``mask``."""
    return [[int(a), int(b) - 1] for a, b in true_runs(mask)]


def _coded_runs(codes: np.ndarray) -> list[list[int]]:
    """(first, last, code) of each run of one code in (F,) ``codes``."""
    codes = np.asarray(codes, np.int64)
    if not len(codes):
        return []
    cut = np.flatnonzero(np.diff(codes)) + 1
    starts = np.concatenate([[0], cut])
    ends = np.concatenate([cut, [len(codes)]]) - 1
    return [[int(a), int(b), int(codes[a])] for a, b in zip(starts, ends)]


def _part_masks(joint_mask: np.ndarray, names: list[str]) -> dict[str, np.ndarray]:
    """(F, J) per-joint flags -> {body part: (F,) flags}, for the parts that have joints."""
    parts = [arkit.body_part(n) for n in names]
    out = {}
    for part in arkit.BODY_PART_NAMES:
        cols = [k for k, p in enumerate(parts) if p == part]
        if cols:
            out[part] = np.asarray(joint_mask[:, cols].any(axis=1))
    return out


def _scored_labels(labels: Labels, detected: dict, lost: np.ndarray, n: int, frames: np.ndarray) -> dict:
    """The simulator's glitches (lost tracking apart) per body part, and each frame of
    them scored against the detections: hits (both), misses (a label alone), false
    alarms (a detection alone); lost frames are not scored (the cleaner knows them)."""
    kinds = [k for k in GLITCH_KINDS if k != "lost" and k in labels.masks]
    true = np.zeros((n, len(labels.joints)), bool)
    for k in kinds:
        true |= labels.masks[k][:n]
    truth = _part_masks(true, labels.joints)
    out: dict = {}
    for part in arkit.BODY_PART_NAMES:
        t = truth.get(part, np.zeros(n, bool))[:n] & ~lost[:n]
        d = detected.get(part, np.zeros(n, bool))[:n] & ~lost[:n]
        out[part] = {
            "truth": _runs(t[frames]),
            "hits": _runs((t & d)[frames]),
            "misses": _runs((t & ~d)[frames]),
            "false_alarms": _runs((~t & d)[frames]),
            "frames": {"hits": int((t & d).sum()), "misses": int((t & ~d).sum()), "false_alarms": int((~t & d).sum())},
        }
    return out


def _errors(metrics, frames: np.ndarray, shown: list[str]) -> dict:
    """Per-joint mean error (mm), the mean over joints per shown frame (mm), and each of
    the ``shown`` joints' error per shown frame (mm)."""
    per_frame = np.asarray(metrics.per_frame["mpjpe_mm"])
    keep = frames[frames < len(per_frame)]
    names = list(metrics.per_joint["names"])
    by_joint = {}
    if metrics.joint_error_m is not None:
        for j in shown:
            if j in names:
                by_joint[j] = np.round(metrics.joint_error_m[keep, names.index(j)] * 1000, 1).tolist()
    return {
        "joints": names,
        "per_joint_mm": [round(float(v), 2) for v in metrics.per_joint["mpjpe_mm"]],
        "over_time_mm": np.round(per_frame[keep], 2).tolist(),
        "by_joint_mm": by_joint,
    }


def _bones(positions: np.ndarray, parents: np.ndarray) -> list[list[int]]:
    """[child, parent] pairs drawn as bones: the two joints keep their distance over the
    take (within BONE_LENGTH_SPREAD of its median) and it is under BONE_MAX_M; zero-length
    links are left out (nothing to draw). (F, J, 3) metres."""
    out = []
    for j, p in enumerate(parents):
        if p < 0:
            continue
        length = np.linalg.norm(positions[:, j] - positions[:, p], axis=-1)
        length = length[np.isfinite(length)]
        if not len(length):
            continue
        med = float(np.median(length))
        if med <= 1e-6 or med > BONE_MAX_M:
            continue
        if np.percentile(np.abs(length - med), 95) > BONE_LENGTH_SPREAD * med + 1e-4:
            continue
        out.append([int(j), int(p)])
    return out


def _display_motion(x: Take | Motion) -> Motion:
    if isinstance(x, Take):
        return take_to_motion(x, ConvertOptions(root="start", floor="auto", joints="body"))
    return x


def _plotly_js() -> str:
    """plotly.js as the plotly package ships it (the page carries it: no network)."""
    try:
        import plotly
    except ImportError:
        raise ArmocapError("the report's charts need plotly: pip install plotly")
    path = os.path.join(os.path.dirname(plotly.__file__), "package_data", "plotly.min.js")
    with open(path, encoding="utf-8") as f:
        return f.read()


def write_report(data: dict, path: str | os.PathLike) -> None:
    """Write the self-contained HTML page, atomically."""
    payload = json.dumps(data, separators=(",", ":")).replace("</", "<\\/")
    page = resources.files(__package__).joinpath("report.html").read_text(encoding="utf-8")
    page = page.replace("__TITLE__", html.escape(data["title"]))
    # the data, then the library (after the 3D view's script, which draws before it is
    # parsed): neither is searched for the other's marker
    head, rest = page.split("__DATA__", 1)
    before, after = rest.split("__PLOTLY__", 1)
    js = _plotly_js().replace("</script", "<\\/script")
    with atomic_write(path) as f:
        for part in (head, payload, before, js, after):
            f.write(part.encode("utf-8"))


def write_pngs(data: dict, folder: str | os.PathLike) -> list[str]:
    """timeline.png, angles.png and (with metrics) metrics.png in ``folder``."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise ArmocapError("--png needs matplotlib: pip install matplotlib")
    os.makedirs(folder, exist_ok=True)
    fps = data["fps"]
    n = data["frames"]
    t = np.arange(n) / fps
    out = []

    rows = [("lost tracking", "#888888", data["lost"])] + [
        (f"glitches: {k}", "#d9534f", v) for k, v in data["glitch_groups"].items()
    ]
    fig, ax = plt.subplots(figsize=(10, 0.9 + 0.35 * len(rows)))
    for row, (_label, colour, runs) in enumerate(rows):
        for a, b in runs:
            ax.broken_barh([(a / fps, (b - a + 1) / fps)], (row - 0.4, 0.8), color=colour)
    ax.set_yticks(range(len(rows)), [r[0] for r in rows], fontsize=8)
    ax.invert_yaxis()
    ax.set_xlim(0, max(t[-1], 1e-3) if n else 1)
    ax.set_xlabel("seconds")
    never = data["never_moving"]
    ax.set_title(
        f"never-moving joints: {len(never)}"
        + (f" ({', '.join(never[:6])}{' ...' if len(never) > 6 else ''})" if never else ""),
        fontsize=9,
    )
    fig.tight_layout()
    out.append(_save(fig, folder, "timeline.png"))

    joints = data["angle_joints"]
    cols = 4
    n_rows = int(np.ceil(len(joints) / cols))
    fig, axes = plt.subplots(n_rows, cols, figsize=(12, 2.0 * n_rows), sharex=True, squeeze=False)
    for ax, joint in zip(axes.ravel(), joints):
        for key, series in data["angles"].items():
            ax.plot(t, series[joint], color=data["colours"][key], lw=0.8, label=key)
        ax.set_title(joint.replace("_joint", ""), fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in axes.ravel()[len(joints) :]:
        ax.axis("off")
    axes.ravel()[0].legend(fontsize=7)
    fig.suptitle("angle from the T-pose (degrees)", fontsize=10)
    fig.tight_layout()
    out.append(_save(fig, folder, "angles.png"))

    if data["metrics"]:
        keys = ["mpjpe_mm", "pa_mpjpe_mm", "mpjae_deg", "mpjae_limbs_deg", "foot_skate_mm"]
        fig, ax = plt.subplots(figsize=(8, 3))
        width = 0.8 / len(data["metrics"])
        for i, (name, m) in enumerate(data["metrics"].items()):
            ax.bar(
                np.arange(len(keys)) + i * width,
                [m[k] for k in keys],
                width,
                color=SERIES_COLOURS.get(name, "#999"),
                label=name,
            )
        ax.set_xticks(np.arange(len(keys)) + 0.4 - width / 2, keys, fontsize=8)
        ax.legend(fontsize=8)
        ax.set_title("error against the truth (lower is better)", fontsize=10)
        fig.tight_layout()
        out.append(_save(fig, folder, "metrics.png"))
    return out


def _save(fig, folder, name) -> str:
    import matplotlib.pyplot as plt

    path = os.path.join(folder, name)
    tmp = path + ".part.png"
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    os.replace(tmp, path)
    return path
