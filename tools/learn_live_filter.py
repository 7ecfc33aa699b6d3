"""Learn the live cleaner's motion statistics (src/armocap/clean/motion_stats.json).

    python tools/learn_live_filter.py [--seeds 101,102,103] [--lags 320] [-o PATH]

For each of the lab's clips (../shared/mocap, read in place) and seed: the truth as the
lab retargets it, and an ARKit-like capture with only the simulator's frame-to-frame
noise (``only("jitter")``: the glitches are the gate's and the depth test's business, the
slow bias no filter can see). Per filter group, the autocovariance of the joints'
rotations (radians, each track about its middle frame) and of the capture's error; for
the root's position, the same in metres (the capture's world fitted to the truth's by
one rigid motion first). The seeds are not the yardstick's (1, 2, ...), so the yardstick
scores captures the statistics never saw. It prints how far the taps learnt from either
half of the clips are from those of all of them.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))

from lab_clips import lab_clips  # noqa: E402

from armocap import arkit  # noqa: E402
from armocap.choices import ARKIT_FPS  # noqa: E402
from armocap.clean.live import STEADINESS, LiveParams  # noqa: E402
from armocap.clean.wiener import MOTION_STATS, autocovariance, wiener_taps  # noqa: E402
from armocap.convert import ConvertOptions, take_to_motion  # noqa: E402
from armocap.lab.simulate import only, simulate  # noqa: E402
from armocap.lab.yardstick import _truth  # noqa: E402
from armocap.transforms import quat_inverse, quat_multiply, quat_to_rotvec  # noqa: E402

FPS = ARKIT_FPS


def tracks(clip: Path, seed: int) -> dict[str, list[tuple[np.ndarray, np.ndarray]]]:
    """{group or "position": [(signal (F, 3), error (F, 3)), ...]} of one clip and seed."""
    truth = _truth(str(clip))
    capture, _labels = simulate(truth, only("jitter"), seed=seed)
    t = take_to_motion(truth, ConvertOptions.as_captured())
    c = take_to_motion(capture, ConvertOptions.as_captured())
    if t.fps != FPS:
        raise SystemExit(f"{clip}: the lab's truth is at {t.fps:g} fps, not {FPS:g}")
    n = min(t.n_frames, c.n_frames)
    out: dict[str, list] = {}
    for k, name in enumerate(t.skeleton.names):
        if name not in arkit.SOLVED_JOINTS and name != "root":
            continue
        qt, qc = t.rotations[:n, k], c.rotations[:n, k]
        mid = np.broadcast_to(qt[n // 2], qt.shape)
        signal = quat_to_rotvec(quat_multiply(quat_inverse(mid), qt))
        error = quat_to_rotvec(quat_multiply(quat_inverse(qt), qc))
        out.setdefault(arkit.filter_group(name), []).append((signal, error))
    rt, rc = t.translations[:n, 0], c.translations[:n, 0]
    turn, _ = Rotation.align_vectors(rt - rt.mean(0), rc - rc.mean(0))
    fitted = turn.apply(rc - rc.mean(0)) + rt.mean(0)
    out["position"] = [(rt, fitted - rt)]
    return out


def stats_of(per_clip: list[dict], lags: int) -> dict:
    keys = sorted({k for d in per_clip for k in d})
    out = {}
    for key in keys:
        pairs = [p for d in per_clip for p in d.get(key, [])]
        out[key] = {
            "signal": autocovariance([s for s, _ in pairs], lags).tolist(),
            "noise": autocovariance([e for _, e in pairs], lags).tolist(),
            "tracks": len(pairs),
        }
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", default="101,102,103")
    ap.add_argument("--lags", type=int, default=320)
    ap.add_argument("-o", "--output", type=Path, default=ROOT / "src" / "armocap" / "clean" / MOTION_STATS)
    args = ap.parse_args()
    clips = lab_clips()
    if not clips:
        raise SystemExit(1)
    seeds = [int(s) for s in args.seeds.split(",")]
    per_clip = []
    for clip in clips:
        for seed in seeds:
            per_clip.append(tracks(clip, seed))
        print(f"  {clip.name}", file=sys.stderr)
    every = stats_of(per_clip, args.lags)
    by_clip = len(seeds)
    halves = [stats_of([d for i, d in enumerate(per_clip) if (i // by_clip) % 2 == h], args.lags) for h in (0, 1)]
    past, steadiness = LiveParams().past_frames, STEADINESS["arm"]  # a limb's filter, no look-ahead
    for key, entry in every.items():
        taps = wiener_taps(np.array(entry["signal"]), np.array(entry["noise"]), past, 0, steadiness)
        diffs = []
        for half in halves:
            h = wiener_taps(np.array(half[key]["signal"]), np.array(half[key]["noise"]), past, 0, steadiness)
            diffs.append(float(np.abs(h - taps).max() / np.abs(taps).max()))
        print(
            f"{key:9s} {entry['tracks']:4d} tracks, noise sd {np.sqrt(entry['noise'][0]):.4g}, "
            f"taps from either half of the clips within {100 * max(diffs):.0f} % of all"
        )
    doc = {
        "about": "autocovariances (lags 0, 1, ... frames) of the lab clips' motion and of ARKit-like capture error, "
        "per live filter group; radians, the position's metres (tools/learn_live_filter.py)",
        "fps": FPS,
        "source": {"clips": [c.name for c in clips], "seeds": seeds, "failure": "jitter"},
        "groups": {k: v for k, v in every.items() if k != "position"},
        "position": every["position"],
    }
    # 6 significant digits: the file stays small
    for entry in [*doc["groups"].values(), doc["position"]]:
        entry["signal"] = [float(f"{x:.6g}") for x in entry["signal"]]
        entry["noise"] = [float(f"{x:.6g}") for x in entry["noise"]]
    tmp = args.output.with_suffix(".tmp")
    tmp.write_text(json.dumps(doc, indent=0, separators=(",", ":")) + "\n")
    tmp.replace(args.output)
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
