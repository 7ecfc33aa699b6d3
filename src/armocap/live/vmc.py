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
import struct

import numpy as np
from pythonosc.osc_bundle_builder import IMMEDIATELY, OscBundleBuilder
from pythonosc.osc_message_builder import OscMessageBuilder

from ..choices import VMC_PORT
from ..errors import ArmocapError
from ..skeleton import Skeleton

DEFAULT_PORT = VMC_PORT  # the receivers' ("Marionette") port
MAX_BUNDLE = 1200  # bytes: what the reference sender keeps each bundle under
_POSE = struct.Struct(">7f")  # a bone's position and rotation: OSC's big-endian float32
_POSE_BYTES = _POSE.size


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

    def __init__(
        self,
        skeleton: Skeleton,
        targets: list[tuple[str, int]],
        bundle: bool = True,
        optional: np.ndarray | None = None,
    ):
        self.names = list(skeleton.names)
        # (R,) bones sent only on frames whose extremities were solved (the finger bones):
        # a stream without camera evidence sends exactly the bones it always did
        self.optional = np.zeros(len(self.names), bool) if optional is None else np.asarray(optional, bool)
        self.offsets = skeleton.offsets
        try:  # resolved once: a name in sendto would be looked up on every datagram
            self.targets = [(socket.gethostbyname(h), p) for h, p in targets]
        except OSError as e:
            raise ArmocapError(f"--vmc: cannot resolve {targets}: {e}")
        self.bundle = bundle
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setblocking(False)
        self.sent = self.errors = 0
        self._templates()

    def _templates(self) -> None:
        """The frame's messages as python-osc builds them, once: a frame changes only
        their float32 arguments, which end each message (OSC: big-endian), so a frame
        writes those into the built bytes - python-osc's builders cost 50 us a message,
        more than the whole pose. Bundles are grouped once too (the sizes never change)."""
        root = _message("/VMC/Ext/Root/Pos", "root", 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0).build().dgram
        ok = _message("/VMC/Ext/OK", 1, 3, 0).build().dgram
        self._bone_heads = []
        for name in self.names:
            built = _message("/VMC/Ext/Bone/Pos", name, *([0.0] * 7)).build().dgram
            assert built[-_POSE_BYTES:] == _POSE.pack(*([0.0] * 7))  # the pose is the message's tail
            self._bone_heads.append(built[:-_POSE_BYTES])
        built_t = _message("/VMC/Ext/T", 0.0).build().dgram
        self._t_head = built_t[:-4]
        sizes = [len(root)] + [len(h) + _POSE_BYTES for h in self._bone_heads] + [len(built_t), len(ok)]
        self._root, self._ok = root, ok
        self._bundle_head = OscBundleBuilder(IMMEDIATELY).build().dgram  # "#bundle", the timetag
        every = list(range(len(sizes)))
        base = [k for k in every if not (1 <= k <= len(self.names) and self.optional[k - 1])]
        self._order = {True: every, False: base}
        self._layouts = {key: self._grouped(order, sizes) for key, order in self._order.items()}
        self._sizes = [struct.pack(">i", n) for n in sizes]

    def _grouped(self, order: list[int], sizes: list[int]) -> list[list[int]]:
        """The messages ``order`` in bundles of at most MAX_BUNDLE bytes, in order."""
        groups: list[list[int]] = [[]]
        size = len(self._bundle_head)
        for k in order:
            n = sizes[k]
            if groups[-1] and size + 4 + n > MAX_BUNDLE:
                groups.append([])
                size = len(self._bundle_head)
            groups[-1].append(k)
            size += 4 + n
        return groups

    def datagrams(self, q: np.ndarray, root: np.ndarray, t: float, optional: bool = False) -> list[bytes]:
        """The datagrams of one frame: ``q`` (R, 4) the rig's local rotations (world-
        aligned rest frames), ``root`` (3,) the first bone's position, metres, ARKit's
        frame; ``t`` seconds; ``optional``: the optional bones too (a frame whose
        extremities were solved)."""
        pos = self.offsets.copy()
        pos[0] = root
        pos, q = to_unity(pos, q)
        poses = np.concatenate([pos, q], axis=1).astype(">f4")  # the seven float32 arguments of each bone
        messages = [self._root]
        messages += [head + poses[k].tobytes() for k, head in enumerate(self._bone_heads)]
        messages += [self._t_head + struct.pack(">f", t), self._ok]
        with_optional = bool(optional) and bool(self.optional.any())
        if not self.bundle:
            return [messages[k] for k in self._order[with_optional]]
        groups = self._layouts[with_optional]
        return [self._bundle_head + b"".join(self._sizes[k] + messages[k] for k in group) for group in groups]

    def send(self, q: np.ndarray, root: np.ndarray, t: float, optional: bool = False) -> None:
        """Send one frame to every target (UDP: a full socket buffer drops the frame,
        counted in ``errors``, rather than stall the server); ``optional`` as for
        ``datagrams``."""
        for data in self.datagrams(q, root, t, optional):
            for target in self.targets:
                try:
                    self.sock.sendto(data, target)
                    self.sent += 1
                except OSError:
                    self.errors += 1

    def close(self) -> None:
        self.sock.close()
