"""Detecting ARKit's misdetections in a motion: per frame and joint, how far to trust it.

Tests, each on rotations (sign-continuous quaternions) or root positions, never on
Euler channels:
- Hampel: a joint's rotation strays from the median rotation of a window around it
  by more than ``k`` robust deviations (and more than a floor angle);
- speed: angular speed beyond what a human joint reaches;
- root: the root's position strays from its windowed median (jumps);
- whole body: the root's heading strays from its windowed median (heading flips,
  sudden body turns) - the root's Hampel test;
- limits: a knee or elbow bent about the wrong axis or backwards;
- swaps: the left and right knees (or hands) on the wrong sides of the body.
Lost tracking (from the take) counts as untrusted too.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import arkit
from ..errors import check_ranges
from ..machine import rows_on_cores, worker_pool
from ..motion import Motion
from ..skeleton import forward_kinematics
from ..transforms import (
    IDENTITY,
    compiled_rows,
    quat_angle,
    quat_apply,
    quat_continuous,
    quat_inverse,
    quat_multiply,
    quat_slerp,
    quat_step_angles,
    quat_to_rotvec,
)
from ..windows import frame_median, windowed_median
from .depth import DEPTH_COS, DEPTH_PRIOR

ABRUPT_REACH = 2  # frames either side of a Hampel run in which its abrupt start or end may be
# a clean capture's sharpest bends (a rotation from the midpoint of its neighbours) at
# 60 fps: a dance's turning points, resampled from 30 fps, reach 11 degrees
ABRUPT_FLOOR_DEG, ABRUPT_FLOOR_FPS = 12.0, 60.0


@dataclass
class DetectParams:
    window_s: float = 0.3  # Hampel window (whole width)
    k: float = 4.0  # robust deviations
    floor_deg: float = 10.0  # never flag a deviation smaller than this
    root_floor_m: float = 0.06
    max_speed: float = 25.0  # rad/s; fast human limbs reach about 15-20
    hinge_off_axis_deg: float = 50.0
    jump_deg: float = 20.0  # a step between frames this large (and well above the noise) is a jump ...
    jump_noise_k: float = 6.0
    return_ratio: float = 0.6  # ... and a glitch if a later jump brings it back this close
    max_glitch_s: float = 1.0
    path_ratio: float = 0.4  # inside a glitch, frames this close to the path across it are right
    jump_m: float = 0.06  # the same for root position
    depth_cos: float = DEPTH_COS  # a limb this near the camera's ray may be reflected (clean.depth)
    depth_prior: float = DEPTH_PRIOR  # radians a frame: the cost of believing a reflection
    chunk: int = 4096

    def check(self) -> None:
        POS, NONNEG, UNIT = (("gt", 0.0), None), (0.0, None), (0.0, 1.0)
        check_ranges(
            "glitch detection",
            self,
            {
                "window_s": POS,
                "k": POS,
                "floor_deg": NONNEG,
                "root_floor_m": NONNEG,
                "max_speed": POS,
                "hinge_off_axis_deg": (0.0, 180.0),
                "jump_deg": POS,
                "jump_noise_k": POS,
                "return_ratio": UNIT,
                "max_glitch_s": POS,
                "path_ratio": UNIT,
                "jump_m": POS,
                "depth_cos": UNIT,
                "depth_prior": NONNEG,
                "chunk": (1, None),
            },
        )


@dataclass
class Detection:
    """confidence (F, J) in [0, 1] (1: trusted); glitch (F, J) bools (any test failed);
    reasons: test name -> (F, J) bools."""

    confidence: np.ndarray
    glitch: np.ndarray
    reasons: dict
    segments: list = field(default_factory=list)  # (joint, first, end) of paired-jump glitches
    root_segments: list = field(default_factory=list)  # (first, end) of root position jumps

    def glitch_frames(self) -> np.ndarray:
        return np.asarray(self.glitch.any(axis=1))


def detect(
    motion: Motion, lost: np.ndarray | None = None, params: DetectParams | None = None, camera: np.ndarray | None = None
) -> Detection:
    """Detect glitches in ``motion`` (BVH-space rotations, metres).

    Args:
        motion: the motion, F frames, J joints.
        lost: (F,) bools, frames without tracking (from the take), or None.
        camera: (3,) the camera's position in the motion's world, if known: enables
            the depth test (limbs reflected along the camera's ray); the other tests
            then look at the motion with those reflections undone, as cleaning does.
    """
    p = params or DetectParams()
    p.check()
    depth_mask = None
    if camera is not None:
        from .depth import resolve_depth

        motion, depth_mask = resolve_depth(motion, np.asarray(camera, float), p.depth_cos, p.depth_prior)
    q = quat_continuous(motion.rotations, axis=0)
    n_frames, n_joints = q.shape[:2]
    half = max(2, int(round(p.window_s * motion.fps / 2)))
    # the tests are independent: the others run beside this thread's (numpy and the
    # compiled loops release the GIL), which does the longest chain - the deviation from
    # the window median, then its outliers - splitting its own work over the cores
    with worker_pool(2) as pool:
        swap_job = pool.submit(_swaps, motion)
        side_job = pool.submit(_side_tests, motion, q, half, p)
        dev = _deviation_from_median(q, half, p.chunk)  # (F, J) radians
        reasons = {"hampel": _abrupt_runs(q, _hampel(dev, half, p.k, np.radians(p.floor_deg)), motion.fps, p)}
        side, segments = side_job.result()
        reasons.update(side)
        reasons["swap"] = swap_job.result()
    root_jumps, root_segments = _position_jump_segments(motion.translations[:, 0], motion.fps, p)
    reasons["root"][:, 0] |= root_jumps
    if depth_mask is not None:
        reasons["depth"] = depth_mask
    if lost is not None:
        reasons["lost"] = np.broadcast_to(np.asarray(lost, bool)[:, None], (n_frames, n_joints)).copy()
    # the reasons in the order they have always been listed
    order = ["hampel", "speed", "root", "jump", "depth", "limits", "swap", "lost"]
    reasons = {key: reasons[key] for key in order if key in reasons}
    glitch = np.any(list(reasons.values()), axis=0)
    # confidence: falls off with the robust deviation, zero where a test failed
    scale = np.radians(p.floor_deg)
    confidence = np.exp(-0.5 * (dev / scale) ** 2) * ~glitch
    return Detection(confidence, glitch, reasons, segments, root_segments)


def _side_tests(motion: Motion, q: np.ndarray, half: int, p: DetectParams) -> tuple[dict[str, np.ndarray], list]:
    """The tests that read the step angles (the quick ones and the jumps), and the jump
    segments found."""
    steps = quat_step_angles(q)  # (F, J) radians
    reasons = _other_tests(motion, q, steps, half, p)
    reasons["jump"], segments = _jump_segments(q, steps, motion.fps, p)
    return reasons, segments


def _other_tests(motion: Motion, q: np.ndarray, steps: np.ndarray, half: int, p: DetectParams) -> dict[str, np.ndarray]:
    """The quick tests: one-frame speed spikes (from ``steps``, quat_step_angles of
    ``q``), the root's outliers, hinges bent off their axis."""
    n_frames, n_joints = q.shape[:2]
    reasons = {}
    fast = steps * motion.fps > p.max_speed
    # a one-frame spike is fast going in and coming out; longer stretches are the
    # jump test's
    spike = np.zeros_like(fast)
    spike[:-1] = fast[:-1] & fast[1:]
    reasons["speed"] = spike
    root = motion.translations[:, 0]
    root_dev = np.linalg.norm(root - windowed_median(root[:, None], half, p.chunk)[:, 0], axis=-1)
    reasons["root"] = np.zeros((n_frames, n_joints), bool)
    reasons["root"][:, 0] = _hampel(root_dev[:, None], half, p.k, p.root_floor_m)[:, 0]
    reasons["limits"] = _hinge_violations(motion, q, np.radians(p.hinge_off_axis_deg))
    return reasons


def _deviation_from_median(q: np.ndarray, half: int, chunk: int) -> np.ndarray:
    """(F, J) geodesic angle between each rotation and its window's median rotation
    (the normalized component-wise median of sign-continuous quats: robust to the
    outliers it is meant to find)."""
    med = windowed_median(q, half, chunk)
    if compiled_rows(med.size // 4):  # the two steps below as one compiled loop
        from ..frame_kernels import _angle_to_direction

        rows = [np.ascontiguousarray(x).reshape(-1, 4) for x in (q, med)]
        return rows_on_cores(_angle_to_direction, None, *rows).reshape(q.shape[:-1])
    med /= np.linalg.norm(med, axis=-1, keepdims=True)
    return quat_angle(q, med)


def _hampel(dev: np.ndarray, half: int, k: float, floor: float) -> np.ndarray:
    """(F, J) deviations -> (F, J) outliers: above k robust sds of the window and above floor."""
    mad = windowed_median(dev[..., None], half, 4096)[..., 0]
    return dev > np.maximum(k * 1.4826 * mad + frame_median(dev)[None], floor)


def _abrupt_runs(q: np.ndarray, outliers: np.ndarray, fps: float, p: DetectParams) -> np.ndarray:
    """The (F, J) Hampel ``outliers`` of sign-continuous ``q`` (F, J, 4) kept only where
    their run (consecutive frames of one joint) starts or ends abruptly: within
    ABRUPT_REACH frames of it the rotation bends away from the midpoint of its two
    neighbours by more than ``k`` robust deviations of that joint's bends and more than
    ABRUPT_FLOOR_DEG at ABRUPT_FLOOR_FPS (scaled by the rate). A glitch arrives and
    leaves in a frame; a fast real motion's turning point, which strays as far from the
    window's median (up to 50 degrees in a dance), bends smoothly (clean studio mocap
    had 23 % of its frames flagged)."""
    if not outliers.any() or len(q) < 3:
        return outliers
    from scipy import ndimage

    mid = q[:-2] + q[2:]
    mid /= np.maximum(np.linalg.norm(mid, axis=-1, keepdims=True), 1e-12)
    bend = np.zeros(q.shape[:2])
    bend[1:-1] = quat_angle(q[1:-1], mid)
    mad = frame_median(np.abs(bend - frame_median(bend)[None]))
    # the floor: what a clean capture's sharpest turn bends at this rate (a 30 fps
    # file's turns, seen in half as many frames, bend about twice as far a frame)
    floor = np.radians(ABRUPT_FLOOR_DEG) * ABRUPT_FLOOR_FPS / fps
    abrupt = bend > np.maximum(p.k * 1.4826 * mad + frame_median(bend), floor)[None]
    abrupt = ndimage.binary_dilation(abrupt, structure=np.ones((2 * ABRUPT_REACH + 1, 1), bool))
    runs, count = ndimage.label(outliers, structure=np.array([[0, 1, 0], [0, 1, 0], [0, 1, 0]], bool))
    keep = np.zeros(count + 1, bool)
    keep[1:] = ndimage.maximum(abrupt, runs, np.arange(1, count + 1)).astype(bool)
    return keep[runs] & outliers


def _jump_segments(
    q: np.ndarray, steps: np.ndarray, fps: float, p: DetectParams
) -> tuple[np.ndarray, list[tuple[int, int, int]]]:
    """(F, J) frames between a jump away and a jump back (a misdetection that lasted a
    while: a mirrored limb, a wrong pose behind the torso, a flipped heading), and the
    segments found: (joint, first frame, end frame exclusive). ``steps``: (F, J)
    quat_step_angles of ``q``.

    A jump is a step between frames larger than ``jump_deg`` and than ``jump_noise_k``
    robust deviations of the joint's steps. It is a glitch when, within
    ``max_glitch_s``, a later jump lands the joint back near where it was before:
    closer than ``return_ratio`` of the first jump's size."""
    n_frames, n_joints = steps.shape
    typical = frame_median(steps)
    mad = frame_median(np.abs(steps - typical)) * 1.4826
    thresh = np.maximum(np.radians(p.jump_deg), typical + p.jump_noise_k * mad)
    # a jump stands out from the steps around it; fast but smooth motion does not
    half = max(2, int(round(0.08 * fps)))
    around = windowed_median(steps[..., None], half, p.chunk)[..., 0]
    isolated = (steps > thresh[None]) & (steps > 3.0 * around)
    out = np.zeros((n_frames, n_joints), bool)
    segments: list[tuple[int, int, int]] = []
    max_len = int(p.max_glitch_s * fps)
    for j in range(n_joints):  # a loop over joints and their few jumps, not over frames
        jumps = np.flatnonzero(isolated[:, j])
        i = 0
        while i < len(jumps):
            s = jumps[i]
            size = steps[s, j]
            before = q[s - 1, j]
            end = _jump_back(q[:, j], steps[:, j], jumps[i + 1 :], s, max_len, p.return_ratio)
            if end is None:
                i += 1
                continue
            # a glitch that came and went more than once: the jumps inside toggle
            # between wrong and right; frames that follow the path from before to
            # after are right either way
            inner = jumps[(jumps > s) & (jumps < end)]
            inside = np.arange(s, end)
            wrong = np.ones(len(inside), bool)
            if len(inner) % 2 == 0 and len(inner):
                edges = np.concatenate([[s], inner, [end]])
                wrong[:] = False
                for a, b in zip(edges[0::2], edges[1::2]):
                    wrong[a - s : b - s] = True
            alpha = (inside - (s - 1)) / (end - (s - 1))
            path = quat_slerp(
                np.broadcast_to(before, (len(inside), 4)), np.broadcast_to(q[end, j], (len(inside), 4)), alpha
            )
            off = quat_angle(path, q[inside, j])
            out[inside, j] = wrong & (off > p.path_ratio * size)
            if len(inner) % 2 == 0 and len(inner):
                segments += [(j, int(a), int(b)) for a, b in zip(edges[0::2], edges[1::2])]
            else:
                segments.append((j, int(s), int(end)))
            i = int(np.searchsorted(jumps, end))
    return out, segments


def _jump_back(q: np.ndarray, steps: np.ndarray, later: np.ndarray, s: int, max_len: int, return_ratio: float):
    """The first of the ``later`` jumps (frame indices) of one joint's (F, 4) rotations
    that ends the jump away at frame ``s``, within ``max_len`` frames, or None. A jump
    ends it by landing back near the pose before ``s`` (closer than ``return_ratio`` of
    the jump's size, allowing for the motion meanwhile) or by undoing the jump away (a
    step of about its size that turns it back)."""
    size = steps[s]
    before = q[s - 1]
    out_step = quat_multiply(quat_inverse(before), q[s])
    for e in later:
        if e - s > max_len:
            return None
        back = float(quat_angle(before, q[e]))
        undo = quat_multiply(out_step, quat_multiply(quat_inverse(q[e - 1]), q[e]))
        similar = 0.6 * size < steps[e] < 1.6 * size
        if (similar and float(quat_angle(undo, IDENTITY)) < 0.8 * size) or back < return_ratio * size:
            return int(e)
    return None


def _position_jump_segments(x: np.ndarray, fps: float, p: DetectParams) -> tuple[np.ndarray, list[tuple[int, int]]]:
    """(F,) root frames between a jump of its position and a jump back (as above), and
    the segments found: (first frame, end frame exclusive)."""
    steps = np.zeros(len(x))
    steps[1:] = np.linalg.norm(np.diff(x, axis=0), axis=-1)
    mad = np.median(np.abs(steps - np.median(steps))) * 1.4826
    thresh = max(p.jump_m, np.median(steps) + p.jump_noise_k * mad)
    jumps = np.flatnonzero(steps > thresh)
    out = np.zeros(len(x), bool)
    segments: list[tuple[int, int]] = []
    max_len = int(p.max_glitch_s * fps)
    i = 0
    while i < len(jumps):
        s = jumps[i]
        size = steps[s]
        end = next(
            (e for e in jumps[i + 1 :] if e - s <= max_len and np.linalg.norm(x[e] - x[s - 1]) < p.return_ratio * size),
            None,
        )
        if end is None:
            i += 1
            continue
        out[s:end] = True
        segments.append((int(s), int(end)))
        i = int(np.searchsorted(jumps, end))
    return out, segments


def _hinge_violations(motion: Motion, q: np.ndarray, off_axis: float) -> np.ndarray:
    """Knees and elbows bent about another axis than their hinge, or backwards. The
    hinge is fitted to the take (the main axis of the joint's rotation vectors), so
    the test holds for any rest convention."""
    out = np.zeros(q.shape[:2], bool)
    for name in arkit.HINGE_JOINTS:
        if name not in motion.skeleton.names:
            continue
        j = motion.skeleton.names.index(name)
        v = quat_to_rotvec(q[:, j])
        angle = np.linalg.norm(v, axis=-1)
        if len(v) < 10 or np.median(angle) < np.radians(5):
            continue  # barely moves: no hinge to fit
        w, vecs = np.linalg.eigh(v.T @ v)
        axis = vecs[:, -1]
        along = v @ axis
        if np.median(along) < 0:
            axis, along = -axis, -along
        off = np.linalg.norm(v - along[:, None] * axis, axis=-1)
        typical_off = np.median(off)
        backwards = along < np.percentile(along, 2) - np.radians(30)
        out[:, j] = (off > typical_off + off_axis) | backwards
    return out


def _swaps(motion: Motion) -> np.ndarray:
    """Left and right knees (and hands) on the wrong side of the body's midline for a
    frame: their order along the hips' left axis reversed by more than 5 cm."""
    names = motion.skeleton.names
    out = np.zeros((motion.n_frames, len(names)), bool)
    pairs = [("left_leg_joint", "right_leg_joint"), ("left_forearm_joint", "right_forearm_joint")]
    if not all(a in names and b in names for a, b in pairs):
        return out
    ends = [names.index(n) for pair in pairs for n in pair]
    world_q, pos = forward_kinematics(motion.skeleton.parents, motion.rotations, motion.translations, targets=ends)
    left_axis = quat_apply(world_q[:, 0], np.array([1.0, 0.0, 0.0]))
    for a, b in pairs:
        ia, ib = names.index(a), names.index(b)
        side = np.sum((pos[:, ia] - pos[:, ib]) * left_axis, axis=-1)
        out[:, ia] = out[:, ib] = side < -0.05
    return out
