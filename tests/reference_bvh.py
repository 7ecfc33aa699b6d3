"""An independent, deliberately plain BVH reader and forward kinematics for tests.

It shares no code with armocap: a line-by-line recursive parser and explicit
elementary rotation matrices, one frame at a time.
"""

import math

import numpy as np


def _rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


_ELEMENTARY = {"X": _rx, "Y": _ry, "Z": _rz}


def parse(path):
    """-> (joints: list of dict(name, parent, offset, channels)), frame_time, data (F, C))"""
    tokens = open(path).read().split()
    i = 0
    joints = []
    stack = []
    while True:
        t = tokens[i]
        if t in ("ROOT", "JOINT"):
            joints.append({"name": tokens[i + 1], "parent": stack[-1] if stack else -1, "offset": None, "channels": []})
            i += 2
        elif t == "End":
            joints.append({"name": None, "parent": stack[-1], "offset": None, "channels": [], "end": True})
            i += 2
        elif t == "{":
            stack.append(len(joints) - 1)
            i += 1
        elif t == "}":
            stack.pop()
            i += 1
        elif t == "OFFSET":
            joints[stack[-1]]["offset"] = [float(x) for x in tokens[i + 1 : i + 4]]
            i += 4
        elif t == "CHANNELS":
            n = int(tokens[i + 1])
            joints[stack[-1]]["channels"] = tokens[i + 2 : i + 2 + n]
            i += 2 + n
        elif t == "MOTION":
            n_frames = int(tokens[i + 2])
            frame_time = float(tokens[i + 5])
            data = np.array([float(x) for x in tokens[i + 6 :]]).reshape(n_frames, -1)
            break
        else:
            i += 1
    real = [j for j in joints if not j.get("end")]
    index = {id(j): k for k, j in enumerate(real)}
    out = []
    for j in real:
        p = j["parent"]
        out.append({**j, "parent": index[id(joints[p])] if p >= 0 else -1})
    return out, frame_time, data


def world_positions(path, scale=1.0, frames=None):
    """(names, (F, J, 3)) joint positions by forward kinematics, times ``scale``; only
    of ``frames`` (indices) when given."""
    joints, _, data = parse(path)
    frames = range(data.shape[0]) if frames is None else frames
    out = np.zeros((len(frames), len(joints), 3))
    for i, f in enumerate(frames):
        col = 0
        rot = [None] * len(joints)
        pos = [None] * len(joints)
        for k, j in enumerate(joints):
            local_t = np.array(j["offset"], float)
            r = np.eye(3)
            for ch in j["channels"]:
                v = data[f, col]
                col += 1
                if ch.endswith("position"):
                    local_t["XYZ".index(ch[0])] = v  # position channels replace the offset
                else:
                    r = r @ _ELEMENTARY[ch[0]](math.radians(v))
            if j["parent"] < 0:
                rot[k], pos[k] = r, local_t
            else:
                p = j["parent"]
                rot[k] = rot[p] @ r
                pos[k] = pos[p] + rot[p] @ local_t
            out[i, k] = pos[k] * scale
    return [j["name"] for j in joints], out
