"""``armocap serve``: one asyncio process (the ``websockets`` library) that takes the
phone's stream, cleans it frame by frame, sends it to VMC receivers, records it, and
serves the monitor page - all on one port.

A phone connects with a WebSocket to ``ws://ADDR:PORT/`` and speaks tyrax-mocap's
protocol or armocap's v1 (told apart by the hello). A browser gets the monitor page at
``http://ADDR:PORT/``; the page's own WebSocket is ``/monitor``. Safety: the hello must
carry the pairing code (else ``deny``); five wrong codes (or control secrets) from one
address within a minute lock it out for a minute; a WebSocket whose ``Origin`` is not
one of serve's own pages is refused at the handshake (a web page open in the user's
browser cannot reach serve); a monitor watches freely but changes nothing (recording,
calibrate, zero) without serve's secret - the token serve prints, or the pairing code;
messages over 64 KiB close the connection; any other message that cannot be used
(malformed, or a frame holding no pose) is dropped and counted, and never ends the
connection. Each performer has its own VMC target(s) and recording.
"""

from __future__ import annotations

import asyncio
import fcntl
import json
import secrets
import signal
import socket
import struct
import sys
import time
import traceback
from collections import deque
from dataclasses import dataclass, field
from http import HTTPStatus
from importlib import resources
from urllib.parse import parse_qs, urlsplit

import numpy as np
from websockets.asyncio.server import serve
from websockets.datastructures import Headers
from websockets.exceptions import ConnectionClosed
from websockets.http11 import Response

from .. import arkit
from ..choices import EXTREMITY_MODES, LIVE_PRESETS, SERVE_PORT
from ..clean.live import LiveParams, live_params
from ..clean.live_frame import LiveFrame, LiveHeader
from ..clean.live_preset import LivePipeline, LivePose
from ..errors import ArmocapError
from ..extremities import HAND_GROUPS
from ..skeleton import forward_kinematics
from . import tyrax, v1
from .avatar import RootFit, read_avatar, root_fit
from .pairing import pairing_uri, qr_svg, qr_terminal
from .record import TakeRecorder
from .sanity import DegenerateFrame, check_frame
from .vmc import VmcSender
from .wire import MAX_MESSAGE, ProtocolError, loads, pack, unpack

DEFAULT_PORT = SERVE_PORT
LOCKOUT_TRIES = 5
LOCKOUT_S = 60.0
HELLO_TIMEOUT_S = 10.0
MONITOR_HZ = 20.0
VMC_PORT_STEP = 2  # performer k's default VMC port: 39539 + 2 k (39540 is the VMC performer's own port)
LOOPBACK = ("127.0.0.1", "::1", "::ffff:127.0.0.1")
LOOPBACK_NAMES = ("127.0.0.1", "localhost", "[::1]")  # as a browser writes them in Host and Origin
MAX_ERRORS_SHOWN = 5  # tracebacks of unexpected errors printed (the rest counted)


@dataclass
class ServeOptions:
    port: int = DEFAULT_PORT
    bind: str = "0.0.0.0"
    vmc: list[tuple[str, int]] = field(default_factory=lambda: [("127.0.0.1", 39539)])
    vmc_bundle: bool = True
    record: str | None = None
    preset: str = "live"
    delay_frames: int = 0
    rig: str = "unity-humanoid"
    code: str | None = None
    performers: int = 1
    token: str | None = None  # the monitor's control secret (random unless given)
    allow_origins: list[str] = field(default_factory=list)  # browser origins allowed besides serve's own
    extremities: str = "auto"  # the joints ARKit freezes, solved frame by frame (extremities.live)
    avatar: str | None = None  # a .vrm/.glb whose size VMC's root fits (None: the take's, 1:1)

    def check(self) -> None:
        if self.code is None:
            self.code = f"{secrets.randbelow(10**6):06d}"
        if not (len(self.code) == 6 and self.code.isdigit()):
            raise ArmocapError(f"--code must be six digits, not {self.code!r}")
        if self.token is None:
            self.token = secrets.token_urlsafe(16)
        if not 0 <= self.port < 65536:
            raise ArmocapError(f"--port must be 0-65535, not {self.port}")
        if self.performers < 1:
            raise ArmocapError("--performers must be 1 or more")
        if self.performers > 1 and len(self.vmc) not in (0, 1, self.performers):
            raise ArmocapError(
                f"--performers {self.performers} with {len(self.vmc)} --vmc targets: give one (performer k then "
                f"gets its port + {VMC_PORT_STEP} k) or one per performer, in order"
            )
        self.live()
        if self.extremities not in EXTREMITY_MODES:
            raise ArmocapError(f"--extremities must be one of {', '.join(EXTREMITY_MODES)}, not {self.extremities!r}")

    def live(self) -> LiveParams | None:
        """The live cleaner's settings (None: preset "none"), the preset and delay checked
        (clean.live.live_params)."""
        return live_params(self.preset, self.delay_frames, LIVE_PRESETS)

    def vmc_of(self, slot: int) -> list[tuple[str, int]]:
        """The VMC targets of performer ``slot`` (0-based): every --vmc for one performer;
        with several, the slot's own --vmc, or the one target's port + VMC_PORT_STEP x slot."""
        if self.performers == 1 or not self.vmc:
            return list(self.vmc)
        if len(self.vmc) == self.performers:
            return [self.vmc[slot]]
        host, port = self.vmc[0]
        return [(host, port + VMC_PORT_STEP * slot)]


class Stats:
    """Counters and latency samples of the server (read by the monitor and the summary)."""

    def __init__(self):
        self.frames = self.malformed = self.dropped = self.denied = self.out_of_order = 0
        self.degenerate = self.refused = self.errors = 0
        self.slow_frames = 0  # frames served while the kernels were compiling (their Python path)
        self.process_ms: deque = deque(maxlen=100_000)  # frame decoded -> pose ready
        self.latency_ms: deque = deque(maxlen=100_000)  # message received -> VMC sent
        # the age of each pose sent: its frame's arrival -> VMC sent (the delay included)
        self.age_ms: deque = deque(maxlen=100_000)
        self.arrivals: deque = deque(maxlen=120)

    def percentile(self, samples, p: float) -> float:
        return float(np.percentile(samples, p)) if samples else 0.0

    def fps(self) -> float:
        a = self.arrivals
        return (len(a) - 1) / (a[-1] - a[0]) if len(a) > 1 and a[-1] > a[0] else 0.0


class Performer:
    """One connected phone: its protocol, pipeline, recording and counters."""

    def __init__(self, ws, name: str, protocol: str, slot: int = 0):
        self.ws, self.name, self.protocol, self.slot = ws, name, protocol, slot
        self.header: LiveHeader | None = None
        self.pipeline: LivePipeline | None = None
        self.recorder: TakeRecorder | None = None
        self.vmc: VmcSender | None = None
        self.root_fit: tuple[object, RootFit] | None = None  # (the skeleton it was fitted on, the fit)
        self.fingers_sent = False  # whether VMC's finger bones go out (see Server._show)
        self.last_seq: int | None = None
        self.last_t: float | None = None
        self.frames = self.malformed = self.degenerate = 0
        self.pose: LivePose | None = None
        self.pose_age_ms = 0.0  # the age of the last pose sent (its frame's arrival -> now)
        self.arrived: deque = deque()  # (frame time, arrival) of the frames the delay holds
        self.tracking = "waiting for the skeleton"


class LiveServer:
    def __init__(self, options: ServeOptions):
        options.check()
        self.o = options
        self.live = options.live()  # each performer's pipeline copies these settings
        self.stats = Stats()
        self.performers: list[Performer] = []
        self.monitors: set = set()
        self.failures: dict[str, deque] = {}
        self.locked: dict[str, float] = {}
        self.recording = options.record is not None
        self.recordings: list[TakeRecorder] = []  # every file this run made (status keeps them)
        self.started = time.monotonic()
        self.kernels = "ready"  # or "preparing": serve_forever compiles them in the background
        self.errors_shown = 0
        self.port = options.port
        self.page = resources.files(__package__).joinpath("monitor.html").read_bytes()
        # the body joints unless the rig follows others (fingers): the recording keeps all
        from ..rigs import load_rig

        sources = {s for s in load_rig(options.rig).sources if s} if options.rig not in (None, "arkit") else set()
        self.joints = "body" if sources <= set(arkit.BODY_JOINTS) else "all"
        self.avatar = read_avatar(options.avatar) if options.avatar else None

    # -- HTTP: the monitor page -------------------------------------------------------

    @property
    def recorded(self) -> list[str]:
        return [str(r.path) for r in self.recordings]

    def origins(self) -> set[str]:
        """The browser origins of serve's own pages: ``http://HOST:PORT`` for loopback,
        every address a phone or browser can reach serve at, the machine's name, and
        --allow-origin's. (React Native's iOS WebSocket, tyrax-mocap's, sends the address
        typed into the phone as its Origin: one of these.)"""
        names = set(LOOPBACK_NAMES) | {f"[{h}]" if ":" in h else h for h in self.hosts()}
        hostname = socket.gethostname().lower()
        names |= {hostname, hostname + ".local"}
        own = {f"http://{h}:{self.port}" for h in names}
        return own | {o.lower().rstrip("/") for o in self.o.allow_origins}

    def _local(self, connection, request) -> bool:
        """A request from this computer to a loopback name: the only one given secrets by
        default (a page of another site that a DNS trick points at 127.0.0.1 carries its
        own name in Host, and is not)."""
        host = request.headers.get("Host", "").lower()
        named = any(host == n or host.startswith(n + ":") for n in LOOPBACK_NAMES)
        return named and (connection.remote_address or ("",))[0] in LOOPBACK

    def process_request(self, connection, request):
        if request.headers.get("Upgrade", "").lower() == "websocket":
            origin = request.headers.get("Origin")
            if origin is not None and origin.lower().rstrip("/") not in self.origins():
                # a browser page of another site (phone apps send none, or serve's own address)
                self.stats.refused += 1
                return connection.respond(HTTPStatus.FORBIDDEN, f"origin {origin[:100]} is not serve's\n")
            return None
        path = request.path.split("?")[0]
        if path in ("/", "/index.html"):
            # the control token only to a page opened on this computer (the banner prints
            # the address with the token for other computers)
            token = self.o.token if self._local(connection, request) else ""
            assert token is not None  # set by ServeOptions.check
            page = self.page.replace(b'content="" id="armocap-token"', f'content="{token}" id="armocap-token"'.encode())
            return _response(page, "text/html; charset=utf-8")
        if path == "/favicon.ico":
            return _response(b"", "image/x-icon")
        if path == "/status.json":
            return _response(json.dumps(self.status(False)).encode(), "application/json")
        if path == "/pairing.svg":
            # the code only to a page opened on this computer: anyone on the network
            # can open the monitor, and the code is what keeps strangers' phones out
            local = self._local(connection, request)
            uri = pairing_uri(self.hosts(), self.port, self.o.code if local else None)
            return _response(qr_svg(uri).encode(), "image/svg+xml")
        return connection.respond(HTTPStatus.NOT_FOUND, "not found\n")

    def hosts(self) -> list[str]:
        """The addresses a phone can reach this server at (every LAN address when
        bound to all interfaces)."""
        return lan_addresses() if self.o.bind in ("0.0.0.0", "") else [self.o.bind]

    # -- the phones -------------------------------------------------------------------

    def _locked_out(self, ip: str) -> bool:
        until = self.locked.get(ip)
        if until is not None and time.monotonic() < until:
            return True
        self.locked.pop(ip, None)
        return False

    def _wrong_code(self, ip: str) -> None:
        now = time.monotonic()
        tries = self.failures.setdefault(ip, deque())
        tries.append(now)
        while tries and now - tries[0] > LOCKOUT_S:
            tries.popleft()
        if len(tries) >= LOCKOUT_TRIES:
            self.locked[ip] = now + LOCKOUT_S
            tries.clear()

    async def _deny(self, ws, reason: str) -> None:
        self.stats.denied += 1
        try:
            await ws.send(pack({"t": "deny", "reason": reason}))
            await ws.close(1008, reason[:100])
        except ConnectionClosed:
            pass

    async def handler(self, ws) -> None:
        if ws.request.path.split("?")[0] == "/monitor":
            return await self._monitor(ws)
        ip = ws.remote_address[0] if ws.remote_address else "?"
        try:
            data = await asyncio.wait_for(ws.recv(), HELLO_TIMEOUT_S)
            if self._locked_out(ip):
                return await self._deny(ws, "too many wrong pairing codes from this address; try again in a minute")
            hello, trailer = unpack(data)
        except (asyncio.TimeoutError, ConnectionClosed):
            return
        except ProtocolError:
            self.stats.malformed += 1
            return await self._deny(ws, "the first message must be a hello")
        if tyrax.is_hello(hello):
            protocol = "tyrax"
        elif v1.is_hello(hello):
            protocol = "armocap"
        else:
            self.stats.malformed += 1
            return await self._deny(ws, "the first message must be a hello (tyrax-mocap proto 1 or armocap v1)")
        if str(hello.get("code", "")) != self.o.code:
            self._wrong_code(ip)
            return await self._deny(ws, "wrong pairing code")
        slots = {q.slot for q in self.performers}
        free = [k for k in range(self.o.performers) if k not in slots]
        if not free:
            return await self._deny(ws, "another performer is connected (armocap serve --performers N allows more)")
        name = str(hello.get("name") or hello.get("client") or protocol)[:60]
        p = Performer(ws, name, protocol, free[0])
        if protocol == "armocap":
            try:
                self._start(p, v1.decode_hello(hello, trailer))
            except ProtocolError as e:
                self.stats.malformed += 1
                return await self._deny(ws, str(e))
        self.performers.append(p)
        try:
            await ws.send(pack({"t": "welcome", "project": "armocap", "server": "armocap serve", "version": 1}))
            async for data in ws:
                self._receive(p, data, time.perf_counter())
        except ConnectionClosed:
            pass
        finally:
            self.performers.remove(p)
            self._finish(p)

    def _finish(self, p: Performer) -> None:
        """A performer's connection ended: the poses its delay still holds go out (to
        VMC and the monitor), its recording closes, its VMC socket too."""
        if p.pipeline is not None:
            for pose in p.pipeline.flush():
                self._show(p, pose)
        self._stop_recording(p)
        if p.vmc is not None:
            p.vmc.close()
            p.vmc = None

    def _start(self, p: Performer, header: LiveHeader) -> None:
        """The skeleton is known: the pipeline (the recording starts at the first frame)."""
        p.header = header
        p.pipeline = LivePipeline(
            header,
            self.live,
            self.o.rig,
            joints=self.joints,
            extremities=self.o.extremities,
        )
        p.tracking = "connected"

    def _start_recording(self, p: Performer) -> None:
        if p.recorder is None and p.header is not None and self.o.record:
            name = p.name if self.o.performers == 1 else f"{p.name}-{p.slot + 1}"
            p.recorder = TakeRecorder(self.o.record, p.header, name)
            self.recordings.append(p.recorder)

    def _stop_recording(self, p: Performer) -> None:
        if p.recorder is not None:
            p.recorder.close()
            p.recorder = None

    def _receive(self, p: Performer, data, t_recv: float) -> None:
        """One message from a phone. One that cannot be used is counted and dropped
        (malformed, or degenerate: a frame holding no pose); an error of the server's own
        is counted and its traceback printed (the first few) - the connection goes on."""
        try:
            self._handle(p, data, t_recv)
        except DegenerateFrame:
            self.stats.degenerate += 1
            p.degenerate += 1
        except ProtocolError:
            self.stats.malformed += 1
            p.malformed += 1
        except Exception:  # a bug: shown, but one message must not end a performance
            self.stats.errors += 1
            if self.errors_shown < MAX_ERRORS_SHOWN:
                self.errors_shown += 1
                print(f"armocap serve: error on a message of {p.name}:\n{traceback.format_exc()}", file=sys.stderr)

    def _handle(self, p: Performer, data, t_recv: float) -> None:
        """One message from a phone; ProtocolError (DegenerateFrame) for one that cannot
        be used (the fuzzer calls this: anything else it raises is a bug)."""
        if len(data) > MAX_MESSAGE:
            raise ProtocolError("too long")
        message, trailer = unpack(data)
        kind = message["t"]
        if kind == "bodyrest" and p.protocol == "tyrax":
            if p.header is None:
                self._start(p, tyrax.decode_bodyrest(message, trailer))
            return
        if kind in ("body", "frame"):
            if p.header is None:
                return  # frames before the skeleton are dropped, as the protocol says
            if (kind == "body") != (p.protocol == "tyrax"):
                raise ProtocolError(f"'{kind}' is not a message of the {p.protocol} protocol")
            decode = tyrax.decode_body if kind == "body" else v1.decode_frame
            frame = decode(message, trailer, p.header)
            self._frame(p, frame, t_recv)
            return
        if kind == "cmd":
            self._command(p, str(message.get("cmd")))
            return
        if kind == "bye":
            if p.ws is not None:
                asyncio.ensure_future(p.ws.close(1000, "bye"))
            return
        raise ProtocolError(f"unknown message type {kind!r}")

    def _command(self, p: Performer | None, cmd: str) -> None:
        targets = [p] if p is not None else list(self.performers)
        for q in targets:
            if q.pipeline is None:
                continue
            if cmd == "calibrate":
                q.pipeline.calibrate()
            elif cmd == "zero":
                q.pipeline.zero()
            else:
                raise ProtocolError(f"unknown command {cmd!r}")

    def _frame(self, p: Performer, frame: LiveFrame, t_recv: float) -> None:
        s = self.stats
        if p.last_t is not None and frame.t <= p.last_t:
            s.out_of_order += 1  # a take's times increase: an older frame is dropped
            return
        check_frame(frame)  # DegenerateFrame: dropped before it reaches the pipeline or the file
        if p.pipeline is None:  # frames before the skeleton (tyrax's bodyrest) are dropped by _handle
            return
        t0 = time.perf_counter()
        pose = p.pipeline.step(frame)  # DegenerateFrame for a first frame that makes no skeleton
        if frame.seq is not None and p.last_seq is not None and frame.seq > p.last_seq + 1:
            s.dropped += frame.seq - p.last_seq - 1
        p.last_t, p.last_seq = frame.t, frame.seq if frame.seq is not None else p.last_seq
        p.arrived.append((frame.t, t_recv))
        if pose is not None:
            s.process_ms.append((time.perf_counter() - t0) * 1e3)
            self._show(p, pose)
            s.latency_ms.append((time.perf_counter() - t_recv) * 1e3)
        if self.recording and p.recorder is None:
            self._start_recording(p)  # a file at the first frame, not at pairing
        if p.recorder is not None:
            p.recorder.append(frame)
        # counted last: a reader of the counts (the monitor, a test's thread) finds the frame handled
        p.tracking = "tracked" if frame.tracked else "lost"
        s.slow_frames += self.kernels != "ready"
        p.frames += 1
        s.arrivals.append(t_recv)
        s.frames += 1

    def _vmc_root(self, p: Performer, pose: LivePose) -> np.ndarray:
        """The root VMC sends: the take's hips fitted to --avatar (1:1 without), the fit
        made again when a calibration rebuilt the skeleton."""
        assert p.pipeline is not None and p.pipeline.skeleton is not None and pose.hips is not None
        if p.root_fit is None or p.root_fit[0] is not p.pipeline.skeleton:
            p.root_fit = (p.pipeline.skeleton, root_fit(self.avatar, p.pipeline.skeleton))
        return p.root_fit[1].place(pose.hips)

    def _show(self, p: Performer, pose: LivePose) -> None:
        """A pose out of the pipeline: to the performer's VMC targets and the monitor,
        its age (from its frame's arrival to its VMC datagrams sent, the delay included)
        measured."""
        if not (np.isfinite(pose.q).all() and np.isfinite(pose.root).all()):
            self.stats.degenerate += 1  # never sent: nothing non-finite goes out
            p.degenerate += 1
            return
        p.pose = pose
        assert p.pipeline is not None  # a pose came from it
        targets = self.o.vmc_of(p.slot)
        if pose.rig_q is not None and pose.rig_root is not None and targets and p.pipeline.rig_map:
            if p.vmc is None:
                rig = p.pipeline.rig_map
                p.vmc = VmcSender(rig.skeleton, targets, self.o.vmc_bundle, rig.optional)
            # the finger bones, from the first pose whose hands were solved on (a receiver keeps
            # a bone's last value: stopping them would leave the fingers where they were)
            p.fingers_sent = p.fingers_sent or bool(pose.sources and any(pose.sources.get(g) for g in HAND_GROUPS))
            p.vmc.send(pose.rig_q, self._vmc_root(p, pose), pose.t, p.fingers_sent)
        while p.arrived and p.arrived[0][0] < pose.t:
            p.arrived.popleft()  # frames the pipeline showed no pose for (before the first tracked one)
        if p.arrived and p.arrived[0][0] == pose.t:
            p.pose_age_ms = (time.perf_counter() - p.arrived.popleft()[1]) * 1e3
            self.stats.age_ms.append(p.pose_age_ms)

    # -- the monitor ------------------------------------------------------------------

    def _control(self, ws) -> bool | None:
        """Whether a monitor may change state: True with the right secret in its address
        (``/monitor?token=``: serve's token or the pairing code), False without one, None
        for a wrong one (counted towards the address' lockout, as a wrong pairing code)."""
        given = parse_qs(urlsplit(ws.request.path).query).get("token", [""])[0]
        if not given:
            return False
        ip = ws.remote_address[0] if ws.remote_address else "?"
        if not self._locked_out(ip) and any(
            secrets.compare_digest(given.encode(), str(secret).encode()) for secret in (self.o.token, self.o.code)
        ):
            return True
        self._wrong_code(ip)
        return None

    async def _monitor(self, ws) -> None:
        control = self._control(ws)
        self.monitors.add(ws)
        try:
            if control is None:
                self.stats.refused += 1
                await ws.send(json.dumps({"t": "refused", "reason": "wrong secret: watching only"}))
            await ws.send(json.dumps(self.status(True) | {"control": bool(control)}))
            async for data in ws:
                try:
                    msg = loads(data)
                    cmd = msg.get("cmd")
                    if cmd not in ("record", "calibrate", "zero"):
                        raise ProtocolError(f"unknown command {cmd!r}")
                    if not control:
                        # watching is for anyone allowed to reach the page; changing needs the secret
                        self.stats.refused += 1
                        await ws.send(json.dumps({"t": "refused", "cmd": cmd, "reason": "needs serve's secret"}))
                    elif cmd == "record":
                        self.set_recording(msg.get("on") is True)
                    else:
                        self._command(None, cmd)
                except (ProtocolError, AttributeError):
                    self.stats.malformed += 1
        except ConnectionClosed:
            pass
        finally:
            self.monitors.discard(ws)

    def set_recording(self, on: bool) -> None:
        """Recording on (a file per performer from its next frame) or off (files closed)."""
        self.recording = on and self.o.record is not None
        if not self.recording:
            for p in self.performers:
                self._stop_recording(p)

    def status(self, with_pose: bool) -> dict:
        s = self.stats
        out = {
            "t": "status",
            "fps": round(s.fps(), 1),
            "frames": s.frames,
            "malformed": s.malformed,
            "dropped": s.dropped,
            "out_of_order": s.out_of_order,
            "degenerate": s.degenerate,
            "denied": s.denied,
            "refused": s.refused,
            "errors": s.errors,
            "latency_ms_p50": round(s.percentile(s.latency_ms, 50), 3),
            "latency_ms_p99": round(s.percentile(s.latency_ms, 99), 3),
            "process_ms_p99": round(s.percentile(s.process_ms, 99), 3),
            "pose_age_ms_p50": round(s.percentile(s.age_ms, 50), 3),
            "pose_age_ms_p99": round(s.percentile(s.age_ms, 99), 3),
            "delay_frames": self.o.delay_frames,
            "kernels": self.kernels,
            "slow_frames": s.slow_frames,
            "recording": self.recording,
            "can_record": self.o.record is not None,
            "files": [{"path": str(r.path), "frames": r.frames, "open": r.fd is not None} for r in self.recordings],
            "clients": [
                {
                    "name": p.name,
                    "slot": p.slot,
                    "protocol": p.protocol,
                    "frames": p.frames,
                    "malformed": p.malformed,
                    "degenerate": p.degenerate,
                    "tracking": p.tracking,
                    "pose_age_ms": round(p.pose_age_ms, 2),
                    "gated": p.pipeline.cleaner.gated if p.pipeline and p.pipeline.cleaner else 0,
                    "vmc": [f"{h}:{port}" for h, port in self.o.vmc_of(p.slot)],
                    "file": str(p.recorder.path) if p.recorder is not None else None,
                }
                for p in self.performers
            ],
            "vmc": [f"{h}:{port}" for h, port in self.o.vmc],
        }
        if with_pose:
            out["skeletons"] = [self._pose_of(p) for p in self.performers if p.pose is not None]
        return out

    def _pose_of(self, p: Performer) -> dict:
        """Body joints of the raw and cleaned poses, millimetres, for drawing."""
        assert p.pipeline is not None and p.pipeline.skeleton is not None and p.pose is not None  # a pose was made
        sk, pose = p.pipeline.skeleton, p.pose
        body = [k for k, n in enumerate(sk.names) if n in arkit.BODY_JOINTS]
        parents = [body.index(sk.parents[k]) if sk.parents[k] in body else -1 for k in body]
        out = {"parents": parents, "name": p.name}
        for key, q, root in (("raw", pose.raw_q, pose.raw_root), ("clean", pose.q, pose.root)):
            trans = sk.offsets.copy()
            trans[0] = root
            _, pos = forward_kinematics(sk.parents, q[None], trans[None])
            out[key] = np.round(pos[0, body] * 1000).astype(int).tolist()
        return out

    async def _push(self) -> None:
        while True:
            await asyncio.sleep(1.0 / MONITOR_HZ)
            if not self.monitors:
                continue
            text = json.dumps(self.status(True))
            for ws in list(self.monitors):
                try:
                    await asyncio.wait_for(ws.send(text), 0.5)
                except (ConnectionClosed, asyncio.TimeoutError):
                    self.monitors.discard(ws)

    # -- running ----------------------------------------------------------------------

    async def run(self, stop: asyncio.Future, ready=None) -> None:
        async with serve(
            self.handler,
            self.o.bind,
            self.o.port,
            process_request=self.process_request,
            max_size=MAX_MESSAGE,
            max_queue=64,
            compression=None,
        ) as server:
            self.port = server.sockets[0].getsockname()[1]
            pusher = asyncio.ensure_future(self._push())
            if ready is not None:
                ready(self)
            try:
                await stop
            finally:
                pusher.cancel()
                for p in list(self.performers):
                    self._finish(p)  # (its handler's own _finish then finds nothing left)
                    await p.ws.close(1001, "server stopping")

    def summary(self) -> str:
        s = self.stats
        return (
            f"served {s.frames} frames in {time.monotonic() - self.started:.0f} s; malformed {s.malformed}, "
            f"dropped {s.dropped}, degenerate {s.degenerate}, denied {s.denied}, refused {s.refused}; "
            f"latency p99 {s.percentile(s.latency_ms, 99):.2f} ms; "
            f"recorded {len(self.recorded)} file(s)" + (f": {', '.join(self.recorded)}" if self.recorded else "")
        )


def _response(body: bytes, content_type: str) -> Response:
    headers = Headers(
        [("Content-Type", content_type), ("Content-Length", str(len(body))), ("Cache-Control", "no-store")]
    )
    return Response(HTTPStatus.OK.value, "OK", headers, body)


def lan_addresses() -> list[str]:
    """The IPv4 addresses of this machine's interfaces other than loopback."""
    found = []
    try:
        for _, name in socket.if_nameindex():
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
                try:
                    req = struct.pack("256s", name.encode()[:15])
                    addr = socket.inet_ntoa(fcntl.ioctl(s.fileno(), 0x8915, req)[20:24])  # SIOCGIFADDR
                except OSError:
                    continue
            if not addr.startswith("127."):
                found.append(addr)
    except (OSError, AttributeError):
        pass
    return found


def banner(server: LiveServer) -> list[str]:
    """What serve prints on start, with the pairing QR code for the recorder app."""
    o = server.o
    hosts = server.hosts()
    lines = ["armocap serve: waiting for the phone" + ("s" if o.performers > 1 else "")]
    lines += [f"  type into the phone:  {h}:{server.port}" for h in hosts] or [
        f"  type into the phone:  <this computer's address>:{server.port} (no network interface found)"
    ]
    lines.append(f"  pairing code:         {o.code}")
    if o.performers == 1:
        lines.append("  VMC to:               " + (", ".join(f"{h}:{p}" for h, p in o.vmc) or "nothing (no --vmc)"))
    else:
        for k in range(o.performers):
            targets = ", ".join(f"{h}:{p}" for h, p in o.vmc_of(k)) or "nothing (no --vmc)"
            lines.append(f"  VMC of performer {k + 1}:   {targets}")
    lines.append(
        "  VMC root:             "
        + (
            f"fitted to the {server.avatar.describe()}"
            if server.avatar
            else "the take's hips 1:1 (an avatar of the performer's size; --avatar FILE.vrm fits another)"
        )
    )
    lines.append(f"  recording to:         {o.record or 'off (--record DIR to record)'}")
    local = "127.0.0.1" if o.bind in ("0.0.0.0", "") else o.bind
    lines.append(f"  monitor page:         http://{local}:{server.port}/")
    # the token in the address's fragment: a browser keeps it out of requests and logs
    lines += [f"  monitor with control: http://{h}:{server.port}/#token={o.token}" for h in hosts or [local]]
    if hosts:
        lines.append("  or scan with the armocap recorder app:")
        lines += ["    " + row for row in qr_terminal(pairing_uri(hosts, server.port, o.code))]
    lines.append("  Ctrl-C stops")
    return lines


def serve_forever(options: ServeOptions, echo=print) -> LiveServer:
    """Run the server until Ctrl-C (SIGINT) or SIGTERM; print the banner and a summary.

    It listens at once: the per-frame kernels compile (or load from numba's cache) in
    the background after the banner - in a process of its own, so that the compiler does
    not hold this one's GIL - the frames meanwhile served by the kernels' numpy paths
    (the same poses, slower); status ``kernels`` says which."""
    from ..compiled import COMPILED, compile_in_background, compile_in_process
    from ..frame_kernels import warm_up

    def prepare() -> None:
        compile_in_process("armocap.frame_kernels")  # numba's disk cache filled by a process of its own
        warm_up()  # then loaded from it (or, had the child failed, compiled here)

    server = LiveServer(options)

    async def main() -> None:
        loop = asyncio.get_running_loop()
        stop = loop.create_future()
        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.add_signal_handler(sig, lambda: None if stop.done() else stop.set_result(None))

        def ready(s: LiveServer) -> None:
            for line in banner(s):
                echo(line)
            if COMPILED:
                s.kernels = "preparing"
                echo("  preparing fast kernels in the background (frames meanwhile take the slower numpy path).")

                def done(seconds: float) -> None:
                    try:
                        loop.call_soon_threadsafe(kernels_ready, seconds)
                    except RuntimeError:  # serve stopped first: nobody to tell
                        pass

                compile_in_background(prepare, done)

        def kernels_ready(seconds: float) -> None:
            server.kernels = "ready"
            echo(f"  fast kernels ready ({seconds:.1f} s)")

        await server.run(stop, ready=ready)

    try:
        asyncio.run(main())
    except OSError as e:
        raise ArmocapError(f"cannot listen on {options.bind}:{options.port}: {e.strerror}")
    echo(server.summary())
    return server
