"""The live preset's one home (clean.live_preset): a take and the same motion as a BVH,
``armocap clean --preset live`` and serve's pipeline, offline's summary and grid; and
the import graph (clean/ imports nothing of live/)."""

import ast
from pathlib import Path

import numpy as np
import pytest

from armocap import ConvertOptions, read_bvh, sample_take, take_to_motion, write_bvh
from armocap.api import clean_file, make_motion
from armocap.clean.live import live_params
from armocap.clean.live_preset import LivePipeline, frame_of, header_of
from armocap.clean.pipeline import CleanOptions, clean_take
from armocap.errors import ArmocapError
from armocap.transforms import quat_angle

SRC = Path(__file__).resolve().parents[1] / "src" / "armocap"


def on_grid_take(seconds=3.0, lost=slice(100, 110)):
    """The sample take with its stamps on the 60 Hz grid (no resampling on either path:
    the frames compared are the frames cleaned) and a run of lost frames."""
    take = sample_take(seconds=seconds)
    take.times = np.arange(take.n_frames) / take.fps
    take.tracked[lost] = False
    return take


def test_a_take_and_the_same_motion_as_bvh_give_the_same_poses(tmp_path):
    """--preset live on a take (converted frame by frame, cleaned, placed) and on the
    take's conversion written as BVH and read back (cleaned frame by frame) give the same
    poses: the BVH's six decimals of a degree are the only difference. The cleaning moves
    the poses by degrees (held lost frames, filtered rotations), so a path that skipped
    or changed it would fail."""
    take = on_grid_take()
    conv = ConvertOptions(root="start", floor="none", joints="body")
    live = clean_take(take, CleanOptions(preset="live"), conv)
    raw = take_to_motion(take, conv)
    write_bvh(raw, tmp_path / "raw.bvh")
    bvh = make_motion(read_bvh(tmp_path / "raw.bvh"), ConvertOptions(), CleanOptions(preset="live"))
    assert live.skeleton.names == bvh.skeleton.names and live.n_frames == bvh.n_frames == take.n_frames
    assert np.degrees(quat_angle(live.rotations, bvh.rotations)).max() < 1e-4
    assert np.abs(live.positions() - bvh.positions()).max() < 1e-6
    assert np.degrees(quat_angle(live.rotations, raw.rotations)).max() > 1.0  # the cleaning did something
    assert live.info["cleaning"] == bvh.info["cleaning"]


@pytest.mark.parametrize("delay", [0, 4])
def test_clean_preset_live_gives_serves_frames(delay):
    """``clean --preset live`` (clean_take) and serve's pipeline (LivePipeline fed the
    take's frames one at a time, as the server feeds it, flushed at the end) give the
    same frames, bit for bit, with and without look-ahead."""
    take = on_grid_take()
    conv = ConvertOptions(joints="body")
    cleaned = clean_take(take, CleanOptions(preset="live", delay_frames=delay), conv)
    pipe = LivePipeline(header_of(take), live_params("live", delay), joints="body")
    poses = [p for k in range(take.n_frames) if (p := pipe.step(frame_of(take, k))) is not None]
    poses += pipe.flush()
    assert len(poses) == cleaned.n_frames == take.n_frames
    assert np.array_equal(np.array([p.q for p in poses]), cleaned.rotations)
    assert np.array_equal(np.array([p.root for p in poses]), cleaned.translations[:, 0])
    assert cleaned.info["cleaning"]["delay_frames"] == delay


def test_live_summary_names_the_gaps_and_frozen_joints_on_offlines_grid(tmp_path):
    """The live preset's summary of a take says what the offline preset's says: the
    frame count on the same grid (the sample's stamps are off the grid by up to 2 ms:
    the last one early, so the grid has one frame fewer than the take), the lost run
    (frames and seconds) and the joints that never move."""
    take = sample_take(seconds=3.0)
    take.tracked[100:110] = False
    live = clean_file(take, tmp_path / "live.bvh", CleanOptions(preset="live"))
    offline = clean_file(take, tmp_path / "offline.bvh", CleanOptions())
    assert live["frames"] == offline["frames"] == take_to_motion(take).n_frames
    assert live["gaps"] == offline["gaps"] and [g[:2] for g in live["gaps"]] == [(100, 109)]
    assert live["untracked"] == offline["untracked"] and "head_joint" in live["untracked"]
    assert live["cleaning"]["preset"] == "live" and live["lost_frames"] == 10


def test_freeze_untracked_on_the_live_preset():
    """--freeze-untracked writes the never-moving joints as zero rotation on the live
    preset too, and both presets list the same ones as ``frozen``."""
    take = on_grid_take()
    conv = ConvertOptions(joints="body", freeze_untracked=True)
    live = clean_take(take, CleanOptions(preset="live"), conv)
    offline = clean_take(take, CleanOptions(), conv)
    assert live.info["frozen"] == offline.info["frozen"] and "head_joint" in live.info["frozen"]
    cols = [live.skeleton.index(j) for j in live.info["frozen"]]
    assert np.array_equal(live.rotations[:, cols], np.broadcast_to([0.0, 0.0, 0.0, 1.0], live.rotations[:, cols].shape))
    moving = clean_take(take, CleanOptions(preset="live"), ConvertOptions(joints="body"))
    assert moving.info["frozen"] == [] and not np.array_equal(moving.rotations[:, cols], live.rotations[:, cols])


def test_a_take_starting_lost_stays_on_its_grid():
    """Frames before the first tracked one hold its pose (serve shows nothing then): the
    motion starts at the take's first stamp, as the offline path's does, and the tracked
    frames are where the offline grid has them."""
    take = on_grid_take(lost=slice(0, 12))
    conv = ConvertOptions.as_captured("body")
    live = clean_take(take, CleanOptions(preset="live"), conv)
    assert live.n_frames == take.n_frames
    assert np.array_equal(live.rotations[:12], np.broadcast_to(live.rotations[12], live.rotations[:12].shape))
    # the first tracked frame is the cleaner's first output: the pose as converted
    raw = take_to_motion(take, conv)
    assert np.degrees(quat_angle(live.rotations[12], raw.rotations[12])).max() < 1e-6


def test_the_preset_is_read_in_one_place():
    """live_params reads --preset/--delay-frames for clean, convert and serve alike."""
    assert live_params("live", 3).delay_frames == 3 and live_params("none") is None
    assert CleanOptions(preset="live", delay_frames=2).live().delay_frames == 2
    with pytest.raises(ArmocapError, match="--delay-frames is for --preset live"):
        CleanOptions(preset="offline", delay_frames=2).check()
    with pytest.raises(ArmocapError, match="--preset must be one of live, none"):
        live_params("offline", 0, ("live", "none"))


def _imports(path: Path) -> list[str]:
    """The absolute module names a module's import statements name (relative ones resolved)."""
    package = ".".join(path.relative_to(SRC.parent).with_suffix("").parts[:-1])
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")
                parts = parts[: len(parts) - node.level + 1]
                base = ".".join(parts + ([node.module] if node.module else []))
            out += [base] + [f"{base}.{a.name}" for a in node.names]
    return out


def test_clean_imports_nothing_of_live():
    """No import runs upward: clean/ (the live preset's home among it) may be imported
    by live/, never the other way round (top-level or inside a function)."""
    modules = sorted((SRC / "clean").glob("*.py"))
    assert len(modules) > 5
    upward = {
        str(p.relative_to(SRC)): name
        for p in modules
        for name in _imports(p)
        if name == "armocap.live" or name.startswith("armocap.live.")
    }
    assert not upward
    # the walker finds live/'s imports of clean/ (it can see an import in the first place)
    server = _imports(SRC / "live" / "server.py")
    assert "armocap.clean.live_preset" in server and "armocap.live.vmc" in server
