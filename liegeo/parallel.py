"""The process's worker threads: how many, and running independent tasks on them.

liegeo's compiled kernels release the GIL, so Python threads run them on
several cores. :func:`in_parallel` runs a list of tasks on up to
:func:`threads` threads — the calling thread takes the first, a pool kept for
the process the others — and returns their results in task order, so what a
computation returns never depends on the number of cores.

Inside a task, further :func:`in_parallel` calls run their tasks one after the
other in that thread: a task never waits for the pool it runs on (no
deadlock), and two concurrent tasks do not queue behind each other.
``LIEGEO_THREADS`` caps the threads (1: everything in the calling thread).
"""

from __future__ import annotations

import functools
import os
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any

#: Environment variable that caps the threads (default: the cores this process
#: may run on, at most 8). Set it to 1 where processes already fill the cores
#: (``liegeo reproduce``'s workers, the benchmarks' process pools).
THREADS_ENV = "LIEGEO_THREADS"

_POOL: dict[int, ThreadPoolExecutor] = {}
_LOCAL = threading.local()
# A forked child has none of its parent's pool threads: a pool inherited from the parent
# would queue its tasks forever. The child makes its own on first use.
os.register_at_fork(after_in_child=_POOL.clear)


def threads() -> int:
    """Threads :func:`in_parallel` may use here: 1 inside a task, else ``$LIEGEO_THREADS``,
    else the usable cores (≤ 8)."""
    if getattr(_LOCAL, "in_task", False):
        return 1
    value = os.environ.get(THREADS_ENV, "").strip()
    if value:
        if not value.isdigit() or int(value) < 1:
            raise ValueError(f"{THREADS_ENV} must be a positive integer, got {value!r}")
        return int(value)
    return _cores()


@functools.cache
def _cores() -> int:
    """The cores this process may run on, at most 8 (read once: a system call)."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return min(cores or 1, 8)


def _run(task: Callable[[], Any]) -> Any:
    """``task()``, this thread marked as running a task meanwhile (its own
    :func:`in_parallel` calls then run serially)."""
    before = getattr(_LOCAL, "in_task", False)
    _LOCAL.in_task = True
    try:
        return task()
    finally:
        _LOCAL.in_task = before


def _pool(workers: int) -> ThreadPoolExecutor:
    """A process-wide pool of ``workers`` threads, made on first use and kept."""
    if workers not in _POOL:
        _POOL[workers] = ThreadPoolExecutor(workers, thread_name_prefix="liegeo")
    return _POOL[workers]


def in_parallel(tasks: Sequence[Callable[[], Any]]) -> list:
    """``[task() for task in tasks]``, the tasks spread over up to :func:`threads` threads.

    The tasks are dealt into one contiguous run per thread; the calling thread
    computes the first run while the pool computes the others. An exception of
    a task is raised here (after every run has ended).
    """
    workers = min(threads(), len(tasks))
    if workers <= 1:
        return [task() for task in tasks]
    size, extra = divmod(len(tasks), workers)
    edges = [k * size + min(k, extra) for k in range(workers + 1)]
    runs = [tasks[a:b] for a, b in zip(edges[:-1], edges[1:], strict=True)]
    pending = [_pool(workers - 1).submit(_run, lambda run=run: [t() for t in run])
               for run in runs[1:]]
    try:
        first = _run(lambda: [t() for t in runs[0]])
    finally:
        rest = [future.result() for future in pending]      # wait for all, even on error
    return first + [r for run in rest for r in run]


__all__ = ["THREADS_ENV", "in_parallel", "threads"]
