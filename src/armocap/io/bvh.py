"""BVH (Biovision Hierarchy) reading and writing, vectorized over frames and joints.

Conventions, as Blender's importer and MotionBuilder read them:
- rotation channels are intrinsic in the order they are listed: ``Zrotation
  Xrotation Yrotation`` means R = Rz @ Rx @ Ry (column vectors), in degrees;
- a joint's position channels replace its OFFSET, as Blender's importer reads them
  (files that put position channels on every joint, such as Bandai Namco's, repeat
  the offset in them). Readers disagree here: three.js's BVHLoader (r187) adds them
  to the OFFSET instead. armocap follows Blender and warns once per file that has
  position channels on a joint other than the root;
- rest frames are world-aligned: zero on every rotation channel is the rest pose;
- an End Site closes every leaf.
Files carry no unit: the reader scales to metres (``units``), the writer from them.
"""

from __future__ import annotations

import functools
import io
import os
import re
import warnings
from collections import deque
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..choices import BVH_UNITS
from ..errors import ArmocapError
from ..euler import ROTATION_ORDERS, euler_chunks
from ..finite import first_non_finite, motion_writer
from ..machine import worker_pool
from ..motion import EulerChannels, Motion, _quats_from_channels
from ..skeleton import MAX_JOINTS, Skeleton
from ..take import MAX_FPS
from .files import atomic_write, read_bytes
from .numtext import format_rows

_CHUNK = 2048  # frames per chunk
_MAX_INDENT = 32  # tabs: deeper joints are indented no further (a chain of 10,000 would write 50 MB of tabs)

UNITS = BVH_UNITS  # metres per file unit


@dataclass
class _Joint:
    name: str
    parent: int
    offset: list[float]
    channels: list[str]
    end_site: list[float] | None = None


_TOKEN = re.compile(rb"\S+")


def _parse_hierarchy(text: bytes, path: str) -> tuple[list[_Joint], int]:
    """Parse up to MOTION. Returns the joints in file order and the offset of MOTION."""
    joints: list[_Joint] = []
    stack: list[int] = []  # joint indices; -2 marks an End Site block
    pending: tuple[str, int] | None = None
    tokens = _TOKEN.finditer(text)
    line_of = lambda pos: _line_at(text, pos)  # noqa: E731  (errors only)

    def need(kind: str, pos: int) -> bytes:
        try:
            return next(tokens).group()
        except StopIteration:
            raise ArmocapError(f"file ends inside the HIERARCHY, expected {kind}", path, f"line {line_of(pos)}")

    def number(pos: int) -> float:
        tok = need("a number", pos)
        try:
            return float(tok)
        except ValueError:
            raise ArmocapError(
                f"expected a number, found {tok.decode(errors='replace')!r}", path, f"line {line_of(pos)}"
            )

    first = next(tokens, None)
    if first is None or first.group().upper() != b"HIERARCHY":
        raise ArmocapError("not a BVH file: it does not start with HIERARCHY", path, "line 1")
    for m in tokens:
        tok, pos = m.group(), m.start()
        word = tok.upper()
        if word in (b"ROOT", b"JOINT"):
            if (word == b"ROOT") != (not stack):
                raise ArmocapError(f"unexpected {tok.decode()}", path, f"line {line_of(pos)}")
            if stack and stack[-1] == -2:
                raise ArmocapError("a JOINT inside an End Site", path, f"line {line_of(pos)}")
            if word == b"ROOT" and joints:
                raise ArmocapError(
                    "more than one ROOT: only one skeleton per file is read", path, f"line {line_of(pos)}"
                )
            name = need("a joint name", pos).decode(errors="replace")
            pending = (name, stack[-1] if stack else -1)
        elif word == b"END":
            need("Site", pos)
            if not stack or stack[-1] < 0:
                raise ArmocapError("End Site outside a joint", path, f"line {line_of(pos)}")
            pending = ("", -2)
        elif tok == b"{":
            if pending is None:
                raise ArmocapError("'{' without a joint", path, f"line {line_of(pos)}")
            name, parent = pending
            pending = None
            if parent == -2:
                stack.append(-2)
            else:
                if len(joints) == MAX_JOINTS:
                    raise ArmocapError(f"more than {MAX_JOINTS} joints", path, f"line {line_of(pos)}")
                joints.append(_Joint(name, parent, [0.0, 0.0, 0.0], []))
                stack.append(len(joints) - 1)
        elif tok == b"}":
            if not stack:
                raise ArmocapError("unbalanced '}'", path, f"line {line_of(pos)}")
            stack.pop()
        elif word == b"OFFSET":
            if not stack:
                raise ArmocapError("OFFSET outside a joint", path, f"line {line_of(pos)}")
            off = [number(pos) for _ in range(3)]
            if stack[-1] == -2:
                joints[stack[-2]].end_site = off
            else:
                joints[stack[-1]].offset = off
        elif word == b"CHANNELS":
            if not stack or stack[-1] < 0:
                raise ArmocapError("CHANNELS outside a joint", path, f"line {line_of(pos)}")
            count_tok = need("a channel count", pos)
            try:
                count = int(count_tok)
            except ValueError:
                raise ArmocapError(
                    f"bad channel count {count_tok.decode(errors='replace')!r}", path, f"line {line_of(pos)}"
                )
            chans = [need("a channel name", pos).decode(errors="replace") for _ in range(count)]
            joint = joints[stack[-1]]
            _check_channels(chans, joint.name, path, functools.partial(line_of, pos))
            joint.channels = chans
        elif word == b"MOTION":
            if stack:
                raise ArmocapError("MOTION before the HIERARCHY is closed (missing '}')", path, f"line {line_of(pos)}")
            if not joints:
                raise ArmocapError("the HIERARCHY has no joints", path, f"line {line_of(pos)}")
            return joints, m.end()
        else:
            raise ArmocapError(
                f"unexpected {tok.decode(errors='replace')!r} in the HIERARCHY", path, f"line {line_of(pos)}"
            )
    raise ArmocapError("no MOTION section", path, f"line {line_of(len(text))}")


_CHANNEL_NAMES = {f"{a}{k}" for a in "XYZ" for k in ("position", "rotation")}


def _check_channels(chans: list[str], joint: str, path: str, line: Callable[[], int]) -> None:
    canon = [c[0].upper() + c[1:].lower() for c in chans]
    for c, orig in zip(canon, chans):
        if c not in _CHANNEL_NAMES:
            raise ArmocapError(f"unknown channel {orig!r} on joint {joint}", path, f"line {line()}")
    rot = [c for c in canon if c.endswith("rotation")]
    pos = [c for c in canon if c.endswith("position")]
    if len(set(canon)) != len(canon) or len(rot) not in (0, 3) or len(pos) not in (0, 3):
        raise ArmocapError(
            f"joint {joint} has channels {' '.join(chans)}; expected 0 or 3 rotations and 0 or 3 positions",
            path,
            f"line {line()}",
        )


def _line_at(text: bytes, pos: int) -> int:
    return text.count(b"\n", 0, pos) + 1


def _parse_header_line(text: bytes, start: int, key: bytes, path: str) -> tuple[bytes, int]:
    m = re.compile(rb"\s*" + key + rb"\s*:?\s*(\S+)", re.IGNORECASE).match(text, start)
    if not m:
        line = _line_at(text, start)
        raise ArmocapError(f"expected '{key.decode()}' after MOTION", path, f"line {line}")
    return m.group(1), m.end()


# a standing adult or child, metres: the unit guess picks the unit that makes the figure this tall
HUMAN_HEIGHT_M = (1.0, 2.3)
TYPICAL_HEIGHT_M = 1.7
UP_AXES = {"y": np.array([0.0, 1.0, 0.0]), "z": np.array([0.0, 0.0, 1.0])}


def guess_units(height: float) -> tuple[str, bool]:
    """The unit (a key of UNITS) that makes a figure ``height`` file units tall a human
    height (HUMAN_HEIGHT_M), the one nearest TYPICAL_HEIGHT_M when several do, and
    whether any did (when none does, the nearest to the range, by ratio).

    >>> guess_units(170.0), guess_units(66.0), guess_units(1.2), guess_units(30.0)
    (('cm', True), ('in', True), ('m', True), ('cmu', True))
    """
    lo, hi = HUMAN_HEIGHT_M

    def miss(unit: str) -> float:  # how far outside the range, as a ratio (0 inside)
        h = height * UNITS[unit]
        return max(np.log(lo / h), np.log(h / hi), 0.0) if h > 0 else np.inf

    fits = [u for u in UNITS if miss(u) == 0.0]
    if fits:
        return min(fits, key=lambda u: abs(np.log(height * UNITS[u] / TYPICAL_HEIGHT_M))), True
    return min(UNITS, key=miss), False


def _figure(joints_pos: np.ndarray, names: list[str]) -> tuple[np.ndarray | None, np.ndarray]:
    """(3,) head-above-feet direction (None when the names find no head and feet) and
    (S, J, 3) the sampled frames' positions, from (S, J, 3) positions in file units."""
    from ..naming import guess_names

    sources = guess_names(names).sources
    # the top of the figure: the head, else the neck, else the top of the spine, else the hips
    head = [k for k, s in enumerate(sources) if s in ("head_joint", "neck_1_joint")]
    head = head or sorted((k for k, s in enumerate(sources) if s and s.startswith("spine_")), reverse=True)
    head = head or [k for k, s in enumerate(sources) if s == "hips_joint"]
    feet = [k for k, s in enumerate(sources) if s and s.endswith(("_foot_joint", "_toes_joint"))]
    if not head or not feet:
        return None, joints_pos
    d = joints_pos[:, head[0]] - joints_pos[:, feet].mean(axis=1)
    return np.median(d, axis=0), joints_pos


def _sampled_positions(skeleton: Skeleton, translations: np.ndarray, euler: EulerChannels) -> np.ndarray:
    """(S, J, 3) joint positions (file units) of up to 9 frames spread over the motion
    (the rest pose when there are none)."""
    from ..skeleton import forward_kinematics

    n = len(translations)
    if n == 0:
        return skeleton.rest_positions()[None]
    idx = np.unique(np.linspace(0, n - 1, min(n, 9)).astype(int))
    q = _quats_from_channels(EulerChannels(euler.angles[idx], euler.orders))
    return forward_kinematics(skeleton.parents, q, translations[idx])[1]


def figure_guess(
    skeleton: Skeleton, translations: np.ndarray, euler: EulerChannels, units, up: str | None, path: str
) -> tuple[str, float, str, list[str], list[str], float]:
    """The unit and up axis of a BVH figure, from where its joints are in (up to 9 of)
    its frames: the up axis is the one along which the head is above the feet (``up``:
    given), the unit the one that makes the figure a human height along it (``units``:
    given). Returns (unit name, metres per unit, up axis "y" or "z", the lines saying
    what was guessed and why, warnings, the figure's height in metres)."""
    pos = _sampled_positions(skeleton, translations, euler)
    direction, pos = _figure(pos, skeleton.names)
    notes: list[str] = []
    warns: list[str] = []
    if up is None:
        if direction is None or not np.linalg.norm(direction) > 0:
            up = "y"
            notes.append(f"{path}: up axis +Y assumed (BVH's own): no head and feet found by name to tell")
        else:
            cos = {a: float(direction @ v / np.linalg.norm(direction)) for a, v in UP_AXES.items()}
            up = max(cos, key=lambda a: cos[a])
            if cos[up] < 0.7:
                warns.append(
                    f"{path}: the head is above the feet along neither +Y nor +Z (cosines {cos['y']:.2f},"
                    f" {cos['z']:.2f}); +{up.upper()} taken as up: give --input-up"
                )
                if cos[up] <= 0:
                    up = "y"
            notes.append(f"{path}: up axis guessed +{up.upper()}: the head is above the feet along it")
    elif up not in UP_AXES:
        raise ArmocapError(f"--input-up must be one of {', '.join(UP_AXES)}, not {up!r}", path)
    axis = UP_AXES[up]
    along = pos @ axis  # (S, J)
    height = float(np.median(along.max(axis=1) - along.min(axis=1)))
    if units is None:
        unit_name, fits = guess_units(height)
        scale = UNITS[unit_name]
        alternatives = ", ".join(f"{u} {height * UNITS[u]:.2g} m" for u in UNITS if u != unit_name)
        notes.append(
            f"{path}: unit guessed {unit_name}: the figure is {height:.4g} file units tall, {height * scale:.2f} m"
            f" in {unit_name} (in {alternatives})"
        )
        if not fits:
            warns.append(
                f"{path}: no unit makes the figure a human height ({HUMAN_HEIGHT_M[0]}-{HUMAN_HEIGHT_M[1]} m);"
                f" read as {unit_name} ({height * scale:.2f} m): give --input-units"
            )
    elif isinstance(units, str):
        if units not in UNITS:
            raise ArmocapError(f"unknown unit {units!r}; use one of {', '.join(UNITS)} or a number", path)
        unit_name, scale = units, UNITS[units]
    else:
        if not (np.isfinite(units) and units > 0):
            raise ArmocapError(f"--input-units must be a positive number of metres, not {units}", path)
        unit_name, scale = f"{units} m", float(units)
    return unit_name, scale, up, notes, warns, height * scale


def to_y_up(skeleton: Skeleton, translations: np.ndarray, rotations: np.ndarray) -> tuple:
    """A +Z-up figure turned to +Y up (a quarter turn about +X: (x, y, z) -> (x, z, -y)):
    every offset, End Site and translation turned, every local rotation conjugated, so
    each joint's world position is the turned one (world-aligned rest frames)."""
    from ..transforms import quat_inverse, quat_multiply

    turn = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
    r = np.array([-np.sin(np.pi / 4), 0.0, 0.0, np.cos(np.pi / 4)])  # the same turn as a quat
    sk = Skeleton(
        skeleton.names,
        skeleton.parents,
        skeleton.offsets @ turn.T,
        {k: turn @ e for k, e in skeleton.end_sites.items()},
    )
    q = quat_multiply(quat_multiply(r, rotations), quat_inverse(r))
    return sk, translations @ turn.T, q


def rate_of_frame_time(text: str) -> float:
    """The frame rate (fps) a BVH ``Frame Time`` (seconds, as written) stands for: the
    whole rate, or NTSC's r * 1000 / 1001, whose frame time rounds to the written digits
    (files print 1 / 30 as 0.0333333: read as 30, not 30.00003), else 1 / frame time.

    >>> rate_of_frame_time("0.0333333"), rate_of_frame_time("0.03333333333"), rate_of_frame_time("0.008333")
    (30.0, 30.0, 120.0)
    >>> round(rate_of_frame_time("0.033367"), 6), rate_of_frame_time("0.04"), round(rate_of_frame_time("0.0331"), 4)
    (29.97003, 25.0, 30.2115)
    """
    frame_time = float(text)
    mantissa = text.lower().split("e")[0]
    decimals = len(mantissa.split(".")[1]) if "." in mantissa else 0
    exponent = int(text.lower().split("e")[1]) if "e" in text.lower() else 0
    half_step = 0.5 * 10.0 ** (exponent - decimals)  # the rounding of the written digits
    rate = 1.0 / frame_time
    for candidate in (float(round(rate)), round(rate * 1.001) * 1000 / 1001):
        if candidate > 0 and abs(1.0 / candidate - frame_time) <= half_step * (1 + 1e-9):
            return candidate
    return rate


def read_bvh(path: str | os.PathLike, units: str | float | None = None, up: str | None = None) -> Motion:
    """Read a BVH file into a Motion (metres, world-aligned rest frames).

    Args:
        path: the file.
        units: file unit: a key of ``UNITS`` ("m", "cm", "mm", "in", "cmu") or metres
            per unit; None guesses from the figure's height (see ``figure_guess``).
        up: the file's up axis, "y" (BVH's) or "z"; None guesses it from where the head
            is. A +Z-up file is turned to +Y up.

    Returns:
        Motion with joints in file order, metres, +Y up; ``rotation_order`` is the
        file's order when every joint uses the same one; ``info["units"]`` the unit
        used, ``info["up"]`` the file's up axis, ``info["figure_height_m"]``,
        ``info["guesses"]`` what was guessed and from what.
    """
    path = os.fspath(path)
    text = read_bytes(path)
    joints, pos = _parse_hierarchy(text, path)
    frames_tok, pos = _parse_header_line(text, pos, rb"Frames", path)
    time_tok, pos = _parse_header_line(text, pos, rb"Frame\s+Time", path)
    try:
        n_frames = int(frames_tok)
        frame_time = float(time_tok)
    except ValueError:
        raise ArmocapError("bad 'Frames' or 'Frame Time' value", path, f"line {_line_at(text, pos)}")
    if n_frames < 0 or not np.isfinite(frame_time) or frame_time < 1.0 / MAX_FPS:
        raise ArmocapError(
            f"'Frames' must be >= 0 and 'Frame Time' at least {1.0 / MAX_FPS:g} s ({MAX_FPS:g} fps)",
            path,
            f"line {_line_at(text, pos)}",
        )
    n_channels = sum(len(j.channels) for j in joints)
    body = text[pos:]
    data = _parse_numbers(body, path, _line_at(text, pos), n_channels)
    expected = n_frames * n_channels
    if data.size != expected:
        first_line = _line_at(text, pos)
        have = data.size // n_channels if n_channels else 0
        raise ArmocapError(
            f"MOTION holds {data.size} numbers, but {n_frames} frames of {n_channels} channels need {expected}"
            + (f" (the data ends in frame {have})" if data.size < expected else ""),
            path,
            f"line {first_line + 1 + min(have, n_frames)}",
        )
    data = data.reshape(n_frames, n_channels)
    bad = first_non_finite(data)
    if bad is not None:  # numpy reads "nan" and "inf" as numbers; a BVH holds none
        frame, column = bad
        joint = next(j for j in joints if (column := column - len(j.channels)) < 0)
        raise ArmocapError(
            "a channel value is not a finite number",
            path,
            f"line {_line_at(text, pos) + 1 + frame}, frame {frame}, joint {joint.name}",
        )

    names = [j.name for j in joints]
    parents = np.array([j.parent for j in joints])
    offsets = np.array([j.offset for j in joints], dtype=np.float64)
    for j in joints:
        if not np.isfinite(j.offset).all() or (j.end_site is not None and not np.isfinite(j.end_site).all()):
            raise ArmocapError("an OFFSET is not a finite number", path, f"joint {j.name}")
    rest = np.zeros_like(offsets)
    for k in range(1, len(joints)):
        rest[k] = rest[parents[k]] + offsets[k]
    ends = {k: np.array(j.end_site) for k, j in enumerate(joints) if j.end_site is not None}
    has_pos = np.zeros(len(joints), bool)
    orders: list[str | None] = [None] * len(joints)
    rot_cols = np.zeros((len(joints), 3), np.int64)
    pos_cols = np.zeros((len(joints), 3), np.int64)
    col = 0
    for k, j in enumerate(joints):
        for i, c in enumerate(j.channels):
            axis = "XYZ".index(c[0].upper())
            if c[1:].lower() == "position":
                has_pos[k] = True
                pos_cols[k, axis] = col + i
        rot = [(col + i, c[0].upper()) for i, c in enumerate(j.channels) if c[1:].lower() == "rotation"]
        if rot:
            orders[k] = "".join(letter for _, letter in rot)
            rot_cols[k] = [i for i, _ in rot]
        col += len(j.channels)
    rotating = np.array([o is not None for o in orders])
    angles = np.zeros((n_frames, len(joints), 3))
    # explicit sizes: with no frames, -1 cannot be inferred
    angles[:, rotating] = data[:, rot_cols[rotating].ravel()].reshape(n_frames, int(rotating.sum()), 3)
    translations = np.broadcast_to(offsets, (n_frames, len(joints), 3)).copy()
    translations[:, has_pos] = data[:, pos_cols[has_pos].ravel()].reshape(n_frames, int(has_pos.sum()), 3)
    euler = EulerChannels(angles, orders)
    file_skeleton = Skeleton(names, parents, offsets, ends)
    unit_name, scale, up, guesses, warnings, height_m = figure_guess(
        file_skeleton, translations, euler, units, up, path
    )
    translations *= scale
    skeleton = Skeleton(names, parents, offsets * scale, {k: e * scale for k, e in ends.items()})
    rotations = None
    if up == "z":
        skeleton, translations, rotations = to_y_up(skeleton, translations, _quats_from_channels(euler))
        guesses.append(f"{path}: turned from +Z up to +Y up")
    used = set(o for o in orders if o)
    if has_pos[1:].any():
        moved = [names[k] for k in np.flatnonzero(has_pos[1:]) + 1]
        warnings.append(
            f"{path}: {len(moved)} joint(s) besides the root have position channels ({', '.join(moved[:3])}"
            f"{' ...' if len(moved) > 3 else ''}); they are read as Blender reads them, in place of the OFFSET"
            " (three.js adds them to it)"
        )
    return Motion(
        skeleton=skeleton,
        fps=rate_of_frame_time(time_tok.decode("ascii", "replace")),
        rotations=rotations,
        translations=translations,
        position_channels=has_pos,
        rotation_order=used.pop() if len(used) == 1 else None,
        info={
            "units": unit_name,
            "up": up,
            "figure_height_m": height_m,
            "frame_time": frame_time,
            "source": path,
            "warnings": warnings,
            "guesses": guesses,
        },
        euler=euler if rotations is None else None,
    )


FAST_PARSE_MIN_BYTES = 1 << 20  # below this, polars' import costs more than it saves
_END_OF_LINE = re.compile(rb"[ \t\r]*\n")
_NON_SPACE = re.compile(rb"\S")


def _parse_regular(body: bytes, n_channels: int) -> np.ndarray | None:
    """The MOTION block of a regular file - one frame a line, numbers separated by
    single spaces - with polars' multi-threaded CSV reader (4-5x numpy's loadtxt here,
    bench/bench_bvh.py), as (F, C) floats; None for anything else (tabs, runs of
    spaces, trailing spaces, blank lines, frames wrapped over lines, a bad token), which
    the general parsers then read (and report)."""
    try:
        import polars as pl
    except ImportError:
        return None
    if not _END_OF_LINE.match(body):  # the rest of the Frame Time line, then the frames
        return None
    try:
        frame = pl.read_csv(
            body,
            skip_lines=1,
            separator=" ",
            has_header=False,
            quote_char=None,
            schema={f"c{k}": pl.Float64 for k in range(n_channels)},
        )
    except pl.exceptions.PolarsError:  # a layout or a token it does not take: not regular
        return None
    if frame.null_count().sum_horizontal().item():  # short lines or blank lines
        return None
    return frame.to_numpy()  # (F, C), column-major: the column gathers that follow like it


def _parse_numbers(body: bytes, path: str, first_line: int, n_channels: int) -> np.ndarray:
    """All numbers in the MOTION data, flat or (F, C); a bad token is reported by line
    and frame.

    A large regular block goes to polars (``_parse_regular``); otherwise numpy's C line
    parser (loadtxt); files that wrap a frame over several lines fall back to the
    whitespace-only parser."""
    if not _NON_SPACE.search(body):
        return np.zeros(0)
    if len(body) >= FAST_PARSE_MIN_BYTES and n_channels:
        data = _parse_regular(body, n_channels)
        if data is not None:
            return data
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        try:
            data = np.loadtxt(io.BytesIO(body), dtype=np.float64, comments=None, ndmin=2)
            if data.shape[1] == n_channels:
                return data.ravel()
        except ValueError:
            pass
    try:
        with warnings.catch_warnings():
            # numpy warns (and will raise) when it stops at a token that is not a number:
            # the scan below then names the token's line
            warnings.simplefilter("error", DeprecationWarning)
            return np.fromstring(body, dtype=np.float64, sep=" ")  # also splits on newlines
    except (ValueError, DeprecationWarning):
        pass
    for i, line in enumerate(body.split(b"\n")):
        for tok in line.split():
            try:
                float(tok)
            except ValueError:
                frame = i - 1  # body starts with the rest of the Frame Time line
                raise ArmocapError(
                    f"not a number: {tok[:40].decode(errors='replace')!r}",
                    path,
                    f"line {first_line + i}, frame {frame}",
                )
    raise ArmocapError("unreadable MOTION data", path, f"line {first_line}")


def _dfs_order(parents: np.ndarray) -> list[int]:
    children: dict[int, list[int]] = {}
    for j, p in enumerate(parents):
        children.setdefault(int(p), []).append(j)
    order: list[int] = []
    stack = list(reversed(children.get(-1, [])))
    while stack:
        j = stack.pop()
        order.append(j)
        stack.extend(reversed(children.get(j, [])))
    return order


def _fmt(v: float) -> str:
    return f"{v + 0.0:.6f}"


def bvh_text_header(motion: Motion, order: str, scale: float) -> tuple[str, list[int]]:
    """The HIERARCHY and MOTION header lines, and the joints in the file's order."""
    sk = motion.skeleton
    order_idx = _dfs_order(sk.parents)
    rot = " ".join(f"{a}rotation" for a in order)
    depth: dict[int, int] = {}
    lines = ["HIERARCHY"]
    open_stack: list[int] = []
    children = {j: sk.children(j) for j in range(sk.n_joints)}
    for j in order_idx:
        p = int(sk.parents[j])
        while open_stack and open_stack[-1] != p:
            lines.append("\t" * min(depth[open_stack.pop()], _MAX_INDENT) + "}")
        d = depth[j] = len(open_stack)
        ind = "\t" * min(d, _MAX_INDENT)
        lines.append(f"{ind}{'ROOT' if p < 0 else 'JOINT'} {sk.names[j]}")
        lines.append(ind + "{")
        off = sk.offsets[j] * scale if p >= 0 else np.zeros(3)
        lines.append(f"{ind}\tOFFSET {' '.join(_fmt(v) for v in off)}")
        if motion.position_channels[j]:
            lines.append(f"{ind}\tCHANNELS 6 Xposition Yposition Zposition {rot}")
        else:
            lines.append(f"{ind}\tCHANNELS 3 {rot}")
        if not children[j]:
            end = sk.end_sites.get(j)
            if end is None:
                end = _default_end_site(sk, j)
            lines += [
                f"{ind}\tEnd Site",
                f"{ind}\t{{",
                f"{ind}\t\tOFFSET {' '.join(_fmt(v) for v in end * scale)}",
                f"{ind}\t}}",
            ]
        open_stack.append(j)
    while open_stack:
        lines.append("\t" * min(depth[open_stack.pop()], _MAX_INDENT) + "}")
    lines += ["MOTION", f"Frames: {motion.n_frames}", f"Frame Time: {1.0 / motion.fps:.10g}"]
    return "\n".join(lines) + "\n", order_idx


def _default_end_site(sk: Skeleton, j: int) -> np.ndarray:
    """A leaf without an End Site gets one continuing its bone by half its length."""
    off = sk.offsets[j]
    n = np.linalg.norm(off)
    return off * 0.5 if n > 1e-9 else np.array([0.0, 0.05, 0.0])


def channel_chunks(motion: Motion, order: str, scale: float, joint_order: list[int]):
    """Yield (first frame, (n, C) channel values in file order) for consecutive chunks:
    positions (file units) then Euler angles (degrees, continuous over frames) of
    each joint in ``joint_order``."""
    source = motion.euler_channels
    in_order = joint_order == list(range(len(joint_order)))  # no gather: a view, not a copy
    if source is not None and all(o in (order, None) for o in source.orders):
        chunks = _own_channel_chunks(source.angles if in_order else source.angles[:, joint_order])  # unchanged
    else:
        chunks = euler_chunks(motion.rotations if in_order else motion.rotations[:, joint_order], order, _CHUNK)
    pos_mask = motion.position_channels[joint_order]
    width = np.where(pos_mask, 6, 3)
    starts = np.concatenate([[0], np.cumsum(width)[:-1]])
    rot_cols = ((starts + np.where(pos_mask, 3, 0))[:, None] + np.arange(3)).ravel()
    pj = np.flatnonzero(pos_mask)
    pos_cols = (starts[pj][:, None] + np.arange(3)).ravel()
    pos_joints = np.array(joint_order)[pj]
    for f0, angles in chunks:
        n = len(angles)
        out = np.empty((n, int(width.sum())))
        out[:, rot_cols] = angles.reshape(n, -1)
        if len(pj):
            out[:, pos_cols] = (motion.translations[f0 : f0 + n, pos_joints] * scale).reshape(n, -1)
        yield f0, out


def _own_channel_chunks(angles: np.ndarray):
    """Yield (first frame, (n, J, 3) degrees) chunks of (F, J, 3) channels as they are.

    A function, not a generator expression in ``channel_chunks``: the expression would
    read ``angles`` late, after the consuming loop had rebound the name to a chunk."""
    for f0 in range(0, len(angles), _CHUNK):
        yield f0, angles[f0 : f0 + _CHUNK]


@motion_writer("BVH")
def write_bvh(
    motion: Motion,
    path: str | os.PathLike,
    rotation_order: str | None = None,
    units: str = "m",
    progress: Callable[[int], None] | None = None,
) -> None:
    """Write ``motion`` as a BVH file, atomically (temporary file, then rename).

    Args:
        motion: the motion (metres).
        path: the output file.
        rotation_order: one of XYZ XZY YXZ YZX ZXY ZYX; default the motion's own
            order, else ZXY.
        units: "m" (Blender's unit), "cm", "mm", "in" or "cmu".
        progress: called with the number of frames written so far, now and then.

    >>> import os, tempfile
    >>> from armocap import sample_take, take_to_motion
    >>> motion = take_to_motion(sample_take(seconds=1.0))
    >>> path = os.path.join(tempfile.mkdtemp(), "sample.bvh")
    >>> write_bvh(motion, path, rotation_order="ZXY", units="cm")
    >>> text = open(path).read()
    >>> text.splitlines()[:2], "Frames: 60" in text
    (['HIERARCHY', 'ROOT root'], True)
    >>> again = read_bvh(path, units="cm")
    >>> bool(abs(again.positions() - motion.positions()).max() < 1e-5)  # six decimals of cm and degrees
    True
    """
    order = (rotation_order or motion.rotation_order or "ZXY").upper()
    if order not in ROTATION_ORDERS:
        raise ArmocapError(f"rotation order must be one of {', '.join(ROTATION_ORDERS)}, not {order!r}")
    if units not in UNITS:
        raise ArmocapError(f"unknown unit {units!r}; use one of {', '.join(UNITS)}")
    scale = 1.0 / UNITS[units]
    header, joint_order = bvh_text_header(motion, order, scale)
    with atomic_write(path) as f, worker_pool() as pool:
        f.write(header.encode())
        # numpy releases the GIL in the formatter's kernels: the pool formats chunks on
        # both cores while this thread makes the next chunk's angles and writes in order
        pending: deque = deque()
        for f0, values in channel_chunks(motion, order, scale, joint_order):
            pending.append((f0 + len(values), pool.submit(format_rows, values)))
            while len(pending) > 3 or (pending and pending[0][1].done()):
                done, fut = pending.popleft()
                f.write(fut.result())
                if progress:
                    progress(done)
        for done, fut in pending:
            f.write(fut.result())
            if progress:
                progress(done)
