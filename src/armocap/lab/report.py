"""The per-take report: one self-contained HTML file (opens offline) and PNG plots.

The page holds a 3D skeleton playback with a timeline (raw, cleaned and truth side
by side when given), the timeline of lost tracking, detected glitches and joints
that never move, per-joint angle plots and, with a reference, the metrics. All
data is embedded; the drawing is plain JavaScript on <canvas>, no library, no
network.
"""

from __future__ import annotations

import html
from importlib import resources
import json
import os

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

MAX_FRAMES = 6000  # frames shown; longer takes are shown at a lower rate
SERIES_COLOURS = {"raw": "#d9534f", "cleaned": "#2b7bd6", "truth": "#3a9d5d"}


def build_report_data(
    raw: Take | Motion,
    reference: Take | Motion | None = None,
    cleaned: Take | Motion | None = None,
    title: str = "armocap report",
) -> dict:
    """Everything the page and the PNGs show, as plain JSON-able values."""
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

    data: dict = {
        "title": title,
        "fps": fps / step,
        "source_fps": fps,
        "frames": int(len(frames)),
        "joints": names,
        "parents": [int(p) for p in base.skeleton.parents],
        "series": {},
        "colours": {k: SERIES_COLOURS[k] for k in motions},
        "lost": [[a, b - 1] for a, b in true_runs(lost[:n][frames])],
        "glitches": [[a, b - 1] for a, b in true_runs(detection.glitch_frames()[:n][frames])],
        "glitch_joints": sorted({names[j] for j in np.flatnonzero(detection.glitch.any(axis=0))}),
        "glitch_groups": _group_runs(detection.glitch[:n][frames], detect_on.skeleton.names),
        "never_moving": never,
        "angles": {},
        "angle_joints": [j for j in names if j in arkit.SOLVED_JOINTS and j != "root"] or names[1:],
        "metrics": None,
    }
    for key, m in motions.items():
        idx = [m.skeleton.names.index(j) for j in names]
        pos = m.positions()[frames][:, idx]
        data["series"][key] = np.round(pos * 1000).astype(int).ravel().tolist()  # millimetres
        angles = np.degrees(np.linalg.norm(quat_to_rotvec(m.rotations[frames][:, idx]), axis=-1))
        data["angles"][key] = {j: np.round(angles[:, names.index(j)], 2).tolist() for j in data["angle_joints"]}
    if reference is not None:
        metrics = evaluate(raw, reference).values
        data["metrics"] = {"raw": metrics}
        if cleaned is not None:
            data["metrics"]["cleaned"] = evaluate(cleaned, reference).values
    return data


def _group_runs(glitch: np.ndarray, names: list[str]) -> dict:
    """Glitch runs (first, last frame) per body part, for the timeline's rows."""
    out = {}
    for label, prefixes in arkit.BODY_PARTS:
        cols = [k for k, n in enumerate(names) if n.startswith(prefixes)]
        if cols:
            out[label] = [[a, b - 1] for a, b in true_runs(glitch[:, cols].any(axis=1))]
    return out


def _display_motion(x: Take | Motion) -> Motion:
    if isinstance(x, Take):
        return take_to_motion(x, ConvertOptions(root="start", floor="auto", joints="body"))
    return x


def write_report(data: dict, path: str | os.PathLike) -> None:
    """Write the self-contained HTML page, atomically."""
    payload = json.dumps(data, separators=(",", ":")).replace("</", "<\\/")
    page = (
        resources.files(__package__).joinpath("report.html").read_text(encoding="utf-8")
    )  # the page's HTML and script
    page = page.replace("__TITLE__", html.escape(data["title"])).replace("__DATA__", payload)
    with atomic_write(path) as f:
        f.write(page.encode("utf-8"))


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
