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

Progress: a tqdm bar over the tasks on a terminal; otherwise (a log file, CI)
one line per call when it ends, ``<desc>: <n> trials in <s> s``.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Iterator, Sequence
from typing import Any

#: Backends :func:`run_tasks` knows.
BACKENDS = ("loky", "dask")


def _bar(total: int, desc: str):
    if not sys.stderr.isatty():
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="trial", leave=True)


def _loky(func: Callable, tasks: Sequence, jobs: int) -> Iterator:
    from joblib import Parallel, delayed

    # generator in task order: results arrive as the slowest earlier task ends
    return Parallel(n_jobs=jobs, backend="loky", return_as="generator")(
        delayed(func)(t) for t in tasks)


def _dask(func: Callable, tasks: Sequence, jobs: int, scheduler: str | None, bar) -> list:
    from distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True,
                               dashboard_address=None)
    client = Client(scheduler if scheduler is not None else cluster)
    try:
        futures = client.map(func, list(tasks), pure=False)
        for _ in as_completed(futures):
            if bar is not None:
                bar.update(1)
        return client.gather(futures)          # in task order
    finally:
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
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if int(jobs) != jobs or jobs < 1:
        raise ValueError(f"jobs must be a positive integer, got {jobs!r}")
    if scheduler is not None and backend != "dask":
        raise ValueError("--scheduler is an address of a Dask scheduler; use --backend dask")
    start = time.perf_counter()
    bar = _bar(len(tasks), desc)
    try:
        if backend == "dask":
            results = _dask(func, tasks, int(jobs), scheduler, bar)
        else:
            results = []
            for r in _loky(func, tasks, int(jobs)):
                results.append(r)
                if bar is not None:
                    bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    if bar is None:
        (log or (lambda s: print(s, file=sys.stderr, flush=True)))(
            f"{desc}: {len(tasks)} trials in {time.perf_counter() - start:.0f} s ({backend}, "
            f"{jobs} job{'s' if jobs > 1 else ''})")
    return results
