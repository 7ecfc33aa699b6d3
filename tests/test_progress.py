"""What a long command says while it works, in a real pseudo-terminal: each stage of
reading, converting, cleaning (by stage) and writing is named on the terminal; nothing
of it with --json or when stderr is not a terminal."""

import json
import os
import pty
import select
import subprocess
import sys

import pytest

from armocap import sample_take, save_take


def _in_terminal(args, stdout_pipe=False, timeout=300):
    """(what the terminal showed, stdout if piped, exit status): the command with stderr
    (and stdout, unless piped) on a pseudo-terminal."""
    master, slave = pty.openpty()
    proc = subprocess.Popen(
        [sys.executable, "-m", "armocap", *map(str, args)],
        stdin=slave,
        stdout=subprocess.PIPE if stdout_pipe else slave,
        stderr=slave,
        env={**os.environ, "COLUMNS": "120"},
    )
    os.close(slave)
    shown = b""
    while True:
        ready, _, _ = select.select([master], [], [], timeout)
        if not ready:
            proc.kill()
            pytest.fail("the command went silent")
        try:
            chunk = os.read(master, 65536)
        except OSError:  # the terminal closed: the command is done
            break
        if not chunk:
            break
        shown += chunk
    out = proc.stdout.read().decode() if stdout_pipe else None
    proc.wait(timeout)
    os.close(master)
    return shown.decode(errors="replace"), out, proc.returncode


@pytest.fixture(scope="module")
def take(tmp_path_factory):
    path = tmp_path_factory.mktemp("progress") / "walk.take.jsonl"
    save_take(sample_take(seconds=3.0), path)
    return path


def test_clean_names_each_stage_on_a_terminal(take, tmp_path):
    shown, _, status = _in_terminal(["clean", take, "-o", tmp_path / "c.bvh"])
    assert status == 0, shown
    for words in (
        "reading walk.take.jsonl",
        "cleaning (offline preset)",
        "cleaning: finding glitches",
        "cleaning: smoothing",
        "cleaning: planting the feet",
        "writing c.bvh",
    ):
        assert f"{words} ..." in shown, (words, shown)
    # (no "filling gaps": a 3-second sample has nothing to fill)
    assert "\x1b[K" in shown  # each stage overwrites the last, and the line is cleared at the end
    assert shown.rstrip().endswith("wrote " + str(tmp_path / "c.bvh"))


def test_convert_names_its_stages(take, tmp_path):
    shown, _, status = _in_terminal(["convert", take, "-o", tmp_path / "c.glb"])
    assert status == 0, shown
    assert "converting walk.take.jsonl ..." in shown and "writing c.glb ..." in shown


def test_json_and_pipes_stay_quiet(take, tmp_path):
    shown, out, status = _in_terminal(["clean", take, "-o", tmp_path / "c.bvh", "--json"], stdout_pipe=True)
    assert status == 0, shown
    assert " ..." not in shown and "\x1b[K" not in shown
    assert json.loads(out)["frames"] > 0  # stdout is one JSON document
    r = subprocess.run(
        [sys.executable, "-m", "armocap", "clean", str(take), "-o", str(tmp_path / "d.bvh")],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0 and " ..." not in r.stderr and "\x1b[K" not in r.stderr


def test_the_lab_commands_and_info_say_what_they_do(take, tmp_path):
    shown, _, status = _in_terminal(["report", take, "-o", tmp_path / "r.html"])
    assert status == 0 and "making the report of walk.take.jsonl ..." in shown, shown
    assert "reading walk.take.jsonl ..." in _in_terminal(["info", take])[0]
    shown, out, status = _in_terminal(["info", take, "--json"], stdout_pipe=True)
    assert status == 0 and " ..." not in shown and json.loads(out)["frames"] > 0
