"""Truncation at every byte: a take in each form, and a BVH, cut at every byte offset,
reads as a clear ArmocapError or as the frames that were complete - never a traceback."""

import os

import numpy as np
import pytest

from armocap import load, save_take, take_to_motion, write_bvh
from armocap.errors import ArmocapError
from random_takes import random_take
from test_formats import _tmocap_bytes


@pytest.fixture(scope="module")
def take():
    t, _ = random_take(11, n_joints=4, n_frames=4)
    t.joint_tracked = np.ones((4, 4), bool)
    t.joint_tracked[2, 1] = False
    return t


def _every_cut(tmp_path, data: bytes, suffix: str, check) -> dict:
    """Load every prefix of ``data``; ``check(obj)`` judges the ones that load.

    Each prefix is written into one open file (write, then cut to its length) rather than
    by reopening it truncated: ext4 flushes a file rewritten after an O_TRUNC when it is
    closed (auto_da_alloc), 3-5 ms a prefix, most of these tests' time."""
    path = tmp_path / f"cut{suffix}"
    counts = {"error": 0, "read": 0}
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        for n in range(len(data)):
            os.pwrite(fd, data[:n], 0)
            os.ftruncate(fd, n)
            assert os.path.getsize(path) == n
            try:
                obj = load(path)
            except ArmocapError as e:
                assert str(path) in str(e)
                counts["error"] += 1
                continue
            check(obj, n)
            counts["read"] += 1
    finally:
        os.close(fd)
    return counts


def _frames_equal_prefix(full):
    def check(back, n):
        k = back.n_frames
        assert 1 <= k <= full.n_frames, n
        assert np.allclose(back.times, full.times[:k], atol=1e-6)
        assert np.allclose(back.transforms, full.transforms[:k], atol=1e-5)
        assert np.allclose(back.anchors, full.anchors[:k], atol=1e-5)
        assert back.names == full.names

    return check


@pytest.mark.parametrize("suffix", [".take.json", ".take.jsonl", ".take.bin"])
def test_take_cut_at_every_byte(tmp_path, take, suffix):
    src = tmp_path / f"full{suffix}"
    save_take(take, src)
    data = src.read_bytes()
    full = load(src)
    counts = _every_cut(tmp_path, data, suffix, _frames_equal_prefix(full))
    assert counts["error"] > 0
    if suffix != ".take.json":  # a recorder's forms keep the whole frames of a cut file
        assert counts["read"] > 0


def test_tmocap_cut_at_every_byte(tmp_path, take):
    data = _tmocap_bytes(take)
    (tmp_path / "full.tmocap").write_bytes(data)
    full = load(tmp_path / "full.tmocap")
    counts = _every_cut(tmp_path, data, ".tmocap", _frames_equal_prefix(full))
    assert counts["read"] > 0 and counts["error"] > 0


def test_bvh_cut_at_every_byte(tmp_path, take):
    src = tmp_path / "full.bvh"
    write_bvh(take_to_motion(take), src)
    data = src.read_bytes()
    full = load(src)

    last_number = data.rstrip().rindex(b" ") + 1

    def check(back, n):
        # A cut inside the last number leaves a shorter number, which no reader can tell
        # from a whole one (files may end without a newline); every other cut is an error.
        assert n > last_number, n
        assert back.n_frames == full.n_frames
        assert np.abs(back.rotations[:-1] - full.rotations[:-1]).max() < 1e-12

    counts = _every_cut(tmp_path, data, ".bvh", check)
    assert counts["read"] <= len(data) - last_number
    assert counts["error"] >= last_number


@pytest.fixture(scope="module")
def vision_take(take):
    """The take with Vision's observations (version 3): a frame without, one with a face
    and landmarks, one with a hand of a few points, one with both."""
    from armocap.vision import VisionObservations

    v = VisionObservations.empty(take.n_frames, landmarks=2)
    v.present[1:] = True
    v.time[1:] = take.times[1:] - 0.01
    v.image_size[1:] = (1920, 1440)
    for k in (1, 3):
        v.face_box[k] = (0.2, 0.3, 0.1, 0.1)
        v.face_angles[k] = (0.1, 0.2, 0.3)
        v.face_confidence[k] = 0.75
    v.face_landmarks[1] = ((0.21, 0.31), (0.25, 0.35))
    for k in (2, 3):
        v.hands[k, 0, :3] = ((0.5, 0.5), (0.52, 0.51), (0.54, 0.53))
        v.hand_confidence[k, 0, :3] = 0.5
        v.chirality[k, 0] = 1
    from dataclasses import replace

    return replace(take, vision=v)


@pytest.mark.parametrize("suffix", [".take.jsonl", ".take.bin"])
def test_v3_take_with_vision_cut_at_every_byte(tmp_path, vision_take, suffix):
    src = tmp_path / f"full{suffix}"
    save_take(vision_take, src)
    full = load(src)
    assert full.vision.present.sum() == 3
    frames = _frames_equal_prefix(full)

    def check(back, n):
        frames(back, n)
        k = back.n_frames
        if back.vision is None:  # the frames kept carry none (JSON Lines: frame 0 only)
            assert suffix == ".take.jsonl" and not full.vision.present[:k].any(), n
            return
        for name in ("present", "time", "hands", "hand_confidence", "chirality", "face_box", "face_angles"):
            a, b = getattr(back.vision, name), getattr(full.vision, name)[:k]
            assert np.array_equal(a, b, equal_nan=True), (n, name)
        if k > 1:  # frame 1 holds the landmarks
            assert np.array_equal(back.vision.face_landmarks, full.vision.face_landmarks[:k], equal_nan=True), n
        assert back.vision.dropped == {}, n

    counts = _every_cut(tmp_path, src.read_bytes(), suffix, check)
    assert counts["error"] > 0 and counts["read"] > 0
