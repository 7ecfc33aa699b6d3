"""BVH dialects as a property test: armocap reads every drawn file as the test's own FK
reader does, rewrites it in any order and unit without losing a joint, and a sample
goes through Blender's importer and agrees."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import reference_bvh
from armocap import read_bvh, write_bvh
from armocap.euler import ROTATION_ORDERS
from bvh_dialects import bvh_files

EXAMPLES = 300
_SETTINGS = dict(
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.function_scoped_fixture],
)


def _write(tmp_path, text: str, name: str = "d.bvh"):
    path = tmp_path / name
    path.write_bytes(text.encode())  # the line endings exactly as drawn
    return path


@settings(max_examples=EXAMPLES, **_SETTINGS)
@given(bvh_files(), st.sampled_from(ROTATION_ORDERS), st.sampled_from(["m", "cm", "mm"]))
def test_every_dialect_reads_and_rewrites(tmp_path, drawn, other_order, unit):
    text, names = drawn
    path = _write(tmp_path, text)
    motion = read_bvh(path, units=1.0)
    ref_names, ref = reference_bvh.world_positions(path)
    assert motion.skeleton.names == names == ref_names
    scale = max(1.0, float(np.abs(ref).max()))
    assert np.abs(motion.positions() - ref).max() < 1e-9 * scale

    expected_warning = motion.position_channels[1:].any()
    assert any("position channels" in w for w in motion.info["warnings"]) == expected_warning
    for order in (None, other_order):
        out = tmp_path / "out.bvh"
        write_bvh(motion, out, rotation_order=order, units=unit)
        again = read_bvh(out, units=unit)
        assert again.skeleton.names == motion.skeleton.names
        assert (again.position_channels == motion.position_channels).all()
        assert again.n_frames == motion.n_frames
        # six decimals of degrees: 1e-8 rad times the longest lever, and of file units
        assert np.abs(again.positions() - motion.positions()).max() < 2e-5 * scale
        assert again.fps == pytest.approx(motion.fps, rel=1e-6)


@pytest.mark.blender
@settings(max_examples=12, **_SETTINGS)
@given(bvh_files(max_joints=5, max_frames=3))
def test_a_sample_of_dialects_agrees_with_blender(tmp_path, drawn):
    pytest.importorskip(
        "bpy", reason="bpy (Blender as a Python module) is not installed: pip install 'armocap[blender]'"
    )
    from test_blender import blender_positions

    text, names = drawn
    path = _write(tmp_path, text)
    motion = read_bvh(path, units=1.0)
    frames = np.arange(motion.n_frames)
    b_names, pos, _ = blender_positions(path, frames, target="ARMATURE")
    idx = [motion.skeleton.names.index(n) for n in b_names]
    assert sorted(b_names) == sorted(names)
    scale = max(1.0, float(np.abs(pos).max()))
    assert np.abs(pos - motion.positions()[:, idx]).max() < 2e-5 * scale  # Blender's float32 bones


@settings(max_examples=120, **_SETTINGS)
@given(bvh_files())
def test_fast_parser_reads_every_dialect_as_numpy_does(tmp_path, monkeypatch, drawn):
    """polars' reader (on any size here) against numpy's parsers: the same numbers to
    the bit, or it steps aside for them."""
    import armocap.io.bvh as bvh

    path = _write(tmp_path, drawn[0])
    monkeypatch.setattr(bvh, "FAST_PARSE_MIN_BYTES", 1 << 62)
    slow = read_bvh(path, units=1.0)
    monkeypatch.setattr(bvh, "FAST_PARSE_MIN_BYTES", 0)
    fast = read_bvh(path, units=1.0)
    np.testing.assert_array_equal(fast.euler_channels.angles, slow.euler_channels.angles)
    np.testing.assert_array_equal(fast.translations, slow.translations)
