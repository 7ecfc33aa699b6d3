"""The per-take report: one self-contained HTML file (opens offline) and PNG plots.

The page holds a 3D skeleton playback with a timeline (raw, cleaned and truth side
by side when given), the timeline of lost tracking, detected glitches and joints
that never move, per-joint angle plots and, with a reference, the metrics. All
data is embedded; the drawing is plain JavaScript on <canvas>, no library, no
network.
"""

from __future__ import annotations

import html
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
from ..take import Take
from ..transforms import quat_to_rotvec
from .evaluate import evaluate

MAX_FRAMES = 6000  # frames shown; longer takes are shown at a lower rate
SERIES_COLOURS = {"raw": "#d9534f", "cleaned": "#2b7bd6", "truth": "#3a9d5d"}


def build_report_data(raw: Take | Motion, reference: Take | Motion | None = None,
                      cleaned: Take | Motion | None = None, title: str = "armocap report") -> dict:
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
        grid = np.arange(base.n_frames) / base.fps + raw.times[0]
        on_grid = np.clip(np.searchsorted(raw.times, grid), 0, raw.n_frames - 1)
        lost = ~raw.tracked[on_grid]
        # as the cleaner does: in ARKit's world, where the phone (its pose per frame, or
        # the origin) tells limbs reflected in depth from real motion
        detect_on = take_to_motion(raw, ConvertOptions.as_captured("body"))
        cameras = raw.camera_positions()
        camera = np.zeros(3) if cameras is None else cameras[on_grid]
    detection = detect(detect_on, lost=lost, camera=camera)
    never = base.info.get("untracked", [])

    data = {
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


GROUPS = (("body", ("root", "hips", "spine", "neck", "head")), ("left arm", ("left_shoulder", "left_arm", "left_forearm", "left_hand")),
          ("right arm", ("right_shoulder", "right_arm", "right_forearm", "right_hand")),
          ("left leg", ("left_upLeg", "left_leg", "left_foot", "left_toes")),
          ("right leg", ("right_upLeg", "right_leg", "right_foot", "right_toes")))


def _group_runs(glitch: np.ndarray, names: list[str]) -> dict:
    """Glitch runs (first, last frame) per body part, for the timeline's rows."""
    out = {}
    for label, prefixes in GROUPS:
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
    page = _PAGE.replace("__TITLE__", html.escape(data["title"])).replace("__DATA__", payload)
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
        (f"glitches: {k}", "#d9534f", v) for k, v in data["glitch_groups"].items()]
    fig, ax = plt.subplots(figsize=(10, 0.9 + 0.35 * len(rows)))
    for row, (label, colour, runs) in enumerate(rows):
        for a, b in runs:
            ax.broken_barh([(a / fps, (b - a + 1) / fps)], (row - 0.4, 0.8), color=colour)
    ax.set_yticks(range(len(rows)), [r[0] for r in rows], fontsize=8)
    ax.invert_yaxis()
    ax.set_xlim(0, max(t[-1], 1e-3) if n else 1)
    ax.set_xlabel("seconds")
    never = data["never_moving"]
    ax.set_title(f"never-moving joints: {len(never)}" + (f" ({', '.join(never[:6])}{' ...' if len(never) > 6 else ''})" if never else ""),
                 fontsize=9)
    fig.tight_layout()
    out.append(_save(fig, folder, "timeline.png"))

    joints = data["angle_joints"]
    cols = 4
    rows = int(np.ceil(len(joints) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(12, 2.0 * rows), sharex=True, squeeze=False)
    for ax, joint in zip(axes.ravel(), joints):
        for key, series in data["angles"].items():
            ax.plot(t, series[joint], color=data["colours"][key], lw=0.8, label=key)
        ax.set_title(joint.replace("_joint", ""), fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in axes.ravel()[len(joints):]:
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
            ax.bar(np.arange(len(keys)) + i * width, [m[k] for k in keys], width,
                   color=SERIES_COLOURS.get(name, "#999"), label=name)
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


_PAGE = r"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>__TITLE__</title>
<style>
body{font:14px system-ui,-apple-system,Segoe UI,sans-serif;margin:0;color:#222;background:#fafafa}
header{padding:12px 20px;background:#263238;color:#fff}
header h1{font-size:18px;margin:0}
main{padding:12px 20px;max-width:1200px}
section{background:#fff;border:1px solid #ddd;border-radius:6px;padding:12px;margin-bottom:14px}
h2{font-size:15px;margin:0 0 8px}
#view{width:100%;height:420px;display:block;cursor:grab;background:#f4f6f8;border-radius:4px}
#timeline{width:100%;height:150px;display:block;cursor:pointer}
.controls{display:flex;gap:10px;align-items:center;margin:8px 0}
.controls input[type=range]{flex:1}
.legend span{display:inline-block;margin-right:14px}
.legend i{display:inline-block;width:12px;height:12px;border-radius:2px;margin-right:4px;vertical-align:-1px}
table{border-collapse:collapse}td,th{padding:3px 10px;border-bottom:1px solid #eee;text-align:right}th:first-child,td:first-child{text-align:left}
.grid{display:grid;grid-template-columns:repeat(auto-fill,minmax(260px,1fr));gap:8px}
.grid canvas{width:100%;height:110px;background:#fcfcfc;border:1px solid #eee}
.small{color:#666;font-size:12px}
</style></head>
<body data-drawn="0">
<header><h1>__TITLE__</h1></header>
<main>
<section><h2>Playback</h2>
<div class="legend" id="legend"></div>
<canvas id="view"></canvas>
<div class="controls"><button id="play">Play</button><input id="slider" type="range" min="0" value="0"><span id="clock"></span></div>
<canvas id="timeline"></canvas>
<div class="small">Grey: lost tracking. Red: detected glitches, by body part. Drag the view to turn it; click the timeline to seek.</div>
</section>
<section id="metrics-section"><h2>Metrics against the truth</h2><div id="metrics"></div></section>
<section><h2>Joints</h2><div id="joints" class="small"></div></section>
<section><h2>Angle from the T-pose, per joint (degrees)</h2><div class="grid" id="angles"></div></section>
</main>
<script type="application/json" id="data">__DATA__</script>
<script>
"use strict";
const D = JSON.parse(document.getElementById("data").textContent);
const J = D.joints.length, N = D.frames, keys = Object.keys(D.series);
let frame = 0, playing = false, yaw = 0.6, pitch = 0.25, last = null;
const view = document.getElementById("view"), slider = document.getElementById("slider");
slider.max = Math.max(0, N - 1);
document.getElementById("legend").innerHTML = keys.map(k =>
  `<span><i style="background:${D.colours[k]}"></i>${k}</span>`).join("");

function fit(canvas) {
  const r = canvas.getBoundingClientRect(), s = window.devicePixelRatio || 1;
  canvas.width = Math.max(1, Math.round(r.width * s)); canvas.height = Math.max(1, Math.round(r.height * s));
  const ctx = canvas.getContext("2d"); ctx.setTransform(s, 0, 0, s, 0, 0); return [ctx, r.width, r.height];
}
function point(k, f, j) { const a = D.series[k], i = (f * J + j) * 3; return [a[i] / 1000, a[i + 1] / 1000, a[i + 2] / 1000]; }

function drawView() {
  const [ctx, w, h] = fit(view);
  ctx.clearRect(0, 0, w, h);
  const cy = Math.cos(yaw), sy = Math.sin(yaw), cp = Math.cos(pitch), sp = Math.sin(pitch);
  const spacing = 1.3, f = 1.5 * Math.min(w, h);
  function project(p, offset) {
    let x = p[0] + offset, y = p[1] - 0.85, z = p[2];
    let x1 = cy * x + sy * z, z1 = -sy * x + cy * z;
    let y1 = cp * y - sp * z1, z2 = sp * y + cp * z1 + 4.5;
    return [w / 2 + f * x1 / z2, h / 2 - f * y1 / z2];
  }
  // floor grid
  ctx.strokeStyle = "#dde2e6"; ctx.lineWidth = 1;
  for (let g = -3; g <= 3; g++) {
    let a = project([g, 0, -3], 0), b = project([g, 0, 3], 0); ctx.beginPath(); ctx.moveTo(a[0], a[1]); ctx.lineTo(b[0], b[1]); ctx.stroke();
    a = project([-3, 0, g], 0); b = project([3, 0, g], 0); ctx.beginPath(); ctx.moveTo(a[0], a[1]); ctx.lineTo(b[0], b[1]); ctx.stroke();
  }
  let drawn = 0;
  keys.forEach((k, s) => {
    const offset = (s - (keys.length - 1) / 2) * spacing;
    const root = point(k, frame, 0);
    ctx.strokeStyle = D.colours[k]; ctx.lineWidth = 3; ctx.lineCap = "round";
    for (let j = 1; j < J; j++) {
      const p = D.parents[j]; if (p < 0) continue;
      const a = point(k, frame, j), b = point(k, frame, p);
      a[0] -= root[0]; a[2] -= root[2]; b[0] -= root[0]; b[2] -= root[2];
      const pa = project(a, offset), pb = project(b, offset);
      ctx.beginPath(); ctx.moveTo(pa[0], pa[1]); ctx.lineTo(pb[0], pb[1]); ctx.stroke(); drawn++;
    }
    const label = project([0, 2.05, 0], offset); ctx.fillStyle = D.colours[k]; ctx.font = "13px sans-serif";
    ctx.textAlign = "center"; ctx.fillText(k, label[0], label[1]);
  });
  document.body.dataset.drawn = String(drawn);
  document.getElementById("clock").textContent = (frame / D.fps).toFixed(2) + " s / " + ((N - 1) / D.fps).toFixed(2) + " s";
}

function drawTimeline() {
  const c = document.getElementById("timeline"), [ctx, w, h] = fit(c);
  ctx.clearRect(0, 0, w, h);
  const x = f => (N > 1 ? f / (N - 1) : 0) * (w - 2) + 1;
  ctx.fillStyle = "#eef1f3"; ctx.fillRect(0, 0, w, h);
  const rows = [["lost tracking", "#9e9e9e", D.lost]].concat(
    Object.entries(D.glitch_groups).map(([label, runs]) => ["glitches: " + label, "#d9534f", runs]));
  const rh = h / rows.length;
  rows.forEach(([label, colour, runs], i) => {
    ctx.fillStyle = colour;
    runs.forEach(([a, b]) => ctx.fillRect(x(a), i * rh + 3, Math.max(1, x(b + 1) - x(a)), rh - 6));
    ctx.fillStyle = "#555"; ctx.font = "11px sans-serif"; ctx.textAlign = "left"; ctx.fillText(label, 4, i * rh + rh / 2 + 4);
  });
  ctx.fillStyle = "#111"; ctx.fillRect(x(frame) - 1, 0, 2, h);
}

function drawAngles() {
  const grid = document.getElementById("angles");
  if (!grid.children.length) {
    D.angle_joints.forEach(j => { const box = document.createElement("div");
      box.innerHTML = `<div class="small">${j.replace("_joint", "")}</div><canvas></canvas>`; grid.appendChild(box); });
  }
  D.angle_joints.forEach((j, i) => {
    const c = grid.children[i].querySelector("canvas"), [ctx, w, h] = fit(c);
    let lo = Infinity, hi = -Infinity;
    keys.forEach(k => D.angles[k][j].forEach(v => { if (v < lo) lo = v; if (v > hi) hi = v; }));
    if (!(hi > lo)) { hi = lo + 1; }
    ctx.clearRect(0, 0, w, h);
    keys.forEach(k => { const a = D.angles[k][j]; ctx.strokeStyle = D.colours[k]; ctx.lineWidth = 1; ctx.beginPath();
      a.forEach((v, f) => { const px = N > 1 ? f / (N - 1) * w : 0, py = h - 4 - (v - lo) / (hi - lo) * (h - 8);
        f ? ctx.lineTo(px, py) : ctx.moveTo(px, py); }); ctx.stroke(); });
    ctx.fillStyle = "#111"; ctx.fillRect((N > 1 ? frame / (N - 1) : 0) * w, 0, 1, h);
    ctx.fillStyle = "#666"; ctx.font = "10px sans-serif"; ctx.fillText(hi.toFixed(0) + "\u00b0", 2, 10); ctx.fillText(lo.toFixed(0) + "\u00b0", 2, h - 2);
  });
}

function showTables() {
  const m = D.metrics, sec = document.getElementById("metrics-section");
  if (!m) { sec.style.display = "none"; } else {
    const rows = [["MPJPE (mm)", "mpjpe_mm"], ["PA-MPJPE (mm)", "pa_mpjpe_mm"], ["MPJAE, solved joints (deg)", "mpjae_deg"],
      ["MPJAE, hips knees shoulders elbows (deg)", "mpjae_limbs_deg"], ["root error (mm)", "root_error_mm"],
      ["acceleration error (m/s\u00b2)", "accel_error"], ["jitter (m/s\u00b3)", "jitter"], ["foot skate (mm/frame)", "foot_skate_mm"],
      ["bone length sd (mm)", "bone_length_sd_mm"]];
    const cols = Object.keys(m);
    document.getElementById("metrics").innerHTML = "<table><tr><th></th>" + cols.map(c => `<th>${c}</th>`).join("") + "</tr>" +
      rows.map(([label, key]) => `<tr><td>${label}</td>` + cols.map(c => `<td>${Number(m[c][key]).toFixed(1)}</td>`).join("") + "</tr>").join("") +
      `<tr><td>truth jitter (m/s\u00b3)</td>` + cols.map(c => `<td>${Number(m[c].jitter_reference).toFixed(1)}</td>`).join("") + "</tr></table>";
  }
  const esc = s => s.replace(/[&<>]/g, ch => ({"&": "&amp;", "<": "&lt;", ">": "&gt;"}[ch]));
  document.getElementById("joints").innerHTML =
    `<p><b>Never moving</b> (${D.never_moving.length}): ${esc(D.never_moving.join(", ") || "none")}</p>` +
    `<p><b>With detected glitches</b> (${D.glitch_joints.length}): ${esc(D.glitch_joints.join(", ") || "none")}</p>` +
    `<p><b>Lost tracking</b>: ${D.lost.length} gap(s); <b>glitches</b>: ${D.glitches.length} stretch(es). ${N} frames shown at ${D.fps.toFixed(1)} fps.</p>`;
}

function redraw() { drawView(); drawTimeline(); drawAngles(); slider.value = frame; }
slider.addEventListener("input", () => { frame = +slider.value; redraw(); });
document.getElementById("timeline").addEventListener("click", e => {
  const r = e.target.getBoundingClientRect(); frame = Math.round((e.clientX - r.left) / r.width * (N - 1)); redraw(); });
document.getElementById("play").addEventListener("click", e => { playing = !playing; e.target.textContent = playing ? "Pause" : "Play"; last = null;
  if (playing) requestAnimationFrame(tick); });
function tick(ts) { if (!playing) return; if (last !== null) { frame = Math.floor(frame + (ts - last) / 1000 * D.fps) % Math.max(1, N); }
  last = ts; drawView(); drawTimeline(); slider.value = frame; requestAnimationFrame(tick); }
view.addEventListener("pointerdown", e => { const x0 = e.clientX, y0 = e.clientY, yaw0 = yaw, p0 = pitch;
  const move = m => { yaw = yaw0 + (m.clientX - x0) * 0.01; pitch = Math.max(-1.2, Math.min(1.2, p0 + (m.clientY - y0) * 0.01)); drawView(); };
  const up = () => { window.removeEventListener("pointermove", move); window.removeEventListener("pointerup", up); };
  window.addEventListener("pointermove", move); window.addEventListener("pointerup", up); });
window.addEventListener("resize", redraw);
showTables(); redraw();
</script>
</body></html>
"""
