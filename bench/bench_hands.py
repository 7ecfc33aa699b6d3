"""The wrist and finger solver (extremities.hands): error against noise, and its cost a
frame on serve's path.

    python bench/bench_hands.py [--images 200] [--cost-only] [--arms]

1. Accuracy: random wrist poses (twist +-60, deviation +-15, flexion +-45 degrees) and
   random finger curls on the sample take's hands, seen by a camera 2.2 m in front of
   them (1920 x 1440, f = 1500 px: the hand about 130 px long), Gaussian pixel noise of
   each size on every point; each image on its own (more than the prior's reach apart).
   Printed: the wrist's median and p90 angle to the truth, the fingers' median joint
   angle error, with 21 points and with tyrax-mocap's five.
2. Cost: LiveHands.step over a 60 fps sequence with an image every second frame
   (30 Hz, both hands, 21 points): per-frame p50, p99 and the image frames' p99;
   ``--arms``: with the arms corrected too (HandOptions.arms).
Synthetic observations (tests/hand_scenes.py), not a device's: numbers are printed,
never asserted.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

from armocap import sample_take
from armocap.convert import ConvertOptions, take_to_motion
from armocap.extremities.hands import HandOptions, LiveHands, solve_hands
from armocap.transforms import quat_angle
from armocap.vision import HAND_POINTS, TYRAX_HAND_POINTS

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))
from hand_scenes import curled, front_camera, joint, observe, posed, quats, wrist_error  # noqa: E402

NOISE_PX = (0.0, 0.5, 1.0, 2.0, 3.0, 5.0)


def accuracy(n_images: int) -> None:
    take = sample_take(seconds=n_images / 30.0 + 0.5, fps=30.0)
    motion = take_to_motion(take, ConvertOptions.as_captured("all"))
    rng = np.random.default_rng(0)
    frames = np.arange(2, motion.n_frames - 2, max(1, (motion.n_frames - 4) // n_images))[:n_images]
    n = len(frames)
    left = quats(rng.uniform([-60, -15, -45], [60, 15, 45], (n, 3)))
    right = quats(rng.uniform([-60, -15, -45], [60, 15, 45], (n, 3)))
    fingers = {}
    for side in ("left", "right"):
        for k in range(n):
            curls = {f: tuple(rng.uniform(0, [60, 80, 50])) for f in ("Index", "Mid", "Ring", "Pinky")}
            for name, q in curled(motion, side, curls, thumb=tuple(rng.uniform(0, [40, 40, 40]))).items():
                fingers.setdefault(name, np.zeros((n, 4)))[k] = q[0]
    truth = posed(motion, frames, {"left": left, "right": right}, fingers)
    cams = [front_camera(motion, f) for f in frames]
    options = HandOptions(prior_s=0.0)  # each image on its own

    def frozen(names) -> np.ndarray:
        idx = [joint(motion, m) for m in names]
        return np.degrees(quat_angle(motion.rotations[frames][:, idx], truth[frames][:, idx])).ravel()

    frozen_w, frozen_f = frozen(["left_hand_joint", "right_hand_joint"]), frozen(list(fingers))
    print(f"{n} images a row, both hands; errors in degrees")
    print(
        f"frozen (the captured pose): wrist median {np.median(frozen_w):.1f}, p90 {np.percentile(frozen_w, 90):.1f}; "
        f"finger joints median {np.median(frozen_f):.1f}, p90 {np.percentile(frozen_f, 90):.1f}"
    )
    print("| points | noise px | wrist median | wrist p90 | finger joints median | finger joints p90 |")
    print("|---|---|---|---|---|---|")
    for points, label in ((HAND_POINTS, "21"), (TYRAX_HAND_POINTS, "5 (tyrax)")):
        for noise in NOISE_PX:
            observe(take, motion, truth, frames, cams, noise_px=noise, seed=int(10 * noise), points=points)
            sol = solve_hands(motion, take, options)
            w = np.concatenate([wrist_error(sol, motion, truth, frames, s) for s in ("left", "right")])
            f_err = []
            for name in fingers:
                c = list(sol.joints).index(joint(motion, name))
                f_err.append(np.degrees(quat_angle(sol.rotations[frames, c], truth[frames, joint(motion, name)])))
            fe = np.concatenate(f_err)
            print(
                f"| {label} | {noise:g} | {np.median(w):.2f} | {np.percentile(w, 90):.2f} | "
                f"{np.median(fe):.1f} | {np.percentile(fe, 90):.1f} |"
            )


def cost(arms: bool = False) -> None:
    take = sample_take(seconds=10.0, fps=60.0)
    motion = take_to_motion(take, ConvertOptions.as_captured("all"))
    frames = np.arange(1, motion.n_frames - 1, 2)
    rng = np.random.default_rng(1)
    eul = np.cumsum(rng.normal(0, 2, (len(frames), 3)), axis=0).clip(-40, 40)
    truth = posed(motion, frames, {"left": quats(eul), "right": quats(-eul)})
    cams = [front_camera(motion, f) for f in frames]
    obs = observe(take, motion, truth, frames, cams, noise_px=1.0)
    rows = [obs.rows(slice(k, k + 1)) if obs.present[k] else None for k in range(take.n_frames)]
    t0 = float(take.times[0])
    for _ in range(2):  # the first run compiles (or loads the cache) and warms up
        live = LiveHands(motion.skeleton, motion.fps, take, HandOptions(arms=arms), t0=t0)
        wall = np.zeros(motion.n_frames)
        cpu = np.zeros(motion.n_frames)
        for k in range(motion.n_frames):
            a, c = time.perf_counter(), time.thread_time()
            live.step(t0 + k / motion.fps, motion.rotations[k], motion.translations[k, 0], rows[k])
            wall[k], cpu[k] = time.perf_counter() - a, time.thread_time() - c
    with_image = np.array([r is not None for r in rows[: motion.n_frames]])
    print(
        f"\nLiveHands.step{' with the arms' if arms else ''}, {motion.n_frames} frames at 60 fps, an image "
        "(2 hands, 21 points) every 2nd frame:"
    )
    # the thread's CPU time as well as the wall clock: on a shared machine the wall
    # clock counts the time other processes held the core
    for label, spent in (("wall", wall), ("thread CPU", cpu)):
        ms = spent * 1e3
        print(
            f"{label}: per frame p50 {np.percentile(ms, 50):.3f} ms, p99 {np.percentile(ms, 99):.3f} ms; "
            f"image frames p50 {np.percentile(ms[with_image], 50):.3f}, p99 {np.percentile(ms[with_image], 99):.3f}; "
            f"frames without p50 {np.percentile(ms[~with_image], 50):.3f}, p99 {np.percentile(ms[~with_image], 99):.3f}"
        )


def machine() -> None:
    """How loaded this machine is: a 3-element ndarray.all(), about 1 us on an idle core."""
    a = np.ones(3)
    spent = []
    for _ in range(2000):
        c = time.thread_time_ns()
        for _ in range(10):
            a.all()
        spent.append((time.thread_time_ns() - c) / 10)
    print(f"(reference: ndarray.all() of 3 elements took {np.median(spent) / 1e3:.2f} us of thread CPU here)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--images", type=int, default=200)
    ap.add_argument("--cost-only", action="store_true", help="skip the accuracy table")
    ap.add_argument("--arms", action="store_true", help="time the live hands with the arms corrected too")
    args = ap.parse_args()
    if not args.cost_only:
        accuracy(args.images)
    cost(args.arms)
    machine()


if __name__ == "__main__":
    main()
