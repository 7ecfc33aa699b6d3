"""`armocap --help` loads no heavy library (issue 12: start-up <= 0.2 s; the time itself
is measured by bench/bench_startup.py, not here), and the package's lazy names resolve."""

import subprocess
import sys

import pytest

HEAVY = ("numpy", "scipy", "polars", "matplotlib", "websockets")


@pytest.mark.parametrize("args", [["--help"], ["convert", "--help"], ["serve", "--help"], ["batch", "--help"]])
def test_help_imports_no_heavy_module(args):
    code = (
        "import sys, runpy\nsys.argv = ['armocap'] + %r\ntry:\n    runpy.run_module('armocap', run_name='__main__')\n"
        "except SystemExit:\n    pass\nprint('IMPORTED:' + ','.join(m for m in %r if m in sys.modules))"
    ) % (args, HEAVY)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().splitlines()[-1] == "IMPORTED:", f"for {' '.join(args)}: {r.stdout.splitlines()[-1]}"


def test_public_names_resolve_lazily():
    import armocap

    for name in armocap.__all__:
        assert getattr(armocap, name) is not None
    assert set(armocap.__all__) <= set(dir(armocap))
    with pytest.raises(AttributeError):
        armocap.no_such_name  # noqa: B018
