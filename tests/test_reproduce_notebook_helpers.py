"""The two helpers notebook 04 calls: the why experiment as one function, and the stopping
tolerance of a setting.

The why rows are checked against what the experiment means (both methods, own and swapped
start simplex, the first truths of Table I), and ``why.csv`` against the rows returned; the
tolerance against the constants it must read (register's default, the long setting's, the
smoke test's) — numbers stated in those modules' docs, not recomputed by the helper.
"""

import pytest

from liegeo.registration.options import XTOL_MM
from liegeo.reproduce import experiments
from liegeo.reproduce.results import read_rows
from liegeo.reproduce.trials import FAST_XTOL_MM, LONG_XTOL_MM, stopping_tolerance_mm


def test_why_runs_both_methods_from_both_start_simplices(tmp_path):
    opts = experiments.RunOptions(trials=2, fast=True, out=tmp_path, groups=("SL2",))
    rows = experiments.why(opts)
    n = experiments.why_trials(opts)
    assert len(rows) == 4 * n                     # 2 methods × 2 start simplices per trial
    assert {(r["method"], r["variant"]) for r in rows} == {
        (m, v) for m in ("geometric", "local") for v in ("own-simplex", "swapped-simplex")}
    assert {r["group"] for r in rows} == {"SL2"} and {r["trial"] for r in rows} == set(range(n))
    on_disk = read_rows(tmp_path / "why.csv")
    assert [(r["method"], r["variant"], r["trial"], r["nit"]) for r in on_disk] == [
        (r["method"], r["variant"], r["trial"], r["nit"]) for r in rows]


def test_stopping_tolerance_of_each_setting():
    assert stopping_tolerance_mm("paper") == XTOL_MM == 0.005   # register's default (mm)
    assert stopping_tolerance_mm("ours") == XTOL_MM
    assert stopping_tolerance_mm("long") == LONG_XTOL_MM == 1e-12
    assert stopping_tolerance_mm("paper", fast=True) == FAST_XTOL_MM
    assert stopping_tolerance_mm("long", fast=True) == LONG_XTOL_MM   # long keeps its own
    with pytest.raises(ValueError, match="unknown setting"):
        stopping_tolerance_mm("short")
