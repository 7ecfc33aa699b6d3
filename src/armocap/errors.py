"""The one exception type for errors a user can cause (bad files, bad options)."""

from __future__ import annotations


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
