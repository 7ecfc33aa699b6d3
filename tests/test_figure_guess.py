"""The BVH unit and up axis are guessed from the figure (io.bvh.figure_guess) and every
writer refuses a non-finite number (armocap.finite)."""

from __future__ import annotations

import glob
import os

import numpy as np
import pytest

from armocap import ConvertOptions, sample_take, take_to_motion
from armocap.errors import ArmocapError
from armocap.io.bvh import UNITS, read_bvh, write_bvh
from armocap.io.formats import save_motion, save_take

CORPUS = sorted(glob.glob(os.path.join(os.environ.get("ARMOCAP_SHARED", "/work/shared"), "mocap", "*.bvh")))


def _variant(src: str, dst, factor: float, z_up: bool) -> None:
    """``src`` read in its guessed unit, written in metres times 1/``factor`` (a file in
    unit ``factor`` m), turned to +Z up when ``z_up``: offsets, positions and rotations."""
    from armocap.transforms import quat_inverse, quat_multiply

    m = read_bvh(src)
    if z_up:  # a quarter turn about +X taking +Y to +Z: the whole world, joints' frames too
        from armocap.motion import Motion
        from armocap.skeleton import Skeleton

        turn = np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])
        r = np.array([np.sin(np.pi / 4), 0, 0, np.cos(np.pi / 4)])
        sk = m.skeleton
        sk2 = Skeleton(sk.names, sk.parents, sk.offsets @ turn.T, {k: turn @ e for k, e in sk.end_sites.items()})
        q = quat_multiply(quat_multiply(r, m.rotations), quat_inverse(r))
        m = Motion(sk2, m.fps, q, m.translations @ turn.T, m.position_channels, None, dict(m.info))
    m.skeleton.offsets = m.skeleton.offsets / factor
    m.skeleton.end_sites = {k: e / factor for k, e in m.skeleton.end_sites.items()}
    m.translations = m.translations / factor
    write_bvh(m, dst, units="m")


@pytest.mark.parametrize("clip", CORPUS, ids=[os.path.basename(c) for c in CORPUS])
def test_the_guess_recovers_each_unit_and_up_axis(tmp_path, clip):
    base = read_bvh(clip)
    assert 1.0 <= base.info["figure_height_m"] <= 2.3
    positions = base.positions()[:3]
    for unit in ("m", "cm", "mm", "in"):
        for z_up in (False, True):
            path = tmp_path / f"v-{unit}-{z_up}.bvh"
            _variant(clip, path, UNITS[unit], z_up)
            again = read_bvh(path)
            assert again.info["units"] == unit, (unit, z_up, again.info["guesses"])
            assert again.info["up"] == ("z" if z_up else "y")
            # turned back to +Y up in metres: the same joints within 0.01 mm
            assert np.abs(again.positions()[:3] - positions).max() < 1e-5


def test_guess_without_a_human_height_warns(tmp_path):
    clip = CORPUS[0]
    path = tmp_path / "huge.bvh"
    _variant(clip, path, 1e-6, False)  # micrometres: no unit in the table fits
    m = read_bvh(path)
    assert any("human height" in w for w in m.info["warnings"])


def _nan_motion():
    m = take_to_motion(sample_take(seconds=0.3), ConvertOptions(joints="body"))
    q = m.rotations.copy()
    q[4, 7, 2] = np.nan
    return m.replace(q)


@pytest.mark.parametrize("ext", [".bvh", ".glb", ".gltf", ".usda", ".usdz", ".fbx", ".csv", ".parquet"])
def test_every_writer_refuses_a_nan(tmp_path, ext):
    m = _nan_motion()
    path = tmp_path / f"out{ext}"
    with pytest.raises(ArmocapError, match="non-finite") as e:
        save_motion(m, path)
    assert "frame 4" in str(e.value) and f"joint {m.skeleton.names[7]}" in str(e.value)
    assert not os.listdir(tmp_path)  # nothing written, no temporary left


@pytest.mark.parametrize("ext", [".take.json", ".take.jsonl", ".take.bin"])
def test_every_take_writer_refuses_a_nan(tmp_path, ext):
    take = sample_take(seconds=0.3)
    take.transforms[3, 5, 0, 3] = np.inf
    with pytest.raises(ArmocapError, match="non-finite") as e:
        save_take(take, tmp_path / f"t{ext}")
    assert "frame 3" in str(e.value) and f"joint {take.names[5]}" in str(e.value)
    assert not os.listdir(tmp_path)


def test_a_nan_in_a_bvh_file_is_refused_at_its_line(tmp_path):
    m = take_to_motion(sample_take(seconds=0.2), ConvertOptions(joints="body"))
    path = tmp_path / "a.bvh"
    write_bvh(m, path)
    lines = path.read_text().splitlines()
    lines[-2] = " ".join(["nan"] + lines[-2].split()[1:])
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ArmocapError, match="not a finite number") as e:
        read_bvh(path)
    assert f"line {len(lines) - 1}" in str(e.value)
