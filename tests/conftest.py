import functools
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


@functools.lru_cache(maxsize=None)
def retargeted(path):
    """retarget_reference(read_bvh(path)) with its defaults, made once a session: the lab's
    and the reference leaves' tests take every shared clip in turn (callers must not
    change it)."""
    from armocap import read_bvh
    from armocap.lab.reference import retarget_reference

    return retarget_reference(read_bvh(path))


# Every armocap command a test runs (subprocesses included) appends the traceback of an
# internal error (exit status 3) to this log; the session fails if any is there.
_CRASH_LOG = Path(os.environ.get("PYTEST_CRASH_LOG_DIR", "/tmp")) / f"armocap-test-crashes-{os.getpid()}.log"


def pytest_configure(config):
    _CRASH_LOG.unlink(missing_ok=True)
    os.environ["ARMOCAP_CRASH_LOG"] = str(_CRASH_LOG)
    # numba loaded up front, so a call takes the compiled kernels from its own threshold
    # on (transforms.COMPILED_MIN_ROWS), as it would after a first large call: the tests
    # comparing them with the numpy steps use inputs smaller than what repays numba's
    # load in a fresh process (compiled.LOAD_MIN_ROWS; tests/test_startup.py runs those)
    import armocap.compiled

    armocap.compiled.load()


def pytest_sessionfinish(session, exitstatus):
    if _CRASH_LOG.exists() and _CRASH_LOG.read_text().strip():
        session.exitstatus = 1
        print(f"\narmocap internal errors (exit 3) during the tests:\n{_CRASH_LOG.read_text()}")
    _CRASH_LOG.unlink(missing_ok=True)
