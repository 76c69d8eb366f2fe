"""History records: packing into plain arrays and the npz + JSON file, without pickle."""

import json
import zipfile

import numpy as np
import pytest

from liegeo.history import (
    OPERATIONS,
    IterationRecord,
    Trial,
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
