"""A short smoke of the fuzzing run (fuzz/run.py, atheris): every target runs a fixed
number of inputs from its seeds (30 each: a count, not a time, so a busy machine runs
the same test, only slower) and finds nothing. The long run is documented in
docs/hardening.md."""

import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("atheris", reason="atheris is not installed: pip install 'armocap[test]'")

REPO = Path(__file__).resolve().parents[1]
RUNS = 30  # inputs per target


def test_fuzz_smoke(tmp_path):
    r = subprocess.run(
        [sys.executable, str(REPO / "fuzz" / "run.py"), "--runs", str(RUNS), "--work", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    print(r.stdout)
    assert r.returncode == 0, r.stdout + r.stderr[-3000:]
    rows = [line.split() for line in r.stdout.splitlines()[1:-1]]
    assert len(rows) == 10
    for row in rows:
        assert int(row[1].replace(",", "")) == RUNS, row  # the target ran every input
        assert int(row[3]) > 10, row  # and was instrumented (coverage grew)
