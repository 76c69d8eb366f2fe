"""liegeo.lessons.nelder_mead_lessons (notebook 03): the stored shrink examples are real
decisions, checked by hand (numpy on R², scipy's Rotation on SO(3)); the boundary crossing is
one (scipy's Slerp); PredictStep's final stage asks for the operation and hides the reason.
"""

import re

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from liegeo import SL2, SO3, Rn, nelder_mead
from liegeo.history import OPERATIONS
from liegeo.lessons.nelder_mead_lessons import (
    RIPPLE_AMPLITUDE,
    RIPPLE_WAVENUMBER,
    SHRINK_SIMPLICES,
    both_contractions,
    double_well,
    first_boundary_crossing,
    shrink_start,
    step_through_sl2,
    step_through_so3,
)
from liegeo.widgets import PredictStep

#: How far apart values must be for the decision not to be a tie (the module's promise).
MARGIN = 0.05


def _well(v):
    v = np.asarray(v, float)
    return (v[0] ** 2 - 1) ** 2 + np.sum(v[1:] ** 2)


def _decide(fv, fr, f_oc, f_ic):
    """The classical rules after ordering; returns the operation."""
    if fr < fv[0] or fr < fv[-2]:
        return "not a contraction"
    if fr < fv[-1]:
        return "contract_outside" if f_oc <= fr else "shrink"
    return "contract_inside" if f_ic < fv[-1] else "shrink"


def test_the_r2_example_shrinks_with_both_contractions_worse_by_hand():
    V = SHRINK_SIMPLICES[2]
    fv = np.array([_well(v) for v in V])
    order = np.argsort(fv)
    V, fv = V[order], fv[order]
    c = V[:-1].mean(axis=0)
    xr, xoc, xic = c + (c - V[-1]), c + 0.5 * (c - V[-1]), c - 0.5 * (c - V[-1])
    fr, f_oc, f_ic = _well(xr), _well(xoc), _well(xic)
    assert _decide(fv, fr, f_oc, f_ic) == "shrink"
    assert np.min(np.diff(fv)) > MARGIN
    assert min(f_oc, f_ic) > fv[-1] + MARGIN, "both contractions worse than the worst vertex"
    rec = nelder_mead(double_well(Rn(2)), V[0], Rn(2), initial_simplex=SHRINK_SIMPLICES[2],
                      maxiter=1).history[0]
    assert rec.operation == "shrink"
    got = both_contractions(Rn(2), double_well(Rn(2)), rec)
    # the same arithmetic on the same doubles, up to the order of additions
    assert got["f(x_oc)"] == pytest.approx(f_oc, abs=1e-12)
    assert got["f(x_ic)"] == pytest.approx(f_ic, abs=1e-12)


def test_the_so3_example_shrinks_with_both_contractions_worse_by_hand():
    rots = Rotation.from_rotvec(SHRINK_SIMPLICES[3])
    fv = np.array([_well(r.as_rotvec()) for r in rots])
    order = np.argsort(fv)
    rots, fv = rots[order], fv[order]
    c = rots[:-1].mean()                       # scipy's mean is the extrinsic (chordal) mean
    xi = (c.inv() * rots[-1]).as_rotvec()      # log(c⁻¹ x_w)
    f_at = {t: _well((c * Rotation.from_rotvec(-t * xi)).as_rotvec()) for t in (1, 0.5, -0.5)}
    assert _decide(fv, f_at[1], f_at[0.5], f_at[-0.5]) == "shrink"
    assert np.min(np.diff(fv)) > MARGIN
    assert min(f_at[0.5], f_at[-0.5]) > fv[-1] + MARGIN
    so3 = SO3()
    X = shrink_start(so3)
    rec = nelder_mead(double_well(so3), X[0], so3, initial_simplex=X, maxiter=1).history[0]
    assert rec.operation == "shrink"
    # scipy's and liegeo's logs and means agree to rounding (3×3 products, a few ulp)
    assert rec.trials[0].f == pytest.approx(f_at[1], abs=1e-9)


def test_the_3d_example_also_shrinks_on_sl2():
    sl2 = SL2()
    X = shrink_start(sl2)
    rec = nelder_mead(double_well(sl2), X[0], sl2, initial_simplex=X, maxiter=1).history[0]
    values = both_contractions(sl2, double_well(sl2), rec)
    assert rec.operation == "shrink"
    assert min(values["f(x_oc)"], values["f(x_ic)"]) > values["f(x_w)"] + MARGIN


def test_shrink_start_refuses_a_dimension_without_an_example():
    with pytest.raises(ValueError, match="no shrink example for a 6-dimensional group"):
        shrink_start(Rn(6))


def test_first_boundary_crossing_is_a_crossing_by_slerp():
    result = step_through_so3().run()
    k = first_boundary_crossing(result)
    assert k is not None
    rec = result.history[k]

    def max_angle(a, b):
        ends = Rotation.from_matrix(np.stack([a, b]))
        return Slerp([0, 1], ends)(np.linspace(0, 1, 401)).magnitude().max()

    crossing = [max_angle(rec.centroid, t.point) for t in rec.trials if t.name != "shrink"]
    # the curve reaches a half turn (samples ≤ 0.01 rad apart on a ≤ 3-rad curve)
    assert max(crossing) == pytest.approx(np.pi, abs=0.01)
    for earlier in result.history[:k]:
        assert all(max_angle(earlier.centroid, t.point) < np.pi - 1e-3
                   for t in earlier.trials if t.name != "shrink")


def test_predict_step_final_stage_asks_for_the_operation_and_hides_the_reason():
    so3 = SO3()
    X = shrink_start(so3)
    rec = nelder_mead(double_well(so3), X[0], so3, initial_simplex=X, maxiter=1).history[0]
    exercise = PredictStep(rec, stage="final")
    assert "inside contraction: f =" in exercise.question.value
    assert "Why" not in exercise.question.value and exercise.answer.value == ""
    assert "shrink" in [key for _, key in exercise.choice.options]
    exercise.choice.value = "contract_inside"
    exercise.check_button.click()
    assert exercise.answer.value.startswith("<b>Not quite:</b>") and "Why:" in exercise.answer.value
    exercise.choice.value = "shrink"
    exercise.check_button.click()
    assert exercise.answer.value.startswith("<b>Right:</b>")
    with pytest.raises(ValueError, match="stage must be"):
        PredictStep(rec, stage="later")


# --------------------------------------------------------------- the step-through runs
def _ripple(x, target):
    """The rippled bowl written out again: ‖x − x*‖² + a Σ (1 − cos k (x − x*))."""
    e = np.asarray(x) - target
    return np.sum(e ** 2) + RIPPLE_AMPLITUDE * np.sum(1 - np.cos(RIPPLE_WAVENUMBER * e))


def _strict_rule(fv, trials):
    """The classical rules (MATH.md §3) on recorded values, requiring every comparison
    that decides to be strict; returns the operation, or raises on a tie."""
    f1, fn, fw, fr = fv[0], fv[-2], fv[-1], trials[0].f
    assert fr not in (f1, fn, fw), "f(x_r) ties with a vertex"
    if f1 < fr < fn:
        return "reflect"
    if fr < f1:
        fe = trials[1].f
        assert fe != fr, "f(x_e) ties with f(x_r)"
        return "expand" if fe < fr else "reflect"
    fc = trials[1].f
    if fr < fw:                                     # outside: accept if f(x_oc) ≤ f(x_r)
        assert fc != fr, "f(x_oc) ties with f(x_r)"
        return "contract_outside" if fc < fr else "shrink"
    assert fc != fw, "f(x_ic) ties with f(x_w)"     # inside: accept if f(x_ic) < f(x_w)
    return "contract_inside" if fc < fw else "shrink"


@pytest.mark.parametrize("walk", [step_through_sl2, step_through_so3], ids=["SL2", "SO3"])
def test_every_step_through_operation_is_a_strict_decision(walk):
    w = walk()
    result = w.run()
    assert {r.operation for r in result.history} == set(OPERATIONS), "all five moves"
    for rec in result.history:
        fv = np.asarray(rec.fvals_before)
        # the recorded values are the objective's (written out again here)
        assert fv[0] == pytest.approx(_ripple(rec.simplex_before[0], w.target), abs=1e-12)
        assert rec.trials[0].f == pytest.approx(_ripple(rec.trials[0].point, w.target), abs=1e-12)
        assert _strict_rule(fv, rec.trials) == rec.operation, rec.decision
        assert "tie" not in rec.decision
        # strict also at the 6 significant digits the decision prints: no "0.1 ≤ 0.1"
        shown = [float(x) for x in re.findall(r"=(-?[\d.]+(?:e[-+]?\d+)?)", rec.decision)]
        assert len(shown) >= 3 and all(a != b for a, b in zip(shown, shown[1:], strict=False)), \
            rec.decision


def test_the_sl2_step_through_shrink_has_both_contractions_strictly_worse_by_scipy():
    from scipy.linalg import expm, logm
    w = step_through_sl2()
    shrinks = [r for r in w.run().history if r.operation == "shrink"]
    assert shrinks
    for rec in shrinks:
        c, xw = np.asarray(rec.centroid), np.asarray(rec.simplex_before)[-1]
        xi = np.real(logm(np.linalg.solve(c, xw)))          # log(c⁻¹ x_w) by scipy

        def p(t, c=c, xi=xi):
            return c @ expm(-t * xi)

        f_w = rec.fvals_before[-1]
        f_oc, f_ic = _ripple(p(0.5), w.target), _ripple(p(-0.5), w.target)
        assert min(f_oc, f_ic) > f_w + MARGIN, (f_oc, f_ic, f_w)
        got = both_contractions(w.group, w.objective, rec)
        # liegeo's geodesic and scipy's expm/logm agree to rounding on 2×2 matrices
        assert got["f(x_oc)"] == pytest.approx(f_oc, abs=1e-9)
        assert got["f(x_ic)"] == pytest.approx(f_ic, abs=1e-9)


def test_the_so3_step_through_shrink_has_both_contractions_strictly_worse_by_scipy():
    w = step_through_so3()
    shrinks = [r for r in w.run().history if r.operation == "shrink"]
    assert shrinks
    for rec in shrinks:
        c = Rotation.from_matrix(rec.centroid)
        xi = (c.inv() * Rotation.from_matrix(rec.simplex_before[-1])).as_rotvec()
        f_oc, f_ic = (_ripple((c * Rotation.from_rotvec(-t * xi)).as_matrix(), w.target)
                      for t in (0.5, -0.5))
        assert min(f_oc, f_ic) > rec.fvals_before[-1] + MARGIN
        # and the centroid is the extrinsic mean of the n best vertices (scipy's mean)
        np.testing.assert_allclose(rec.centroid, Rotation.from_matrix(
            rec.simplex_before[:-1]).mean().as_matrix(), atol=1e-12)


def test_prediction_answer_states_the_move_the_rules_give():
    from liegeo.lessons.nelder_mead_lessons import prediction_answer
    result = step_through_so3().run()
    rec = next(r for r in result.history if r.operation == "contract_outside")
    text = prediction_answer(rec)
    fv = rec.fvals_before
    assert fv[-2] <= rec.trials[0].f < fv[-1], "the rule of the outside contraction"
    assert "answer: try the outside contraction x_oc. Why: " + rec.decision in text
    shrink = next(r for r in result.history if r.operation == "shrink")
    assert "answer: shrink. Why:" in prediction_answer(shrink, "final")
    assert f"then f({shrink.trials[1].name}) = {shrink.trials[1].f:.4g}" in \
        prediction_answer(shrink, "final")
    with pytest.raises(ValueError, match="stage must be"):
        prediction_answer(rec, "later")


def test_the_sl2_step_through_settles_in_a_local_minimum_not_at_the_target():
    """Notebook 03 says so: continued until the simplex collapses, the run ends with f > 0
    (the bowl's minimum f(A*) = 0), at a point the ripple holds."""
    w = step_through_sl2()
    done = nelder_mead(w.objective, w.start, w.group, steps=w.steps, maxiter=2000)
    assert done.converged and done.fun > 1.0
    assert done.fun == pytest.approx(w.run().fun, abs=0.01), "the 45-iteration run is near it"
    # a local minimum: f grows along every Lie-algebra direction from x (steps of 1e-3)
    for e in np.eye(3):
        for s in (1e-3, -1e-3):
            assert w.objective(w.group.exp_at(done.x, s * e)) > done.fun
