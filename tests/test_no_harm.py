"""Cleaning does no harm to a good capture (issues 29 and 30): regression tests for the
harms found on the shared studio clips, and a smoke of bench/no_harm.py."""

from __future__ import annotations

import subprocess
import sys
from functools import lru_cache

import numpy as np
import pytest

from armocap.convert import ConvertOptions, take_to_motion
from armocap.motion import Motion
from conftest import MOCAP, REPO, SHARED

DANCE = MOCAP / "bandai1_dance-short_normal_001.bvh"
needs_clips = pytest.mark.skipif(not DANCE.is_file(), reason=f"shared mocap clips not found at {MOCAP}")


@lru_cache(maxsize=2)
def _flawless(path: str, seconds: float):
    """The first ``seconds`` of a clip's truth (retargeted onto ARKit's skeleton) and its
    flawless ARKit-like capture, as motions in ARKit's world (the phone at the origin)."""
    from armocap.io.bvh import read_bvh
    from armocap.lab.reference import retarget_reference
    from armocap.lab.simulate import FLAWLESS, SimParams, simulate

    studio = read_bvh(path)
    n = int(seconds * studio.fps)
    studio = Motion(studio.skeleton, studio.fps, studio.rotations[:n], studio.translations[:n])
    truth = retarget_reference(studio).truth
    capture, _ = simulate(truth, SimParams(**FLAWLESS), seed=1)
    return take_to_motion(truth, ConvertOptions.as_captured()), take_to_motion(capture, ConvertOptions.as_captured())


@needs_clips
def test_live_depth_reflects_nothing_on_a_flawless_dance():
    """A flawless capture of the dance clip has no limb reflected in depth, so the live
    depth test must reflect none back. It reflected 32 joint-frames in 17 s (the first
    at 11.4 s, a right forearm), each time the arm pose prior (an arm pointing where it
    had seldom pointed) outweighing a 50-60 degree jump the reflection would make, and
    the wrong choice then held by continuity with itself for up to 8 frames."""
    from armocap.clean.live import LiveParams
    from armocap.clean.live_depth import LiveDepth

    _, raw = _flawless(str(DANCE), 17.0)
    test = LiveDepth(raw.skeleton, LiveParams())
    camera = np.zeros(3)  # ARKit's world origin: the phone, 3 m in front
    for f in range(raw.n_frames):
        test.step(raw.rotations[f], raw.translations[f, 0], camera)
    assert test.facing is True
    assert test.reflected == 0


@needs_clips
def test_detect_leaves_clean_studio_mocap_and_its_flawless_capture_alone():
    """Clean studio mocap (the dance clip, 30 fps, as read) and the first 17 s of its
    flawless 60 fps capture have no glitch a Hampel test should find; the fast turning
    points of a dance stray 10-50 degrees from the window's median rotation, and 392 of
    the file's 1,901 frames (612 of the capture's 1,020) were flagged. At most 1 %."""
    from armocap.clean.detect import detect
    from armocap.io.bvh import read_bvh

    studio = read_bvh(DANCE)
    _, raw = _flawless(str(DANCE), 17.0)
    for motion in (studio, raw):
        hampel = detect(motion).reasons["hampel"].any(axis=1)
        assert hampel.sum() <= 0.01 * motion.n_frames, (motion.fps, int(hampel.sum()))


def test_detect_still_finds_a_short_wrong_pose_on_clean_motion():
    """The Hampel test still flags a wrong pose that arrives and leaves in a frame: a
    forearm turned 25 degrees for 4 frames of the sample take, those 4 frames and no
    other of that joint (the Hampel test's own finding, whatever the jump test says)."""
    from scipy.spatial.transform import Rotation

    from armocap import sample_take
    from armocap.clean.detect import detect

    motion = take_to_motion(sample_take(seconds=3.0), ConvertOptions.as_captured())
    j = motion.skeleton.names.index("left_forearm_joint")
    q = motion.rotations.copy()
    rows = slice(90, 94)
    q[rows, j] = (Rotation.from_rotvec([0.0, 0.0, np.radians(25.0)]) * Rotation.from_quat(q[rows, j])).as_quat()
    found = detect(motion.replace(q)).reasons["hampel"][:, j]
    assert found[rows].all()
    assert found.sum() == 4


def test_live_root_gate_lets_a_runner_through_and_still_holds_a_jump():
    """A root moving 10 cm a frame at a steady 6 m/s (a dash, 60 fps) is not a jump: the
    live cleaner gated such a flawless capture on 34 of its 38 frames, its gate reading
    each frame's step as a jump. A 30 cm jump of the capture for 5 frames on the same run
    is still held (the output keeps to the runner's line, not the jump)."""
    from armocap import sample_take
    from armocap.clean.live import LiveCleaner

    motion = take_to_motion(sample_take(seconds=2.0), ConvertOptions.as_captured())
    n = motion.n_frames
    path = np.zeros((n, 3))
    path[:, 2] = 0.1 * np.arange(n)  # metres: 6 m/s at 60 fps
    for jump in (False, True):
        root = motion.translations[:, 0] + path
        if jump:
            root[60:65, 0] += 0.3
        cleaner = LiveCleaner(motion.fps, motion.skeleton)
        out = np.array([cleaner.step(motion.rotations[f], root[f])[1] for f in range(n)])
        if not jump:
            assert cleaner.flagged == 0
        else:
            assert cleaner.flagged >= 5
            line = motion.translations[60:65, 0] + path[60:65]
            assert np.abs(out[60:65, 0] - line[:, 0]).max() < 0.1


@needs_clips
def test_no_harm_bench_smoke():
    """bench/no_harm.py on one short clip (no lab capture, to stay quick): a MET/MISSED
    line for every figure of the studio file and its flawless capture, and ``--check``
    exiting 1 exactly when a line says MISSED."""
    env = {"PYTHONPATH": str(REPO / "src"), "ARMOCAP_SHARED": str(SHARED), "PATH": "/usr/bin:/bin"}
    run = subprocess.run(
        [sys.executable, "no_harm.py", "--clips", "bandai1_walk-back*", "--seeds", "0", "--jobs", "1", "--check"],
        cwd=REPO / "bench",
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    lines = [line.split() for line in run.stdout.splitlines() if line.strip().startswith(("MET", "MISSED"))]
    wheres = {" ".join(w[1:3]) for w in lines}
    assert {"studio offline", "studio live", "flawless offline", "flawless live"} <= wheres, run.stdout
    assert len(lines) >= 20
    missed = any(w[0] == "MISSED" for w in lines)
    assert run.returncode == (1 if missed else 0), run.stderr


def test_no_harm_checks_name_a_miss():
    """The checks of armocap.lab.no_harm against hand-made figures: within every target
    all MET, and each figure pushed past its target alone MISSED."""
    from armocap.lab import no_harm as nh

    good = {"mpjpe_change_mm": 0.5, "flagged_fraction": 0.0, "skate_mm": 1.0, "skate_raw_mm": 1.0}
    flawless = {**good, "further_deg": 1.0, "off_run_frames": 0}
    lab = {"seed": 1, "raw_mpjpe_mm": 60.0, "offline": {"further_deg": 5.0}, "live": {"mpjpe_mm": 50.0}}
    lab[f"live, delay {nh.LIVE_DELAY}"] = {"mpjpe_mm": 45.0}
    result = {
        "studio": {"offline": dict(good), "live": dict(good)},
        "flawless": {"offline": dict(flawless), "live": dict(flawless)},
        "lab": [lab],
    }
    assert all(met for *_, met in nh.checks(result))
    for kind, name, key, value in (
        ("studio", "offline", "mpjpe_change_mm", 2.5),
        ("studio", "live", "mpjpe_change_mm", -3.5),
        ("flawless", "offline", "flagged_fraction", 0.02),
        ("flawless", "live", "skate_mm", 1.2),
        ("flawless", "offline", "further_deg", 11.0),
        ("flawless", "live", "off_run_frames", 4),
    ):
        bad = {k: {n: dict(f) for n, f in v.items()} if isinstance(v, dict) else v for k, v in result.items()}
        bad[kind][name][key] = value
        missed = [(where, figure) for where, figure, _, _, met in nh.checks(bad) if not met]
        assert len(missed) == 1 and missed[0][0] == f"{kind} {name}", (key, missed)
    lab_bad = {**lab, "live": {"mpjpe_mm": 60.5}}
    assert [w for w, _, _, _, met in nh.checks({**result, "lab": [lab_bad]}) if not met] == ["lab seed 1 live"]


@needs_clips
def test_offline_depth_reflects_nothing_on_a_flawless_kick():
    """The offline depth stage on the flawless capture of the kick clip: no limb is
    reflected in it, so none may be reflected back. The Viterbi's pose prior, summed
    over a run of a pose the take seldom shows, reflected the right forearm on 19
    frames (155 degrees from the truth) with no jump of the capture at either end."""
    from armocap.clean.depth import resolve_depth

    _, raw = _flawless(str(MOCAP / "bandai1_kick_normal_001.bvh"), 12.0)
    _, mask = resolve_depth(raw, np.zeros(3))
    assert not mask.any(), int(mask.any(axis=1).sum())
