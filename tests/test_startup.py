"""`armocap --help` loads no heavy library (issue 12: start-up <= 0.2 s), a command on a
small take loads no library it does not need (issue 31: numba's import and load cost
about 1 s, more than the numpy steps over a small take; scipy is the cleaning's only) -
the times themselves are measured by bench/bench_startup.py, not here - and the
package's lazy names resolve."""

import subprocess
import sys

import pytest

HEAVY = ("numpy", "scipy", "polars", "matplotlib", "websockets")


@pytest.mark.parametrize("args", [["--help"], ["convert", "--help"], ["serve", "--help"], ["batch", "--help"]])
def test_help_imports_no_heavy_module(args):
    assert _imported_by(args, HEAVY) == [], f"for {' '.join(args)}"


def _imported_by(args: list[str], modules: tuple[str, ...]) -> list[str]:
    """Which of ``modules`` an ``armocap`` process running ``args`` (exit status 0) imported."""
    code = (
        "import sys, runpy\nsys.argv = ['armocap'] + %r\ntry:\n    runpy.run_module('armocap', run_name='__main__')\n"
        "except SystemExit as e:\n    assert not e.code, e.code\n"
        "print('IMPORTED:' + ','.join(m for m in %r if m in sys.modules))"
    ) % (args, modules)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return [m for m in r.stdout.strip().splitlines()[-1].removeprefix("IMPORTED:").split(",") if m]


def _sample(path: str) -> None:
    """``armocap convert --sample -o path`` in a process of its own."""
    subprocess.run(
        [sys.executable, "-m", "armocap", "convert", "--sample", "-o", path],
        check=True,
        capture_output=True,
        timeout=300,
    )


# what converting the sample take (480 frames) must not load: numba (its import and its
# registries ~1 s, with the scipy.linalg it imports) and scipy (the cleaning's filters)
NOT_FOR_CONVERT = ("numba", "scipy", "llvmlite", "polars", "matplotlib")


@pytest.mark.parametrize("form", ["--sample", ".take.bin", ".take.jsonl"])
def test_converting_a_small_take_loads_neither_numba_nor_scipy(tmp_path, form):
    source = ["--sample"]
    if form != "--sample":
        source = [str(tmp_path / f"sample{form}")]
        _sample(source[0])
    unwanted = tuple(m for m in NOT_FOR_CONVERT if not (m == "polars" and form == ".take.jsonl"))  # its parser
    assert _imported_by(["convert", *source, "-o", str(tmp_path / "x.bvh")], unwanted) == []


def test_cleaning_a_small_take_loads_no_numba(tmp_path):
    take = str(tmp_path / "sample.take.bin")
    _sample(take)
    assert _imported_by(["clean", take, "-o", str(tmp_path / "x.bvh")], ("numba", "llvmlite")) == []


def test_a_small_take_converts_to_the_same_bytes_with_numba_loaded_or_not(tmp_path):
    """The numpy steps a fresh process takes on a small take (numba not loaded) and the
    compiled kernels a process that has loaded numba takes (from transforms.
    COMPILED_MIN_ROWS rows on; this one has: conftest) write the same BVH bytes."""
    from click.testing import CliRunner

    import armocap.compiled
    from armocap.cli import cli

    if not armocap.compiled.COMPILED:
        pytest.skip("numba is not installed: there is one path")
    assert armocap.compiled.worth(480 * 30, 8192)  # the sample's rows run compiled here
    fresh = tmp_path / "fresh.bvh"
    _sample(str(fresh))  # a process of its own: numba not loaded
    result = CliRunner().invoke(cli, ["convert", "--sample", "-o", str(tmp_path / "loaded.bvh")])
    assert result.exit_code == 0, result.output
    assert fresh.read_bytes() == (tmp_path / "loaded.bvh").read_bytes()


def test_a_process_loads_numba_only_for_work_that_repays_it(monkeypatch):
    """compiled.worth: before any kernel has loaded, a call runs compiled from
    LOAD_MIN_ROWS rows on; after, from the caller's own threshold on."""
    import armocap.compiled as compiled

    monkeypatch.setattr(compiled, "COMPILED", True)
    monkeypatch.setattr(compiled, "_LOADED", False)
    assert not compiled.worth(compiled.LOAD_MIN_ROWS - 1, 8192)
    assert compiled.worth(compiled.LOAD_MIN_ROWS, 8192)
    monkeypatch.setattr(compiled, "_LOADED", True)
    assert compiled.worth(8192, 8192) and not compiled.worth(8191, 8192)
    monkeypatch.setattr(compiled, "COMPILED", False)
    assert not compiled.worth(10**9)


def test_public_names_resolve_lazily():
    import armocap

    for name in armocap.__all__:
        assert getattr(armocap, name) is not None
    assert set(armocap.__all__) <= set(dir(armocap))
    with pytest.raises(AttributeError):
        armocap.no_such_name  # noqa: B018
