import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("ARMOCAP_SHARED", REPO.parent / "shared"))
MOCAP = SHARED / "mocap"


def mocap_files():
    """The shared real-mocap BVH clips, or a skip naming the missing folder."""
    if not MOCAP.is_dir():
        return [pytest.param(None, marks=pytest.mark.skip(reason=f"shared mocap folder not found at {MOCAP}"))]
    return [pytest.param(p, id=p.name) for p in sorted(MOCAP.glob("*.bvh"))]
