"""Reading the shared real-mocap BVH files and rewriting them in another order and unit."""

import numpy as np
import pytest

from armocap import convert_file, read_bvh
from conftest import mocap_files

import reference_bvh


@pytest.mark.parametrize("path", mocap_files())
def test_reader_matches_independent_fk(path):
    motion = read_bvh(path, units=1.0)
    names, pos = reference_bvh.world_positions(path)
    assert motion.skeleton.names == names
    frames = np.unique(np.linspace(0, motion.n_frames - 1, 10).astype(int))
    scale = max(1.0, np.abs(pos).max())
    assert np.abs(motion.positions()[frames] - pos[frames]).max() < 1e-9 * scale


@pytest.mark.parametrize("path", mocap_files())
def test_rewrite_xyz_cm_keeps_the_motion(tmp_path, path):
    out = tmp_path / "out.bvh"
    summary = convert_file(path, out, rotation_order="XYZ", units="cm")
    original = read_bvh(path)
    again = read_bvh(out, units="cm")
    assert summary["frames"] == original.n_frames
    assert again.skeleton.names == original.skeleton.names
    assert again.fps == pytest.approx(original.fps, rel=1e-7)
    assert (again.position_channels == original.position_channels).all()
    assert set(again.skeleton.end_sites) == set(original.skeleton.end_sites)
    assert np.abs(again.positions() - original.positions()).max() < 2e-5  # metres
    text = out.read_text()
    assert "Zrotation" in text and text.index("Xrotation") < text.index("Yrotation") < text.index("Zrotation")


def test_bandai_layout_survives(tmp_path):
    from conftest import MOCAP

    src = MOCAP / "bandai1_dash_normal_001.bvh"
    if not src.exists():
        pytest.skip(f"shared mocap folder not found at {MOCAP}")
    out = tmp_path / "b.bvh"
    convert_file(src, out, units="cm")
    text = out.read_text()
    assert text.count("CHANNELS 6") == 22  # position channels on every joint, as in the source
    a, b = read_bvh(src), read_bvh(out)
    assert sorted(a.skeleton.end_sites) == sorted(b.skeleton.end_sites)
    for k, e in a.skeleton.end_sites.items():
        assert b.skeleton.end_sites[k] == pytest.approx(e, abs=1e-9)
