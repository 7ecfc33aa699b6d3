"""Conversion options on the sample take: root modes, floor, units, rate, joint sets,
untracked joints and lost tracking."""

import subprocess
import sys

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from armocap import ConvertOptions, arkit, sample_take, take_to_motion, write_bvh
from cli_in_process import armocap_in_process


@pytest.fixture(scope="module")
def take():
    return sample_take()


def _world(take):
    """(F, J, 3) captured world joint positions: anchor @ model."""
    return (take.anchors[:, None] @ take.model_transforms())[..., :3, 3]


def _heading(q):
    fwd = Rotation.from_quat(q).apply([0, 0, 1])
    return np.degrees(np.arctan2(fwd[..., 0], fwd[..., 2]))


def test_root_world_is_the_anchor(take):
    m = take_to_motion(take, ConvertOptions.as_captured())
    world = _world(take)
    # the take's frames are jittered in time: compare on the tracked frames nearest the grid
    grid = np.arange(m.n_frames) / m.fps
    near = np.abs(take.times[:, None] - grid[None]).argmin(axis=1)
    ok = take.tracked & (np.abs(take.times - grid[near]) < 1e-9)
    assert ok.sum() >= 1
    assert np.abs(m.positions()[near[ok]] - world[ok]).max() < 1e-5


def test_root_start_zero_position_and_heading(take):
    m = take_to_motion(take, ConvertOptions(root="start", floor="none"))
    assert m.translations[0, 0, [0, 2]] == pytest.approx([0, 0], abs=1e-9)
    assert _heading(m.rotations[0, 0]) == pytest.approx(0.0, abs=1e-6)
    # the sample turns by 180 degrees over the take
    assert abs(abs(_heading(m.rotations[-1, 0])) - 180.0) < 1.0


def test_root_in_place_has_no_horizontal_travel(take):
    m = take_to_motion(take, ConvertOptions(root="in-place"))
    assert np.abs(m.translations[:, 0, [0, 2]]).max() == 0.0
    assert np.ptp(m.translations[:, 0, 1]) > 0.005  # the vertical bob stays


def test_floor_auto_puts_lowest_foot_on_zero(take):
    m = take_to_motion(take, ConvertOptions(joints="all"))
    pos = m.positions()
    feet = [m.skeleton.names.index(n) for n in arkit.FOOT_JOINTS]
    assert pos[:, feet, 1].min() == pytest.approx(0.0, abs=1e-4)
    none = take_to_motion(take, ConvertOptions(joints="all", floor="none"))
    assert none.positions()[:, feet, 1].min() < -1.0  # ARKit's origin is the phone, 1.2 m up


def test_body_joint_set_and_end_sites(take, tmp_path):
    m = take_to_motion(take)
    assert m.skeleton.names == [n for n in arkit.joint_names() if n in arkit.BODY_JOINTS]
    leaves = m.skeleton.leaves()
    assert sorted(m.skeleton.names[k] for k in leaves) == sorted(
        ["left_toes_joint", "right_toes_joint", "left_hand_joint", "right_hand_joint", "head_joint"]
    )
    assert all(k in m.skeleton.end_sites for k in leaves)
    path = tmp_path / "b.bvh"
    write_bvh(m, path)
    assert path.read_text().count("End Site") == 5


def test_body_positions_match_full_skeleton(take):
    body = take_to_motion(take)
    full = take_to_motion(take, ConvertOptions(joints="all"))
    idx = [full.skeleton.names.index(n) for n in body.skeleton.names]
    assert np.abs(body.positions() - full.positions()[:, idx]).max() < 1e-9


def test_resampling_to_constant_rate(take, tmp_path):
    m = take_to_motion(take, ConvertOptions(fps=30.0))
    assert m.fps == 30.0
    assert m.n_frames == int(np.floor(take.duration * 30 + 1e-6)) + 1
    path = tmp_path / "r.bvh"
    write_bvh(m, path)
    frame_time = [line for line in path.read_text().splitlines() if line.startswith("Frame Time")][0]
    value = frame_time.split(":")[1].strip()
    assert float(value) == pytest.approx(1 / 30, rel=1e-9)
    assert len(value.replace("0.", "", 1).lstrip("0")) >= 8  # at least 8 significant digits


def test_resampling_is_slerp_between_neighbours():
    from armocap.motion import Motion
    from armocap.resample import resample
    from armocap.skeleton import Skeleton

    sk = Skeleton(["a"], [-1], np.zeros((1, 3)))
    q = Rotation.from_euler("y", [[0], [90]], degrees=True).as_quat()[:, None]
    t = np.zeros((2, 1, 3))
    t[1, 0] = [1, 0, 0]
    out = resample(Motion(sk, 1.0, q, t), np.array([0.0, 1.0]), 4.0)
    assert out.n_frames == 5
    angles = Rotation.from_quat(out.rotations[:, 0]).as_euler("YXZ", degrees=True)[:, 0]
    assert angles == pytest.approx([0, 22.5, 45, 67.5, 90], abs=1e-9)
    assert out.translations[:, 0, 0] == pytest.approx([0, 0.25, 0.5, 0.75, 1.0])


def test_untracked_joints_reported_and_frozen(take, tmp_path):
    m = take_to_motion(take)
    assert "left_hand_joint" in m.info["untracked"] and "left_forearm_joint" not in m.info["untracked"]
    frozen = take_to_motion(take, ConvertOptions(freeze_untracked=True))
    assert frozen.info["frozen"] == m.info["untracked"]
    for name in m.info["untracked"]:
        k = m.skeleton.names.index(name)
        assert np.abs(frozen.rotations[:, k, :3]).max() == 0.0


def test_lost_tracking_holds_last_good_pose(take):
    m = take_to_motion(take, ConvertOptions.as_captured("body"))
    ((first, last, t0, t1),) = m.info["gaps"]
    assert not take.tracked[first : last + 1].any() and take.tracked[first - 1]
    # frames inside the gap equal the pose at the last good frame
    inside = np.flatnonzero((np.arange(m.n_frames) / m.fps > t0 + 0.02) & (np.arange(m.n_frames) / m.fps < t1))
    assert len(inside) > 5
    assert np.abs(np.diff(m.rotations[inside], axis=0)).max() < 1e-12
    assert np.abs(np.diff(m.translations[inside], axis=0)).max() < 1e-12


def test_untracked_start_is_held_from_first_good_frame():
    t = sample_take()
    t.tracked[:10] = False
    t.transforms[:10] = np.eye(4)  # garbage while lost
    m = take_to_motion(t, ConvertOptions.as_captured("body"))
    assert np.isfinite(m.rotations).all()
    assert m.info["gaps"][0][:2] == (0, 9)


def test_bone_lengths_from_capture_scale():
    """A take whose bones are 10% longer than the neutral skeleton's (scale estimation
    on) keeps its real lengths, so FK still lands on the captured joints."""
    t = sample_take(seconds=1.0)
    t.transforms[..., :3, 3] *= 1.1
    m = take_to_motion(t, ConvertOptions.as_captured())
    world = _world(t)
    assert np.abs(m.positions()[0] - world[0]).max() < 1e-5


@pytest.mark.parametrize(
    "make,name",
    [
        (lambda: __import__("armocap.clean.detect", fromlist=["x"]).DetectParams(window_s=0.0), "window_s"),
        (lambda: __import__("armocap.clean.detect", fromlist=["x"]).DetectParams(return_ratio=1.5), "return_ratio"),
        (
            lambda: __import__("armocap.clean.feet", fromlist=["x"]).FeetParams(contact_speed_m_s=-1.0),
            "contact_speed_m_s",
        ),
        (
            lambda: __import__("armocap.lab.simulate", fromlist=["x"]).SimParams(occlusion_frames=(20, 6)),
            "occlusion_frames",
        ),
        (lambda: __import__("armocap.lab.simulate", fromlist=["x"]).SimParams(camera_distance=0.1), "camera_distance"),
        (lambda: __import__("armocap.lab.simulate", fromlist=["x"]).SimParams(depth_prob=float("nan")), "depth_prob"),
    ],
)
def test_parameter_dataclasses_check_their_ranges(make, name):
    from armocap.errors import ArmocapError

    with pytest.raises(ArmocapError, match=f"{name} must be"):
        make().check()


def test_defaults_and_presets_pass_their_checks():
    from armocap.clean.detect import DetectParams
    from armocap.clean.feet import FeetParams
    from armocap.lab.simulate import FLAWLESS, SimParams

    for p in (
        DetectParams(),
        FeetParams(),
        SimParams(),
        SimParams(**FLAWLESS),
        SimParams(handheld=True),
        SimParams().scaled(2.0),
    ):
        p.check()


def test_simulate_strength_is_checked(tmp_path):
    from conftest import MOCAP

    src = MOCAP / "bandai1_bow_normal_001.bvh"
    if not src.exists():
        pytest.skip(f"shared mocap clip not found at {src}")
    r = armocap_in_process("simulate", src, "-o", tmp_path / "x.take.json", "--strength", "-1")
    assert r.returncode == 2 and r.stderr.strip() == "armocap: error: --strength must be zero or more, not -1.0"


def test_sample_length_and_seed(tmp_path):
    """``armocap sample --seconds N --seed S``: N seconds at 60 fps, the same take for the
    same seed and another for another seed."""
    from armocap import load

    paths = {}
    for name, args in (
        ("a", ["--seconds", "2.5", "--seed", "3"]),
        ("b", ["--seconds", "2.5", "--seed", "3"]),
        ("c", ["--seconds", "2.5", "--seed", "4"]),
    ):
        paths[name] = tmp_path / f"{name}.take.bin"
        r = subprocess.run(
            [sys.executable, "-m", "armocap", "sample", "-o", str(paths[name]), *args], capture_output=True, text=True
        )
        assert r.returncode == 0, r.stderr
    a, b, c = (load(paths[k]) for k in "abc")
    assert a.n_frames == 150 and abs(a.duration - 149 / 60) < 0.01
    assert paths["a"].read_bytes() == paths["b"].read_bytes()
    assert not np.array_equal(a.times, c.times)
    r = subprocess.run(
        [sys.executable, "-m", "armocap", "sample", "-o", str(tmp_path / "x.take.bin"), "--seconds", "-1"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and not (tmp_path / "x.take.bin").exists()


def test_info_prints_the_warnings_convert_prints(tmp_path):
    """A take whose skeleton lacks ARKit's names: convert warns it writes all joints, and
    info says the same."""
    from armocap import save_take

    take = sample_take(seconds=0.5)
    take.names = [f"j{k}" for k in range(take.n_joints)]
    path = tmp_path / "renamed.take.json"
    save_take(take, path)
    conv = armocap_in_process("convert", path, "-o", tmp_path / "x.bvh")
    info = armocap_in_process("info", path)
    assert conv.returncode == 0 and info.returncode == 0, (conv.stderr, info.stderr)
    said = [line for line in conv.stderr.splitlines() if line.startswith("warning:")]
    assert said and any("--joints body needs ARKit's joint names" in w for w in said)
    assert all(w in info.stderr.splitlines() for w in said)


def test_the_live_preset_reports_the_gaps_and_frozen_joints_as_offline_does(tmp_path):
    """``convert --clean --preset live`` prints the take's lost tracking and never-moving
    joints, the same lines as the offline preset."""
    from armocap import save_take

    path = tmp_path / "s.take.json"
    save_take(sample_take(seconds=7.0), path)  # the sample's tracking is lost at 6.0-6.25 s
    lines = {}
    for preset in ("offline", "live"):
        r = armocap_in_process("convert", path, "-o", tmp_path / f"{preset}.bvh", "--clean", "--preset", preset)
        assert r.returncode == 0, r.stderr
        lines[preset] = [x for x in r.stdout.splitlines() if x.startswith(("lost tracking:", "never-moving joints:"))]
    assert len(lines["live"]) == 2 and "1 gap(s)" in lines["live"][0]
    assert lines["live"] == lines["offline"]


def test_choice_text_names_every_choice_in_order():
    """The Blender extension's panels are built from choices.CHOICE_TEXT: each kind lists
    exactly the choices the CLI offers, in the same order, so a new mode shows up in both."""
    from armocap import choices

    kinds = {
        "clean": choices.CLEAN_PRESETS,
        "root": choices.ROOT_MODES,
        "floor": choices.FLOOR_MODES,
        "joints": choices.JOINT_SETS,
        "extremities": choices.EXTREMITY_MODES,
    }
    assert set(choices.CHOICE_TEXT) == set(kinds)
    for kind, offered in kinds.items():
        assert tuple(choices.CHOICE_TEXT[kind]) == offered, kind
