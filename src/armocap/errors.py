"""The exception types: ArmocapError for errors a user can cause (bad files, bad
options); ProtocolError and DegenerateFrame for a live message that cannot be used
(dropped and counted, the connection goes on)."""

from __future__ import annotations

import math


class ArmocapError(Exception):
    """A user-caused error, carrying the file and the place in it.

    The CLI prints ``str(err)`` as one line on stderr and exits with status 2.

    Args:
        message: what is wrong, in the user's terms.
        file: the path of the offending file, if any.
        where: the place inside it, e.g. ``"frame 12, joint left_hand_joint, field 'model'"``
            or ``"line 40"``.
    """

    def __init__(self, message: str, file: str | None = None, where: str | None = None):
        self.message = message
        self.file = file
        self.where = where
        super().__init__(self._line())

    def _line(self) -> str:
        place = ", ".join(p for p in (self.file, self.where) if p)
        return f"{place}: {self.message}" if place else self.message


class ProtocolError(ValueError):
    """A message that does not follow the protocol (it is dropped and counted)."""


class DegenerateFrame(ProtocolError):
    """A frame that follows the protocol but holds no pose (dropped and counted): here
    beside ProtocolError because the live preset (clean.live_preset), below the live
    link, refuses a frame that makes no skeleton with it."""


def check_ranges(owner: str, obj: object, ranges: dict) -> None:
    """Raise ArmocapError naming the first field of ``obj`` outside its range.

    ``ranges`` maps a field name to ``(low, high)``, either side None for open, each
    bound inclusive unless given as ``("gt", value)``; a tuple-valued field (a
    ``(min, max)`` pair) must have each element in range and be ordered.

    >>> from dataclasses import dataclass
    >>> @dataclass
    ... class P:
    ...     window_s: float = -1.0
    >>> check_ranges("detect", P(), {"window_s": (("gt", 0.0), None)})
    Traceback (most recent call last):
    armocap.errors.ArmocapError: detect: window_s must be > 0, not -1.0
    """
    for name, (low, high) in ranges.items():
        value = getattr(obj, name)
        values = value if isinstance(value, tuple) else (value,)
        ok = all(isinstance(v, (int, float)) and not isinstance(v, bool) and not math.isnan(v) for v in values)
        if ok and low is not None:
            strict = isinstance(low, tuple)
            bound = low[1] if strict else low
            ok = all(v > bound if strict else v >= bound for v in values)
        if ok and high is not None:
            ok = all(v <= high for v in values)
        if ok and len(values) == 2:
            ok = values[0] <= values[1]
        if not ok:
            lo = "" if low is None else (f"> {low[1]:g}" if isinstance(low, tuple) else f">= {low:g}")
            hi = "" if high is None else f"<= {high:g}"
            rule = " and ".join(r for r in (lo, hi) if r) + (" (low <= high)" if len(values) == 2 else "")
            raise ArmocapError(f"{owner}: {name} must be {rule}, not {value!r}")
