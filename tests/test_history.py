"""History records: packing into plain arrays and the npz + JSON file, without pickle; a whole
run (with restarts) through the file field by field; the group looked up, never evaluated;
the decision sentences."""

import json
import math
import zipfile
from dataclasses import fields

import numpy as np
import pytest

from liegeo import SE2, SE3, SL2, SO2, NelderMeadResult, Rn, nelder_mead
from liegeo.history import (
    OPERATIONS,
    IterationRecord,
    Trial,
    explain,
    pack_history,
    read_npz,
    unpack_history,
    write_npz,
)


def _records(rng):
    """Two hand-made records on 3×3 matrices with 1 and 3 trials (shapes of SO(3), n = 3)."""
    recs = []
    for k, (op, names) in enumerate([("reflect", ["reflect"]),
                                     ("shrink", ["reflect", "contract_inside", "shrink"])]):
        trials = [Trial(name, rng.standard_normal((3, 3)), float(rng.standard_normal()),
                        accepted=(i == len(names) - 1)) for i, name in enumerate(names)]
        recs.append(IterationRecord(
            iteration=k, simplex_before=rng.standard_normal((4, 3, 3)),
            fvals_before=np.sort(rng.standard_normal(4)), centroid=rng.standard_normal((3, 3)),
            operation=op, trials=trials, decision=f"f(x_r)={k}.5 ≥ f(x_n)=0.25: contract",
            simplex=rng.standard_normal((4, 3, 3)), fvals=np.array([0.0, 1.0, np.inf, 2.0]),
            diameter=0.125 * (k + 1)))
    return recs


def _assert_same(a: list[IterationRecord], b: list[IterationRecord]):
    assert len(a) == len(b)
    for ra, rb in zip(a, b, strict=True):
        assert (ra.iteration, ra.operation, ra.decision, ra.diameter) == \
               (rb.iteration, rb.operation, rb.decision, rb.diameter)
        for name in ("simplex_before", "fvals_before", "centroid", "simplex", "fvals"):
            np.testing.assert_array_equal(getattr(ra, name), getattr(rb, name))
        assert len(ra.trials) == len(rb.trials)
        for ta, tb in zip(ra.trials, rb.trials, strict=True):
            assert (ta.name, ta.f, ta.accepted) == (tb.name, tb.f, tb.accepted)
            np.testing.assert_array_equal(ta.point, tb.point)


def test_pack_unpack_is_lossless():
    recs = _records(np.random.default_rng(0))
    arrays = pack_history(recs)
    assert all(a.dtype != object for a in arrays.values())
    _assert_same(recs, unpack_history(arrays))
    assert unpack_history(pack_history([])) == []


def test_file_round_trip_without_pickle(tmp_path):
    recs = _records(np.random.default_rng(1))
    path = tmp_path / "run.nm"  # no .npz suffix: the file must be written at exactly this path
    write_npz(path, pack_history(recs), {"message": "xtol reached", "nit": 2})
    assert path.exists() and not (tmp_path / "run.nm.npz").exists()
    # The header is plain JSON inside the zip (readable by any tool).
    with zipfile.ZipFile(path) as zf:
        assert "__meta__.npy" in zf.namelist()
    arrays, meta = read_npz(path)  # read_npz uses np.load(..., allow_pickle=False)
    assert meta == {"message": "xtol reached", "nit": 2}
    _assert_same(recs, unpack_history(arrays))


def test_bad_files_are_refused(tmp_path):
    plain = tmp_path / "plain.npz"
    np.savez(plain, a=np.zeros(2))
    with pytest.raises(ValueError, match="not a liegeo file"):
        read_npz(plain)
    future = tmp_path / "future.npz"
    np.savez(future, __meta__=np.array(json.dumps({"format_version": 99})))
    with pytest.raises(ValueError, match="format version 99"):
        read_npz(future)
    pickled = tmp_path / "pickled.npz"
    np.savez(pickled, __meta__=np.array(json.dumps({"format_version": 1})),
             obj=np.array([{"a": 1}], dtype=object))
    with pytest.raises(ValueError, match="allow_pickle"):
        read_npz(pickled)
    with pytest.raises(ValueError, match="reserved"):
        write_npz(tmp_path / "x.npz", {"__meta__": np.zeros(1)}, {})


def test_operation_names_are_the_papers():
    assert OPERATIONS == ("reflect", "expand", "contract_outside", "contract_inside", "shrink")


# ---------------------------------------------------------------------------------------
# A whole run through the file: every field, a run with restarts, the group rebuilt
# ---------------------------------------------------------------------------------------

def _assert_same_value(a, b, where):
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        assert np.asarray(a).dtype == np.asarray(b).dtype, where
        np.testing.assert_array_equal(a, b, err_msg=where)
    else:
        assert type(a) is type(b) and a == b, f"{where}: {a!r} != {b!r}"


def _assert_same_run(a, b):
    """Every field of the result, of each record and of each trial (dataclasses.fields, so
    a field added later without being saved fails here)."""
    for fld in fields(NelderMeadResult):
        if fld.name != "history":
            _assert_same_value(getattr(a, fld.name), getattr(b, fld.name), fld.name)
    assert len(a.history) == len(b.history)
    for ra, rb in zip(a.history, b.history, strict=True):
        for fld in fields(IterationRecord):
            if fld.name != "trials":
                _assert_same_value(getattr(ra, fld.name), getattr(rb, fld.name),
                                   f"record {ra.iteration} {fld.name}")
        assert len(ra.trials) == len(rb.trials)
        for ta, tb in zip(ra.trials, rb.trials, strict=True):
            for fld in fields(Trial):
                _assert_same_value(getattr(ta, fld.name), getattr(tb, fld.name),
                                   f"record {ra.iteration} trial {fld.name}")


def test_a_run_with_restarts_survives_the_file_field_by_field(tmp_path):
    """f(x, y) = x² ignores y, so the simplex collapses; restart=True rebuilds it several
    times. Every field — restarts, message, fvals with +inf, simplices, centroids, trials —
    must come back identical, with its type."""
    def f(x):
        return float(x[0] ** 2) if x[1] < 0.6 else math.nan   # +inf values in the file too

    res = nelder_mead(f, np.array([1.0, 0.0]), Rn(2), steps=0.5, xtol=1e-300, maxiter=400,
                      restart=True)
    assert res.restarts >= 2 and "restarts" in res.message     # the case is what it claims
    assert math.inf in [t.f for r in res.history for t in r.trials]
    path = tmp_path / "restarts.npz"
    res.save(path)
    _assert_same_run(res, NelderMeadResult.load(path))


@pytest.mark.parametrize("group", [Rn(3), SE3(length_scale=7.5), SE2(length_scale=0.25),
                                   SO2(), SL2()], ids=repr)
def test_groups_are_rebuilt_from_the_registry_with_their_arguments(tmp_path, group):
    target = group.random(0, scale=0.3)
    res = nelder_mead(lambda x: float(np.sum((x - target) ** 2)), group.identity(), group,
                      maxiter=5)
    res.save(tmp_path / "g.npz")
    back = NelderMeadResult.load(tmp_path / "g.npz")
    assert back.group == group and repr(back.group) == repr(group)
    _assert_same_run(res, back)


@pytest.mark.parametrize("text, match", [
    ("__import__('os').system('echo hacked')", "cannot rebuild"),   # never evaluated
    ("SO3(length_scale=open('x'))", "cannot rebuild"),
    ("LieGroup()", "no group named 'LieGroup'"),
    ("NelderMeadResult()", "no group named"),
    ("Rn(-1)", "cannot rebuild a group from 'Rn\\(-1\\)'"),
    ("SO3(2)", "cannot rebuild"),
    ("SE3(length_scale=1)", "gave SE3\\(length_scale=1.0\\)"),
])
def test_a_group_in_a_file_is_only_ever_looked_up(tmp_path, text, match):
    res = nelder_mead(lambda x: float(x @ x), np.ones(2), Rn(2), maxiter=2)
    res.save(tmp_path / "g.npz")
    arrays, meta = read_npz(tmp_path / "g.npz")
    write_npz(tmp_path / "g.npz", arrays, {**meta, "group": text})
    with pytest.raises(ValueError, match=match):
        NelderMeadResult.load(tmp_path / "g.npz")


def test_the_decision_sentence_is_built_from_the_record():
    """explain() on hand-made values: each branch of MATH.md §3 says its inequality."""
    F = np.array([1.0, 2.0, 4.0])

    def trials(*pairs):
        return [Trial(name, np.zeros(2), value, False) for name, value in pairs]

    cases = [
        (trials(("reflect", 0.5), ("expand", 0.25)), "expand",
         "f(x_r)=0.5 < f(x_1)=1: the reflection beats the best vertex, so try expanding; "
         "f(x_e)=0.25 < f(x_r)=0.5: accept x_e"),
        (trials(("reflect", 0.5), ("expand", 0.75)), "reflect",
         "f(x_e)=0.75 ≥ f(x_r)=0.5: keep x_r"),
        (trials(("reflect", 1.5)), "reflect",
         "f(x_1)=1 ≤ f(x_r)=1.5 < f(x_2)=2: accept the reflection"),
        (trials(("reflect", 3.0), ("contract_outside", 2.5)), "contract_outside",
         "f(x_2)=2 ≤ f(x_r)=3 < f(x_3)=4: contract outside; f(x_oc)=2.5 ≤ f(x_r)=3: accept x_oc"),
        (trials(("reflect", 3.0), ("contract_outside", 3.5), ("shrink", 1.0)), "shrink",
         "f(x_oc)=3.5 > f(x_r)=3: shrink"),
        (trials(("reflect", 5.0), ("contract_inside", 3.0)), "contract_inside",
         "f(x_r)=5 ≥ f(x_3)=4: contract inside; f(x_ic)=3 < f(x_3)=4: accept x_ic"),
        (trials(("reflect", 5.0), ("contract_inside", math.inf)), "shrink",
         "f(x_ic)=inf ≥ f(x_3)=4: shrink"),
    ]
    for tried, operation, sentence in cases:
        assert sentence in explain(F, tried, operation)


def test_a_decision_taken_by_a_tie_says_so_and_a_strict_one_does_not():
    """Each non-strict inequality of MATH.md §3 that holds with equality is named as a tie."""
    F = np.array([1.0, 2.0, 4.0])

    def trials(*pairs):
        return [Trial(name, np.zeros(2), value, False) for name, value in pairs]

    tied = [
        (trials(("reflect", 1.0)), "reflect", ["f(x_1) = f(x_r) = 1"]),
        (trials(("reflect", 0.5), ("expand", 0.5)), "reflect", ["f(x_e) = f(x_r) = 0.5"]),
        (trials(("reflect", 2.0), ("contract_outside", 2.0)), "contract_outside",
         ["f(x_2) = f(x_r) = 2", "f(x_oc) = f(x_r) = 2"]),
        (trials(("reflect", 4.0), ("contract_inside", 4.0), ("shrink", 1.0)), "shrink",
         ["f(x_r) = f(x_3) = 4", "f(x_ic) = f(x_3) = 4"]),
    ]
    for tried, operation, ties in tied:
        text = explain(F, tried, operation)
        assert text.endswith(" — a tie: " + "; ".join(ties)), text
    strict = explain(F, trials(("reflect", 5.0), ("contract_inside", 4.5), ("shrink", 1.0)),
                     "shrink")
    assert "tie" not in strict and strict.endswith(": shrink")
