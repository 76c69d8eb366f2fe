"""One trial's row: a process's first registration of each kind runs once untimed first, so
that no trial's ``seconds`` carries the first-call costs (numba's kernels loaded or compiled),
and the row is the same whether or not its trial was the one that paid them."""

import math

import numpy as np

from liegeo.reproduce import trials
from liegeo.reproduce.trials import TrialSpec, run_trial


def _spec(method: str, trial: int = 0) -> TrialSpec:
    t = math.radians(8.0 + trial)
    truth = np.array([[math.cos(t), -math.sin(t), 1.5], [math.sin(t), math.cos(t), -1.0],
                      [0.0, 0.0, 1.0]])
    return TrialSpec("table1", "SL2", "paper", method, trial, tuple(truth.ravel()), seed=trial,
                     fast=True, image="ct_head")


def _without_measured(row: dict) -> dict:
    return {k: v for k, v in row.items() if k not in ("seconds", "mi")}


def test_the_first_trial_of_each_kind_registers_once_untimed_and_its_row_is_unchanged(
        monkeypatch):
    monkeypatch.setattr(trials, "_WARMED", set())
    calls = []
    register = trials._register

    def counted(spec, *args, **kwargs):
        calls.append((spec.method, spec.trial))
        return register(spec, *args, **kwargs)

    monkeypatch.setattr(trials, "_register", counted)
    first = run_trial(_spec("geometric"))
    assert calls == [("geometric", 0), ("geometric", 0)]       # the untimed run, then the row's
    again = run_trial(_spec("geometric"))
    other_trial = run_trial(_spec("geometric", trial=1))
    assert calls[2:] == [("geometric", 0), ("geometric", 1)]   # that kind is warm: once each
    run_trial(_spec("local"))
    assert calls[4:] == [("local", 0), ("local", 0)]           # another method is another kind
    # The warm-up changes no number but the measured seconds: a trial is a pure function of
    # its spec, whether it was the first of its kind in the process or not.
    assert _without_measured(first) == _without_measured(again)
    np.testing.assert_array_equal(first["mi"], again["mi"])
    assert _without_measured(other_trial) != _without_measured(first)
