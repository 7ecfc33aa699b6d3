"""Where tasks run: this process, a pool of processes on this machine, or a Dask
``distributed`` cluster. One interface for the batch and for the accuracy lab:
``fan_out(fn, items, ...)`` yields ``(index, result, error)`` as tasks finish.

``fn`` must be a module-level function (it is pickled to the workers) and its
results plain values. An exception inside ``fn`` comes back as ``error`` (the task's
one-line message), never stopping the other tasks. A Dask worker lost mid-task is
the scheduler's to retry on another worker; a local pool that breaks (a worker killed)
has its remaining tasks rerun in a fresh pool.
"""

from __future__ import annotations

from collections.abc import Callable, Generator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from ..errors import ArmocapError
from ..machine import cores


def default_jobs() -> int:
    """Processes a batch runs by default: the cores this process may use."""
    return cores()


def _call(fn: Callable, item: Any) -> tuple[Any, str | None]:
    """Run one task; a failure becomes its one-line message."""
    try:
        return fn(item), None
    except ArmocapError as e:
        return None, str(e)
    except Exception as e:  # noqa: BLE001  (one bad input must not stop the batch)
        return None, f"internal error: {type(e).__name__}: {e}".splitlines()[0]


def fan_out(
    fn: Callable, items: Sequence, jobs: int | None = None, scheduler: str | None = None, max_pool_restarts: int = 3
) -> Generator[tuple[int, Any, str | None], None, None]:
    """Run ``fn(item)`` for every item; yield ``(index, result, error)`` as each ends.

    Args:
        fn: a picklable module-level function of one item.
        items: the tasks' inputs (picklable).
        jobs: processes on this machine (default: the cores); 1 runs in this process.
        scheduler: a Dask scheduler address (``tcp://host:8786``), or ``local`` for a
            ``distributed.LocalCluster`` of ``jobs`` worker processes; None for no Dask.
    """
    jobs = jobs or default_jobs()
    if jobs < 1:
        raise ArmocapError(f"--jobs must be 1 or more, not {jobs}")
    if scheduler:
        yield from _dask(fn, items, jobs, scheduler)
    elif jobs == 1:
        for i, item in enumerate(items):
            yield (i, *_call(fn, item))
    else:
        yield from _pool(fn, items, jobs, max_pool_restarts)


def _worker_init() -> None:
    """A pool worker's initializer: Ctrl-C is the batch's to handle (a worker finishes
    the file it is writing), and on Linux the worker is killed when the batch process
    dies (a SIGKILLed batch must not leave workers writing into its folder)."""
    import ctypes
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, int(signal.SIGKILL))  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def _pool(fn, items, jobs: int, restarts: int):
    todo = list(range(len(items)))
    while todo:
        pool = ProcessPoolExecutor(max_workers=jobs, initializer=_worker_init)
        # on Ctrl-C (or the consumer stopping) the queued tasks are cancelled and only the
        # ones in flight finish: shutdown's default would run the whole queue first
        try:
            running = {pool.submit(_call, fn, items[i]): i for i in todo}
            todo = []
            broken = False
            while running:
                done, _ = wait(running, return_when=FIRST_COMPLETED)
                for fut in done:
                    i = running.pop(fut)
                    try:
                        result, error = fut.result()
                    except BrokenProcessPool:
                        broken = True
                        todo.append(i)
                        continue
                    yield i, result, error
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
        if broken:
            if restarts == 0:
                for i in todo:
                    yield i, None, "a worker process died (killed, or out of memory) three times"
                return
            restarts -= 1


def _dask(fn, items, jobs: int, scheduler: str):
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise ArmocapError("--scheduler needs Dask's distributed: pip install 'armocap[dask]'")
    cluster = None
    try:
        if scheduler == "local":
            cluster = LocalCluster(
                n_workers=jobs, threads_per_worker=1, processes=True, dashboard_address=None, host="127.0.0.1"
            )
            client = Client(cluster)
        else:
            client = Client(scheduler, timeout="20s")
    except OSError as e:
        raise ArmocapError(f"cannot reach the Dask scheduler {scheduler}: {e}")
    try:
        futures = {client.submit(_call, fn, item, pure=False): i for i, item in enumerate(items)}
        for fut in as_completed(futures):
            i = futures[fut]
            try:
                result, error = fut.result()
            except Exception as e:  # noqa: BLE001  (e.g. KilledWorker after the retries)
                result, error = None, f"the cluster lost this task: {type(e).__name__}: {e}".splitlines()[0]
            yield i, result, error
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
