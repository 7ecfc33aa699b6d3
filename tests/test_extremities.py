"""The extremities stage: a take without observations is written byte for byte as
before by convert and clean (offline and live); with observations the head is solved
through every path, each group's sources are in info, the feet are solved with "on"."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from armocap import ConvertOptions, sample_take, take_to_motion
from armocap.api import clean_file, convert_file, make_motion
from armocap.clean.live_preset import run_live
from armocap.clean.pipeline import CleanOptions
from armocap.extremities import GROUPS, ExtremityOptions, joint_group, solve_extremities
from armocap.extremities.evidence import SOURCE_ARKIT, SOURCE_CAMERA, SOURCE_FLOOR, SOURCE_LEG, grid_index
from armocap.extremities.feet import HEEL_DEAD_BAND_M
from face_obs import face_observations

RELATIVE = Rotation.from_euler("YXZ", [40.0, 15.0, -10.0], degrees=True).as_matrix()


def observed_take(seconds: float = 3.0, lag_frames: int = 2, every: int = 4):
    """The sample take with a face seen every ``every`` frames (15 Hz), each image
    carried ``lag_frames`` after it was taken, of a head turned RELATIVE from spine_7;
    returns the take and the rows of the images (take frames)."""
    take = sample_take(seconds=seconds)
    world = take_to_motion(take, ConvertOptions.as_captured("all"))
    images = np.arange(4, take.n_frames - lag_frames, every)
    frames = grid_index(take.times[images], take.times[0], world.fps, world.n_frames)
    wq, _ = world.world()
    s7 = Rotation.from_quat(wq[frames, world.skeleton.index("spine_7_joint")]).as_matrix()
    take.vision = face_observations(
        take.n_frames, images + lag_frames, take.times[images], s7 @ RELATIVE, np.tile(np.eye(4), (len(images), 1, 1))
    )
    return take, frames


def _relative_head(motion, frames):
    wq, _ = motion.world()
    s7 = Rotation.from_quat(wq[frames, motion.skeleton.index("spine_7_joint")])
    head = Rotation.from_quat(wq[frames, motion.skeleton.index("head_joint")])
    return (s7.inv() * head).as_matrix()


def _err_deg(a, b):
    return np.degrees(Rotation.from_matrix(np.swapaxes(a, -1, -2) @ b).magnitude())


@pytest.mark.parametrize(
    "how",
    ["convert", "convert --joints all", "clean offline", "clean live", "convert --clean --joints all --fps 30"],
)
def test_a_take_without_observations_is_byte_identical(tmp_path, how):
    take = sample_take(seconds=3.0)
    assert take.vision is None
    words = how.split()
    joints = words[words.index("--joints") + 1] if "--joints" in words else "body"
    fps = float(words[words.index("--fps") + 1]) if "--fps" in words else None
    conv = ConvertOptions(joints=joints, fps=fps)
    outs = {}
    for mode in ("off", "auto"):
        out = tmp_path / f"{mode}.bvh"
        ext = ExtremityOptions(enable=mode)
        if words[0] == "clean" or "--clean" in words:
            preset = "live" if "live" in words else "offline"
            clean_file(take, out, CleanOptions(preset=preset), conv, extremities=ext)
        else:
            convert_file(take, out, conv, extremities=ext)
        outs[mode] = out.read_bytes()
    assert outs["off"] == outs["auto"]
    if words == ["convert"]:  # and today's path itself: take_to_motion straight to BVH
        from armocap.api import write_motion

        write_motion(take_to_motion(take, conv), tmp_path / "today.bvh")
        assert (tmp_path / "today.bvh").read_bytes() == outs["auto"]


@pytest.mark.parametrize("how", ["convert", "clean live"])
def test_with_the_feet_solver_off_a_take_is_byte_identical(tmp_path, how):
    """``enable="on"`` with ``feet=False`` on a take without observations runs no solver:
    the same bytes as "off" (and with the feet on, not: the switch is what differs)."""
    take = sample_take(seconds=3.0)
    conv = ConvertOptions(joints="body")
    outs = {}
    for name, ext in (
        ("off", ExtremityOptions(enable="off")),
        ("feet off", ExtremityOptions(enable="on", feet=False)),
        ("feet on", ExtremityOptions(enable="on")),
    ):
        out = tmp_path / f"{name}.bvh"
        if how == "convert":
            convert_file(take, out, conv, extremities=ext)
        else:
            clean_file(take, out, CleanOptions(preset="live"), conv, extremities=ext)
        outs[name] = out.read_bytes()
    assert outs["feet off"] == outs["off"]
    assert outs["feet on"] != outs["off"]


def test_cli_extremities_flag_keeps_bytes(tmp_path):
    """Through the command line (in process: click's runner), on a take file: off and
    auto agree byte for byte; a mode that is not one is a usage error (status 2)."""
    from click.testing import CliRunner

    from armocap.cli import cli
    from armocap.io.formats import save_take

    take_file = tmp_path / "s.take.json"
    save_take(sample_take(seconds=2.0), take_file)
    outs = []
    for mode in ("off", "auto"):
        out = tmp_path / f"{mode}.bvh"
        r = CliRunner().invoke(cli, ["clean", str(take_file), "-o", str(out), "--extremities", mode])
        assert r.exit_code == 0, r.output
        outs.append(out.read_bytes())
    assert outs[0] == outs[1]
    bad = CliRunner().invoke(cli, ["convert", str(take_file), "-o", str(tmp_path / "x.bvh"), "--extremities", "maybe"])
    assert bad.exit_code == 2


@pytest.mark.parametrize("path", ["convert", "clean", "live"])
def test_head_solved_on_every_path_with_sources_in_info(path):
    take, frames = observed_take()
    conv = ConvertOptions(joints="body")
    if path == "convert":
        motion = make_motion(take, conv)
    elif path == "clean":
        motion = make_motion(take, conv, CleanOptions())
    else:
        motion = run_live(take, convert=conv)
    info = motion.info["extremities"]
    assert set(info["source"]) == set(GROUPS)
    for g in GROUPS:
        assert info["source"][g].shape == (motion.n_frames,)
    head = info["source"]["head"]
    tol = 1.0 if path == "convert" else 6.0  # cleaning smooths the torso the solve was made against
    err = _err_deg(_relative_head(motion, frames), RELATIVE)
    assert np.median(err) < tol, np.median(err)
    # live: an image's solution shows from the frame that carries it (held until the next)
    assert (head[frames[1:] if path == "live" else frames] != SOURCE_ARKIT).all()
    assert (head == SOURCE_CAMERA).sum() >= len(frames) // 2
    # "auto" runs the solvers the lab measured to help (AUTO_SOLVERS: the head and fingers); the feet
    # and wrists stay as captured unless asked for with "on"
    assert (info["source"]["left foot"] == SOURCE_ARKIT).all()
    assert (info["source"]["left wrist"] == SOURCE_ARKIT).all()
    # the joints now move, so they are no longer listed as never moving
    if path != "live":
        assert "head_joint" not in motion.info["untracked"]


@pytest.mark.parametrize("path", ["convert", "live"])
def test_on_solves_the_feet_and_hands_of_an_observed_take(path):
    take, frames = observed_take()
    conv = ConvertOptions(joints="body")
    on = ExtremityOptions(enable="on")
    motion = (
        make_motion(take, conv, extremities=on) if path == "convert" else run_live(take, convert=conv, extremities=on)
    )
    feet = motion.info["extremities"]["source"]["left foot"]
    if path == "live":  # live starts with the first observation
        feet = feet[frames[0] + 4 :]
    assert set(np.unique(feet)) <= {SOURCE_FLOOR, SOURCE_LEG} and (feet == SOURCE_FLOOR).any()


def test_on_solves_the_feet_of_a_take_without_observations():
    take = sample_take(seconds=3.0)
    motion = make_motion(take, ConvertOptions(joints="body"), extremities=ExtremityOptions(enable="on"))
    src = motion.info["extremities"]["source"]
    assert (src["left foot"] == SOURCE_FLOOR).any() and (src["right foot"] == SOURCE_LEG).any()
    assert (src["head"] == SOURCE_ARKIT).all()
    # root and floor placed as clean_take does: the solved feet's floor at y = 0 (the toes
    # at most the heel's dead band above it - a foot pivots once its heel is that high -
    # plus the few millimetres the raw ankle lies from the averaged one the heel reads)
    toes = motion.positions()[:, motion.skeleton.index("left_toes_joint"), 1]
    assert abs(np.median(toes[src["left foot"] == SOURCE_FLOOR])) < HEEL_DEAD_BAND_M + 0.003
    before = take_to_motion(take, ConvertOptions(joints="body"))
    assert np.allclose(motion.translations[0, 0, [0, 2]], before.translations[0, 0, [0, 2]])


def test_stage_leaves_a_motion_alone_when_off():
    take, _ = observed_take(seconds=1.0)
    world = take_to_motion(take, ConvertOptions.as_captured("all"))
    assert solve_extremities(world, take, ExtremityOptions(enable="off")) is world
    solved = solve_extremities(world, take)
    assert solved is not world and "extremities" not in world.info
    assert not np.array_equal(solved.rotations, world.rotations)


def test_bad_face_observations_are_dropped_and_counted():
    take, frames = observed_take(seconds=1.0)
    obs = copy.deepcopy(take.vision)
    rows = np.flatnonzero(obs.present)
    obs.face_angles[rows[0]] = (np.nan, 0.1, 0.0)
    obs.face_confidence[rows[1]] = 1.5
    take.vision = obs
    motion = make_motion(take, ConvertOptions(joints="body"))
    dropped = motion.info["extremities"]["dropped"]
    assert sum(dropped.values()) == 2
    assert motion.info["extremities"]["report"]["head"]["observed"] == len(rows) - 2
    assert take.vision.face_confidence[rows[1]] == 1.5  # the take keeps what was read


def test_joint_groups():
    assert joint_group("left_hand_joint") == "left wrist"
    assert joint_group("right_handThumb_2_joint") == "right fingers"
    assert joint_group("head_joint") == "head"
    assert joint_group("spine_7_joint") is None


def _vmc_bones(take, frames: int = 120) -> dict[str, list]:
    """The live pipeline (unity-humanoid rig, all joints) over the take's first frames,
    sent over VMC to 127.0.0.1 and read back with python-osc's parsers: each bone's
    received (x, y, z, w) per frame."""
    import socket

    from pythonosc.osc_bundle import OscBundle
    from pythonosc.osc_message import OscMessage

    from armocap.clean.live_preset import LivePipeline, frame_of, header_of
    from armocap.live.vmc import VmcSender

    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    rx.settimeout(2.0)
    pipe = LivePipeline(header_of(take), rig="unity-humanoid", joints="all")
    sender = None
    bones: dict[str, list] = {}
    try:
        for k in range(frames):
            pose = pipe.step(frame_of(take, k))
            if pose is None or pose.rig_q is None:
                continue
            if sender is None:
                sender = VmcSender(pipe.rig_map.skeleton, [rx.getsockname()], True, pipe.rig_map.optional)
            sender.send(pose.rig_q, pose.rig_root, pose.t, pose.sources is not None)
            for _ in range(len(sender.datagrams(pose.rig_q, pose.rig_root, pose.t, pose.sources is not None))):
                data = rx.recv(65536)
                for m in OscBundle(data):  # (its contents: the frame's messages)
                    if isinstance(m, OscMessage) and m.address == "/VMC/Ext/Bone/Pos":
                        bones.setdefault(m.params[0], []).append(m.params[4:8])
    finally:
        rx.close()
        if sender is not None:
            sender.close()
    return bones


def test_vmc_sends_head_and_finger_bones_when_the_take_has_observations():
    take, _ = observed_take(seconds=2.0)
    bones = _vmc_bones(take)
    fingers = [
        f"{s}{f}{p}"
        for s in ("Left", "Right")
        for f in ("Thumb", "Index", "Middle", "Ring", "Little")
        for p in ("Proximal", "Intermediate", "Distal")
    ]
    assert all(f in bones for f in fingers)
    head = np.array(bones["Head"])
    # the head turns: VMC's Head differs from the frozen capture's by the solved turn
    turn = np.degrees(2 * np.arccos(np.clip(np.abs(np.sum(head[:1] * head, axis=1)), 0, 1)))
    assert turn.max() > 10
    plain = _vmc_bones(sample_take(seconds=2.0))
    assert not any(f in plain for f in fingers)  # a stream without evidence: the bones it always had
    assert set(plain) == set(bones) - set(fingers)
    still = np.array(plain["Head"])
    assert np.degrees(2 * np.arccos(np.clip(np.abs(np.sum(still[:1] * still, axis=1)), 0, 1))).max() < 10
