"""Peak memory of converting a long take to BVH, against the take's float32 size.

    python bench/bench_memory.py [--minutes 60] [--form .take.bin] [--joints all]

Writes a synthetic 60 fps, 91-joint take of the given length (the sample motion made
longer) in the given form, then runs ``armocap convert`` on it in a child process and
reads the child's peak resident memory (``ru_maxrss``). Target (issue 12): at most 2x the
take's float32 size (F x 91 x 16 x 4 bytes of joint transforms). Needs about 3x that
size free while writing the take.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

TARGET_RATIO = 2.0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--minutes", type=float, default=60.0)
    ap.add_argument("--form", default=".take.bin", choices=[".take.bin", ".take.jsonl"])
    ap.add_argument("--joints", default="all", choices=["body", "all"])
    args = ap.parse_args()
    folder = tempfile.mkdtemp(prefix="armocap-mem-")
    take_path = os.path.join(folder, "long" + args.form)
    # the take is made and written in a child too, so this process stays small
    make = (
        "import sys; from armocap import sample_take, save_take; "
        f"save_take(sample_take(seconds={args.minutes * 60.0}), {take_path!r})"
    )
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", make], check=True)
    frames = round(args.minutes * 60.0 * 60.0)
    float32_mb = frames * 91 * 16 * 4 / 1e6
    print(
        f"take: {frames} frames x 91 joints, {os.path.getsize(take_path) / 1e6:.0f} MB on disk, "
        f"{float32_mb:.0f} MB as float32 transforms (written in {time.perf_counter() - t0:.0f} s)"
    )
    out = os.path.join(folder, "long.bvh")
    t0 = time.perf_counter()
    cmd = [sys.executable, "-m", "armocap", "convert", take_path, "-o", out, "--joints", args.joints]
    child = subprocess.Popen(cmd, stdout=subprocess.DEVNULL)
    _, status, usage = os.wait4(child.pid, 0)  # this child's own peak, not the take writer's
    child.returncode = os.waitstatus_to_exitcode(status)
    if child.returncode:
        raise SystemExit(f"armocap convert failed ({child.returncode})")
    seconds = time.perf_counter() - t0
    peak_mb = usage.ru_maxrss / 1e3  # kilobytes on Linux
    ratio = peak_mb / float32_mb
    print(
        f"armocap convert {args.form} -> BVH ({args.joints} joints): {seconds:.1f} s, peak {peak_mb:.0f} MB = "
        f"{ratio:.2f}x the float32 size   target <= {TARGET_RATIO}x   {'ok' if ratio <= TARGET_RATIO else 'MISSED'}"
    )
    for f in (take_path, out):
        os.remove(f)
    os.rmdir(folder)


if __name__ == "__main__":
    main()
