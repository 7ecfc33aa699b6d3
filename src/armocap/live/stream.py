"""``armocap stream``: play a take to ``armocap serve`` (or any server of the two
protocols) in real time, as a phone would - for demos, without an iPhone, and tests."""

from __future__ import annotations

import asyncio
import time

from websockets.asyncio.client import connect
from websockets.exceptions import ConnectionClosed, InvalidHandshake, InvalidURI

from ..errors import ArmocapError
from ..take import Take
from . import tyrax, v1
from .wire import ProtocolError, pack, unpack

PROTOCOLS = ("armocap", "tyrax")


def messages(take: Take, protocol: str, code: str) -> tuple[list[bytes], list[bytes]]:
    """(the messages before the frames, one message per frame) of a take."""
    if protocol == "tyrax":
        return [tyrax.encode_hello(code), tyrax.encode_bodyrest(take)], list(tyrax.encode_bodies(take))
    if protocol == "armocap":
        return [v1.encode_hello(take, code)], list(v1.encode_frames(take))
    raise ArmocapError(f"--protocol must be one of {', '.join(PROTOCOLS)}, not {protocol!r}")


async def stream_take(
    take: Take,
    address: str,
    code: str,
    protocol: str = "armocap",
    speed: float = 1.0,
    loops: int = 1,
    max_seconds: float | None = None,
) -> dict:
    """Send the take to ``address`` (HOST:PORT) at ``speed`` times real time, ``loops``
    times; returns {"frames": sent, "seconds": ..., "project": ...}."""
    if not speed > 0:
        raise ArmocapError("--speed must be positive")
    first, frames = messages(take, protocol, code)
    url = f"ws://{address}/"
    times = take.times - take.times[0]
    period = float(times[-1]) + 1.0 / take.fps
    sent = 0
    try:
        async with connect(url, max_size=2**20, compression=None, open_timeout=10) as ws:
            await ws.send(first[0])
            answer, _ = unpack(await asyncio.wait_for(ws.recv(decode=False), 10))
            if answer.get("t") != "welcome":
                raise ArmocapError(f"the server refused: {answer.get('reason', answer.get('t'))}", address)
            for m in first[1:]:
                await ws.send(m)
            start = time.perf_counter()
            for loop in range(loops):
                if max_seconds is not None and time.perf_counter() - start > max_seconds:
                    break
                for k, m in enumerate(frames):
                    due = start + (loop * period + times[k]) / speed
                    wait = due - time.perf_counter()
                    if wait > 0:
                        await asyncio.sleep(wait)
                    if max_seconds is not None and time.perf_counter() - start > max_seconds:
                        break
                    if loop:  # times (and sequence numbers) go on increasing
                        msg, trailer = unpack(m)
                        msg["ts"] += loop * period
                        if "seq" in msg:
                            msg["seq"] += loop * len(frames)
                        m = pack(msg, trailer)
                    await ws.send(m)
                    sent += 1
            await ws.send(pack({"t": "bye", "reason": "end of take"}))
            seconds = time.perf_counter() - start
    except (OSError, InvalidHandshake, InvalidURI, asyncio.TimeoutError) as e:
        raise ArmocapError(f"cannot stream to ws://{address}/: {e}", address)
    except ConnectionClosed as e:
        raise ArmocapError(f"the server closed the connection: {e.rcvd.reason if e.rcvd else 'no reason'}", address)
    except ProtocolError as e:
        raise ArmocapError(f"the server's answer does not follow the protocol: {e}", address)
    return {"frames": sent, "seconds": seconds}
