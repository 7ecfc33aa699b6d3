"""VMC bone directions on a VRM-style straight T-pose avatar against the take, per clip.

    python bench/vmc_avatar.py [--clips PATTERN] [--every 4]

For every BVH in ../shared/mocap: its retargeted reference (an ARKit take, the truth)
through the live pipeline (preset none, the unity-humanoid rig), each frame's VMC
datagrams as serve builds them, parsed by python-osc, the local rotations applied to
the straight T-pose humanoid of tests/test_vmc_avatar.py (Unity's convention), and the
angle between each bone of the spine, neck, arms and legs and the take's same bone
(every ``--every``-th frame). Prints the worst per clip and overall; target <= 1 deg.
"""

from __future__ import annotations

import argparse
import fnmatch
import sys
from pathlib import Path

import numpy as np
from lab_clips import SHARED
from pythonosc.osc_bundle import OscBundle
from pythonosc.osc_message import OscMessage

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from armocap.clean.live_preset import LivePipeline, frame_of, header_of  # noqa: E402
from armocap.io.formats import load  # noqa: E402
from armocap.lab.reference import retarget_reference  # noqa: E402
from armocap.live.vmc import VmcSender  # noqa: E402
from test_vmc_avatar import BONES, heading_removed, received_positions, take_positions  # noqa: E402

TARGET_DEG = 1.0


def bones_of(datagrams: list[bytes]) -> dict:
    """The /VMC/Ext/Bone/Pos values of one frame's datagrams, by bone name."""
    out = {}
    items: list = [OscBundle(d) if OscBundle.dgram_is_bundle(d) else OscMessage(d) for d in datagrams]
    while items:
        m = items.pop()
        if isinstance(m, OscBundle):
            items.extend(m)
        elif m.address == "/VMC/Ext/Bone/Pos":
            out[m.params[0]] = np.array(m.params[1:])
    return out


def clip_worst(path: Path, every: int) -> tuple[float, str, int]:
    take = retarget_reference(load(str(path))).truth
    pipe = LivePipeline(header_of(take), None, rig="unity-humanoid", extremities="off")
    truth = heading_removed(take, take_positions(take))
    names = list(take.names)
    sender = None
    worst, where, n = 0.0, "", 0
    for k in range(take.n_frames):
        pose = pipe.step(frame_of(take, k))
        if pose is None or k % every:
            continue
        if sender is None:
            assert pipe.rig_map is not None
            sender = VmcSender(pipe.rig_map.skeleton, [("127.0.0.1", 9)], True, pipe.rig_map.optional)
        got = received_positions(bones_of(sender.datagrams(pose.rig_q, pose.hips, pose.t)))
        n += 1
        for a, b, ja, jb in BONES:
            u = got[b] - got[a]
            v = truth[k, names.index(jb)] - truth[k, names.index(ja)]
            deg = float(np.degrees(np.arccos(np.clip(u @ v / np.linalg.norm(u) / np.linalg.norm(v), -1, 1))))
            if deg > worst:
                worst, where = deg, f"frame {k}, {a} -> {b}"
    if sender is not None:
        sender.close()
    return worst, where, n


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--clips", default="*.bvh")
    ap.add_argument("--every", type=int, default=4, help="compare every N-th frame")
    args = ap.parse_args()
    clips = [p for p in sorted((SHARED / "mocap").glob("*.bvh")) if fnmatch.fnmatch(p.name, args.clips)]
    overall = 0.0
    for path in clips:
        worst, where, n = clip_worst(path, args.every)
        if not n:
            print(f"{path.name}: too short")
            continue
        overall = max(overall, worst)
        print(f"{path.name}: worst {worst:.3f} deg over {n} frames ({where})")
    print(
        f"worst over every clip: {overall:.3f} deg (target <= {TARGET_DEG} deg):",
        "MET" if overall <= TARGET_DEG else "MISSED",
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
