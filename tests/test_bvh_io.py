"""Reading the shared real-mocap BVH files and rewriting them in another order and unit."""

import numpy as np
import pytest

import reference_bvh
from armocap import ArmocapError, convert_file, read_bvh
from conftest import mocap_files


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


def test_large_regular_motion_block_parses_as_numpy_does(tmp_path, monkeypatch):
    """A block above the fast parser's threshold: polars' numbers equal numpy's to the
    bit (six decimals, exponents, denormals, -0), and a bad token far into the file is
    still reported with its line and frame."""
    import armocap.io.bvh as bvh

    rng = np.random.default_rng(4)
    n_frames, n_ch = 6000, 3 + 3 * 20
    header = "HIERARCHY\nROOT r\n{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
    for k in range(19):
        header += (
            "\t" * (k + 1)
            + f"JOINT j{k}\n"
            + "\t" * (k + 1)
            + "{\n"
            + "\t" * (k + 2)
            + "OFFSET 0 1 0\n"
            + "\t" * (k + 2)
            + "CHANNELS 3 Zrotation Xrotation Yrotation\n"
        )
    header += "\t" * 20 + "End Site\n" + "\t" * 20 + "{\n" + "\t" * 21 + "OFFSET 0 1 0\n" + "\t" * 20 + "}\n"
    for k in range(19, -1, -1):
        header += "\t" * k + "}\n"
    values = rng.uniform(-180, 180, (n_frames, n_ch))
    rows = [" ".join(f"{v:.6f}" for v in row) for row in values]
    rows[10] = " ".join(["1e-310", "-0.000000", "2.5E+02", "7e-3"] + rows[10].split()[4:])
    text = header + f"MOTION\nFrames: {n_frames}\nFrame Time: 0.0166667\n" + "\n".join(rows) + "\n"
    assert len(text) > bvh.FAST_PARSE_MIN_BYTES
    path = tmp_path / "big.bvh"
    path.write_text(text)
    fast = read_bvh(path, units=1.0)
    monkeypatch.setattr(bvh, "FAST_PARSE_MIN_BYTES", 1 << 62)
    slow = read_bvh(path, units=1.0)
    np.testing.assert_array_equal(fast.euler_channels.angles, slow.euler_channels.angles)
    np.testing.assert_array_equal(fast.translations, slow.translations)
    assert fast.translations[10, 0, 0] == 1e-310
    monkeypatch.undo()
    rows[5000] = rows[5000].replace(" ", " 12x4 ", 1)
    path.write_text(header + f"MOTION\nFrames: {n_frames}\nFrame Time: 0.0166667\n" + "\n".join(rows) + "\n")
    with pytest.raises(ArmocapError, match=r"big.bvh, line 5109, frame 5000: not a number: '12x4'"):
        read_bvh(path)
