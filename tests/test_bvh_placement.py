"""BVH input honours --root and --floor as a take does, and keeps its unit (issue 29,
item 3). The references: the input's own forward kinematics (the figure moved as one
rigid body), the hips' path, and the feet's lowest point, all computed here."""

import subprocess
import sys

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from armocap import ConvertOptions, read_bvh, take_to_motion
from armocap.api import make_motion
from cli_in_process import armocap_in_process
from conftest import MOCAP

CLIP = MOCAP / "bandai2_walk-turn-left_normal_001.bvh"  # root joint_Root is static; Hips travels
FEET = ["Foot_L", "Foot_R", "Toes_L", "Toes_R"]  # read from the file by hand


def run_process(*args):
    return subprocess.run([sys.executable, "-m", "armocap", *map(str, args)], capture_output=True, text=True)


run = armocap_in_process  # the command through the CLI's entry point, here (the batch runs as its own process)


@pytest.fixture(scope="module")
def walk():
    if not CLIP.exists():
        pytest.skip(f"shared mocap clip not found at {CLIP}")
    return read_bvh(CLIP)


def _rigid(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """R, t with b = a @ R.T + t in the least-squares sense (Kabsch), from (N, 3) points."""
    ca, cb = a.mean(axis=0), b.mean(axis=0)
    u, _, vt = np.linalg.svd((a - ca).T @ (b - cb))
    d = np.sign(np.linalg.det(vt.T @ u.T))
    r = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
    return r, cb - ca @ r.T


def _heading_deg(q):
    fwd = Rotation.from_quat(q).apply([0.0, 0.0, 1.0])
    return float(np.degrees(np.arctan2(fwd[0], fwd[2])))


def test_clip_is_what_the_tests_assume(walk):
    names = walk.skeleton.names
    assert names[0] == "joint_Root" and names[1] == "Hips" and all(f in names for f in FEET)
    travel = np.ptp(walk.positions()[:, 1, [0, 2]], axis=0)
    assert travel.max() > 0.5  # it walks: start and in-place have something to do


def test_root_start_moves_the_figure_as_one_to_the_hips_start(walk):
    placed = make_motion(walk, ConvertOptions(root="start"))
    before, after = walk.positions(), placed.positions()
    hips = walk.skeleton.names.index("Hips")
    assert after[0, hips, [0, 2]] == pytest.approx([0.0, 0.0], abs=1e-9)
    assert after[:, hips, 1] == pytest.approx(before[:, hips, 1], abs=1e-9)  # heights kept
    world_q, _ = placed.world()
    assert _heading_deg(world_q[0, hips]) == pytest.approx(0.0, abs=1e-6)
    # one rotation about +Y and one shift carry every joint of every frame
    r, t = _rigid(before.reshape(-1, 3), after.reshape(-1, 3))
    assert np.abs(before @ r.T + t - after).max() < 1e-8  # metres
    assert r[1] == pytest.approx([0.0, 1.0, 0.0], abs=1e-9)
    assert abs(_heading_deg(Rotation.from_matrix(r).as_quat())) > 1.0  # the clip does not start facing +Z


def test_root_in_place_keeps_the_hips_over_the_origin(walk):
    start = make_motion(walk, ConvertOptions(root="start")).positions()
    placed = make_motion(walk, ConvertOptions(root="in-place")).positions()
    hips = 1
    assert np.abs(placed[:, hips, [0, 2]]).max() < 1e-9
    # each frame is the start placement shifted horizontally: the pose itself is untouched
    shift = placed - start
    assert np.abs(shift - shift[:, :1]).max() < 1e-9
    assert np.abs(shift[..., 1]).max() < 1e-12


def test_root_world_and_no_floor_keep_the_file_as_it_is(walk):
    kept = make_motion(walk, ConvertOptions())
    assert np.array_equal(kept.translations, walk.translations)
    assert np.array_equal(kept.rotations, walk.rotations)


def test_floor_auto_puts_the_lowest_foot_on_y0(walk):
    placed = make_motion(walk, ConvertOptions(floor="auto"))
    names = walk.skeleton.names
    feet = [names.index(f) for f in FEET]
    q, p = walk.world()
    ends = walk.skeleton.end_sites
    tips = [p[:, k] + Rotation.from_quat(q[:, k]).apply(ends[k]) for k in feet if k in ends]
    lowest = min([p[:, feet, 1].min()] + [t[:, 1].min() for t in tips])
    assert placed.info["floor_shift_m"] == pytest.approx(-lowest, abs=1e-12)
    assert np.abs(placed.positions() - walk.positions() - [0.0, -lowest, 0.0]).max() < 1e-12


def test_take_to_motion_given_a_motion_applies_the_same_options(walk):
    direct = make_motion(walk, ConvertOptions(root="in-place", floor="auto", fps=30.0))
    via = take_to_motion(walk, ConvertOptions(root="in-place", floor="auto", fps=30.0))
    assert via.fps == 30.0 and via.n_frames == direct.n_frames
    assert np.abs(via.positions() - direct.positions()).max() == 0.0


def test_cli_root_modes_differ_on_bvh_input(tmp_path, walk):
    hips_paths = {}
    for mode in ("world", "start", "in-place"):
        out = tmp_path / f"{mode}.bvh"
        r = run("convert", CLIP, "-o", out, "--root", mode)
        assert r.returncode == 0, r.stderr
        hips_paths[mode] = read_bvh(out, units="cm").positions()[:, 1]
    assert np.abs(hips_paths["world"] - walk.positions()[:, 1]).max() < 1e-6  # six decimals of cm
    assert np.abs(hips_paths["in-place"][:, [0, 2]]).max() < 1e-6
    travel = {m: np.linalg.norm(p[-1, [0, 2]] - p[0, [0, 2]]) for m, p in hips_paths.items()}
    assert travel["start"] == pytest.approx(travel["world"], abs=1e-6) and travel["start"] > 0.5
    assert np.abs(hips_paths["start"][0, [0, 2]]).max() < 1e-6 < np.abs(hips_paths["world"][0, [0, 2]]).max()


def test_bvh_to_bvh_keeps_its_unit(tmp_path):
    src = MOCAP / "bvhio_example_2frames.bvh"
    cm = MOCAP / "bandai1_walk_normal_001.bvh"  # centimetres (a 1.37 m figure at 137 units)
    for path in (src, cm):
        if not path.exists():
            pytest.skip(f"shared mocap clip not found at {path}")
    before = read_bvh(cm)
    assert before.info["units"] == "cm"
    out = tmp_path / "same.bvh"
    r = run("convert", cm, "-o", out)
    assert r.returncode == 0, r.stderr
    again = read_bvh(out)
    assert again.info["units"] == "cm"
    # the offsets in the file are the input's numbers, not a hundredth of them
    assert np.abs(read_bvh(out, units="m").skeleton.offsets - read_bvh(cm, units="m").skeleton.offsets).max() < 1e-6
    assert np.abs(again.positions() - before.positions()).max() < 1e-7
    m_out = tmp_path / "metres.bvh"
    r = run("convert", cm, "-o", m_out, "--units", "m")
    assert r.returncode == 0, r.stderr
    assert np.abs(read_bvh(m_out, units="m").positions() - before.positions()).max() < 1e-6


def test_batch_honours_input_up(tmp_path):
    """``batch --input-up`` reaches the reader (it was dropped: every file guessed)."""
    from convention_skeletons import bvh_text

    src = tmp_path / "in"
    src.mkdir()
    (src / "fig.bvh").write_text(bvh_text("mixamo"))
    for up in ("y", "z"):
        r = run_process("batch", src, "-o", tmp_path / f"out-{up}", "--to", "bvh", "--jobs", "1", "--input-up", up)
        assert r.returncode == 0, r.stderr
        c = run("convert", src / "fig.bvh", "-o", tmp_path / f"single-{up}.bvh", "--input-up", up)
        assert c.returncode == 0, c.stderr
        assert (tmp_path / f"out-{up}" / "fig.bvh").read_bytes() == (tmp_path / f"single-{up}.bvh").read_bytes()
    assert (tmp_path / "out-y" / "fig.bvh").read_bytes() != (tmp_path / "out-z" / "fig.bvh").read_bytes()
