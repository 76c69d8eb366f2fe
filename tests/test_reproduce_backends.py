"""run_tasks: results in task order on every backend, an existing Dask scheduler used when given,
bad options refused."""

import operator
import os
import re

import pytest

from liegeo.reproduce.backends import run_tasks


def _square_tag(x):
    return (x, x * x)


def test_loky_returns_results_in_task_order():
    tasks = list(range(12))[::-1]
    assert run_tasks(_square_tag, tasks, jobs=2) == [(x, x * x) for x in tasks]
    assert run_tasks(_square_tag, tasks, jobs=1) == [(x, x * x) for x in tasks]


def _threads(_):
    from liegeo.parallel import threads

    return threads()


def test_worker_processes_evaluate_on_one_thread_and_this_process_keeps_its_setting(
        monkeypatch):
    # Two worker processes already fill two cores: an MI evaluation in a worker must not
    # start threads of its own. In this process (jobs=1) the user's setting stays.
    monkeypatch.setenv("LIEGEO_THREADS", "3")
    assert run_tasks(_threads, list(range(4)), jobs=2) == [1, 1, 1, 1]
    assert run_tasks(_threads, [0], jobs=1) == [3]
    assert os.environ["LIEGEO_THREADS"] == "3"


def test_dask_uses_an_existing_scheduler_and_keeps_task_order(monkeypatch):
    distributed = pytest.importorskip("distributed")
    monkeypatch.delenv("LIEGEO_THREADS", raising=False)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as cluster:
        lines = []
        out = run_tasks(operator.neg, [3, 1, 2], backend="dask",
                        scheduler=cluster.scheduler_address, log=lines.append)
        assert out == [-3, -1, -2]
        assert lines and "3 trials" in lines[0] and "dask" in lines[0]
        assert "LIEGEO_THREADS" not in os.environ     # in-process workers: nothing set here


def test_bad_options_are_refused():
    with pytest.raises(ValueError, match="backend must be one of"):
        run_tasks(_square_tag, [1], backend="mpi")
    with pytest.raises(ValueError, match="jobs must be a positive integer"):
        run_tasks(_square_tag, [1], jobs=0)
    with pytest.raises(ValueError, match="use --backend dask"):
        run_tasks(_square_tag, [1], scheduler="tcp://localhost:8786")


def test_in_a_notebook_kernel_the_bar_is_text_on_stdout_with_the_time_left(monkeypatch, capsys):
    """A kernel's stderr is not a terminal: the bar goes to stdout (no widget, nothing on the
    page's stderr) and shows done/total and [elapsed<remaining]."""
    import io

    import liegeo._notebook_env as env
    from liegeo.reproduce import backends

    monkeypatch.setattr(env, "redraws_in_place", lambda stream: True)
    monkeypatch.setattr(backends.sys, "stderr", io.StringIO())
    bar = backends._bar(4, "table1 SL2", "trial")
    for _ in range(4):
        bar.update(1)
    bar.close()
    out = capsys.readouterr().out
    assert backends.sys.stderr.getvalue() == ""
    assert re.search(r"table1 SL2: 100%\|#+\| 4/4 \[\d\d:\d\d<\d\d:\d\d", out), out
