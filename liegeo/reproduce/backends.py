"""Run independent trials in parallel: joblib's loky processes, or a Dask cluster.

:func:`run_tasks` maps a module-level function over task specs and returns
the results **in task order**, whatever the backend and the number of jobs,
so the rows of an experiment do not depend on how it was run.

* ``backend="loky"`` (default): ``joblib.Parallel(n_jobs=jobs, backend="loky")``;
  ``jobs=1`` runs in this process.
* ``backend="dask"``: ``dask.distributed``. With ``scheduler="tcp://host:8786"``
  the tasks go to that existing cluster (its workers need liegeo installed);
  otherwise a :class:`~distributed.LocalCluster` of ``jobs`` single-threaded
  worker processes is started for the call and closed after it.

In worker processes each trial evaluates MI on one thread (``LIEGEO_THREADS=1``):
the processes already fill the cores, and a trial's timing is then that of one core.

Progress: a tqdm bar over the tasks, with the estimated time left, on a terminal
(stderr) or in a notebook (text on stdout); otherwise (a log file, CI) one line per
call when it ends, ``<desc>: <n> trials in <s> s``.
"""

from __future__ import annotations

import contextlib
import functools
import multiprocessing
import os
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from typing import Any

#: Backends :func:`run_tasks` knows.
BACKENDS = ("loky", "dask")


def _bar(total: int, desc: str, unit: str):
    """A tqdm bar with the time left: on a terminal (stderr), in a notebook (stdout), else None.

    In a Jupyter kernel the bar is text on stdout, redrawn in place: it shows the units
    done, the time so far and the estimate of the time left while the cell runs, and stays
    readable as the cell's output on a page rendered without a kernel (a widget bar would
    not), and nothing reaches the notebook's stderr.
    """
    from liegeo._notebook_env import redraws_in_place

    if not redraws_in_place(sys.stderr):
        return None
    from tqdm.std import tqdm

    in_kernel = not _isatty(sys.stderr)
    return tqdm(total=total, desc=desc, unit=unit, leave=True,
                file=sys.stdout if in_kernel else sys.stderr, ascii=in_kernel or None)


def _isatty(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False


def _check(jobs: int, backend: str, scheduler: str | None) -> None:
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if int(jobs) != jobs or jobs < 1:
        raise ValueError(f"jobs must be a positive integer, got {jobs!r}")
    if scheduler is not None and backend != "dask":
        raise ValueError("--scheduler is an address of a Dask scheduler; use --backend dask")


def _in_one_thread(func: Callable, task: Any) -> Any:
    """``func(task)``, its MI evaluations on one thread when this is a worker process: the
    workers already fill the cores (:data:`liegeo.parallel.THREADS_ENV`). A
    thread of this process (a Dask cluster with ``processes=False``) keeps the setting."""
    from liegeo.parallel import THREADS_ENV

    if multiprocessing.parent_process() is not None:
        os.environ[THREADS_ENV] = "1"
    return func(task)


def _indexed(func: Callable, k: int, task: Any) -> tuple[int, Any]:
    return k, func(task)


def _loky_map(jobs: int):
    from joblib import Parallel, delayed

    def run(func: Callable, tasks: Sequence, bar, each) -> list:
        # results as they end (loky's reusable executor keeps its workers between calls),
        # put back in task order at the end
        if jobs > 1:
            func = functools.partial(_in_one_thread, func)
        out = [None] * len(tasks)
        for k, r in Parallel(n_jobs=jobs, backend="loky", return_as="generator_unordered")(
                delayed(_indexed)(func, k, t) for k, t in enumerate(tasks)):
            out[k] = r
            _done(k, r, bar, each)
        return out

    return run


def _dask_map(client):
    from distributed import as_completed

    def run(func: Callable, tasks: Sequence, bar, each) -> list:
        futures = client.map(functools.partial(_in_one_thread, func), list(tasks), pure=False)
        index = {future.key: k for k, future in enumerate(futures)}
        for future in as_completed(futures):
            _done(index[future.key], future.result() if each is not None else None, bar, each)
        return client.gather(futures)          # in task order

    return run


def _done(k: int, result: Any, bar, each: Callable[[int, Any], None] | None) -> None:
    """Task ``k`` has ended with ``result``: tell ``each`` (in this process), move the bar."""
    if each is not None:
        each(k, result)
    if bar is not None:
        bar.update(1)


@contextlib.contextmanager
def pool(jobs: int = 1, backend: str = "loky", scheduler: str | None = None,
         log: Callable[[str], None] | None = None) -> Iterator[Callable[..., list]]:
    """A ``run(func, tasks, desc, unit, each)`` that maps ``func`` over ``tasks`` in task
    order, kept open for several calls (one Dask cluster or client for all of them).

    Parameters are those of :func:`run_tasks`. ``unit`` names a task in the bar and the
    log line (default ``"trial"``); ``each(k, result)``, if given, is called in this
    process as each task ``k`` ends, in the order they end.
    """
    _check(jobs, backend, scheduler)
    say = log or (lambda s: print(s, file=sys.stderr, flush=True))
    client = cluster = None
    if backend == "dask":
        from distributed import Client, LocalCluster

        if scheduler is None:
            cluster = LocalCluster(n_workers=int(jobs), threads_per_worker=1, processes=True,
                                   dashboard_address=None)
        client = Client(scheduler if scheduler is not None else cluster)
    mapper = _dask_map(client) if client is not None else _loky_map(int(jobs))

    def run(func: Callable, tasks: Sequence, desc: str = "trials", unit: str = "trial",
            each: Callable[[int, Any], None] | None = None) -> list:
        start = time.perf_counter()
        bar = _bar(len(tasks), desc, unit)
        try:
            results = mapper(func, tasks, bar, each)
        finally:
            if bar is not None:
                bar.close()
        if bar is None:
            say(f"{desc}: {len(tasks)} {unit}s in {time.perf_counter() - start:.0f} s "
                f"({backend}, {jobs} job{'s' if jobs > 1 else ''})")
        return results

    try:
        yield run
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()


def run_tasks(func: Callable[[Any], Any], tasks: Sequence, *, jobs: int = 1,
              backend: str = "loky", scheduler: str | None = None, desc: str = "trials",
              log: Callable[[str], None] | None = None) -> list:
    """``[func(t) for t in tasks]``, computed in parallel, in task order.

    Parameters
    ----------
    func : callable
        A module-level (picklable) function of one task.
    tasks : sequence
        Picklable task specs.
    jobs : int
        Worker processes (loky: ``n_jobs``; dask: LocalCluster workers).
    backend : {"loky", "dask"}
    scheduler : str, optional
        Address of an existing Dask scheduler (dask only).
    desc : str
        Label of the progress bar / log line.
    log : callable, optional
        Where the non-terminal line goes (default: print to stderr).

    Returns
    -------
    list
        ``func(t)`` for each task, in the order of ``tasks``.
    """
    with pool(jobs, backend, scheduler, log) as run:
        return run(func, tasks, desc)
