"""liegeo.parallel: results in task order on any number of threads, the thread count from the
environment, tasks that never wait for their own pool, errors raised in the caller."""

import os
import threading
import time

import numpy as np
import pytest

from liegeo.parallel import in_parallel, threads


def test_results_come_in_task_order_on_every_thread_count(monkeypatch):
    tasks = [lambda k=k: (k, k * k) for k in range(7)]
    for count in ("1", "2", "3", "8"):
        monkeypatch.setenv("LIEGEO_THREADS", count)
        assert in_parallel(tasks) == [(k, k * k) for k in range(7)]
    assert in_parallel([]) == []


def test_the_tasks_really_run_on_several_threads(monkeypatch):
    # Three tasks that each wait for the others at a barrier can only all pass it when
    # they run at the same time: on one thread the barrier would time out.
    monkeypatch.setenv("LIEGEO_THREADS", "3")
    barrier = threading.Barrier(3, timeout=10)

    def task():
        barrier.wait()
        return threading.get_ident()

    idents = in_parallel([task, task, task])
    assert len(set(idents)) == 3 and idents[0] == threading.get_ident()


def test_a_task_runs_its_own_parallel_calls_in_its_thread(monkeypatch):
    # Nested calls: inside a task, threads() is 1 and in_parallel runs serially in that
    # thread — a task waiting for its own (busy) pool would deadlock.
    monkeypatch.setenv("LIEGEO_THREADS", "2")

    def outer():
        inner = in_parallel([threading.get_ident, threading.get_ident])
        return threads(), threading.get_ident(), inner

    for count, ident, inner in in_parallel([outer, outer]):
        assert count == 1 and inner == [ident, ident]
    assert threads() == 2                  # the caller's own setting is back


def test_an_error_in_a_task_is_raised_in_the_caller_after_every_task_ended(monkeypatch):
    monkeypatch.setenv("LIEGEO_THREADS", "2")
    done = []

    def slow():
        time.sleep(0.2)
        done.append(1)

    def bad():
        raise KeyError("from a task")

    with pytest.raises(KeyError, match="from a task"):
        in_parallel([bad, slow])
    assert done == [1]


@pytest.mark.parametrize("value", ["0", "-2", "two", "1.5"])
def test_a_bad_thread_count_in_the_environment_is_refused_by_name(value, monkeypatch):
    monkeypatch.setenv("LIEGEO_THREADS", value)
    with pytest.raises(ValueError, match=f"LIEGEO_THREADS must be a positive integer.*{value}"):
        in_parallel([int, int])


def test_the_thread_count_defaults_to_the_usable_cores(monkeypatch):
    monkeypatch.delenv("LIEGEO_THREADS", raising=False)
    assert threads() == min(len(os.sched_getaffinity(0)), 8)
    monkeypatch.setenv("LIEGEO_THREADS", " 5 ")
    assert threads() == 5


def test_numpy_work_gives_the_same_bits_on_one_thread_and_on_several(monkeypatch):
    # What liegeo relies on: each task's result is its own, whatever thread computed it.
    rng = np.random.default_rng(0)
    blocks = [rng.random(10_000) for _ in range(6)]
    tasks = [lambda b=b: float(np.sum(np.sin(b))) for b in blocks]
    monkeypatch.setenv("LIEGEO_THREADS", "1")
    one = in_parallel(tasks)
    monkeypatch.setenv("LIEGEO_THREADS", "3")
    assert in_parallel(tasks) == one


def _squares_on_two_threads(_):
    return in_parallel([lambda k=k: k * k for k in range(4)])


def test_a_forked_child_gets_its_own_pool(monkeypatch):
    # A forked child has none of its parent's pool threads; a pool inherited from the
    # parent would queue the child's tasks forever (the timeout fails the test).
    import multiprocessing

    monkeypatch.setenv("LIEGEO_THREADS", "2")
    assert _squares_on_two_threads(0) == [0, 1, 4, 9]          # the parent's pool exists
    with multiprocessing.get_context("fork").Pool(1) as pool:
        assert pool.apply_async(_squares_on_two_threads, (0,)).get(timeout=60) == [0, 1, 4, 9]
