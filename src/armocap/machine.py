"""Facts about the machine armocap runs on, in one place."""

from __future__ import annotations

import os
from functools import lru_cache


@lru_cache(maxsize=1)
def cores() -> int:
    """The CPU cores this process may use: its affinity mask (a container's or a
    ``taskset``'s limit), not the machine's count. Thread pools over frame chunks and
    the batch's process pool are sized by it."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)
