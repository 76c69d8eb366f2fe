"""liegeo.lessons.nelder_mead_lessons (notebook 03): the stored shrink examples are real
decisions, checked by hand (numpy on R², scipy's Rotation on SO(3)); the boundary crossing is
one (scipy's Slerp); PredictStep's final stage asks for the operation and hides the reason.
"""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from liegeo import SL2, SO3, Rn, nelder_mead
from liegeo.lessons.nelder_mead_lessons import (
    SHRINK_SIMPLICES,
    both_contractions,
    double_well,
    first_boundary_crossing,
    shrink_start,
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
    so3 = SO3()
    target, start = so3.exp([-1.9, -0.2, 0.9]), so3.exp([2.5, 0.5, -0.8])

    def f(R):
        return np.floor(10 * so3.distance(target, R) ** 2) / 10

    result = nelder_mead(f, start, so3, steps=0.4, maxiter=45)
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
