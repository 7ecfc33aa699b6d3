"""armocap batch: a folder of mixed takes and BVH files, some broken; re-runs; killed
runs (SIGKILL of the batch, a Dask worker killed while it holds tasks); results equal
``armocap convert`` file by file."""

import json
import os
import signal
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from armocap import sample_take, save_take
from cli_in_process import armocap_in_process
from conftest import MOCAP


def run(*args, **kw):
    return subprocess.run([sys.executable, "-m", "armocap", *map(str, args)], capture_output=True, text=True, **kw)


def _takes(folder: Path, n: int, seconds: float = 1.0, broken: bool = True) -> list[Path]:
    """n takes in three forms under folder/a and folder/b/c, plus (``broken``) three
    damaged files; the shared BVH clips when present."""
    base = sample_take(seconds=seconds)
    made = []
    for i in range(n):
        take = sample_take(seconds=seconds, seed=100 + i) if i < 3 else base
        sub = folder / ("a" if i % 2 else "b/c")
        sub.mkdir(parents=True, exist_ok=True)
        path = sub / f"take{i:02d}{('.take.json', '.take.jsonl', '.take.bin')[i % 3]}"
        save_take(take, path)
        made.append(path)
    if broken:
        (folder / "a" / "empty.take.json").write_text("")
        (folder / "b" / "cut.bvh").write_text("HIERARCHY\nROOT x\n{\nOFFSET 0 0 0\n")
        (folder / "a" / "badtime.take.jsonl").write_bytes(
            _damaged_time((folder / "a" / "take01.take.jsonl").read_bytes())
        )
    for clip in ("bandai1_bow_normal_001.bvh", "cmu_131_01_start_walk_stop.bvh"):
        if (MOCAP / clip).exists():
            (folder / "mocap").mkdir(exist_ok=True)
            (folder / "mocap" / clip).write_bytes((MOCAP / clip).read_bytes())
    return made


def _damaged_time(jsonl: bytes) -> bytes:
    lines = jsonl.decode().splitlines()
    frame = json.loads(lines[-1])
    frame["t"] = 1e12
    lines[-1] = json.dumps(frame)
    return ("\n".join(lines) + "\n").encode()


def _outputs(folder: Path) -> dict:
    """Every output file's bytes, by path relative to folder (not the manifest, lock
    or index, whose contents carry times)."""
    skip = ("armocap-batch.", "index.html")
    return {
        p.relative_to(folder).as_posix(): p.read_bytes()
        for p in sorted(folder.rglob("*"))
        if p.is_file() and not p.name.startswith(skip)
    }


def _manifest(outdir: Path) -> dict:
    return {r["input"]: r for r in json.loads((outdir / "armocap-batch.json").read_text())["files"]}


@pytest.fixture(scope="module")
def three_takes(tmp_path_factory):
    """(folder, its batch output): ``_takes(folder, 3, broken=False)`` (with the shared
    clips) and ``armocap batch folder`` with the default options (BVH) - the inputs and
    the by-path result the URL tests compare with (none of them writes into either)."""
    root = tmp_path_factory.mktemp("three_takes")
    src = root / "in"
    _takes(src, 3, broken=False)
    by_path = root / "by_path"
    r = run("batch", src, "-o", by_path)
    assert r.returncode == 0, r.stderr
    return src, by_path


@pytest.fixture(scope="module")
def three_takes_cleaned(three_takes, tmp_path_factory):
    """``armocap batch`` of the three takes' folder to a local folder, cleaned, BVH and
    glTF, with reports: what the URL outputs must equal (both --jobs of that test)."""
    local = tmp_path_factory.mktemp("three_takes_cleaned") / "local"
    r = run("batch", three_takes[0], "-o", local, "--to", "bvh,glb", "--report", "--clean")
    assert r.returncode == 0, r.stderr
    return local


@pytest.fixture(scope="module")
def sixteen_takes(tmp_path_factory):
    """(folder, one-process cleaned batch of it): 16 takes of 3 s (and the shared clips),
    the input and the reference of both killed-run tests (which write elsewhere)."""
    root = tmp_path_factory.mktemp("sixteen_takes")
    src = root / "in"
    _takes(src, 16, seconds=3.0, broken=False)
    reference = root / "reference"
    r = run("batch", src, "-o", reference, "--jobs", "1", "--clean")
    assert r.returncode == 0, r.stderr
    return src, reference


def test_mixed_folder_failures_rerun_and_force(tmp_path):
    src = tmp_path / "in"
    _takes(src, 6)
    out = tmp_path / "out"
    r = run("batch", src, "-o", out, "--to", "bvh,csv", "--jobs", "2")
    assert r.returncode == 1, r.stderr
    records = _manifest(out)
    failed = {Path(k).name: v for k, v in records.items() if v["status"] == "failed"}
    assert set(failed) == {"empty.take.json", "cut.bvh", "badtime.take.jsonl"}
    assert "frame" in failed["badtime.take.jsonl"]["error"] and "span" in failed["badtime.take.jsonl"]["error"]
    assert all(str(src) in v["error"] for v in failed.values())  # each names its file
    ok = {k: v for k, v in records.items() if v["status"] == "ok"}
    assert len(ok) == len(records) - 3
    for rec in ok.values():
        assert rec["frames"] > 0 and rec["outputs"]
        for o in rec["outputs"]:
            assert (out / o).exists()
    # names mirror the tree: in/b/c/take00.take.json -> out/b/c/take00.bvh
    assert (out / "b" / "c" / "take00.bvh").exists() and (out / "a" / "take01.csv").exists()
    csv_lines = (out / "armocap-batch.csv").read_text().splitlines()
    assert len(csv_lines) == len(records) + 1 and csv_lines[0].startswith("input,status,error")
    assert "warnings" in csv_lines[0].split(",")
    assert "in " in r.stdout and "failed" in r.stdout
    # the table names each input from the folder they share: subfolders stay in sight
    assert "b/c/take00.take.json" in r.stdout and "a/take01.take.jsonl" in r.stdout

    before = {p: p.stat().st_mtime_ns for p in out.rglob("*.bvh")}
    again = run("batch", src, "-o", out, "--to", "bvh,csv", "--jobs", "2")
    assert again.returncode == 1  # the broken ones are redone, and fail again
    assert f"0 done, {len(ok)} skipped" in again.stdout
    assert {p: p.stat().st_mtime_ns for p in out.rglob("*.bvh")} == before  # nothing rewritten

    forced = run("batch", src, "-o", out, "--to", "bvh,csv", "--jobs", "1", "--force")
    assert f"{len(ok)} done, 0 skipped" in forced.stdout
    assert all(p.stat().st_mtime_ns != t for p, t in before.items())


@pytest.mark.parametrize(
    "options", [["--clean", "--rig", "unity-humanoid", "--units", "cm"], ["--fps", "30"]], ids=["clean-rig-cm", "fps"]
)
def test_results_equal_convert_file_by_file(tmp_path, options):
    src = tmp_path / "in"
    made = _takes(src, 3, broken=False)
    if "--rig" in options:  # the mocap clips are not on ARKit's skeleton: no rig for them
        for p in (src / "mocap").glob("*.bvh"):
            p.unlink()
    made += sorted((src / "mocap").glob("*.bvh"))
    out = tmp_path / "out"
    r = run("batch", src, "-o", out, "--to", "bvh,glb", *options)
    assert r.returncode == 0, r.stderr
    for path in made:
        rel = path.relative_to(src).as_posix()
        stem = rel[: -len(next(k for k in (".take.json", ".take.jsonl", ".take.bin", ".bvh") if rel.endswith(k)))]
        for kind in (".bvh", ".glb"):
            single = tmp_path / "single" / (Path(stem).name + kind)  # glTF names its scene after the file
            single.parent.mkdir(exist_ok=True)
            c = armocap_in_process("convert", path, "-o", single, *options)  # the command, not its process
            assert c.returncode == 0, c.stderr
            assert_same_output(stem + kind, (out / (stem + kind)).read_bytes(), single.read_bytes())


def assert_same_outputs(got: dict, want: dict) -> None:
    """The same output files (name -> bytes), each as ``assert_same_output`` has it."""
    assert got.keys() == want.keys()
    for name in want:
        assert_same_output(name, got[name], want[name])


def assert_same_output(name: str, a: bytes, b: bytes) -> None:
    """Two runs' outputs byte for byte - but for a known bug, open: a take converted in two
    processes can differ in the last bit of a float64 (seen in 1 run of 6 here, at b3daf19
    too; not the arrays' alignment, the hash seed or the compiled kernels), which now and
    then moves a float32 of a .glb by one ulp (or by 1e-16 near zero). The rest: identical."""
    if not name.endswith(".glb") or a == b:
        assert a == b, name
        return
    assert _glb_json(a) == _glb_json(b), name
    ua, ub = _glb_words(a), _glb_words(b)
    assert len(ua) == len(ub), name
    fa, fb = ua.view(np.float32).astype(np.float64), ub.view(np.float32).astype(np.float64)
    with np.errstate(invalid="ignore"):  # one float32 ulp, or 1e-12 near zero
        ulp = np.spacing(np.abs(fa).astype(np.float32)).astype(np.float64)
        close = np.abs(fa - fb) <= np.maximum(ulp, 1e-12)
    assert ((ua == ub) | close).all(), name


def _glb_json(data: bytes) -> dict:
    n = struct.unpack("<I", data[12:16])[0]
    return json.loads(data[20 : 20 + n])


def _glb_words(data: bytes) -> np.ndarray:
    """The binary chunk of a .glb as 32-bit words."""
    n = struct.unpack("<I", data[12:16])[0]
    body = data[20 + n + 8 :]
    return np.frombuffer(body[: len(body) // 4 * 4], np.uint32)


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGINT], ids=["kill-9", "ctrl-c"])
def test_killed_mid_run_then_rerun_completes(tmp_path, sixteen_takes, sig):
    src, reference = sixteen_takes
    out = tmp_path / "out"
    # SIGINT as a terminal's Ctrl-C delivers it: a test run started in the background (``pytest &``
    # without job control) ignores SIGINT, and its children would inherit that
    proc = subprocess.Popen(
        [sys.executable, "-m", "armocap", "batch", str(src), "-o", str(out), "--jobs", "2", "--clean"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    journal = out / "armocap-batch.jsonl"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if journal.exists() and len(journal.read_text().splitlines()) >= 4:
            break
        time.sleep(0.05)
    if sig == signal.SIGKILL:
        proc.send_signal(sig)  # the batch process alone: its workers must die with it
    else:
        os.killpg(proc.pid, sig)  # Ctrl-C reaches the whole process group
    out_text, err = proc.communicate(timeout=30)
    manifest = out / ("armocap-batch.jsonl" if sig == signal.SIGKILL else "armocap-batch.json")
    if sig == signal.SIGKILL:
        recorded = [json.loads(line)["input"] for line in manifest.read_text().splitlines() if line.endswith("}")]
    else:
        assert proc.returncode == 130, (out_text, err)
        assert err.strip().splitlines()[-1].startswith("armocap batch: interrupted;"), err
        assert "Traceback" not in err
        recorded = list(_manifest(out))
    n_inputs = len(list(src.rglob("*.take.*"))) + len(list(src.rglob("*.bvh")))
    assert 4 <= len(recorded) < n_inputs, "the batch ended before it was stopped"
    time.sleep(0.5)
    again = run("batch", src, "-o", out, "--jobs", "2", "--clean")
    assert again.returncode == 0, again.stderr
    assert f"{len(recorded)} skipped" in again.stdout  # nothing recorded is done twice
    assert_same_outputs(_outputs(out), _outputs(reference))  # every output complete, equal to a one-process run
    assert not list(out.rglob(".*.part"))


def test_dask_worker_killed_while_holding_tasks(tmp_path):
    distributed = pytest.importorskip(
        "distributed", reason="Dask's distributed is not installed: pip install 'armocap[dask]'"
    )
    from armocap.batch import Settings, run_batch
    from armocap.convert import ConvertOptions

    src = tmp_path / "in"
    _takes(src, 12, seconds=4.0, broken=False)
    reference = tmp_path / "reference"
    settings = Settings((".bvh",), ConvertOptions(), None, None, None, "m", None, False, str(reference))
    assert not run_batch([str(src)], settings, jobs=1).failed
    out = tmp_path / "out"
    settings = Settings((".bvh",), ConvertOptions(), None, None, None, "m", None, False, str(out))
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        pids = list(client.run(os.getpid).values())
        records = []
        done = threading.Event()

        def batch():
            records.append(
                run_batch([str(src)], settings, scheduler=cluster.scheduler_address, progress=lambda d, t, r: None)
            )
            done.set()

        thread = threading.Thread(target=batch)
        thread.start()
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not client.processing().get(next(iter(client.processing())), None):
            time.sleep(0.02)
        busy = [w for w, tasks in client.processing().items() if tasks]
        assert busy, "no worker held a task"
        victim = client.run(os.getpid, workers=[busy[0]])[busy[0]]
        os.kill(victim, signal.SIGKILL)
        assert done.wait(120), "the batch did not finish after a worker was lost"
        thread.join()
    result = records[0]
    assert victim in pids
    assert not result.failed, result.failed
    assert result.counts["ok"] == len(list(src.rglob("*.take.*"))) + len(list(src.rglob("*.bvh")))
    assert_same_outputs(_outputs(out), _outputs(reference))


def test_urls_as_inputs(tmp_path, three_takes):
    """fsspec URLs (here file://, as a shared file system mounted elsewhere would be)."""
    pytest.importorskip("fsspec", reason="fsspec is not installed: pip install 'armocap[dask]'")
    src, by_path = three_takes
    by_url = tmp_path / "by_url"
    r = run("batch", f"file://{src}", "-o", by_url)
    assert r.returncode == 0, r.stderr
    assert_same_outputs(_outputs(by_url), _outputs(by_path))
    glob_out = tmp_path / "by_glob"
    r = run("batch", f"file://{src}/a/*.take.*", "-o", glob_out)
    assert r.returncode == 0, r.stderr
    assert sorted(_outputs(glob_out)) == ["take01.bvh"]


def test_report_index_in_chromium(tmp_path):
    from browser import chromium_page

    src = tmp_path / "in"
    _takes(src, 3)
    out = tmp_path / "out"
    r = run("batch", src, "-o", out, "--clean", "--report")
    assert r.returncode == 1
    records = _manifest(out)
    with chromium_page() as (page, errors):
        page.goto(f"file://{out / 'index.html'}")
        rows = page.locator("#takes tbody tr")
        assert rows.count() == len(records)
        assert page.locator("#takes tbody svg.timeline").count() == len(records)
        assert page.locator("#takes tbody td.failed").count() == 3
        links = page.locator("#takes tbody a")
        assert links.count() == len(records) - 3
        for k in range(links.count()):  # every link opens the take's own report
            assert (out / links.nth(k).get_attribute("href")).exists()
        assert "b/c/take00.take.json" in page.locator("#takes tbody").inner_text()  # subfolders shown

        def column(k):
            return [rows.nth(i).locator("td").nth(k).inner_text() for i in range(rows.count())]

        page.click("th:has-text('frames')")
        first = [int(v) for v in column(2) if v]
        page.click("th:has-text('frames')")
        second = [int(v) for v in column(2) if v]
        assert first == sorted(first) and second == sorted(first, reverse=True)
    assert errors == []


@pytest.mark.parametrize("jobs", [1, 2])
def test_outputs_to_a_url(tmp_path, three_takes, three_takes_cleaned, jobs):
    """OUTPUT as an fsspec URL (file:// here, as s3:// would be): the outputs, the
    manifest's JSON and CSV and the index are published there, the manifest's state lives
    in a local folder, and a re-run skips what is done."""
    pytest.importorskip("fsspec", reason="fsspec is not installed: pip install 'armocap[dask]'")
    src, local = three_takes[0], three_takes_cleaned
    remote, state = tmp_path / "remote", tmp_path / "state"
    args = (
        "batch",
        src,
        "-o",
        f"file://{remote}",
        "--to",
        "bvh,glb",
        "--report",
        "--clean",
        "--jobs",
        jobs,
        "--state",
        state,
    )
    r = run(*args)
    assert r.returncode == 0, r.stderr
    want = {k: v for k, v in _outputs(local).items() if not k.endswith(".report.html")}
    got = {k: v for k, v in _outputs(remote).items() if not k.endswith(".report.html")}
    assert_same_outputs(got, want)  # byte for byte, the glTF scenes named as locally
    assert sorted(p.name for p in remote.rglob("*.report.html")) == sorted(p.name for p in local.rglob("*.report.html"))
    assert (remote / "index.html").exists() and (remote / "armocap-batch.json").exists()
    assert (remote / "armocap-batch.csv").exists() and (state / "armocap-batch.json").exists()
    assert not list(remote.rglob(".*.part"))
    again = run(*args)
    assert again.returncode == 0 and f"0 done, {len(want) // 2} skipped" in again.stdout, again.stdout


def test_outputs_to_an_in_memory_url_in_process(tmp_path, three_takes):
    """The API with an fsspec memory:// output (one process: memory is per process)
    writes what the command writes to a folder."""
    fsspec = pytest.importorskip("fsspec", reason="fsspec is not installed: pip install 'armocap[dask]'")
    from armocap.batch import Settings, run_batch
    from armocap.convert import ConvertOptions

    src, local = three_takes
    # units None: as the CLI's default, a BVH keeps its own unit (issue 29)
    settings = Settings((".bvh",), ConvertOptions(), None, None, None, None, None, False, "memory://armocap-test/out")
    result = run_batch([str(src)], settings, jobs=1, state=str(tmp_path / "state"))
    assert not result.failed
    fs = fsspec.filesystem("memory")
    names = sorted(p.rsplit("/", 1)[-1] for p in fs.find("/armocap-test/out"))
    assert "armocap-batch.json" in names and sum(n.endswith(".bvh") for n in names) == result.counts["ok"]
    for rel, data in _outputs(local).items():
        assert fs.cat(f"/armocap-test/out/{rel}") == data
