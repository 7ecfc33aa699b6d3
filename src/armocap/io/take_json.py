"""Take JSON (``*.take.json``, version 3; 1 and 2 still read) and its JSON Lines form
(``*.take.jsonl``).

The contract with recorder apps: see docs/take-format.md and docs/take.schema.json.
Every 4x4 matrix is 16 numbers in column-major order (simd_float4x4 memory order,
translation in elements 12, 13, 14).
"""

from __future__ import annotations

import io
import json
import os
from typing import Any, Callable, Iterator, NoReturn

import numpy as np

from ..errors import ArmocapError
from ..skeleton import validate_tree
from ..take import Take, frame_label, validate_take
from ..transforms import from_column_major, to_column_major
from ..video import VIDEO_KEY, video_of
from ..vision import VisionObservations
from .files import atomic_write, open_for_reading, read_bytes
from .take_chunks import TakeChunks, head_take
from .take_vision import for_writing, parse_vision, vision_object

FORMAT = "armocap.take"
VERSION = 3  # 2: optional per-frame camera, intrinsics, state, reason; 3: vision (Vision's observations)
READS = (1, 2, 3)  # version 1 and 2 takes still read
VISION_SINCE = 3  # before, ``vision`` was reserved with no defined shape (see _reserved_vision)
_DIGITS = 8  # decimals written: 10 nm, well below ARKit's float32 precision


def _read_text(path: str) -> str:
    try:
        return read_bytes(path).decode("utf-8")
    except UnicodeDecodeError as e:
        raise ArmocapError(f"not UTF-8 text (byte {e.start})", path)


_TOO_DEEP = "not a take: JSON nested too deeply"


def read_take_json(path: str | os.PathLike) -> Take:
    """Read a ``*.take.json`` file into a validated Take."""
    path = os.fspath(path)
    text = _read_text(path)
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as e:
        raise ArmocapError(f"not valid JSON: {e.msg}", path, f"line {e.lineno}, column {e.colno}")
    except RecursionError:
        raise ArmocapError(_TOO_DEEP, path)
    if not isinstance(doc, dict):
        raise ArmocapError("the file must hold one JSON object", path)
    header = _parse_header(doc, path)
    frames = doc.get("frames")
    if not isinstance(frames, list):
        raise ArmocapError("missing 'frames' (a list of frame objects)", path, "frames")
    return _build(header, frames, path, [], frame_label)


def read_take_jsonl(path: str | os.PathLike) -> Take:
    """Read a ``*.take.jsonl`` file: a header line, then one frame object a line.

    A last line cut off in the middle (a recorder still writing, or killed) is
    dropped with a warning; every complete frame is kept."""
    return open_take_jsonl(path).read()


def open_take_jsonl(path: str | os.PathLike) -> TakeChunks:
    """A ``*.take.jsonl`` file's header, and its frames parsed from the file a chunk of
    lines at a time (see io.take_chunks): memory stays flat however long the take.
    Header errors raise ArmocapError now, frame errors when the frames are read."""
    path = os.fspath(path)
    with open_for_reading(path) as f:
        lineno, offset = 0, 0
        for raw in f:
            lineno += 1
            if raw.strip():
                break
            offset += len(raw)
        else:
            raise ArmocapError("the file is empty", path, "line 1")
    doc = _json_line(raw, path, lineno, offset)
    if not isinstance(doc, dict):
        raise ArmocapError("line 1 must be the take's header object", path, f"line {lineno}")
    header = _parse_header(doc, path)
    head_line, start = lineno, offset + len(raw)

    def pieces(size: int, warnings: list) -> Iterator[tuple[Take, Callable[[int], str]]]:
        space: str | None = None
        first = 0
        raws: list[bytes] = []
        lines: list[int] = []
        offsets: list[int] = []
        with open_for_reading(path) as f:
            f.seek(start)
            lineno, offset = head_line, start
            for raw in f:
                lineno += 1
                if raw.strip():
                    if not raw.endswith(b"\n"):  # only the last line can lack its newline
                        try:
                            _json_line(raw, path, lineno, offset)
                        except ArmocapError:  # a recorder stopped mid-line
                            warnings.append(
                                f"{path}: line {lineno} is cut off; it was dropped ({first + len(raws)} frames kept)"
                            )
                            break
                    raws.append(raw)
                    lines.append(lineno)
                    offsets.append(offset)
                offset += len(raw)
                if len(raws) == size:
                    piece, space = _chunk_piece(header, raws, lines, offsets, path, first, space)
                    yield piece, _line_label(lines, first)
                    first += len(raws)
                    raws, lines, offsets = [], [], []
        if raws:
            piece, space = _chunk_piece(header, raws, lines, offsets, path, first, space)
            yield piece, _line_label(lines, first)

    head = head_take(
        header["names"], header["parents"], header["neutral_local"], header["fps"], "model", header["source"]
    )
    _check_neutral_model(head, header["neutral_model"], path)
    return TakeChunks(head, pieces, path)


def _json_line(raw: bytes, path: str, lineno: int, offset: int) -> Any:
    """One line of a JSON Lines file (bytes, starting at byte ``offset``) parsed."""
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ArmocapError(f"not UTF-8 text (byte {offset + e.start})", path)
    try:
        return json.loads(text)
    except RecursionError:
        raise ArmocapError(_TOO_DEEP, path, f"line {lineno}")
    except json.JSONDecodeError as e:
        raise ArmocapError(f"not valid JSON: {e.msg}", path, f"line {lineno}, column {e.colno}")


def _chunk_piece(
    header: dict, raws: list[bytes], lines: list[int], offsets: list[int], path: str, first: int, space: str | None
) -> tuple[Take, str]:
    """Frame lines (frames ``first``.. of the file, on ``lines``, starting at byte
    ``offsets``) -> a Take of them (not yet validated) and their space: through polars'
    multi-threaded JSON reader when the lines are plain enough for it to read exactly as
    Python's json does (``_fast_piece``), else line by line, with errors naming the line."""
    if sum(len(r) for r in raws) >= FAST_PARSE_MIN_BYTES:
        split = _split_vision(raws) if header["version"] >= VISION_SINCE else None
        if split is not None:
            plain, values = split
            fast = _fast_piece(header, plain, space)
            if fast is not None:
                if any(v is not None for v in values):
                    fast[0].vision = parse_vision(values, fast[0].times)
                return fast
    objects = [_json_line(raw, path, n, offset) for raw, n, offset in zip(raws, lines, offsets)]
    return _piece(header, objects, path, _line_label(lines, first), first, space)


FAST_PARSE_MIN_BYTES = 1 << 20  # below this, polars' import costs more than it saves

_FRAME_KEYS = (
    "t",
    "anchor",
    "model",
    "local",
    "tracked",
    "scale",
    "joint_tracked",
    "camera",
    "intrinsics",
    "state",
    "reason",
)


_VISION_KEY = '"vision"'
_DECODER = json.JSONDecoder()


def _split_vision(raws: list[bytes]) -> tuple[list[bytes], list] | None:
    """Frame lines -> the lines without their ``vision`` member (for polars' reader,
    which cannot read it as Python's json does) and each line's ``vision`` value (None
    where absent), parsed by Python's json from where it starts: what ``json.loads`` of
    the whole line would give, at a fraction of the cost. None (the line-by-line path
    then reads them) when a line is not plain enough to be sure: ``"vision"`` more than
    once, not followed by a colon, not a member of the line's own object (another object
    opens before it), or a value json cannot read."""
    plain: list[bytes] = []
    values: list = []
    for raw in raws:
        if b'"vision"' not in raw:
            plain.append(raw)
            values.append(None)
            continue
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError:
            return None
        i = text.find(_VISION_KEY)
        if text.count(_VISION_KEY) != 1 or text.count("{", 0, i) != 1:
            return None
        before, after = text[:i].rstrip(), text[i + len(_VISION_KEY) :].lstrip()
        if not after.startswith(":") or not before.endswith((",", "{")):
            return None
        start = len(text) - len(after) + 1
        while start < len(text) and text[start] in " \t\r\n":
            start += 1
        try:
            value, end = _DECODER.raw_decode(text, start)
        except (json.JSONDecodeError, RecursionError):
            return None
        rest = text[end:]
        if before.endswith(","):
            before = before[:-1]
        elif rest.lstrip().startswith(","):  # the object's first member
            rest = rest.lstrip()[1:]
        plain.append((before + rest).encode("utf-8"))
        values.append(value)
    return plain, values


def _plain_keys(blob: bytes) -> dict[str, int] | None:
    """How many times each frame key occurs as a key in JSON Lines text, or None when the
    text holds what polars' reader would read otherwise than Python's json, or not at
    all: JSON null (a number or a field left out: the line-by-line path knows which),
    NaN or Infinity, Vision's free-form values (or any key unknown here holding an
    object), a state or reason that is not a string (polars would make it one), escapes.
    From the quotes' places (numpy) and single-byte counts: substring searches or a
    regular expression over the numbers cost as much as polars' whole parse."""
    if b"\\" in blob:
        return None
    a = np.frombuffer(blob, np.uint8)
    quotes = np.flatnonzero(a == ord('"'))
    if len(quotes) % 2:
        return None
    starts, ends = quotes[0::2].tolist(), quotes[1::2].tolist()
    tokens = [blob[x + 1 : y] for x, y in zip(starts, ends)]
    inside = b"".join(tokens)
    if any(blob.count(ch) != inside.count(ch) for ch in (b"n", b"N", b"I")):  # null, NaN, Infinity outside strings
        return None
    after = a[np.minimum(np.array(ends, np.int64) + 1, len(a) - 1)] == ord(":")
    counts = dict.fromkeys(_FRAME_KEYS, 0)
    for i in np.flatnonzero(after).tolist():
        key = tokens[i].decode("utf-8", "replace")
        if key not in counts:
            continue  # a key this reader ignores (its value a number, string or list: no letters n/N/I)
        counts[key] += 1
        if key in ("state", "reason") and (i + 1 == len(tokens) or blob[ends[i] + 2 : starts[i + 1]].strip()):
            return None  # the value is not the next string
    if b'"vision"' in inside:
        return None
    return counts


def _fast_piece(header: dict, raws: list[bytes], space: str | None) -> tuple[Take, str] | None:
    """Frame lines read by polars' ``read_ndjson`` (both cores), or None when the lines
    hold anything it would read otherwise than Python's json (see _FAST_UNSAFE; a key
    given twice in a frame, where json keeps the last value and polars the first) or
    anything the line-by-line path must name as an error (a missing or mistyped field, a
    matrix of the wrong size). The numbers are the same to the bit: both round decimal
    text to the nearest double."""
    blob = b"".join(raws)
    n, n_joints = len(raws), len(header["names"])
    try:
        blob.decode("utf-8")
    except UnicodeDecodeError:
        return None
    counts = _plain_keys(blob)  # a key given twice in a frame shows in its count
    if counts is None or any(c > n for c in counts.values()) or counts["t"] != n or counts["anchor"] != n:
        return None
    found = [key for key in ("model", "local") if counts[key]]
    if len(found) != 1 or counts[found[0]] != n or found[0] != (space or found[0]):
        return None
    space = found[0]
    import polars as pl

    lists = pl.List(pl.Float64)
    schema: dict[str, Any] = {
        "t": pl.Float64,
        "anchor": lists,
        space: pl.List(lists),
        "tracked": pl.Boolean,
        "scale": pl.Float64,
    }
    schema.update(joint_tracked=pl.List(pl.Boolean), camera=lists, intrinsics=lists, state=pl.String, reason=pl.String)
    try:
        df = pl.read_ndjson(io.BytesIO(blob), schema=schema)
    except Exception:  # polars names no line: the line-by-line path will
        return None
    if df.height != n or df["t"].null_count():
        return None

    anchor, joint = df["anchor"], df[space]
    if anchor.null_count() or (anchor.list.len() != 16).any() or joint.null_count():
        return None
    if (joint.list.len() != n_joints).any():
        return None
    joint = joint.explode()
    if (joint.list.len() != 16).any():
        return None
    # copies: polars' arrays are read-only, and validation marks lost frames in place
    anchors = np.array(anchor.explode().to_numpy()).reshape(n, 16)
    joints = np.array(joint.explode().to_numpy()).reshape(n, n_joints, 16)
    optional: dict[str, Any] = {}
    for key, size in (("camera", 16), ("intrinsics", 9), ("joint_tracked", n_joints)):
        if not counts[key]:
            optional[key] = None
            continue
        rows = df[key].is_not_null().to_numpy()
        present = df[key].drop_nulls()
        if (present.list.len() != size).any():
            return None
        out = np.full((n, size), True if key == "joint_tracked" else np.nan)
        out[rows] = present.explode().to_numpy().reshape(-1, size)
        optional[key] = out.astype(bool) if key == "joint_tracked" else from_column_major(out)
    strings: dict[str, Any] = {}
    for key in ("state", "reason"):
        strings[key] = None if not counts[key] else [v[:64] if v is not None else "" for v in df[key].to_list()]
    take = Take(
        names=list(header["names"]),
        parents=header["parents"],
        neutral_local=header["neutral_local"],
        fps=header["fps"],
        times=np.array(df["t"].to_numpy(), np.float64),
        anchors=from_column_major(anchors),
        transforms=from_column_major(joints),
        space=space,
        tracked=np.array(df["tracked"].fill_null(True).to_numpy(), bool),
        scale=np.array(df["scale"].fill_null(1.0).to_numpy(), np.float64),
        joint_tracked=optional["joint_tracked"],
        source=header["source"],
        camera=optional["camera"],
        intrinsics=optional["intrinsics"],
        tracking_state=strings["state"],
        tracking_reason=strings["reason"],
    )
    return take, space


def _line_label(lines: list[int], first: int) -> Callable[[int], str]:
    """Labels frame k of the file (the piece starting at frame ``first``, its frames on
    ``lines``) by its line."""
    return lambda k: f"line {lines[k - first]} (frame {k})"


def _parse_header(doc: dict, path: str) -> dict:
    if doc.get("format") != FORMAT:
        raise ArmocapError(f"'format' must be {FORMAT!r}, not {doc.get('format')!r}", path, "format")
    if doc.get("version") not in READS:
        raise ArmocapError(
            f"unsupported version {doc.get('version')!r} (this reader knows {', '.join(map(str, READS))})",
            path,
            "version",
        )
    fps = doc.get("fps")
    if not _is_number(fps) or fps is None or not np.isfinite(float(fps)) or fps <= 0:
        raise ArmocapError(f"'fps' must be a positive number, not {fps!r}", path, "fps")
    sk = doc.get("skeleton")
    if not isinstance(sk, dict):
        raise ArmocapError("missing 'skeleton' object", path, "skeleton")
    names, parents = sk.get("joints"), sk.get("parents")
    if not isinstance(names, list) or not isinstance(parents, list):
        raise ArmocapError("'skeleton' needs 'joints' and 'parents' lists", path, "skeleton")
    bad = [
        i for i, p in enumerate(parents) if not isinstance(p, int) or isinstance(p, bool) or not -1 <= p < len(parents)
    ]
    if bad:
        raise ArmocapError(
            f"parent indices must be integers from -1 to {len(parents) - 1}", path, f"skeleton.parents[{bad[0]}]"
        )
    n = len(names)
    neutral_local = _matrices(sk.get("neutral_local"), n, path, "skeleton.neutral_local", names)
    neutral_model = None
    if sk.get("neutral_model") is not None:
        neutral_model = _matrices(sk["neutral_model"], n, path, "skeleton.neutral_model", names)
    source = doc.get("source") or {}
    if not isinstance(source, dict):
        raise ArmocapError("'source' must be an object", path, "source")
    if doc.get(VIDEO_KEY) is not None:  # a recorder may name its video at the top level: kept in source
        source = {**source, VIDEO_KEY: doc[VIDEO_KEY]}
    video_of(source, path)  # a bad entry is a clear error now, not a surprise in the report
    return {
        "version": doc["version"],
        "fps": float(fps),
        "names": names,
        "parents": np.array(parents, np.int64),
        "neutral_local": neutral_local,
        "neutral_model": neutral_model,
        "source": source,
    }


def _matrices(value: Any, n: int, path: str, where: str, names: list) -> np.ndarray:
    """A list of n lists of 16 numbers -> (n, 4, 4) matrices, with precise errors."""
    if not isinstance(value, list) or len(value) != n:
        got = len(value) if isinstance(value, list) else type(value).__name__
        raise ArmocapError(f"expected {n} matrices of 16 numbers, found {got}", path, where)
    try:
        arr = np.array(value, dtype=np.float64)
    except (ValueError, TypeError, OverflowError):  # OverflowError: an integer beyond float range
        arr = None
    if arr is None or arr.shape != (n, 16):
        for j, m in enumerate(value):
            if not isinstance(m, list) or len(m) != 16 or not all(_is_number(x) for x in m):
                name = names[j] if j < len(names) and isinstance(names[j], str) else j
                raise ArmocapError("expected a matrix of 16 numbers", path, f"{where}, joint {name}")
        raise ArmocapError("expected matrices of 16 numbers", path, where)
    return from_column_major(arr)


_LARGEST_FLOAT_INT = int(np.finfo(np.float64).max)


def _is_number(x: Any) -> bool:
    """A JSON number a float64 can hold, or null (read as NaN: a lost frame)."""
    if isinstance(x, int) and not isinstance(x, bool):
        return abs(x) <= _LARGEST_FLOAT_INT
    return isinstance(x, float) or x is None


def _build(header: dict, frames: list, path: str, warnings: list[str], where) -> Take:
    """A whole-file take from its parsed header and frame objects, validated."""
    validate_tree(header["names"], header["parents"], path)
    take, _ = _piece(header, frames, path, where, 0, None)
    take.warnings = warnings + take.warnings
    _check_neutral_model(take, header["neutral_model"], path)
    return validate_take(take, path)


def _check_neutral_model(take: Take, neutral_model: np.ndarray | None, path: str) -> None:
    """A header's optional neutral model transforms must agree with its local ones by FK."""
    if neutral_model is None:
        return
    validate_tree(take.names, take.parents, path)
    fk = take.neutral_model()
    err = np.abs(fk - neutral_model).max(axis=(1, 2))
    if err.max() > 1e-4:
        j = int(np.argmax(err))
        raise ArmocapError(
            f"neutral_model disagrees with neutral_local by forward kinematics ({err[j]:.3g})",
            path,
            f"skeleton.neutral_model, joint {take.names[j]}",
        )


def _piece(header: dict, frames: list, path: str, file_where, first: int, space: str | None) -> tuple[Take, str]:
    """Frame objects (frames ``first``.. of the file; ``file_where(k)`` labels frame k) -> a
    Take of them, not yet validated, and their transform space (each frame must hold
    ``space`` when given: the earlier frames')."""
    names, n = header["names"], len(header["names"])
    if not frames:
        raise ArmocapError("the take has no frames", path, "frames")

    def where(k: int) -> str:  # the piece's frame k
        return file_where(first + k)

    for k, fr in enumerate(frames):
        if not isinstance(fr, dict):
            raise ArmocapError("a frame must be an object", path, where(k))
        has = [key for key in ("model", "local") if key in fr]
        if len(has) != 1:
            raise ArmocapError("a frame needs exactly one of 'model' and 'local'", path, where(k))
        if space is None:
            space = has[0]
        elif has[0] != space:
            raise ArmocapError(f"frame has '{has[0]}' but earlier frames have '{space}'", path, where(k))
        for key in ("t", "anchor"):
            if key not in fr:
                raise ArmocapError(f"missing field '{key}'", path, f"{where(k)}, field '{key}'")
    assert space is not None  # every frame has one of the two (checked above)
    try:
        times = np.array([fr["t"] for fr in frames], dtype=np.float64)
        anchors = np.array([fr["anchor"] for fr in frames], dtype=np.float64)
        joints = np.array([fr[space] for fr in frames], dtype=np.float64)
    except (ValueError, TypeError, OverflowError):  # OverflowError: an integer beyond float range
        _locate_frame_error(frames, space, names, path, where)
    if times.shape != (len(frames),) or anchors.shape != (len(frames), 16) or joints.shape != (len(frames), n, 16):
        _locate_frame_error(frames, space, names, path, where)
    tracked = np.array([fr.get("tracked", True) for fr in frames], dtype=object)
    bad = [k for k, v in enumerate(tracked) if not isinstance(v, bool)]
    if bad:
        raise ArmocapError("'tracked' must be true or false", path, f"{where(bad[0])}, field 'tracked'")
    scale = [fr.get("scale", 1.0) for fr in frames]
    bad = [k for k, v in enumerate(scale) if not _is_number(v)]
    if bad:
        raise ArmocapError("'scale' must be a number", path, f"{where(bad[0])}, field 'scale'")
    joint_tracked = None
    if any("joint_tracked" in fr for fr in frames):
        jt = [fr.get("joint_tracked", [True] * n) for fr in frames]
        bad = [
            k
            for k, v in enumerate(jt)
            if not (isinstance(v, list) and len(v) == n and all(isinstance(b, bool) for b in v))
        ]
        if bad:
            raise ArmocapError(f"'joint_tracked' must be {n} booleans", path, f"{where(bad[0])}, field 'joint_tracked'")
        joint_tracked = np.array(jt, bool)
    camera = _optional_matrices(frames, "camera", 16, path, where)
    intrinsics = _optional_matrices(frames, "intrinsics", 9, path, where)
    tracking_state = _optional_strings(frames, "state", path, where)
    tracking_reason = _optional_strings(frames, "reason", path, where)
    vision: VisionObservations | None = None
    warnings: list[str] = []
    if any(fr.get("vision") is not None for fr in frames):
        if header["version"] >= VISION_SINCE:
            vision = parse_vision([fr.get("vision") for fr in frames], times)
        else:
            vision, warnings = _reserved_vision(frames, times, path, first, header["version"])
    take = Take(
        names=list(names),
        parents=header["parents"],
        neutral_local=header["neutral_local"],
        fps=header["fps"],
        times=times,
        anchors=from_column_major(anchors),
        transforms=from_column_major(joints),
        space=space,
        tracked=tracked.astype(bool),
        scale=np.array(scale, dtype=np.float64),
        joint_tracked=joint_tracked,
        source=header["source"],
        warnings=warnings,
        camera=camera,
        intrinsics=intrinsics,
        tracking_state=tracking_state,
        tracking_reason=tracking_reason,
        vision=vision,
    )
    return take, space


def _reserved_vision(
    frames: list, times: np.ndarray, path: str, first: int, version: int
) -> tuple[VisionObservations | None, list[str]]:
    """Version 1 and 2 frames' ``vision`` (reserved then, with no defined shape): what
    ``armocap serve`` recorded from tyrax-mocap - its Vision keys as they came (cq, fa,
    ia, hl, hr) - read as tyrax's live link reads them (live.tyrax.vision_of); anything
    else ignored, with a warning. Returns (the observations or None, warnings)."""
    from ..live.tyrax import VISION_KEYS, vision_of

    rows, other = [], []
    for k, fr in enumerate(frames):
        v = fr.get("vision")
        row = None
        if isinstance(v, dict) and v and set(v) <= set(VISION_KEYS):
            row = vision_of(v, float(times[k]))
        elif v is not None:
            other.append(first + k)
        rows.append(row if row is not None else VisionObservations.empty(1))
    warnings = []
    if other:
        warnings.append(
            f"{path}: {len(other)} frame(s) from frame {other[0]} carry 'vision', which version {version} reserved"
            f" without a defined shape: ignored (version {VISION_SINCE} defines it)"
        )
    found = any(r.present.any() or r.dropped for r in rows)
    return (VisionObservations.concatenate(rows) if found else None), warnings


def _optional_matrices(frames: list, key: str, size: int, path: str, where) -> np.ndarray | None:
    """The frames' optional ``key`` (``size`` numbers, column-major; absent or null:
    unknown, NaN) as (F, n, n) matrices, or None when no frame has it."""
    if not any(fr.get(key) is not None for fr in frames):
        return None
    out = np.full((len(frames), size), np.nan)
    for k, fr in enumerate(frames):
        v = fr.get(key)
        if v is None:
            continue
        if not isinstance(v, list) or len(v) != size or not all(_is_number(x) and x is not None for x in v):
            raise ArmocapError(f"'{key}' must be {size} numbers or null", path, f"{where(k)}, field '{key}'")
        out[k] = v
    return from_column_major(out)


def _optional_strings(frames: list, key: str, path: str, where) -> list[str] | None:
    if not any(key in fr for fr in frames):
        return None
    out = []
    for k, fr in enumerate(frames):
        v = fr.get(key, "")
        if not isinstance(v, str):
            raise ArmocapError(f"'{key}' must be a string", path, f"{where(k)}, field '{key}'")
        out.append(v[:64])
    return out


def _locate_frame_error(frames: list, space: str, names: list, path: str, where) -> NoReturn:
    n = len(names)
    for k, fr in enumerate(frames):
        if not _is_number(fr["t"]) or fr["t"] is None:
            raise ArmocapError("'t' must be a number", path, f"{where(k)}, field 't'")
        a = fr["anchor"]
        if not isinstance(a, list) or len(a) != 16 or not all(_is_number(x) for x in a):
            raise ArmocapError("'anchor' must be 16 numbers", path, f"{where(k)}, field 'anchor'")
        ms = fr[space]
        if not isinstance(ms, list) or len(ms) != n:
            got = len(ms) if isinstance(ms, list) else type(ms).__name__
            raise ArmocapError(f"'{space}' must hold {n} matrices, found {got}", path, f"{where(k)}, field '{space}'")
        for j, m in enumerate(ms):
            if not isinstance(m, list) or len(m) != 16 or not all(_is_number(x) for x in m):
                raise ArmocapError("expected 16 numbers", path, f"{where(k)}, joint {names[j]}, field '{space}'")
    raise ArmocapError("unreadable frames", path, "frames")


def take_header(take: Take) -> dict:
    """The take's JSON object without frames (the first line of a JSON Lines file)."""
    return {
        "format": FORMAT,
        "version": VERSION,
        "fps": take.fps,
        "source": take.source,
        "skeleton": {
            "joints": list(take.names),
            "parents": [int(p) for p in take.parents],
            "neutral_local": np.round(to_column_major(take.neutral_local), _DIGITS).tolist(),
        },
    }


def frame_object(
    t: float,
    anchor: np.ndarray,
    transforms: np.ndarray,
    space: str,
    tracked: bool = True,
    scale: float = 1.0,
    joint_tracked=None,
    **extra,
) -> dict:
    """One frame of a take as its JSON object: ``anchor`` (4, 4) and ``transforms``
    (J, 4, 4) row-major, written column-major; ``extra`` keys are kept as given (the
    reader ignores keys it does not know)."""
    fr = {
        "t": float(t),
        "anchor": np.round(to_column_major(anchor), _DIGITS).tolist(),
        space: np.round(to_column_major(transforms), _DIGITS).tolist(),
        "tracked": bool(tracked),
        "scale": float(scale),
    }
    if joint_tracked is not None:
        fr["joint_tracked"] = [bool(b) for b in joint_tracked]
    fr.update(extra)
    return fr


def _frame_objects(take: Take):
    jt = take.joint_tracked
    cam = None if take.camera is None else np.round(to_column_major(take.camera), _DIGITS)
    intr = None if take.intrinsics is None else np.round(to_column_major(take.intrinsics), 6)
    vision_rows = None if take.vision is None else for_writing(take.vision)
    for k in range(take.n_frames):
        extra = {}
        if cam is not None and np.isfinite(cam[k]).all():
            extra["camera"] = cam[k].tolist()
        if intr is not None and np.isfinite(intr[k]).all():
            extra["intrinsics"] = intr[k].tolist()
        for key, values in (("state", take.tracking_state), ("reason", take.tracking_reason)):
            if values is not None and values[k]:
                extra[key] = values[k]
        vision = None if vision_rows is None else vision_object(vision_rows, k)
        if vision is not None:
            extra["vision"] = vision
        yield frame_object(
            take.times[k],
            take.anchors[k],
            take.transforms[k],
            take.space,
            take.tracked[k],
            take.scale[k],
            None if jt is None else jt[k],
            **extra,
        )


def write_take_json(take: Take, path: str | os.PathLike) -> None:
    """Write a ``*.take.json`` file atomically."""
    doc = take_header(take)
    doc["frames"] = list(_frame_objects(take))
    with atomic_write(path) as f:
        f.write(json.dumps(doc, separators=(",", ":")).encode())


def write_take_jsonl(take: Take, path: str | os.PathLike) -> None:
    """Write a ``*.take.jsonl`` file atomically: header line, then a line per frame."""
    with atomic_write(path) as f:
        f.write((json.dumps(take_header(take), separators=(",", ":")) + "\n").encode())
        for fr in _frame_objects(take):
            f.write((json.dumps(fr, separators=(",", ":")) + "\n").encode())
