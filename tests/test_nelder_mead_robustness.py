"""What happens when things go wrong: NaN/inf values, f raising, a student pressing stop,
a collapsed simplex, bad arguments; and saving a whole run without pickle."""

import math
import re

import numpy as np
import pytest

from liegeo import SO3, NelderMeadResult, NotInGroupError, Rn, nelder_mead
from liegeo.nelder_mead import NelderMeadOptions


def bowl(x):
    return float(np.sum((np.asarray(x) - 0.5) ** 2))


def test_nan_and_inf_are_treated_as_plus_inf():
    """f is NaN for x0 > 1.2 and -inf for x1 < 0.1 (the start simplex touches both):
    those points must never be preferred (-inf is not a wonderful minimum)."""
    bad = []

    def f(x):
        if x[0] > 1.2:
            bad.append("nan")
            return math.nan
        if x[1] < 0.1:
            bad.append("-inf")
            return -math.inf
        return bowl(x)

    res = nelder_mead(f, np.array([1.0, 0.0]), Rn(2), steps=0.4, xtol=1e-8)
    assert {"nan", "-inf"} <= set(bad)
    assert res.converged
    np.testing.assert_allclose(res.x, [0.5, 0.5], atol=1e-7)  # xtol 1e-8 on a smooth bowl
    recorded = list(res.history[0].fvals_before) + [t.f for r in res.history for t in r.trials]
    assert math.inf in recorded
    assert all(v == math.inf or math.isfinite(v) for v in recorded)


def test_f_raising_propagates_with_the_partial_result():
    calls = []

    def f(x):
        calls.append(1)
        if len(calls) == 30:
            raise ZeroDivisionError("boom")
        return bowl(x)

    with pytest.raises(ZeroDivisionError, match="boom") as info:
        nelder_mead(f, np.zeros(2), Rn(2), steps=0.3)
    part = info.value.partial_result
    assert isinstance(part, NelderMeadResult)
    assert part.message == "error: ZeroDivisionError: boom"
    assert part.nfev == 30  # the call that raised is counted
    assert part.nit == len(part.history) > 0
    # the partial result is the last completed iteration's simplex
    np.testing.assert_array_equal(part.simplex, part.history[-1].simplex)
    # it is consistent: 3 start calls + every trial recorded + the interrupted iteration's calls
    assert 3 + sum(len(r.trials) for r in part.history) < 30


def test_keyboard_interrupt_returns_best_so_far():
    calls = []

    def f(x):
        calls.append(1)
        if len(calls) == 25:
            raise KeyboardInterrupt
        return bowl(x)

    res = nelder_mead(f, np.zeros(2), Rn(2), steps=0.3)
    assert res.message == "interrupted" and not res.converged
    assert res.nfev == 25 and res.nit == len(res.history) > 0
    np.testing.assert_array_equal(res.x, res.history[-1].simplex[0])
    assert res.fun == min(r.fvals[0] for r in res.history)


def test_interrupt_from_callback_and_stop_iteration():
    seen = []

    def cb(rec):
        seen.append(rec.iteration)
        if rec.iteration == 4:
            raise StopIteration("enough")

    res = nelder_mead(bowl, np.zeros(2), Rn(2), steps=0.3, callback=cb)
    assert seen == [0, 1, 2, 3, 4] and res.nit == 5
    assert res.message == "callback: stopped after iteration 4 (enough)"


def _ratio(simplex):
    """Independent collapse measure: singular values of the edge matrix (Rⁿ)."""
    sv = np.linalg.svd(simplex[1:] - simplex[0], compute_uv=False)
    return sv[-1] / sv[0]


def test_collapsed_simplex_is_detected_and_restart_rebuilds_it():
    """f(x, y) = x² ignores y: the simplex flattens onto a segment parallel to the y axis
    while its y extent stays, so its vertices become affinely dependent."""
    def f(x):
        return float(x[0] ** 2)

    kw = dict(steps=0.5, xtol=1e-300, maxiter=400)
    res = nelder_mead(f, np.array([1.0, 0.0]), Rn(2), **kw)
    assert res.message.startswith("collapsed") and not res.converged
    assert _ratio(res.simplex) < 1e-10 and res.history[-1].diameter > 1e-3
    assert _ratio(res.history[-2].simplex) >= 1e-10  # it stopped at the first collapsed one

    again = nelder_mead(f, np.array([1.0, 0.0]), Rn(2), restart=True, **kw)
    assert again.restarts >= 1 and again.nit == 400 and again.message.startswith("maxiter")
    assert again.message.endswith(f"(after {again.restarts} restarts)")
    # Each restart evaluates the n = 2 rebuilt vertices: the count of calls adds up.
    assert again.nfev == 3 + sum(len(r.trials) for r in again.history) + 2 * again.restarts
    # Right after the first restart the simplex is x_1 + 0.5 e_k again (the original steps).
    k = res.nit  # the first collapse happens at the same iteration as above
    rebuilt = again.history[k].simplex_before
    np.testing.assert_array_equal(again.history[k - 1].simplex[0], res.history[-1].simplex[0])
    edges = np.sort(np.abs(rebuilt[1:] - rebuilt[0]).ravel())
    assert _ratio(rebuilt) > 0.1 and edges[-2:].tolist() == [0.5, 0.5]


def test_maxiter_and_maxfev_messages_and_defaults():
    res = nelder_mead(bowl, np.zeros(3), Rn(3), steps=0.3, xtol=0.0, collapse_tol=0.0)
    assert res.message.startswith(("maxiter", "maxfev"))  # defaults: 200·dim each, as scipy
    assert res.nit <= 600 and res.nfev <= 600
    assert nelder_mead(bowl, np.zeros(3), Rn(3), maxiter=7).nit == 7
    capped = nelder_mead(bowl, np.zeros(3), Rn(3), maxfev=10, xtol=0.0)
    assert capped.nfev == 10 and capped.message == "maxfev: 10 function evaluations reached"
    ftol = nelder_mead(bowl, np.zeros(2), Rn(2), steps=0.3, ftol=1e-3)
    assert ftol.converged and ftol.message.startswith("ftol")
    assert ftol.fvals[-1] - ftol.fvals[0] < 1e-3


@pytest.mark.parametrize("kwargs, error, match", [
    (dict(alpha=0.0), ValueError, "alpha must be > 0"),
    (dict(gamma=1.0), ValueError, "gamma must be > 1"),
    (dict(beta=1.0), ValueError, r"beta must be in \(0, 1\)"),
    (dict(delta=0.0), ValueError, r"delta must be in \(0, 1\)"),
    (dict(adaptive=True, gamma=3.0), ValueError, "leave them at their defaults"),
    (dict(steps=[0.1, 0.2]), ValueError, r"steps must be a scalar or have shape \(3,\)"),
    (dict(steps=0.0), ValueError, "finite and non-zero"),
    (dict(xtol=-1.0), ValueError, "xtol must be a non-negative"),
    (dict(maxiter=2.5), ValueError, "maxiter must be a non-negative integer"),
    (dict(callback=3), TypeError, "callback must be callable"),
    (dict(chart="iwasawa"), ValueError, "no chart 'iwasawa'"),
    (dict(initial_simplex=np.eye(3)), ValueError, r"initial_simplex must have shape \(4, 3\)"),
    (dict(initial_simplex=np.zeros((4, 3))), ValueError, "degenerate"),
])
def test_bad_arguments_are_named(kwargs, error, match):
    with pytest.raises(error, match=match):
        nelder_mead(bowl, np.zeros(3), Rn(3), **kwargs)


def test_x0_must_be_in_the_group():
    with pytest.raises(NotInGroupError, match="SO3"):
        nelder_mead(bowl, 2.0 * np.eye(3), SO3())


def test_save_load_round_trip(tmp_path):
    group = SO3()
    target = group.random(1, scale=0.5)
    res = nelder_mead(lambda R: float(group.distance(R, target)) ** 2, group.identity(), group,
                      steps=0.2, maxiter=60)
    path = tmp_path / "run.npz"
    res.save(path)
    back = NelderMeadResult.load(path)  # np.load(..., allow_pickle=False) inside
    assert back.group == group and back.chart is None
    assert (back.nit, back.nfev, back.message, back.converged, back.fun) == \
           (res.nit, res.nfev, res.message, res.converged, res.fun)
    np.testing.assert_array_equal(back.simplex, res.simplex)
    for a, b in zip(res.history, back.history, strict=True):
        assert (a.operation, a.decision, a.diameter) == (b.operation, b.decision, b.diameter)
        np.testing.assert_array_equal(a.simplex_before, b.simplex_before)
        assert [(t.name, t.f, t.accepted) for t in a.trials] == \
               [(t.name, t.f, t.accepted) for t in b.trials]


def test_f_errors_propagate_unchanged_and_bad_return_values_are_named():
    def buggy(x):
        raise TypeError("unsupported operand")   # a bug inside f, not a bad return value

    with pytest.raises(TypeError, match="unsupported operand") as info:
        nelder_mead(buggy, np.zeros(2), Rn(2))
    assert info.value.partial_result.nfev == 1


#: What f may not return, with the type name the refusal must give. A bool is refused on
#: purpose: True/False as a cost is a comparison returned where a value was meant.
NOT_NUMBERS = [("1.0", "str"), (b"1.0", "bytes"), (None, "NoneType"), (1 + 0j, "complex"),
               (np.complex128(1.0), "complex128"), (np.zeros(2), "ndarray of shape (2,)"),
               (np.zeros((1, 2)), "ndarray of shape (1, 2)"), (np.array("1.0"), "ndarray"),
               (np.array([1 + 0j]), "ndarray"), (True, "bool"), (np.bool_(False), "bool"),
               ([1.0], "list"), (object(), "object")]


@pytest.mark.parametrize("value, kind", NOT_NUMBERS, ids=[k for _, k in NOT_NUMBERS])
def test_f_returning_a_non_number_is_refused_by_type(value, kind):
    """Bad input: "1.0" used to be read as 1.0 and the run reported "converged"."""
    with pytest.raises(TypeError, match=re.escape(f"f must return a real number, got {kind}")) \
            as info:
        nelder_mead(lambda x, v=value: v, np.zeros(2), Rn(2))
    assert info.value.partial_result.nfev == 1   # refused at the first call


@pytest.mark.parametrize("wrap", [int, float, np.float32, np.float64, np.int64,
                                  np.array, lambda v: np.array([v])],
                         ids=["int", "float", "float32", "float64", "int64", "0-d", "size-1"])
def test_real_numbers_of_every_common_type_are_accepted(wrap):
    """f = the integer-valued ⌊4‖x‖²⌋ wrapped in each type: the same run as with floats."""
    def f(x):
        return wrap(math.floor(4.0 * float(x @ x)))

    ref = nelder_mead(lambda x: float(math.floor(4.0 * float(x @ x))), np.ones(2), Rn(2),
                      steps=0.5, maxiter=30)
    res = nelder_mead(f, np.ones(2), Rn(2), steps=0.5, maxiter=30)
    assert (res.nfev, res.message) == (ref.nfev, ref.message)
    np.testing.assert_array_equal(res.simplex, ref.simplex)
    assert all(type(v) is float for r in res.history for v in [t.f for t in r.trials])


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf], ids=["nan", "inf", "-inf"])
def test_an_objective_never_finite_is_a_failure(bad):
    """NaN everywhere used to end "converged" by xtol after 17 shrinks (scipy: success=False).
    The simplex still shrinks, but the run must say that nothing was minimised."""
    res = nelder_mead(lambda x: bad, np.zeros(2), Rn(2))
    assert not res.converged
    assert res.message.startswith("nonfinite: f was never finite")
    assert f"all {res.nfev} values were NaN or ±inf" in res.message
    assert "xtol" in res.message                 # what made the simplex stop
    assert res.fun == math.inf and np.all(res.fvals == math.inf)
    # Under an iteration cap the cap is named, and the note is added.
    capped = nelder_mead(lambda x: bad, np.zeros(2), Rn(2), maxiter=5)
    assert not capped.converged and capped.message.startswith("maxiter: 5 iterations")
    assert capped.message.endswith(f"f was never finite: all {capped.nfev} values were NaN "
                                   "or ±inf")


def test_one_finite_value_is_enough_to_converge():
    """f finite only on the half-plane y < -0.05, which the start simplex (0,0), (0.1,0),
    (0,0.1) misses but its first reflection (0.1,-0.1) reaches: the run converges there, as
    it should (the nonfinite rule must not fire)."""
    def f(x):
        return float(np.sum((x - [0.5, -0.5]) ** 2)) if x[1] < -0.05 else math.nan

    res = nelder_mead(f, np.zeros(2), Rn(2), steps=0.1, xtol=1e-8)
    assert res.history[0].fvals_before.tolist() == [math.inf] * 3
    assert math.isfinite(res.history[0].trials[0].f)
    assert res.converged and res.message.startswith("xtol")
    np.testing.assert_allclose(res.x, [0.5, -0.5], atol=1e-7)  # xtol 1e-8 on a smooth bowl


def test_group_as_a_class_or_a_name_is_made_by_the_registry():
    """Bad input: SO3 (the class) and "SO3" ended in TypeError/AttributeError inside."""
    target = SO3().random(4, scale=0.5)

    def f(R):
        return float(np.sum((R - target) ** 2))

    ref = nelder_mead(f, np.eye(3), SO3(), maxiter=20)
    for spelling in (SO3, "SO3"):
        res = nelder_mead(f, np.eye(3), spelling, maxiter=20)
        assert res.group == SO3()
        np.testing.assert_array_equal(res.simplex, ref.simplex)


@pytest.mark.parametrize("group, error, match", [
    (Rn, TypeError, r"group must be .*the class Rn cannot be made without arguments.*Rn\(2\)"),
    ("SO4", ValueError, r"group must be .*no group named 'SO4'"),
    ("Rn", ValueError, r"group must be .*no group named 'Rn'.*Rn\(2\)"),
    (3, TypeError, r"group must be a LieGroup such as SO3\(\).*got 3"),
    (None, TypeError, "group must be"),
    (np.eye(3), TypeError, "group must be"),
])
def test_what_is_not_a_group_is_named(group, error, match):
    with pytest.raises(error, match=match):
        nelder_mead(bowl, np.zeros(3), group)


def test_f_must_be_callable():
    with pytest.raises(TypeError, match="f must be callable"):
        nelder_mead(1.0, np.zeros(2), Rn(2))


def test_keyboard_interrupt_while_evaluating_the_start_simplex():
    calls = []

    def f(x):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return bowl(x)

    res = nelder_mead(f, np.ones(2), Rn(2), steps=0.3)
    assert res.message == "interrupted" and res.nit == 0 and res.nfev == 2
    # Only x0 was evaluated: it is the best so far; the others count as +inf.
    np.testing.assert_array_equal(res.x, np.ones(2))
    assert res.fun == bowl(np.ones(2)) and list(res.fvals[1:]) == [math.inf, math.inf]


def test_chart_mode_iwasawa_and_its_saved_file(tmp_path):
    """chart="iwasawa" on SL(2) is Rn(3) on f∘from_coords (same steps, same counts), and a
    chart-mode result with a length-scaled group survives save/load."""
    from liegeo import SE3, SL2

    g = SL2()
    target = g.random(1, scale=0.3)

    def f(x):
        return float(np.sum((x - target) ** 2))

    res = nelder_mead(f, g.identity(), g, chart="iwasawa", maxiter=50)
    ref = nelder_mead(lambda q: f(g.from_coords(q)), g.to_coords(g.identity()), Rn(3),
                      maxiter=50)
    assert (res.nit, res.nfev) == (ref.nit, ref.nfev)
    np.testing.assert_array_equal(res.simplex, g.from_coords(ref.simplex))
    se3 = SE3(length_scale=7.5)
    run = nelder_mead(lambda x: float(np.sum((x - np.eye(4)) ** 2)), se3.random(0, 0.3), se3,
                      chart="euler-zyx", maxiter=20)
    run.save(tmp_path / "chart.npz")
    back = NelderMeadResult.load(tmp_path / "chart.npz")
    assert back.group == se3 and back.chart == "euler-zyx" and back.nit == 20
    np.testing.assert_array_equal(back.history[-1].simplex, run.history[-1].simplex)


def test_options_live_in_one_frozen_place():
    """NelderMeadOptions: scipy's cap rule, Gao–Han's coefficients (n = 5: γ = 1.4,
    β = 0.65, δ = 0.8), the trial parameters −α, −αγ, −αβ, β, and validation by name."""
    o = NelderMeadOptions.for_dimension(5)
    assert (o.maxiter, o.maxfev) == (1000, 1000)
    only = NelderMeadOptions.for_dimension(5, maxfev=40)
    assert (only.maxiter, only.maxfev) == (math.inf, 40)
    ad = NelderMeadOptions.for_dimension(5, adaptive=True)
    assert (ad.alpha, ad.gamma, ad.beta, ad.delta) == pytest.approx((1.0, 1.4, 0.65, 0.8),
                                                                    rel=1e-15)
    odd = NelderMeadOptions(alpha=1.5, gamma=2.5, beta=0.3)
    np.testing.assert_allclose(odd.trial_parameters, [-1.5, -3.75, -0.45, 0.3], rtol=1e-15)
    with pytest.raises(AttributeError):
        o.xtol = 1.0                                   # frozen: one run, one set of options
    with pytest.raises(TypeError, match="alpha must be a real number, got str"):
        NelderMeadOptions(alpha="1")
    for bad in (True, -1, 2.5, math.nan, "5"):
        with pytest.raises(ValueError, match="maxiter must be a non-negative integer"):
            NelderMeadOptions(maxiter=bad)


def test_the_cheap_collapse_bound_never_hides_a_collapse():
    """_collapse_ratio returns the exact SVD ratio, or a lower bound |det E|/‖E‖_Fⁿ that is
    ≥ 2·collapse_tol; checked against numpy's SVD on random and nearly singular matrices."""
    from liegeo.nelder_mead import _collapse_ratio

    rng = np.random.default_rng(5)
    for n in (2, 4, 8):
        for k in range(-14, 1):           # smallest singular value 10^k (largest ~1)
            U, _ = np.linalg.qr(rng.standard_normal((n, n)))
            V, _ = np.linalg.qr(rng.standard_normal((n, n)))
            E = U @ np.diag(np.r_[1.0, rng.uniform(0.1, 1.0, n - 2), 10.0 ** k][:n]) @ V
            sv = np.linalg.svd(E, compute_uv=False)
            exact = sv[-1] / sv[0]
            for tol in (0.0, 1e-10, 1e-6):
                r = _collapse_ratio(E, tol)
                # never above the ratio but for the rounding of det E: LU is backward
                # stable, an absolute error ~n·ε·‖E‖ⁿ, i.e. ≤ 8·2.2e-16·(growth) on the bound
                assert r <= exact + 1e-14
                assert (r < tol) == (exact < tol)                    # the same verdict
                if r < 2 * tol:
                    assert r == exact                                # exact where it matters
    assert _collapse_ratio(np.zeros((3, 3)), 1e-10) == 0.0


def test_the_decision_is_written_lazily_and_equals_explain():
    from liegeo.history import explain

    res = nelder_mead(bowl, np.zeros(3), Rn(3), steps=0.3, maxiter=40)
    ops = set()
    for rec in res.history:
        assert "_decision" not in rec.__dict__ or rec.__dict__["_decision"] is None
        assert rec.decision == explain(rec.fvals_before, rec.trials, rec.operation)
        ops.add(rec.operation)
    assert len(ops) >= 3                  # several branches of explain were exercised


def test_shrinking_onto_the_last_finite_point_is_not_convergence():
    """f = |x|² for the first 20 calls, NaN after: every trial point after call 20 is
    non-finite, so the simplex shrinks onto the best of the first 20 points until xtol
    fires. That used to be reported converged ("xtol") at f = 0.0056, the true minimum
    being 0. The run must say it did not converge, and why."""
    calls = []

    def f(x):
        calls.append(1)
        return math.nan if len(calls) > 20 else float(np.sum(np.asarray(x) ** 2))

    res = nelder_mead(f, np.array([1.0, 0.7]), Rn(2), steps=0.5)
    assert len(calls) > 20                       # the NaN phase was reached
    assert not res.converged
    assert res.message.startswith("nonfinite: every vertex but x_1 has f NaN or ±inf")
    assert "xtol" in res.message                 # what made the simplex stop
    assert math.isfinite(res.fun) and np.all(res.fvals[1:] == math.inf)
    # the same objective without the NaN phase reaches the true minimum 0: the point above
    # is far from it, so reporting it converged would have been wrong
    assert res.fun > 1e-3
    calls.clear()
    ok = nelder_mead(lambda x: float(np.sum(np.asarray(x) ** 2)), np.array([1.0, 0.7]), Rn(2),
                     steps=0.5, xtol=1e-8)
    assert ok.converged and ok.fun < 1e-12       # xtol 1e-8: f ~ diameter² on this bowl
