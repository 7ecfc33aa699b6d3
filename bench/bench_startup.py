"""Start-up time of the command line: ``armocap --help`` against bare Python and
Python importing numpy, measured in the same run (median of N runs each).

    python bench/bench_startup.py [--runs 15]

Target (issue 12): ``armocap --help`` <= 0.2 s; the library's heavy modules (numpy,
scipy, polars) load when a command runs, not for help.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time

TARGET_S = 0.2


def median_seconds(cmd: list[str], runs: int) -> float:
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        subprocess.run(cmd, stdout=subprocess.DEVNULL, check=True)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=15)
    args = ap.parse_args()
    rows = [
        ("python -c pass", [sys.executable, "-c", "pass"]),
        ("python -c 'import numpy'", [sys.executable, "-c", "import numpy"]),
        ("armocap --help", [sys.executable, "-m", "armocap", "--help"]),
        ("armocap convert --help", [sys.executable, "-m", "armocap", "convert", "--help"]),
    ]
    base = None
    print(f"{'command':<28}{'median s':>10}{'x bare python':>15}")
    for label, cmd in rows:
        s = median_seconds(cmd, args.runs)
        base = base or s
        print(f"{label:<28}{s:>10.3f}{s / base:>15.1f}")
    help_s = median_seconds(rows[2][1], args.runs)
    print(f"\narmocap --help: {help_s:.3f} s, target <= {TARGET_S} s: {'ok' if help_s <= TARGET_S else 'MISSED'}")


if __name__ == "__main__":
    main()
