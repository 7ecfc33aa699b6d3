"""The joints ARKit freezes, frozen (as today) against solved (the extremities stage),
offline and live, tripod and hand-held, on the yardstick's clips: per joint group the
angle to the truth, and MPJPE over all 91 joints (fingertips included), with MET/MISSED
against issue 27's targets.

    PYTHONPATH=src python bench/extremities.py [--clips 'bandai*'] [--seconds 20] [--seeds 1]
        [--extremities on] [--exact-vision]

Angles, each against the truth's same measure (degrees):
- wrists: the hand's rotation relative to the forearm (median, p90 over frames);
- head: the head's world rotation, the capture's world turned onto the truth's (the
  lab's alignment): what the face measures (median); also, without a target, the head
  relative to spine_7 (the neck chain's product), which carries ARKit's torso error;
- ankles during contact: the foot relative to the shin, on the truth's contact frames
  (the cleaning feet stage's contact test on the truth) (median);
  beside it, without targets, the foot's world rotation against the truth's, the
  oracle (the truth's world foot made local against the motion's shin: what a foot
  right in the world scores with that shin), the truth's own foot pitch over the
  horizontal on its contacts (0 for a foot flat as ARKit's neutral is) and the ankle
  figure against the truth's foot turned by the constant that undoes that pitch (a truth
  whose flat foot is ARKit's);
- MPJPE: the lab's (``lab.evaluate``, root-relative after aligning the worlds) over
  all 91 joints;
- fingers: per finger the curl (the summed rotation angles of its three joints), the
  absolute difference (median). The truth's fingers are procedural (the lab's
  reference gives plausible open, fist, grasp and point motion; no real finger truth
  exists in ../shared/mocap): a finger figure measures the solver against that.
  Added, without a target: "finger curl, hand seen", the same over the frames whose
  fingers the offline solver had camera evidence for (solved, bridged, held or fading;
  per capture, then averaged over the captures that have any): apart from the hands
  the phone never sees (bandai1_walk-back's, bandai1_dash's right), which stay ARKit's.
Live is serve's path (``run_live``, no cleaning, the root in ARKit's world) on the same
captures. Captures come from the lab's ``simulate``; where it gives no Vision
observations the camera groups are skipped (said so) and the feet are solved with
``enable="on"``.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
from lab_clips import lab_clips
from scipy.spatial.transform import Rotation

from armocap.clean.feet import FeetParams, foot_contacts, rest_ankle_height
from armocap.clean.live_preset import run_live
from armocap.convert import ConvertOptions, take_to_motion
from armocap.extremities import ExtremityOptions, solve_extremities
from armocap.extremities.evidence import SOURCE_ARKIT, observations_of
from armocap.extremities.feet import ankle_floor
from armocap.io.bvh import read_bvh
from armocap.lab.evaluate import evaluate
from armocap.lab.observe import EXACT
from armocap.lab.reference import retarget_reference
from armocap.lab.simulate import SimParams, simulate

SIDES = ("left", "right")
# the figures that explain the ankle's (measure's comments)
EXPLAIN_ANKLE = (
    "ankle world (contact)",
    "ankle oracle (contact)",
    "truth foot pitch (contact)",
    "ankle vs level truth",
)
FINGERS = ("Thumb", "Index", "Mid", "Ring", "Pinky")
TARGETS = {  # issue 27's table
    "wrist median": 12.0,
    "wrist p90": 25.0,
    "head median": 8.0,
    "ankle (contact) median": 8.0,
    "finger curl median": 20.0,
}


def _local(m, name):
    return Rotation.from_quat(m.rotations[:, m.skeleton.index(name)])


def _chain(m, parent, child):
    wq, _ = m.world()
    return Rotation.from_quat(wq[:, m.skeleton.index(parent)]).inv() * Rotation.from_quat(
        wq[:, m.skeleton.index(child)]
    )


def _angle(a: Rotation, b: Rotation) -> np.ndarray:
    return np.degrees((a.inv() * b).magnitude())


def _curls(m, side) -> np.ndarray:
    """(F, 5) each finger's summed joint angles, degrees."""
    out = []
    for f in FINGERS:
        joints = ("Start", "_1", "_2") if f == "Thumb" else ("_1", "_2", "_3")
        out.append(sum(np.degrees(_local(m, f"{side}_hand{f}{j}_joint").magnitude()) for j in joints))
    return np.stack(out, axis=1)


def _contacts(truth) -> dict[str, np.ndarray]:
    pos = truth.positions()
    names = truth.skeleton.names
    rest = truth.skeleton.rest_positions()
    ankles = [names.index(f"{s}_foot_joint") for s in SIDES]
    toes = [names.index(f"{s}_toes_joint") for s in SIDES]
    planted = rest_ankle_height(rest, ankles[0], toes[0])
    floor = ankle_floor(pos[:, ankles], planted)
    return {
        s: foot_contacts(pos[:, a], pos[:, t], truth.fps, floor, planted, FeetParams())
        for s, a, t in zip(SIDES, ankles, toes)
    }


def stand_in_faces(capture, truth, every: int = 4) -> None:
    """Noiseless face observations (15 Hz at 60) from the truth's head, for a capture the
    simulator gave none: the truth's world turned and shifted onto the capture's (the
    lab's alignment of the roots, lab.evaluate), each image's face angles by the
    inverse of ``vision.face_rotation`` for the capture's camera, a face only where it
    looks within 80 degrees of the phone. Sets ``capture.vision``."""
    from armocap.lab.evaluate import _align_world
    from armocap.vision import VisionObservations, face_angles

    world = take_to_motion(capture, ConvertOptions.as_captured("all"))
    n = min(world.n_frames, truth.n_frames, capture.n_frames)
    t_q, t_p = truth.world()
    c_q, c_p = world.world()
    a_q, a_p = _align_world(t_q[:n], t_p[:n], c_q[:n], c_p[:n])
    head = truth.skeleton.index("head_joint")
    cams = np.tile(np.eye(4), (n, 1, 1)) if capture.camera is None else np.asarray(capture.camera[:n], float)
    g = Rotation.from_quat(a_q[:, head]).as_matrix()
    to_cam = cams[:, :3, 3] - a_p[:, head]
    to_cam /= np.linalg.norm(to_cam, axis=-1, keepdims=True)
    seen = (np.sum(g[:, :, 2] * to_cam, axis=-1) > np.cos(np.radians(80))) & (np.arange(n) % every == 0)
    rows = np.flatnonzero(seen)
    obs = VisionObservations.empty(capture.n_frames)
    obs.present[rows] = True
    obs.time[rows] = capture.times[rows]
    obs.image_size[rows] = (1920.0, 1440.0)
    obs.face_angles[rows] = face_angles(np.swapaxes(cams[rows, :3, :3], -1, -2) @ g[rows], 1)
    obs.face_box[rows] = (0.45, 0.6, 0.06, 0.08)
    obs.face_confidence[rows] = 0.9
    capture.vision = obs


def _mask(mask: np.ndarray, n: int) -> np.ndarray:
    """(n,) bool: ``mask`` cut or padded (False) to n frames."""
    out = np.zeros(n, bool)
    out[: min(n, len(mask))] = mask[:n]
    return out


def measure(m, truth, contact, seen=None) -> dict[str, float]:
    """Each figure of one motion against the truth (same skeleton, same frames).
    ``seen``: side -> (F,) bool, the frames whose fingers had camera evidence (the
    offline solution's source not ARKit's) for the added "hand seen" finger figure."""
    n = min(m.n_frames, truth.n_frames)
    m, truth = (
        m.replace(m.rotations[:n], m.translations[:n]),
        truth.replace(truth.rotations[:n], truth.translations[:n]),
    )
    wrist = np.concatenate([_angle(_local(m, f"{s}_hand_joint"), _local(truth, f"{s}_hand_joint")) for s in SIDES])
    head_rel = _angle(_chain(m, "spine_7_joint", "head_joint"), _chain(truth, "spine_7_joint", "head_joint"))
    # the head in the world (the capture's world turned onto the truth's, the lab's alignment):
    # what the face measures, free of ARKit's error in the torso below it
    from armocap.lab.evaluate import _align_world

    c_q, c_p = m.world()
    r_q, r_p = truth.world()
    c_q, _ = _align_world(c_q, c_p, r_q, r_p)
    h = m.skeleton.index("head_joint")
    head = _angle(Rotation.from_quat(c_q[:, h]), Rotation.from_quat(r_q[:, h]))
    ankle = np.concatenate(
        [_angle(_local(m, f"{s}_foot_joint"), _local(truth, f"{s}_foot_joint"))[contact[s][:n]] for s in SIDES]
    )
    # what explains it (no targets): the foot's world rotation against the truth's; the
    # oracle - the truth's world foot made local against this motion's shin, the best a
    # foot right in the world can score with the shin it has; the truth's own foot pitch
    feet = {s: (m.skeleton.index(f"{s}_foot_joint"), m.skeleton.index(f"{s}_leg_joint")) for s in SIDES}
    # over the horizontal (YXZ, + toes down) on its contacts, where a foot flat by ARKit's
    # neutral has 0; and the ankle figure against the truth's foot turned by the constant
    # that undoes that pitch (its median over the contacts, per foot): a truth whose flat
    # foot is ARKit's
    ankle_world, ankle_oracle, truth_pitch, ankle_level = [], [], [], []
    for s, (a, k) in feet.items():
        c = contact[s][:n]
        if not c.any():
            continue
        t_foot, t_local = Rotation.from_quat(r_q[c, a]), _local(truth, f"{s}_foot_joint")[c]
        ankle_world.append(_angle(Rotation.from_quat(c_q[c, a]), t_foot))
        ankle_oracle.append(_angle(Rotation.from_quat(c_q[c, k]).inv() * t_foot, t_local))
        pitch = t_foot.as_euler("YXZ", degrees=True)[:, 1]
        truth_pitch.append(pitch)
        level = t_local * Rotation.from_euler("X", -np.median(pitch), degrees=True)
        ankle_level.append(_angle(_local(m, f"{s}_foot_joint")[c], level))
    errs = {s: np.abs(_curls(m, s) - _curls(truth, s)) for s in SIDES}
    curl = np.concatenate([e.ravel() for e in errs.values()])
    seen_curl = np.concatenate([errs[s][_mask(seen[s], n)].ravel() for s in SIDES]) if seen else np.zeros(0)
    mpjpe = evaluate(m, truth, joints="all").values["mpjpe_mm"]  # the lab's: root-relative, world aligned
    return {
        "wrist median": float(np.median(wrist)),
        "wrist p90": float(np.percentile(wrist, 90)),
        "head median": float(np.median(head)),
        "head vs spine_7 median": float(np.median(head_rel)),
        "ankle (contact) median": float(np.median(ankle)) if len(ankle) else float("nan"),
        **{
            k: float(np.median(np.concatenate(v))) if v else float("nan")
            for k, v in (
                ("ankle world (contact)", ankle_world),
                ("ankle oracle (contact)", ankle_oracle),
                ("truth foot pitch (contact)", truth_pitch),
                ("ankle vs level truth", ankle_level),
            )
        },
        "finger curl median": float(np.median(curl)),
        "finger curl, hand seen": float(np.median(seen_curl)) if len(seen_curl) else float("nan"),
        "MPJPE all 91 (mm)": float(mpjpe),
    }


def live_cost(capture, rounds: int = 3, mode: str = "auto") -> None:
    """Serve's added cost a frame: the live pipeline (serve's: the live cleaner, the
    unity-humanoid rig) frame by frame on ``capture`` with the extremities off and on
    (``mode``; "on" without observations), alternating runs, per-frame times pooled;
    prints p50 and p99 of each and their difference."""
    from armocap.clean.live_preset import LivePipeline, frame_of, header_of

    frames = [frame_of(capture, k) for k in range(capture.n_frames)]
    mode = mode if observations_of(capture) is not None else "on"
    times: dict[str, list[float]] = {"off": [], mode: []}
    for _ in range(rounds):
        for m in times:
            pipe = LivePipeline(header_of(capture), rig="unity-humanoid", joints="all", extremities=m)
            for f in frames:
                t = time.perf_counter()
                pipe.step(f)
                times[m].append(time.perf_counter() - t)
    p = {m: np.percentile(np.array(v[60:]) * 1e3, [50, 99]) for m, v in times.items()}
    print(
        f"\nserve's pipeline a frame ({len(frames)} frames x {rounds}): off p50 {p['off'][0]:.3f} ms p99 "
        f"{p['off'][1]:.3f} ms; {mode} p50 {p[mode][0]:.3f} ms p99 {p[mode][1]:.3f} ms; added p50 "
        f"{p[mode][0] - p['off'][0]:.3f} ms, p99 {p[mode][1] - p['off'][1]:.3f} ms (target <= 0.5 ms p99)"
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--clips", default="*.bvh", help="glob over ../shared/mocap's clips")
    ap.add_argument("--seconds", type=float, default=20.0, help="the first seconds of each clip")
    ap.add_argument("--seeds", type=int, default=1)
    ap.add_argument(
        "--stand-in-faces",
        action="store_true",
        help="where the simulator gives no Vision observations, noiseless faces from the truth (stand_in_faces)",
    )
    ap.add_argument("--live-cost", action="store_true", help="also time serve's added cost a frame")
    ap.add_argument(
        "--extremities",
        choices=("auto", "on"),
        default="auto",
        help="the stage's mode on captures with observations (auto: the solvers measured to help; on: all)",
    )
    ap.add_argument(
        "--exact-vision",
        action="store_true",
        help="observations without noise, misses or confusions (observe.EXACT): the solvers' systematic error",
    )
    args = ap.parse_args()
    clips = lab_clips(args.clips)
    if clips is None:
        return 0
    rows: dict[tuple[str, str], list[dict]] = {}
    no_vision = 0
    last = None
    t0 = time.perf_counter()
    for clip in clips:
        ref = read_bvh(str(clip))
        keep = min(ref.n_frames, int(args.seconds * ref.fps))
        ref = ref.replace(ref.rotations[:keep], ref.translations[:keep])
        truth_take = retarget_reference(ref).truth
        truth = take_to_motion(truth_take, ConvertOptions.as_captured("all"))
        contact = _contacts(truth)
        for handheld in (False, True):
            rig = "hand-held" if handheld else "tripod"
            for seed in range(args.seeds):
                exact = EXACT if args.exact_vision else {}
                capture, _ = simulate(truth_take, SimParams(handheld=handheld, **exact), seed=seed)
                has_obs = observations_of(capture) is not None
                no_vision += not has_obs
                if not has_obs and args.stand_in_faces:
                    stand_in_faces(capture, truth)
                    has_obs = observations_of(capture) is not None
                mode = ExtremityOptions(enable=args.extremities if has_obs else "on")
                frozen = take_to_motion(capture, ConvertOptions.as_captured("all"))
                solved = solve_extremities(frozen, capture, mode)
                live = run_live(capture, None, ConvertOptions.as_captured("all"), extremities=mode)
                last = capture
                src = solved.info.get("extremities", {}).get("source", {})
                seen = {s: src[f"{s} fingers"] != SOURCE_ARKIT for s in SIDES} if "left fingers" in src else None
                for name, m in (("frozen", frozen), ("offline", solved), ("live", live)):
                    rows.setdefault((rig, name), []).append(measure(m, truth, contact, seen))
        print(f"  {clip.name}: done ({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    if no_vision:
        print(
            f"note: the simulator gave no Vision observations for {no_vision} capture(s): "
            + (
                "their faces are noiseless stand-ins from the truth (--stand-in-faces); wrists and fingers frozen"
                if args.stand_in_faces
                else "wrists, fingers and head are frozen there (their figures below are ARKit's); the feet were "
                "solved with enable='on'"
            )
        )
    if args.live_cost and last is not None:
        live_cost(last, mode=args.extremities)  # (with "on" the hands run too)
    print("finger figures are against the lab's procedural finger truth (no real finger truth exists)")
    keys = list(TARGETS) + ["finger curl, hand seen", "head vs spine_7 median", *EXPLAIN_ANKLE, "MPJPE all 91 (mm)"]
    for rig in ("tripod", "hand-held"):
        print(f"\n{rig}: {len(rows[(rig, 'frozen')])} capture(s)")
        print(f"  {'figure':26s} {'frozen':>8s} {'offline':>8s} {'live':>8s}  target")
        avg = {
            name: {k: float(np.nanmean([r[k] for r in rows[(rig, name)]])) for k in keys}
            for name in ("frozen", "offline", "live")
        }
        for k in keys:
            f, o, lv = avg["frozen"][k], avg["offline"][k], avg["live"][k]
            if k in TARGETS:
                verdict = f"<= {TARGETS[k]:g}: {'MET' if o <= TARGETS[k] else 'MISSED'}"
            elif not k.startswith("MPJPE"):
                verdict = "(no target)"
            else:
                cut = 1 - o / f
                verdict = f">= 30 % below frozen: {cut * 100:.0f} % {'MET' if cut >= 0.30 else 'MISSED'}"
            live_ok = lv <= 1.5 * o + 1e-9
            print(
                f"  {k:26s} {f:8.1f} {o:8.1f} {lv:8.1f}  {verdict}; live within 1.5x: {'MET' if live_ok else 'MISSED'}"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
