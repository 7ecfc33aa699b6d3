"""Fast decimal text for large float arrays (BVH motion data), vectorized with numpy.

Python's per-value formatting runs at about 20 MB/s. Here every value becomes two
or three 8-byte words looked up in small digit tables (sign and integer digits,
then '.', six decimals and the separator), in cache-sized chunks; zero bytes pad
the words and are squeezed out at the end.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

DECIMALS = 6
_CHUNK = 1 << 16  # values per chunk: keeps the work in cache and avoids page faults


def _words(texts: list[bytes], align_right: bool) -> np.ndarray:
    """Texts of at most 8 bytes -> uint64 words holding them, zero-padded (every byte
    placed by one scatter: a loop over the 20,000 texts cost 0.1 s a process)."""
    lens = np.fromiter(map(len, texts), np.int64, len(texts))
    flat = np.frombuffer(b"".join(texts), np.uint8)
    rows = np.repeat(np.arange(len(texts)), lens)
    col = np.arange(len(flat)) - np.repeat(np.cumsum(lens) - lens, lens)  # place within its text
    if align_right:
        col += 8 - np.repeat(lens, lens)
    raw = np.zeros((len(texts), 8), np.uint8)
    raw[rows, col] = flat
    return raw.view("<u8").ravel()


@lru_cache(maxsize=1)
def _tables() -> dict[str, np.ndarray]:
    n4 = range(10**4)
    return {
        # sign and up to 4 integer digits, indexed by int_part + 10**4 * negative
        "int": _words([b"%d" % i for i in n4] + [b"-%d" % i for i in n4], True),
        # the high integer digits (0 -> only the sign), then the low four, zero-padded
        "high": _words([b"%d" % i if i else b"" for i in n4] + [b"-%d" % i if i else b"-" for i in n4], True),
        "low0": _words([b"%04d" % i for i in n4], True),
        # '.' and the first three decimals; the last three and the separator
        "frac_a": _words([b".%03d" % i for i in range(1000)], False),
        "frac_b": _words([b"\0\0\0\0%03d " % i for i in range(1000)], False),
    }


def format_rows(values: np.ndarray) -> bytes:
    """(R, C) floats -> text: C values a line, separated by single spaces, each as
    ``%.6f`` would write it (but minus zero is written ``0.000000``), each line
    ending in a newline. Values of 1e8 or more in magnitude, or non-finite ones,
    are written by Python's formatting instead (slow but exact)."""
    values = np.asarray(values, dtype=np.float64)
    n_rows, n_cols = values.shape
    if values.size == 0:
        return b"\n" * n_rows
    flat = values.ravel()
    if not np.isfinite(flat).all() or np.abs(flat).max() >= 1e8 - 1:
        return _format_rows_slow(values)
    tables = _tables()
    is_last = np.zeros(_CHUNK, bool)
    parts = []
    rows_per_chunk = max(1, _CHUNK // n_cols)
    for r0 in range(0, n_rows, rows_per_chunk):
        chunk = flat[r0 * n_cols : min(n_rows, r0 + rows_per_chunk) * n_cols]
        n = len(chunk)
        scaled = np.rint(np.abs(chunk) * 10**DECIMALS).astype(np.int64)
        int_part = scaled // 10**DECIMALS
        frac = (scaled - int_part * 10**DECIMALS).astype(np.int32)
        negative = (chunk < 0) & (scaled > 0)
        frac_word = tables["frac_a"][frac // 1000] | tables["frac_b"][frac % 1000]
        is_last[:n] = False
        is_last[n_cols - 1 : n : n_cols] = True
        last = is_last[:n]  # the line's last value ends in a newline, not a space
        frac_word[last] = (frac_word[last] & np.uint64(0x00FFFFFFFFFFFFFF)) | np.uint64(ord("\n") << 56)
        if int_part.max() < 10**4:
            words = np.empty((n, 2), np.uint64)
            words[:, 0] = tables["int"][int_part + negative * 10**4]
            words[:, 1] = frac_word
        else:
            high = int_part // 10**4
            low = int_part - high * 10**4
            words = np.empty((n, 3), np.uint64)
            words[:, 0] = tables["high"][high + negative * 10**4]
            words[:, 1] = np.where(high > 0, tables["low0"][low], tables["int"][low])
            words[:, 2] = frac_word
        text = words.view(np.uint8)
        parts.append(text[text != 0].tobytes())
    return b"".join(parts)


def _format_rows_slow(values: np.ndarray) -> bytes:
    lines = (" ".join("%.6f" % (v + 0.0) for v in row) for row in values.tolist())
    return ("\n".join(lines) + "\n").encode()
