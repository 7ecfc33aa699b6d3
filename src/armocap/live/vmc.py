"""VMC output: a pose on a humanoid rig as the Virtual Motion Capture protocol's OSC
messages over UDP (python-osc builds them; docs/live.md names the receivers).

Per frame: ``/VMC/Ext/Root/Pos "root" 0 0 0 0 0 0 1`` (the model root stays at the
origin: the Hips carry the travel), one ``/VMC/Ext/Bone/Pos <HumanBodyBones name> px py
pz qx qy qz qw`` per rig bone - the bone's local pose relative to a T-pose whose bone
frames are world-aligned (VRM's normalized bones), in Unity's left-handed frame, metres
- then one ``/VMC/Ext/T t`` and one ``/VMC/Ext/OK 1 3 0`` (loaded, calibrated, normal
mode). Pose values are float32, the OK's ints. Messages go in bundles of at most
``MAX_BUNDLE`` bytes with immediate timetags, one datagram each (or one datagram per
message for receivers that cannot read bundles).

ARKit's frame (right-handed, +Y up, facing +Z, the character's left along +X) becomes
Unity's (left-handed, +Y up, facing +Z) by mirroring X: positions (-x, y, z) and
quaternions (x, -y, -z, w).

>>> p, q = to_unity(np.array([1.0, 2.0, 3.0]), np.array([0.1, 0.2, 0.3, 0.927]))
>>> p.tolist(), q.round(3).tolist()
([-1.0, 2.0, 3.0], [0.1, -0.2, -0.3, 0.927])
"""

from __future__ import annotations

import socket

import numpy as np
from pythonosc.osc_bundle_builder import IMMEDIATELY, OscBundleBuilder
from pythonosc.osc_message_builder import OscMessageBuilder

from ..errors import ArmocapError
from ..skeleton import Skeleton

DEFAULT_PORT = 39539  # the receivers' ("Marionette") port
MAX_BUNDLE = 1200  # bytes: what the reference sender keeps each bundle under


def to_unity(positions: np.ndarray, quats: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(..., 3) positions and (..., 4) quats (x, y, z, w) in ARKit's right-handed frame
    -> the same in Unity's left-handed frame (X mirrored)."""
    return positions * [-1.0, 1.0, 1.0], quats * [1.0, -1.0, -1.0, 1.0]


def parse_target(text: str) -> tuple[str, int]:
    """``HOST:PORT`` (or ``HOST``: port 39539) -> (host, port)."""
    host, _, port = text.rpartition(":") if ":" in text else (text, "", str(DEFAULT_PORT))
    try:
        number = int(port)
    except ValueError:
        number = -1
    if not host or not 0 < number < 65536:
        raise ArmocapError(f"--vmc needs HOST:PORT (e.g. 127.0.0.1:{DEFAULT_PORT}), not {text!r}")
    return host, number


def _message(address: str, *args) -> OscMessageBuilder:
    m = OscMessageBuilder(address)
    for a in args:
        if isinstance(a, str):
            m.add_arg(a, "s")
        elif isinstance(a, int):
            m.add_arg(a, "i")
        else:
            m.add_arg(float(a), "f")  # python-osc writes 'f' as float32
    return m


class VmcSender:
    """Sends rig poses to VMC receivers. ``skeleton``: the rig's (bone names are
    HumanBodyBones names, offsets its rest pose); ``targets``: (host, port) pairs;
    ``bundle``: False sends each message in its own datagram."""

    def __init__(self, skeleton: Skeleton, targets: list[tuple[str, int]], bundle: bool = True):
        self.names = list(skeleton.names)
        self.offsets = skeleton.offsets
        try:  # resolved once: a name in sendto would be looked up on every datagram
            self.targets = [(socket.gethostbyname(h), p) for h, p in targets]
        except OSError as e:
            raise ArmocapError(f"--vmc: cannot resolve {targets}: {e}")
        self.bundle = bundle
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setblocking(False)
        self.sent = self.errors = 0

    def datagrams(self, q: np.ndarray, root: np.ndarray, t: float) -> list[bytes]:
        """The datagrams of one frame: ``q`` (R, 4) the rig's local rotations (world-
        aligned rest frames), ``root`` (3,) the first bone's position, metres, ARKit's
        frame; ``t`` seconds."""
        pos = self.offsets.copy()
        pos[0] = root
        pos, q = to_unity(pos, q)
        pos, q = pos.astype(np.float32).tolist(), q.astype(np.float32).tolist()
        messages = [_message("/VMC/Ext/Root/Pos", "root", 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)]
        messages += [_message("/VMC/Ext/Bone/Pos", name, *pos[k], *q[k]) for k, name in enumerate(self.names)]
        messages += [_message("/VMC/Ext/T", float(t)), _message("/VMC/Ext/OK", 1, 3, 0)]
        built = [m.build() for m in messages]
        if not self.bundle:
            return [m.dgram for m in built]
        out: list[bytes] = []
        current: list = []
        size = 16  # "#bundle\0" and the timetag
        for m in built:
            if current and size + 4 + m.size > MAX_BUNDLE:
                out.append(self._bundle(current))
                current, size = [], 16
            current.append(m)
            size += 4 + m.size
        out.append(self._bundle(current))
        return out

    @staticmethod
    def _bundle(messages) -> bytes:
        b = OscBundleBuilder(IMMEDIATELY)
        for m in messages:
            b.add_content(m)
        return b.build().dgram

    def send(self, q: np.ndarray, root: np.ndarray, t: float) -> None:
        """Send one frame to every target (UDP: a full socket buffer drops the frame,
        counted in ``errors``, rather than stall the server)."""
        for data in self.datagrams(q, root, t):
            for target in self.targets:
                try:
                    self.sock.sendto(data, target)
                    self.sent += 1
                except OSError:
                    self.errors += 1

    def close(self) -> None:
        self.sock.close()
