"""The report page driven in real headless Chromium (Playwright): every control of the
3D view (wheel zoom, drag, Space, arrow keys, reset), the body in view on every frame,
charts with time axes, units and legends, the simulator's labels against the
detections, any skeleton (ARKit takes, Bandai Namco BVH) - with no network at all.
Screenshots go to ``test-artifacts/report/`` at the repository's root."""

from pathlib import Path

import numpy as np
import pytest

from armocap import sample_take
from armocap.io.bvh import read_bvh
from armocap.lab import files as lab_files
from armocap.lab.reference import retarget_reference
from armocap.lab.simulate import simulate
from browser import chromium_page
from conftest import MOCAP, REPO

ARTIFACTS = REPO / "test-artifacts" / "report"


def _page(path: Path, name: str):
    """Open the report; yields (page, errors, requests that left the file)."""
    return _Opened(path, name)


class _Opened:
    def __init__(self, path, name):
        self.path, self.name = path, name

    def __enter__(self):
        self._cm = chromium_page()
        page, errors = self._cm.__enter__()
        self.outside = []

        def route(r):  # the page opens offline: anything but the file itself is refused and noted
            if r.request.url.startswith("file://"):
                r.continue_()
            else:
                self.outside.append(r.request.url)
                r.abort()

        page.route("**/*", route)
        page.set_viewport_size({"width": 1280, "height": 900})
        page.goto(f"file://{self.path}", timeout=180_000)  # a busy machine parses plotly.js slowly
        page.wait_for_selector("body[data-ready='1']", timeout=120_000)
        return page, errors, self.outside

    def __exit__(self, *exc):
        return self._cm.__exit__(*exc)


def _shot(page, name):
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / f"{name}.png"), full_page=True)


def _in_view_every_frame(page):
    """Each frame's drawn joints inside the canvas, below the band of the series' names."""
    w, h = page.evaluate("[document.getElementById('view').clientWidth, document.getElementById('view').clientHeight]")
    frames = page.evaluate("report.frames")
    b = np.array(page.evaluate(f"Array.from({{length: {frames}}}, (_, f) => report.bounds(f))"))
    assert len(b) == frames
    assert (b[:, 0] >= 0).all() and (b[:, 2] <= w).all(), "a figure leaves the canvas sideways"
    assert (b[:, 1] >= 22).all() and (b[:, 3] <= h).all(), "a figure leaves the canvas or covers the names"
    # and it is not lost in a corner: the body fills a fair part of the height
    assert np.median(b[:, 3] - b[:, 1]) > 0.3 * h


def _chart_axes(page, chart_id):
    return page.evaluate(
        f"""(() => {{ const d = document.getElementById({chart_id!r});
        return {{x: d.layout.xaxis.title?.text, y: d.layout.yaxis.title?.text, legend: d._fullLayout.showlegend,
                names: d.data.map(t => t.name)}}; }})()"""
    )


@pytest.fixture(scope="module")
def lab_report(tmp_path_factory):
    """A simulated capture of a real clip, cleaned, with its truth and labels."""
    clip = MOCAP / "bandai1_walk_normal_001.bvh"
    if not clip.exists():
        pytest.skip(f"shared mocap clip not found at {clip}")
    folder = tmp_path_factory.mktemp("lab")
    truth = retarget_reference(read_bvh(clip), fps=60.0).truth
    capture, labels = simulate(truth, seed=1)
    from armocap.clean.pipeline import clean_take

    cleaned = clean_take(capture)
    data_labels = folder / "cap.labels.json"
    import json

    data_labels.write_text(json.dumps(labels.to_json()))
    lab_files.report_file(capture, folder / "lab.html", reference=truth, cleaned=cleaned, labels=data_labels)
    return folder / "lab.html"


def test_controls_work_and_the_body_stays_in_view(tmp_path):
    path = tmp_path / "sample.html"
    lab_files.report_file(sample_take(seconds=4.0), path)
    with _page(path, "sample") as (page, errors, outside):
        view = page.locator("#view")
        view.scroll_into_view_if_needed()
        box = view.bounding_box()
        page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
        scroll = page.evaluate("window.scrollY")
        page.mouse.wheel(0, -400)  # zoom in: the camera changes, the page does not scroll
        page.wait_for_timeout(100)
        assert page.evaluate("report.camera.zoom") > 1.2
        assert page.evaluate("window.scrollY") == scroll
        page.keyboard.press("r")
        assert page.evaluate("report.camera.zoom") == 1
        # drag turns, shift-drag pans
        yaw = page.evaluate("report.camera.yaw")
        page.mouse.down()
        page.mouse.move(box["x"] + box["width"] / 2 + 80, box["y"] + box["height"] / 2)
        page.mouse.up()
        assert page.evaluate("report.camera.yaw") != yaw
        page.keyboard.down("Shift")
        page.mouse.down()
        page.mouse.move(box["x"] + box["width"] / 2 + 20, box["y"] + box["height"] / 2 + 30)
        page.mouse.up()
        page.keyboard.up("Shift")
        assert page.evaluate("report.camera.panY") != 0
        page.click("#reset")
        assert page.evaluate("report.camera") == page.evaluate("({yaw: 0.6, pitch: 0.25, zoom: 1, panX: 0, panY: 0})")
        # keys: arrows step one frame, Space plays and pauses
        page.locator("body").click(position={"x": 5, "y": 5})
        page.keyboard.press("ArrowRight")
        page.keyboard.press("ArrowRight")
        assert page.evaluate("report.frame") == 2
        page.keyboard.press("ArrowLeft")
        assert page.evaluate("report.frame") == 1
        page.keyboard.press("Space")
        assert page.evaluate("report.playing") is True
        page.wait_for_timeout(300)
        page.keyboard.press("Space")
        assert page.evaluate("report.playing") is False
        assert page.evaluate("report.frame") > 1  # it played
        page.keyboard.press("End")
        assert page.evaluate("report.frame") == page.evaluate("report.frames") - 1
        # the speed select: at 0.1x the frames advance a tenth as fast as the page's own clock
        page.keyboard.press("Home")
        page.select_option("#speed", "0.1")
        t0 = page.evaluate("document.getElementById('play').click(), performance.now()")
        page.wait_for_timeout(500)
        t1, advanced = page.evaluate("[performance.now(), (document.getElementById('play').click(), report.frame)]")
        fps = page.evaluate("D.fps")
        assert advanced <= (t1 - t0) / 1000 * fps * 0.1 + 1
        _in_view_every_frame(page)
        page.keyboard.press("Home")
        _shot(page, "sample-take")
        assert errors == [] and outside == []
        assert int(page.evaluate("document.body.dataset.drawn")) > 20
        for chart in ("angles", "speed-chart"):
            axes = _chart_axes(page, chart)
            assert axes["x"] == "time (s)" and "(" in axes["y"] and axes["legend"], axes
        assert page.evaluate("getComputedStyle(document.getElementById('errors-section')).display") == "none"


def test_a_lab_capture_shows_labels_against_detections(lab_report):
    with _page(lab_report, "lab") as (page, errors, outside):
        names = _chart_axes(page, "timeline")["names"]
        assert {"hit", "missed", "false alarm"} & set(names), names
        assert "hit" in names
        rows = page.evaluate("document.getElementById('timeline').layout.yaxis.categoryarray")
        assert any(r.startswith("simulated: ") for r in rows) and any(r.startswith("detected: ") for r in rows)
        # the row labels are in the left margin, not under the bars
        assert page.evaluate("document.getElementById('timeline')._fullLayout._size.l") >= 100
        for chart in ("error-joints", "error-time", "joint-error", "angles", "jitter"):
            axes = _chart_axes(page, chart)
            assert axes["y"] and axes["legend"] and set(axes["names"]) >= {"raw", "cleaned"}, (chart, axes)
        assert (
            _chart_axes(page, "error-time")["x"] == "time (s)" and _chart_axes(page, "joint-error")["x"] == "time (s)"
        )
        # another joint: its own error over time
        page.select_option("#joint", "right_forearm_joint")
        assert "right_forearm" in page.evaluate("document.getElementById('joint-error').layout.title.text")
        # clicking the timeline seeks there
        tl = page.locator("#timeline").bounding_box()
        size = page.evaluate("document.getElementById('timeline')._fullLayout._size")
        page.mouse.click(tl["x"] + size["l"] + size["w"] * 0.5, tl["y"] + size["t"] + 5)
        half = page.evaluate("report.frames") / 2
        assert abs(page.evaluate("report.frame") - half) < 0.1 * half
        _in_view_every_frame(page)
        _shot(page, "lab-capture")
        assert errors == [] and outside == []


def test_a_bandai_bvh_draws_bones_only_and_keeps_the_body_in_view(tmp_path):
    clip = MOCAP / "bandai1_walk_normal_001.bvh"  # its joint_Root stays put while the hips walk 8 m
    if not clip.exists():
        pytest.skip(f"shared mocap clip not found at {clip}")
    path = tmp_path / "bandai.html"
    lab_files.report_file(clip, path)
    with _page(path, "bandai") as (page, errors, outside):
        # joint_Root stays at the origin while the hips travel: no line between them
        bones = page.evaluate("D.bones.map(([j, p]) => [D.joints[j], D.joints[p]])")
        assert ["Hips", "joint_Root"] not in bones and ["Spine", "Hips"] in bones
        rows = page.evaluate("document.getElementById('timeline').layout.yaxis.categoryarray")
        assert "detected: left leg" in rows  # body parts found from Bandai's names
        _in_view_every_frame(page)
        _shot(page, "bandai-bvh")
        assert errors == [] and outside == []


def test_the_in_view_check_can_fail(tmp_path):
    """Zoomed far in, the body leaves the canvas: the check sees it."""
    path = tmp_path / "sample.html"
    lab_files.report_file(sample_take(seconds=1.0), path)
    with _page(path, "zoomed") as (page, _, _):
        box = page.locator("#view").bounding_box()
        page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
        for _ in range(5):
            page.mouse.wheel(0, -600)
        with pytest.raises(AssertionError):
            _in_view_every_frame(page)


def test_a_z_up_bvh_stands_up_in_the_report(tmp_path):
    """A +Z-up file (AnimatedDrawings', pybvh's) is read upright (the up axis guessed from
    the figure), so its report shows it standing, in view on every frame."""
    from test_figure_guess import _variant

    clip = MOCAP / "bandai1_walk_normal_001.bvh"
    if not clip.exists():
        pytest.skip(f"shared mocap clip not found at {clip}")
    zup = tmp_path / "zup.bvh"
    _variant(str(clip), zup, 0.01, z_up=True)  # centimetres, +Z up
    path = tmp_path / "zup.html"
    lab_files.report_file(zup, path)
    with _page(path, "z-up") as (page, errors, outside):
        head_y, foot_y = page.evaluate(
            "[point('raw', 0, D.joints.indexOf('Head'))[1], point('raw', 0, D.joints.indexOf('Foot_L'))[1]]"
        )
        assert head_y - foot_y > 1.0  # metres: the head well above the feet, +Y up
        _in_view_every_frame(page)
        _shot(page, "z-up-bvh")
        assert errors == [] and outside == []
