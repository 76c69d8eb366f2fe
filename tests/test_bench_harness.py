"""benchmarks/_harness.py: the alternation, summaries, tables and report sections every
benchmark shares (no peer tool, no liegeo needed)."""

from __future__ import annotations

import importlib.util
import sys
import time
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


@pytest.fixture(scope="module")
def H():
    spec = importlib.util.spec_from_file_location("_harness", BENCH / "_harness.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    yield module
    sys.modules.pop(spec.name, None)


def test_alternate_runs_every_contender_once_per_repeat_in_turn(H):
    calls, seen = [], []

    def run(name):
        return lambda k: calls.append((name, k)) or f"{name}{k}"

    out = H.alternate({"a": run("a"), "b": run("b")}, 3,
                      progress=lambda key, k, value: seen.append(value))
    assert calls == [("a", 0), ("b", 0), ("a", 1), ("b", 1), ("a", 2), ("b", 2)]
    assert out == {"a": ["a0", "a1", "a2"], "b": ["b0", "b1", "b2"]}
    assert seen == ["a0", "b0", "a1", "b1", "a2", "b2"]


def test_summary_is_the_median_and_minimum_of_the_runs(H):
    # hand-computed: walls 3, 1, 2, 10 → median 2.5, minimum 1; CPUs 5, 6, 7, 8 → 6.5
    s = H.summary([(3.0, 5.0), (1.0, 6.0), (2.0, 7.0), (10.0, 8.0)])
    assert s == {"wall": 2.5, "min": 1.0, "cpu": 6.5, "n": 4}


def test_time_alternated_warms_up_then_measures_each_contender(H):
    counts = {"x": 0, "y": 0}
    given = iter([(1.0, 1.0), (4.0, 4.0), (3.0, 3.0), (2.0, 2.0), (5.0, 5.0), (6.0, 6.0)])

    def measure(fn):
        fn()
        return next(given)

    def bump(key):
        return lambda: counts.__setitem__(key, counts[key] + 1)

    stats = H.time_alternated({"x": bump("x"), "y": bump("y")}, 3, measure=measure,
                              warm=True)
    assert counts == {"x": 4, "y": 4}             # one warm-up call and three timed ones
    # x got the 1st, 3rd, 5th measurements (1, 3, 5), y the others (4, 2, 6)
    assert stats["x"] == {"wall": 3.0, "min": 1.0, "cpu": 3.0, "n": 3}
    assert stats["y"] == {"wall": 4.0, "min": 2.0, "cpu": 4.0, "n": 3}


def test_timed_measures_a_sleep(H):
    wall, cpu = H.timed(lambda: time.sleep(0.05))
    assert wall >= 0.05                            # perf_counter never undercounts a sleep
    assert cpu < wall                              # a sleep costs (almost) no CPU
    value, seconds = H.call_timed(lambda: 7)
    assert value == 7 and seconds >= 0


def test_table_and_cells(H):
    lines = H.table(["a", "b"], [[1, "x"], [2.5, ""]])
    assert lines == ["| a | b |", "| --- | --- |", "| 1 | x |", "| 2.5 |  |"]
    assert H.ratio(1.0, 4.0) == "0.25" and H.ms(0.0123) == "12.3"
    assert H.verdict(True) == "met" and H.verdict(False) == "not met"


def test_write_section_replaces_only_its_own_markers(H, tmp_path):
    path = tmp_path / "P.md"
    b1, e1 = H.markers("one")
    b2, e2 = H.markers("two")
    H.write_section(path, f"{b1}\nfirst\n{e1}\n", b1, e1)        # appended to a new file
    path.write_text("# title\n\nhand-written\n\n" + path.read_text()
                    + f"\nbetween\n\n{b2}\nother\n{e2}\n\ntail\n")
    H.write_section(path, f"{b1}\nsecond\n{e1}\n", b1, e1)
    text = path.read_text()
    for kept in ("hand-written", "between", "other", "tail", "# title"):
        assert kept in text
    assert "second" in text and "first" not in text and text.count(b1) == 1
    assert text.index("# title") < text.index("second") < text.index("other")


def test_results_round_trip(H, tmp_path):
    part = H.record("cmd", time.perf_counter(), "0.1 0.2 0.3", [{"case": "c", "s": 1.5}])
    assert part["command"] == "cmd" and part["date"].endswith("UTC")
    H.save_results("speed", part, tmp_path)
    back = H.load_results("speed", tmp_path)
    assert back["rows"] == [{"case": "c", "s": 1.5}] and back["loads"][0] == "0.1 0.2 0.3"
    assert H.load_results("missing", tmp_path) is None
    assert "Command: `cmd`" in H.provenance(back)
