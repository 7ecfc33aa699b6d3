"""The accuracy lab: reference retargeting, the simulator and its labels, the metrics."""

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from armocap import ConvertOptions, read_bvh, sample_take, take_to_motion
from armocap.lab.evaluate import evaluate, foot_skate_mm, jitter
from armocap.lab.reference import retarget_reference
from armocap.lab.simulate import FLAWLESS, GLITCH_KINDS, Labels, SimParams, simulate
from armocap.motion import Motion
from armocap.skeleton import Skeleton
from conftest import MOCAP, mocap_files, retargeted

OFF = FLAWLESS


@pytest.fixture(scope="module")
def truth():
    path = MOCAP / "bandai1_kick_normal_001.bvh"
    if not path.exists():
        pytest.skip(f"shared mocap folder not found at {MOCAP}")
    return retarget_reference(read_bvh(path)).truth


@pytest.mark.parametrize("path", mocap_files())
def test_retarget_follows_reference_bones(path):
    if path.name.startswith("bvhio"):
        pytest.skip("a parser fixture, not a body")
    r = retargeted(path)
    assert max(r.bone_error_deg.values()) < 0.1
    assert max(r.chain_error_deg.values()) < 3.0
    assert len(r.bone_error_deg) >= 24
    # the feet reach the reference's floor
    world = (r.truth.anchors[:, None] @ r.truth.model_transforms())[..., :3, 3]
    ref_floor = read_bvh(path).positions()[..., 1].min()
    toes = [r.truth.names.index(n) for n in ("left_toesEnd_joint", "right_toesEnd_joint")]
    assert abs(world[:, toes, 1].min() - ref_floor) < 0.06


@pytest.mark.parametrize("path", mocap_files())
def test_retarget_turns_bones_like_the_reference(path):
    """Bone twists: the shoulders sit on the reference's shoulder line, frame by frame;
    every bone's twist relative to its parent is zero on average (ARKit's neutral), so
    a frozen ankle points the performer's way; and no local rotation jumps."""
    if path.name.startswith("bvhio"):
        pytest.skip("a parser fixture, not a body")
    from armocap.lab.reference import find_map
    from armocap.resample import resample
    from armocap.transforms import quat_angle, quat_step_angles

    ref = read_bvh(path)
    r = retargeted(path)
    ref = resample(ref, np.arange(ref.n_frames) / ref.fps, 60.0)
    chains = {c["arkit"][0]: c["ref"] for c in find_map(ref.skeleton.names).chains}
    _, r_pos = ref.world()
    m = take_to_motion(r.truth, ConvertOptions.as_captured())
    names = m.skeleton.names
    _, pos = m.world()
    n = min(len(pos), len(r_pos))

    def line(p, a, b):
        return p[:n, a] - p[:n, b]

    want = line(
        r_pos,
        ref.skeleton.names.index(chains["left_arm_joint"][0]),
        ref.skeleton.names.index(chains["right_arm_joint"][0]),
    )
    have = line(pos, names.index("left_shoulder_1_joint"), names.index("right_shoulder_1_joint"))
    cos = np.sum(want * have, -1) / np.linalg.norm(want, axis=-1) / np.linalg.norm(have, axis=-1)
    assert np.degrees(np.arccos(np.clip(cos, -1, 1))).mean() < 6.0
    for side in ("left", "right"):
        foot = m.rotations[:, names.index(f"{side}_foot_joint")]
        assert np.degrees(quat_angle(foot, np.array([0.0, 0.0, 0.0, 1.0]))).mean() < 60.0
    # a local rotation steps no further between frames than the reference's joints do
    mapped = [names.index(j) for j in r.bone_error_deg]
    steps = np.degrees(quat_step_angles(m.rotations[:n, mapped])).max(axis=1)
    ref_steps = np.degrees(quat_step_angles(ref.rotations[:n])).max(axis=1)
    assert (steps - ref_steps).max() < 10.0


def test_simulator_is_deterministic(truth):
    a, la = simulate(truth, seed=5)
    b, lb = simulate(truth, seed=5)
    c, _ = simulate(truth, seed=6)
    assert np.array_equal(a.transforms, b.transforms) and np.array_equal(a.anchors, b.anchors)
    assert all(np.array_equal(la.masks[k], lb.masks[k]) for k in la.masks)
    assert not np.array_equal(a.transforms, c.transforms)


def test_nothing_on_means_the_truth(truth):
    cap, labels = simulate(truth, SimParams(**OFF), seed=1)
    m = evaluate(cap, truth)
    assert m.values["mpjpe_mm"] < 1e-6 and m.values["mpjae_deg"] < 1e-4
    assert not labels.glitch_frames().any()


def test_heading_flip_labels_match_injection(truth):
    cap, labels = simulate(truth, SimParams(**{**OFF, "heading_flip_rate": 30.0}), seed=2)
    t = take_to_motion(truth, ConvertOptions.as_captured())
    c = take_to_motion(cap, ConvertOptions.as_captured())
    # the phone's frame, read on a frame without a flip, is the same on every frame
    flipped = labels.masks["heading_flip"][:, 0]
    assert flipped.any() and not flipped.all()
    rel = Rotation.from_quat(c.rotations[:, 0]) * Rotation.from_quat(t.rotations[:, 0]).inv()
    base = rel[int(np.argmin(flipped))]
    angle = np.degrees((base.inv() * rel).magnitude())
    assert np.all(np.abs(angle[flipped] - 90) < 1e-6)
    assert np.all(angle[~flipped] < 1e-6)


def test_lost_and_frozen_labels(truth):
    cap, labels = simulate(truth, SimParams(**{**OFF, "lost_rate": 20.0, "freeze": True}), seed=3)
    lost = labels.masks["lost"].all(axis=1)
    assert lost.any() and np.array_equal(lost, ~cap.tracked)
    frozen = labels.masks["frozen"].all(axis=0)
    assert "left_hand_joint" in np.array(labels.joints)[frozen]
    assert "left_forearm_joint" not in np.array(labels.joints)[frozen]


def test_default_strength_is_calibrated(truth):
    """Raw joint-angle error near ARKit-versus-Vicon's 18.8 degrees (Reimer et al. 2022)."""
    cap, _ = simulate(truth, seed=1)
    v = evaluate(cap, truth).values
    assert 12.0 < v["mpjae_limbs_deg"] < 28.0


def test_labels_round_trip(truth):
    _, labels = simulate(truth, seed=4)
    back = Labels.from_json(json.loads(json.dumps(labels.to_json())))
    assert all(np.array_equal(back.masks[k], labels.masks[k]) for k in labels.masks)
    assert set(GLITCH_KINDS) <= set(back.masks)


# --- metrics on hand-computed cases ---------------------------------------------------


def _chain(positions_root, angles_deg, fps=10.0):
    """A two-bone chain along +X: root at positions_root (F, 3), joint 1 rotated about
    +Z by angles_deg (F,)."""
    sk = Skeleton(["root", "a", "b"], [-1, 0, 1], np.array([[0, 0, 0], [1.0, 0, 0], [1.0, 0, 0]]))
    f = len(angles_deg)
    rot = np.zeros((f, 3, 4))
    rot[..., 3] = 1
    rot[:, 1] = Rotation.from_euler("z", np.asarray(angles_deg, float)[:, None], degrees=True).as_quat()
    tr = np.broadcast_to(sk.offsets, (f, 3, 3)).copy()
    tr[:, 0] = positions_root
    return Motion(sk, fps, rot, tr)


def test_metrics_against_itself_are_zero():
    m = take_to_motion(sample_take(seconds=1.0))
    v = evaluate(m, m).values
    for key in ("mpjpe_mm", "pa_mpjpe_mm", "mpjae_deg", "root_error_mm", "accel_error"):
        assert v[key] == pytest.approx(0.0, abs=1e-9)


def test_metrics_known_offsets():
    zeros = np.zeros((5, 3))
    ref = _chain(zeros, np.zeros(5))
    moved = _chain(zeros + [0.1, 0, 0], np.zeros(5))
    v = evaluate(moved, ref, align=False).values
    assert v["mpjpe_mm"] == pytest.approx(0.0, abs=1e-9)  # root-aligned
    assert v["root_error_mm"] == pytest.approx(100.0)
    bent = _chain(zeros, np.full(5, 90.0))
    v = evaluate(bent, ref, align=False).values
    # joint b swings from (2,0,0) to (1,1,0): error sqrt(2) m on one of 3 joints
    assert v["mpjpe_mm"] == pytest.approx(np.sqrt(2) * 1000 / 3)
    assert v["pa_mpjpe_mm"] > 1.0  # a bend is no similarity transform
    assert v["mpjae_deg"] == pytest.approx(45.0)  # 90 degrees on one of the two non-root joints


def test_jitter_and_skate_by_hand():
    fps = 10.0
    t = np.arange(8)
    pos = np.zeros((8, 1, 3))
    pos[:, 0, 0] = 0.001 * t**3  # jerk = 6 * 0.001 m per frame^3
    assert jitter(pos, fps) == pytest.approx(0.006 * fps**3)
    feet = np.zeros((8, 1, 3))
    feet[:, 0, 0] = 0.002 * t  # on the floor, sliding 2 mm a frame (0.02 m/s)
    assert foot_skate_mm(feet, fps) == pytest.approx(2.0)


def test_pa_mpjpe_removes_a_similarity():
    ref = _chain(np.zeros((5, 3)), np.linspace(0, 60, 5))
    other = _chain(np.zeros((5, 3)), np.linspace(0, 60, 5))
    turn = Rotation.from_euler("y", 40, degrees=True)
    other.rotations[:, 0] = (turn * Rotation.from_quat(other.rotations[:, 0])).as_quat()
    v = evaluate(other, ref, align=False).values
    assert v["mpjpe_mm"] > 100  # root-aligned, the turn remains
    assert v["pa_mpjpe_mm"] == pytest.approx(0.0, abs=1e-6)


def test_evaluate_cli_json_keys(tmp_path):
    import subprocess
    import sys

    from armocap import save_take

    a, b = tmp_path / "a.take.json", tmp_path / "b.take.json"
    save_take(sample_take(seconds=1.0), a)
    save_take(sample_take(seconds=1.0, seed=9), b)
    r = subprocess.run(
        [sys.executable, "-m", "armocap", "evaluate", str(a), "--reference", str(b), "--json"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    for key in ("mpjpe_mm", "pa_mpjpe_mm", "mpjae_deg", "accel_error", "jitter", "foot_skate_mm", "frames"):
        assert key in doc
    assert len(doc["per_frame"]["mpjpe_mm"]) == doc["frames"]


def test_yardstick_fans_out_with_equal_results():
    """bench/accuracy.py's captures on the batch engine: two processes give what one gives."""
    from armocap.batch.engines import fan_out
    from armocap.lab.yardstick import Task, score
    from conftest import MOCAP

    clip = MOCAP / "bandai1_bow_normal_001.bvh"
    if not clip.exists():
        pytest.skip(f"shared mocap clip not found at {clip}")
    tasks = [Task(str(clip), seed, az) for seed in (1, 2) for az in (0.0, 90.0)] + [Task(str(clip), 0, flawless=True)]
    one = {i: r for i, r, e in fan_out(score, tasks, jobs=1)}
    two = {i: (r, e) for i, r, e in fan_out(score, tasks, jobs=2)}
    assert all(e is None for _, e in two.values())
    # to 1e-12, not to the bit: one capture scored twice can differ in the 16th digit (a
    # known, open bug, at b3daf19 too: see test_results_equal_convert_file_by_file), so
    # bit equality held by chance; a task scored on the wrong clip or seed differs in the 1st
    assert one.keys() == two.keys()
    for i, (r, _) in two.items():
        assert r.keys() == one[i].keys() and r.get("hits") == one[i].get("hits")
        if "harm_mm" in r:
            assert r["harm_mm"] == pytest.approx(one[i]["harm_mm"], rel=1e-12)
            continue
        for method, values in r["metrics"].items():
            assert values == pytest.approx(one[i]["metrics"][method], rel=1e-12), method
    assert one[0]["metrics"]["armocap clean"][0] < one[0]["metrics"]["raw capture"][0]
    assert one[4]["harm_mm"] < 5.0


def test_handheld_phone_pose_is_in_the_take_and_the_depth_stage_uses_it(truth, tmp_path):
    """simulate --handheld: the phone's pose per frame is recorded (ARKit's convention:
    it looks along its -Z at the performer), survives the take files, and the depth stage
    reads it: cleaning with it differs from cleaning with the phone assumed at the origin.
    On a tripod the recorded pose is the origin (to 1e-16 m), so both agree."""
    from dataclasses import replace

    from armocap import load, save_take
    from armocap.clean.pipeline import clean_take

    cap, _ = simulate(truth, SimParams(handheld=True), seed=3)
    pos = cap.camera[:, :3, 3]
    assert np.allclose(pos[0], 0, atol=1e-9)  # ARKit's world starts at the phone
    travel = np.linalg.norm(pos - pos[0], axis=-1).max()
    assert 0.2 < travel < 4.0
    # each frame's camera looks at the performer: the root is ahead, along its -Z
    root = cap.anchors[:, :3, 3] + np.einsum("fij,fj->fi", cap.anchors[:, :3, :3], cap.transforms[:, 0, :3, 3])
    to_root = root - pos
    forward = -cap.camera[:, :3, 2]
    cos = np.sum(forward * to_root, -1) / np.linalg.norm(to_root, axis=-1)
    assert np.median(cos) > 0.9
    for ext in (".take.json", ".take.bin"):
        # (without the Vision observations until the take files carry them: format 3)
        save_take(replace(cap, vision=None), tmp_path / f"h{ext}")
        assert np.allclose(load(tmp_path / f"h{ext}").camera, cap.camera, atol=1e-5)
    with_pose = clean_take(cap)
    assumed = clean_take(replace(cap, camera=None))
    assert not np.allclose(with_pose.rotations, assumed.rotations)

    tripod, _ = simulate(truth, SimParams(), seed=3)
    assert np.allclose(tripod.camera[:, :3, 3], 0, atol=1e-9)
    assert np.allclose(clean_take(tripod).rotations, clean_take(replace(tripod, camera=None)).rotations, atol=1e-9)


def test_simulate_cli_handheld(truth, tmp_path):
    import subprocess
    import sys

    from armocap import load

    src = MOCAP / "bandai1_kick_normal_001.bvh"
    out = tmp_path / "h.take.jsonl"
    r = subprocess.run(
        [sys.executable, "-m", "armocap", "simulate", str(src), "-o", str(out), "--handheld"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    cap = load(out)
    assert cap.camera is not None and np.ptp(cap.camera[:, :3, 3], axis=0).max() > 0.1


def test_each_failure_alone_and_all_of_them_together():
    """simulate.only(kind) switches exactly its failure on, at the default strength: every
    FLAWLESS field belongs to one failure, all of them together are the defaults, and an
    unknown kind is one clear error."""
    from dataclasses import asdict

    from armocap.errors import ArmocapError
    from armocap.lab.simulate import FAILURES, FLAWLESS, only

    fields = [f for group in FAILURES.values() for f in group]
    assert sorted(fields) == sorted(FLAWLESS) and len(set(fields)) == len(fields)
    defaults, flawless = asdict(SimParams()), asdict(SimParams(**FLAWLESS))
    assert asdict(only("none")) == flawless
    for kind, group in FAILURES.items():
        changed = {k for k, v in asdict(only(kind)).items() if v != flawless[k]}
        assert changed == set(group), kind
        assert all(asdict(only(kind))[k] == defaults[k] for k in group)
    together = dict(flawless)
    for kind in FAILURES:
        together.update({k: asdict(only(kind))[k] for k in FAILURES[kind]})
    assert together == defaults
    with pytest.raises(ArmocapError, match="unknown failure 'wobble'"):
        only("wobble")


def test_failure_breakdown_scores_a_flawless_capture():
    """bench/live_breakdown.py's unit: a flawless capture's raw error is nil (it is the
    truth), and each cleaner's is its harm; jitter ratios are the truth's or below."""
    from armocap.lab.yardstick import BREAKDOWN, FailureTask, score_failure
    from conftest import MOCAP

    clip = MOCAP / "bandai1_bow_normal_001.bvh"
    if not clip.exists():
        pytest.skip(f"shared mocap clip not found at {clip}")
    out = score_failure(FailureTask(str(clip), "none"))
    assert list(out) == list(BREAKDOWN)
    assert out["raw capture"][0] < 0.01 and out["raw capture"][1] == pytest.approx(1.0, abs=1e-6)
    assert 0 < out["offline clean"][0] < 5.0
    assert all(0 < mpjpe < 30 and jitter <= 1.01 for mpjpe, jitter in out.values() if mpjpe > 0.01)
