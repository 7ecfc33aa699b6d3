"""The shared motion-capture clips the lab benchmarks score (``../shared/mocap``, or
``$ARMOCAP_SHARED/mocap``), read in place, never copied into the repository."""

from __future__ import annotations

import fnmatch
import os
from pathlib import Path

SHARED = Path(os.environ.get("ARMOCAP_SHARED", Path(__file__).resolve().parents[1].parent / "shared"))


def lab_clips(pattern: str = "*.bvh") -> list[Path] | None:
    """The clips whose names match ``pattern`` (bvhio's two-frame example left out: it
    is a parser fixture, not a performance), or None with a message when the folder is
    absent."""
    folder = SHARED / "mocap"
    if not folder.is_dir():
        print(f"skipped: shared mocap folder not found at {folder}")
        return None
    return [p for p in sorted(folder.glob("*.bvh")) if fnmatch.fnmatch(p.name, pattern) and "bvhio" not in p.name]
