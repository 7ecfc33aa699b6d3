"""What the fuzzer feeds: one function per reader, and the whole path, each taking the
raw bytes of one input. The only exception any of them may raise is ArmocapError (the
documented one-line error); anything else is a crash the fuzzer reports.

Readers take paths, so an input is written to a file on a RAM disk first (its name
carries the ending that picks the reader)."""

from __future__ import annotations

import os
import struct
import tempfile
import time
import warnings

import numpy as np

from armocap.errors import ArmocapError

# A RAM disk when there is one: the fuzzer writes a file per input.
_DIR = tempfile.mkdtemp(prefix="armocap-fuzz-", dir="/dev/shm" if os.path.isdir("/dev/shm") else None)


def _file(data: bytes, suffix: str) -> str:
    path = os.path.join(_DIR, "input" + suffix)
    with open(path, "wb") as f:
        f.write(data)
    return path


def _reader(suffix: str):
    def run(data: bytes) -> None:
        from armocap.io.formats import load

        motion_or_take = load(_file(data, suffix))
        motion_or_take.n_frames  # noqa: B018  (a reader returns a whole object)

    return run


def _rig(suffix: str):
    def run(data: bytes) -> None:
        from armocap.rigs import load_rig

        load_rig(_file(data, suffix))

    return run


def pipeline(data: bytes) -> None:
    """load -> convert -> clean -> write, for a take (first byte even) or a BVH (odd):
    what ``armocap clean`` does."""
    from armocap.api import clean_file

    if not data:
        return
    suffix = ".take.bin" if data[0] % 2 == 0 else ".bvh"
    clean_file(_file(data[1:], suffix), os.path.join(_DIR, "out.bvh"))


def live(data: bytes) -> None:
    """A connection's messages, as a phone would send them ([u32 length][message] ...),
    through the server's own receive path (``_handle``: what ``_receive`` calls, without
    its net for the server's own errors): hello, skeleton, frames, commands. A message
    may only be refused with ProtocolError (counted and dropped; the connection goes on)."""
    from armocap.live import tyrax, v1
    from armocap.live.server import LiveServer, Performer, ServeOptions
    from armocap.live.wire import MAX_MESSAGE, ProtocolError, unpack

    messages = []
    pos = 0
    while pos + 4 <= len(data) and len(messages) < 200:
        (n,) = struct.unpack_from("<I", data, pos)
        n = min(n, MAX_MESSAGE + 1, len(data) - pos - 4)
        messages.append(data[pos + 4 : pos + 4 + n])
        pos += 4 + n
    if not messages:
        return
    server = LiveServer(ServeOptions(vmc=[], record=None, code="000000"))
    try:
        hello, trailer = unpack(messages[0])
    except ProtocolError:
        return
    if tyrax.is_hello(hello):
        performer = Performer(None, "fuzz", "tyrax")
    elif v1.is_hello(hello):
        performer = Performer(None, "fuzz", "armocap")
        try:
            server._start(performer, v1.decode_hello(hello, trailer))
        except ProtocolError:
            return
    else:
        return
    for k, m in enumerate(messages[1:]):
        try:
            server._handle(performer, m, float(k))
        except ProtocolError:
            pass


TARGETS = {
    "take_json": _reader(".take.json"),
    "take_jsonl": _reader(".take.jsonl"),
    "take_bin": _reader(".take.bin"),
    "tmocap": _reader(".tmocap"),
    "bvh": _reader(".bvh"),
    "rig_json": _rig(".json"),
    "rig_bvh": _rig(".bvh"),
    "rig_gltf": _rig(".glb"),
    "pipeline": pipeline,
    "live": live,
}


READERS = ("take_json", "take_jsonl", "take_bin", "tmocap", "bvh", "rig_json", "rig_bvh", "rig_gltf")
# A reader may take a second per megabyte, and this long for any input however small
# (the fixed cost of a call; seeds read in 1-5 ms). Counted in this thread's CPU time, not
# the clock's: on a machine busy with other work a seed's read took 0.29 s by the clock
# (TooSlow, a false crash in the test suite's smoke run) while a blow-up costs CPU anyway.
MIN_BUDGET_S = 0.25


class TooSlow(Exception):
    """A reader ran longer than its budget: a crash for the fuzzer."""


def run_one(target: str, data: bytes) -> None:
    """Run ``target`` on ``data``; ArmocapError is the expected way to refuse it. A
    reader that takes longer than max(MIN_BUDGET_S, 1 s per MB) of CPU raises TooSlow."""
    t0 = time.thread_time()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        np.seterr(all="ignore")
        try:
            TARGETS[target](data)
        except ArmocapError:
            pass
    took = time.thread_time() - t0
    if target in READERS and took > max(MIN_BUDGET_S, len(data) / 1e6):
        raise TooSlow(f"{target} took {took:.3f} s for {len(data)} bytes")
