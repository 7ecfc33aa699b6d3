"""Seed corpora for the fuzz targets, made by armocap's own writers (and, for .tmocap,
which armocap only reads, by the test suite's writer from that format's PROTOCOL)."""

from __future__ import annotations

import json
import os
import struct
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests"))


def _small_takes():
    """A few short takes: the built-in sample cut to a few frames and joints subsets,
    and random trees (model and local spaces, tracked bits, lost frames)."""
    from armocap import sample_take
    from random_takes import random_take

    full = sample_take(seconds=0.1)
    takes = [full]
    for seed, space in ((1, "model"), (2, "local"), (3, "model")):
        take, _ = random_take(seed, n_joints=6, n_frames=7, space=space)
        takes.append(take)
    lossy, _ = random_take(4, n_joints=5, n_frames=9)
    lossy.tracked[3:5] = False
    lossy.joint_tracked = np.ones((9, 5), bool)
    lossy.joint_tracked[:, 2] = False
    takes.append(lossy)
    from dataclasses import replace

    cam = np.tile(np.eye(4), (9, 1, 1))
    cam[:, :3, 3] = np.linspace([0, 0, 0], [0.4, 0.1, 0.2], 9)
    cam[6] = np.nan
    takes.append(
        replace(
            lossy,
            camera=cam,
            intrinsics=np.tile(np.diag([1500.0, 1500.0, 1.0]), (9, 1, 1)),
            tracking_state=["normal"] * 8 + ["limited"],
            tracking_reason=[""] * 8 + ["relocalizing"],
        )
    )
    from armocap.vision import VisionObservations
    from random_takes import random_vision

    # version 3: Vision's observations (hands, faces, landmarks, the image's camera), on a
    # lossy take and on ARKit's skeleton (which the live target's rig follows)
    takes.append(replace(takes[-1], vision=VisionObservations(**random_vision(6, lossy.times, landmarks=3))))
    takes.append(replace(full, vision=VisionObservations(**random_vision(7, full.times, landmarks=0))))
    return takes


def _tyrax_vision_bodies(take):
    """tyrax ``body`` messages carrying its Vision keys (cq, fa, ia, hl, hr; an unsure
    thumb as (-1, -1)), as its PROTOCOL.md describes them."""
    from armocap.live import tyrax
    from armocap.live.wire import pack, unpack

    out = []
    for k, body in enumerate(tyrax.encode_bodies(take)):
        message, trailer = unpack(body)
        message.update(cq=[0.0, 0.0, 0.0, 1.0], ia=[1920, 1440] if k % 2 else 1.3333, fa=[0.1 * k, 0.0, -0.05])
        message["hl"] = [0.8, 0.3, 0.4, 0.32, 0.45, 0.3, 0.47, 0.27, 0.46, -1, -1]
        if k % 3:
            message["hr"] = [0.6, 0.7, 0.4, 0.72, 0.45, 0.7, 0.47, 0.67, 0.46, 0.75, 0.42]
        out.append(pack(message, trailer))
    return out


def _small_motions():
    from armocap import take_to_motion
    from armocap.io.bvh import read_bvh
    from conftest import MOCAP

    motions = [take_to_motion(t) for t in _small_takes()[:2]]
    for name in ("bandai1_dash_normal_001.bvh", "cmu_01_01_forward_jumps_turn.bvh"):
        if (MOCAP / name).exists():
            m = read_bvh(MOCAP / name)
            from armocap.motion import Motion

            motions.append(
                Motion(
                    m.skeleton, m.fps, m.rotations[:4], m.translations[:4], m.position_channels, m.rotation_order, {}
                )
            )
    return motions


def write_seeds(root: str | os.PathLike) -> dict[str, int]:
    """Write every target's seed files under ``root/<target>/``; returns counts."""
    from armocap.io.bvh import write_bvh
    from armocap.io.formats import save_take
    from armocap.io.gltf import write_gltf
    from armocap.live import tyrax, v1
    from armocap.rigs import PRESETS, load_rig  # noqa: F401  (presets are files)
    from test_formats import _tmocap_bytes

    root = Path(root)
    counts: dict[str, int] = {}

    def put(target: str, name: str, data: bytes) -> None:
        d = root / target
        d.mkdir(parents=True, exist_ok=True)
        (d / name).write_bytes(data)
        counts[target] = counts.get(target, 0) + 1

    tmp = root / ".work"
    tmp.mkdir(parents=True, exist_ok=True)
    takes = _small_takes()
    for i, take in enumerate(takes):
        for suffix, target in ((".take.json", "take_json"), (".take.jsonl", "take_jsonl"), (".take.bin", "take_bin")):
            path = tmp / f"t{i}{suffix}"
            save_take(take, path)
            put(target, f"t{i}", path.read_bytes())
            if suffix == ".take.bin" and i > 0 and take.vision is None:  # (the pipeline reads no vision yet)
                put("pipeline", f"take{i}", b"\0" + path.read_bytes())
        put("tmocap", f"t{i}", _tmocap_bytes(take))
        put(
            "live",
            f"v1-{i}",
            _messages(
                [v1.encode_hello(take, "000000"), *v1.encode_frames(take), _pack_cmd("calibrate"), _pack_cmd("zero")]
            ),
        )
        put(
            "live",
            f"tyrax-{i}",
            _messages([tyrax.encode_hello("000000"), tyrax.encode_bodyrest(take), *tyrax.encode_bodies(take)]),
        )
        if take.vision is not None:
            put(
                "live",
                f"tyrax-vision-{i}",
                _messages([tyrax.encode_hello("000000"), tyrax.encode_bodyrest(take), *_tyrax_vision_bodies(take)]),
            )
    _live_bad_seeds(takes[0], put)
    for i, motion in enumerate(_small_motions()):
        path = tmp / f"m{i}.bvh"
        write_bvh(motion, path, units="cm" if i % 2 else "m", rotation_order=None if i % 3 else "XYZ")
        put("bvh", f"m{i}", path.read_bytes())
        put("rig_bvh", f"m{i}", path.read_bytes())
        put("pipeline", f"bvh{i}", b"\1" + path.read_bytes())
        glb = tmp / f"m{i}.glb"
        write_gltf(motion, glb)
        put("rig_gltf", f"m{i}", glb.read_bytes())
    presets = Path(__import__("armocap.rigs", fromlist=["x"]).__file__).parent / "presets"
    for p in sorted(presets.glob("*.json")):
        put("rig_json", p.stem, p.read_bytes())
    return counts


def _live_bad_seeds(take, put) -> None:
    """Connections with every kind of bad message (fuzz/live_messages.py) between good
    frames, and ones whose first tracked frame holds no skeleton (all zero; identity
    bases at one point)."""
    from live_messages import frame, tyrax_bad, v1_bad

    from armocap.live import tyrax, v1

    hello, frames = v1.encode_hello(take, "000000"), list(v1.encode_frames(take))
    bad = v1_bad(frames[2], take.n_joints)
    for kind, messages in bad.items():
        put("live", f"v1-{kind}", _messages([hello, *frames[:2], *messages, *frames[3:]]))
    n = take.n_joints
    size = v1.frame_size(n)
    zero = frame({"t": "frame", "seq": 0, "ts": 0.0, "tracked": True}, bytes(size))
    eye = np.tile(np.eye(4, dtype="<f4").T.ravel(), 2 + n)  # anchor, camera, joints: identity at the origin
    point = np.concatenate([eye[:32], np.zeros(9, "<f4"), eye[32:]])
    dot = frame(
        {"t": "frame", "seq": 0, "ts": 0.0, "tracked": True},
        point.astype("<f4").tobytes() + bytes([1] * n) + bytes(size - 4 * len(point) - n),
    )
    put("live", "v1-zero-first", _messages([hello, zero, *frames]))
    put("live", "v1-point-first", _messages([hello, dot, *frames]))
    bodies = list(tyrax.encode_bodies(take))
    for kind, messages in tyrax_bad(bodies[2]).items():
        if messages:
            put(
                "live",
                f"tyrax-{kind}",
                _messages(
                    [tyrax.encode_hello("000000"), tyrax.encode_bodyrest(take), *bodies[:2], *messages, *bodies[3:]]
                ),
            )


def _pack_cmd(cmd: str) -> bytes:
    from armocap.live.wire import pack

    return pack({"t": "cmd", "cmd": cmd})


def _messages(messages: list[bytes]) -> bytes:
    """A connection as the live target reads it: [u32 length][message] ..."""
    return b"".join(struct.pack("<I", len(m)) + m for m in messages)


if __name__ == "__main__":
    print(json.dumps(write_seeds(sys.argv[1] if len(sys.argv) > 1 else "fuzz-corpus")))
