"""CSV and Parquet tables of world joint positions and rotations, read back by
independent readers (Python's csv module, pyarrow) and checked against the BVH's
forward kinematics by the test's own BVH reader."""

import csv

import numpy as np
import pytest

import reference_bvh
from armocap import convert_file, sample_take


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("tables")
    take = sample_take(seconds=1.0)
    for ext in ("bvh", "csv"):
        convert_file(take, folder / f"t.{ext}")
    return folder, take


def test_csv_matches_bvh_fk(files):
    folder, _ = files
    names, pos = reference_bvh.world_positions(folder / "t.bvh")
    with open(folder / "t.csv", newline="") as f:
        rows = list(csv.reader(f))
    header, data = rows[0], np.array(rows[1:], dtype=float)
    assert header[:2] == ["frame", "time_s"] and len(data) == len(pos)
    assert np.array_equal(data[:, 0], np.arange(len(pos)))
    for k, name in enumerate(names):
        cols = [header.index(f"{name}.p{a}") for a in "xyz"]
        assert np.abs(data[:, cols] - pos[:, k]).max() < 2e-6
    q = data[:, [header.index(f"hips_joint.q{a}") for a in "xyzw"]]
    assert np.allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-5)


def test_parquet_matches_csv(files, tmp_path):
    pq = pytest.importorskip("pyarrow.parquet", reason="pyarrow is not installed: pip install 'armocap[parquet]'")
    folder, take = files
    convert_file(take, tmp_path / "t.parquet")
    table = pq.read_table(tmp_path / "t.parquet")
    with open(folder / "t.csv", newline="") as f:
        rows = list(csv.reader(f))
    header, data = rows[0], np.array(rows[1:], dtype=float)
    assert table.schema.names == header
    for name in ("left_hand_joint.px", "head_joint.qw", "time_s"):
        assert np.abs(table.column(name).to_numpy() - data[:, header.index(name)]).max() < 1e-6
    assert table.schema.metadata[b"armocap.units"] == b"m"
