"""Start-up and fixed cost of a process, measured from outside as a user waits for it:
whole ``armocap`` processes against ``python -c "import numpy"`` measured in the same
rounds (the machine's speed wanders, so the targets are checked as ratios too).

    python bench/bench_startup.py [--rounds 3] [--first-run] [--check]

Each row is the median of ``--rounds`` interleaved rounds (every command once a round,
in turn), its peak resident memory read from the kernel (``ru_maxrss``); the ratio is
the median of each round's command / floor. The children load Python's bytecode from a
cache of the bench's own (an installed package has its ``.pyc`` files; the
``PYTHONDONTWRITEBYTECODE`` of a development shell would add the compiling of armocap's
sources to every run), warmed by one run of each command before the clock.

Targets: issue 12, ``armocap --help`` <= 0.2 s; issue 31, the fixed cost of ``convert``
of the sample take <= 0.4 s and <= 4x the floor, of ``clean`` of the sample take <= 0.6 s
and <= 6x. ``--first-run`` also runs each command once with an empty numba cache (as
the first run after an install) and prints what that run paid beyond a warm one
(issue 31: no command pays more than 3 s compiling). ``--check`` exits with status 1
when a target is missed. Figures: docs/speed.md.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HELP_TARGET_S = 0.2
# (seconds, x the floor) for the fixed cost of a command on the sample take (issue 31)
CONVERT_TARGET = (0.4, 4.0)
CLEAN_TARGET = (0.6, 6.0)
FIRST_RUN_COMPILE_S = 3.0  # what the first run after an install may pay beyond a warm run


def run(cmd: list[str], env: dict) -> tuple[float, float, float]:
    """(wall seconds, CPU seconds (user + system), peak resident MB) of one child process
    running ``cmd``."""
    t0 = time.perf_counter()
    child = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(child.pid, 0)  # this child's own peak
    wall = time.perf_counter() - t0
    err = child.stderr.read().decode() if child.stderr else ""
    child.returncode = os.waitstatus_to_exitcode(status)
    if child.returncode:
        raise SystemExit(f"{' '.join(cmd)} failed ({child.returncode}): {err.strip()[-500:]}")
    return wall, usage.ru_utime + usage.ru_stime, usage.ru_maxrss / 1e3  # kilobytes on Linux


def verdict(ok: bool) -> str:
    return "MET" if ok else "MISSED"


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--first-run", action="store_true", help="also time each command on an empty numba cache")
    ap.add_argument("--check", action="store_true", help="exit with status 1 when a target is missed")
    args = ap.parse_args()
    py = sys.executable
    with tempfile.TemporaryDirectory() as tmp:
        env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
        env["PYTHONPYCACHEPREFIX"] = str(Path(tmp) / "pyc")
        out = str(Path(tmp) / "out.bvh")
        take = str(Path(tmp) / "sample.take.bin")
        run([py, "-m", "armocap", "convert", "--sample", "-o", take], env)  # the take clean reads
        rows = {
            "python -c pass": [py, "-c", "pass"],
            "python -c 'import numpy'": [py, "-c", "import numpy"],
            "armocap --help": [py, "-m", "armocap", "--help"],
            "armocap convert --sample": [py, "-m", "armocap", "convert", "--sample", "-o", out],
            "armocap clean sample.take.bin": [py, "-m", "armocap", "clean", take, "-o", out],
        }
        floor = "python -c 'import numpy'"
        for cmd in rows.values():  # bytecode cached, numba's cache filled if a command needs it
            run(cmd, env)
        walls: dict[str, list[float]] = {k: [] for k in rows}
        cpus: dict[str, list[float]] = {k: [] for k in rows}
        peaks: dict[str, list[float]] = {k: [] for k in rows}
        for _ in range(args.rounds):
            for label, cmd in rows.items():
                wall, cpu, peak = run(cmd, env)
                walls[label].append(wall)
                cpus[label].append(cpu)
                peaks[label].append(peak)
        ratio = {k: statistics.median(w / f for w, f in zip(walls[k], walls[floor])) for k in rows}
        wall = {k: statistics.median(v) for k, v in walls.items()}
        print(f"median of {args.rounds} interleaved rounds; ratio: x {floor} in the same round")
        # CPU seconds beside the wall: what the process itself spent, which other work on a
        # busy machine inflates less (the targets are on the wall clock)
        cpu = {k: statistics.median(v) for k, v in cpus.items()}
        print(f"{'command':<32}{'wall s':>8}{'x floor':>9}{'cpu s':>8}{'x floor':>9}{'peak MB':>9}")
        for label in rows:
            cpu_ratio = cpu[label] / cpu[floor]
            print(
                f"{label:<32}{wall[label]:>8.3f}{ratio[label]:>9.1f}{cpu[label]:>8.3f}{cpu_ratio:>9.1f}"
                f"{max(peaks[label]):>9.0f}"
            )
        checks = [(f"armocap --help <= {HELP_TARGET_S} s", wall["armocap --help"] <= HELP_TARGET_S)]
        for label, (seconds, times) in (
            ("armocap convert --sample", CONVERT_TARGET),
            ("armocap clean sample.take.bin", CLEAN_TARGET),
        ):
            checks.append((f"{label} <= {seconds} s", wall[label] <= seconds))
            checks.append((f"{label} <= {times:g}x the floor", ratio[label] <= times))
        if args.first_run:
            print("\nfirst run after an install (an empty numba cache), against the warm median:")
            for label in ("armocap convert --sample", "armocap clean sample.take.bin"):
                fresh = {**env, "NUMBA_CACHE_DIR": tempfile.mkdtemp(dir=tmp)}
                first, _, _ = run(rows[label], fresh)
                extra = max(0.0, first - wall[label])
                print(f"{label:<32}{first:>8.3f} s, {extra:.3f} s more")
                what = f"{label}: the first run pays <= {FIRST_RUN_COMPILE_S} s more"
                checks.append((what, extra <= FIRST_RUN_COMPILE_S))
        print()
        for what, ok in checks:
            print(f"{verdict(ok):<7}{what}")
        missed = [what for what, ok in checks if not ok]
    return 1 if args.check and missed else 0


if __name__ == "__main__":
    sys.exit(main())
