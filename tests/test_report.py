"""The report page in real headless Chromium: it loads with no console errors and
the 3D view draws; and the PNG plots."""

import os
import shutil
import subprocess

import pytest

from armocap import sample_take
from armocap.lab import files as lab_files

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def open_in_chromium(path, tmp_path):
    """(dumped DOM after the scripts ran, console error lines)"""
    if not CHROMIUM:
        pytest.skip("Chromium is not installed (Debian: apt-get install chromium)")
    args = [
        CHROMIUM,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--user-data-dir={tmp_path / 'profile'}",
        "--enable-logging=stderr",
        "--v=0",
        "--virtual-time-budget=5000",
        "--window-size=1280,1600",
        "--dump-dom",
        f"file://{path}",
    ]
    r = subprocess.run(args, capture_output=True, text=True, timeout=120)
    errors = [line for line in r.stderr.splitlines() if "CONSOLE" in line and ("Error" in line or "error" in line)]
    return r.stdout, errors


def _drawn(dom):
    marker = 'data-drawn="'
    i = dom.index(marker) + len(marker)
    return int(dom[i : dom.index('"', i)])


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    folder = tmp_path_factory.mktemp("report")
    take = sample_take(seconds=3.0)
    summary = lab_files.report_file(
        take, folder / "report.html", reference=sample_take(seconds=3.0, seed=8), png=folder / "png"
    )
    return folder, summary


def test_page_loads_without_errors_and_draws(report, tmp_path):
    folder, _ = report
    dom, errors = open_in_chromium(folder / "report.html", tmp_path)
    assert errors == []
    # two figures (raw, truth) of the body set's 29 bones, less root -> hips_joint, which
    # ARKit puts at one place (nothing to draw)
    assert _drawn(dom) == 2 * 28
    assert "MPJPE" in dom and "Never moving" in dom
    page = (folder / "report.html").read_text()
    # no address the page could load from: plotly.js is inside it (its own source names
    # links in comments and strings it never fetches, so look at the tags only)
    import re

    assert not re.findall(r"<(?:script|link|img|iframe)[^>]+(?:src|href)=[\"']https?:", page)


def test_checker_sees_a_broken_page(tmp_path):
    """The console check can fail: a page with a script error is caught."""
    bad = tmp_path / "bad.html"
    bad.write_text('<html><body data-drawn="0"><script>undefinedFunction();</script></body></html>')
    _, errors = open_in_chromium(bad, tmp_path)
    assert errors


def test_pngs(report):
    folder, summary = report
    names = sorted(os.path.basename(p) for p in summary["png"])
    assert names == ["angles.png", "metrics.png", "timeline.png"]
    for p in summary["png"]:
        with open(p, "rb") as f:
            assert f.read(8) == b"\x89PNG\r\n\x1a\n"
