"""Batch throughput: files per minute for many short takes at --jobs 1 and 2, and through
a local Dask cluster of 2 worker processes, with each engine's per-file overhead; and
the per-core rate in capture seconds per second, for sizing a cluster.

    python bench/bench_batch.py [--files 200] [--seconds 1] [--clean] [--to bvh]

Per-file overhead is the core time an engine spends outside the work itself:
(jobs x wall time - the sum of the files' own processing times) / files.
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path

from armocap import sample_take, save_take
from armocap.batch import Settings, output_kinds, run_batch
from armocap.clean.pipeline import CleanOptions
from armocap.convert import ConvertOptions


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--files", type=int, default=200)
    ap.add_argument("--seconds", type=float, default=1.0, help="length of each take")
    ap.add_argument("--clean", action="store_true")
    ap.add_argument("--to", default="bvh")
    ap.add_argument("--no-dask", action="store_true")
    args = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="armocap-bench-batch-"))
    try:
        src = work / "in"
        src.mkdir()
        take = sample_take(seconds=args.seconds)
        for i in range(args.files):
            save_take(take, src / f"take{i:04d}.take.bin")
        capture_s = args.files * take.duration
        print(
            f"{args.files} takes of {take.duration:.2f} s ({take.n_frames} frames, 91 joints) -> {args.to}"
            f"{', cleaned' if args.clean else ''}"
        )
        print(f"{'engine':<26}{'files/min':>10}{'x jobs 1':>10}{'overhead ms/file':>18}{'capture s per core s':>22}")
        base = None
        engines = [("processes, --jobs 1", 1, None), ("processes, --jobs 2", 2, None)]
        cluster = None
        if not args.no_dask:
            # started here, as a running cluster would be: its start-up is printed apart
            from distributed import LocalCluster

            t0 = time.perf_counter()
            cluster = LocalCluster(
                n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
            )
            startup = time.perf_counter() - t0
            engines.append(("Dask, 2 worker processes", 2, cluster.scheduler_address))
        for label, jobs, scheduler in engines:
            out = work / f"out-{jobs}-{scheduler}"
            settings = Settings(
                tuple(output_kinds(args.to)),
                ConvertOptions(),
                CleanOptions() if args.clean else None,
                None,
                None,
                "m",
                None,
                False,
                str(out),
            )
            t0 = time.perf_counter()
            result = run_batch([str(src)], settings, jobs=jobs, scheduler=scheduler)
            wall = time.perf_counter() - t0
            assert not result.failed, result.failed[:1]
            busy = sum(r["seconds"] for r in result.records)
            rate = 60 * args.files / wall
            base = base or rate
            overhead_ms = 1000 * (jobs * wall - busy) / args.files
            print(f"{label:<26}{rate:>10.0f}{rate / base:>10.2f}{overhead_ms:>18.1f}{capture_s / busy:>22.0f}")
        if cluster is not None:
            cluster.close()
            print(f"(the local Dask cluster took {startup:.1f} s to start; `--scheduler local` pays it once a batch)")
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
