"""liegeo.experiments: the geometric-vs-local comparisons of notebook 04 (paper §IV, Table I).

References: scipy's Nelder–Mead on the chart objective (the local method must be
exactly the classical algorithm), hand-computed medians, and an independent
displacement-error computation for registrations.
"""

import math

import numpy as np
import pytest
from scipy.optimize import minimize

from liegeo import SE2, SL2, SO3, Rn, data, nelder_mead
from liegeo.experiments import (
    Comparison,
    Outcome,
    compare_methods,
    compare_registrations,
    distance_problem,
    principal_domain,
)
from liegeo.registration import downsample


def _outcomes(method, nits, seconds):
    return [Outcome(k, method, n, 2 * n, s, 0.0, True, None)
            for k, (n, s) in enumerate(zip(nits, seconds, strict=True))]


def test_medians_and_savings_are_those_of_the_outcomes():
    cmp = Comparison("hand", _outcomes("geometric", [10, 20, 30], [1.0, 3.0, 2.0])
                     + _outcomes("local", [20, 40, 100], [4.0, 4.0, 1.0]))
    med = cmp.medians()
    assert med["geometric"]["nit"] == 20 and med["local"]["nit"] == 40
    assert cmp.saving("nit") == pytest.approx(50.0)       # (40 − 20) / 40, exact in binary
    assert cmp.saving("seconds") == pytest.approx(50.0)   # medians 2 s and 4 s
    assert med["local"]["success"] == 1.0
    assert "50.0 % of the iterations" in cmp.table()
    assert set(cmp.runs(1)) == {"geometric", "local"}
    with pytest.raises(ValueError, match="no trial 7"):
        cmp.runs(7)
    with pytest.raises(ValueError, match="method must be"):
        cmp.of("euler")


def test_on_rn_both_methods_are_the_classical_algorithm():
    """On Rn both methods must be scipy's Nelder–Mead itself, run from the same simplex
    (x0 and x0 + 0.2 e_k) for the same 60 iterations (scipy counts from 1: maxiter 61)."""
    cmp = compare_methods(Rn(3), distance_problem, n_trials=3, steps=0.2, xtol=0.0,
                          maxiter=60, collapse_tol=0.0)
    for k in range(3):
        problem = distance_problem(Rn(3), np.random.default_rng(k))
        sim = np.vstack([problem.x0, problem.x0 + 0.2 * np.eye(3)])
        ref = minimize(problem.f, problem.x0, method="Nelder-Mead",
                       options={"initial_simplex": sim, "maxiter": 61, "xatol": -1.0,
                                "fatol": -1.0})
        assert ref.nit == 61
        for method, run in cmp.runs(k).items():
            assert run.nfev == ref.nfev, method
            # same arithmetic form for every trial point: equal to the bit
            np.testing.assert_array_equal(run.simplex, ref.final_simplex[0], err_msg=method)
            np.testing.assert_array_equal(run.fvals, ref.final_simplex[1], err_msg=method)


def test_local_method_takes_scipys_steps_on_the_chart():
    cmp = compare_methods(SL2(), distance_problem, n_trials=2, steps=0.1, maxiter=40,
                          xtol=0.0)
    g = SL2()
    for k in range(2):
        problem = distance_problem(g, np.random.default_rng(k))
        local = cmp.runs(k)["local"]
        sim = np.stack([g.to_coords(v) for v in local.history[0].simplex_before])
        ref = minimize(lambda q, p=problem: p.f(g.from_coords(q)), sim[0], method="Nelder-Mead",
                       options={"initial_simplex": sim, "maxiter": 41, "xatol": 0.0,
                                "fatol": 0.0})
        assert local.nfev == ref.nfev
        # same arithmetic up to the chart round trip of the start vertices
        np.testing.assert_allclose(g.to_coords(local.x), ref.x, atol=1e-12)


def test_both_methods_reach_the_target_away_from_singularities():
    cmp = compare_methods(SO3(), distance_problem, n_trials=4, steps=0.1, success_tol=1e-4)
    for o in cmp.outcomes:
        target = distance_problem(SO3(), np.random.default_rng(o.trial)).target
        # independent check of the error: the rotation angle between answer and target
        angle = np.arccos(np.clip((np.trace(target.T @ o.result.x) - 1) / 2, -1, 1))
        assert o.success and angle < 1e-4
    assert cmp.medians()["geometric"]["success"] == 1.0


def test_principal_domain_recreates_the_angle_singularity():
    g = SL2()
    target = g.from_coords([-0.1, 0.1, -0.15])          # θ = −0.1 ≡ 2π − 0.1

    def f(x):
        return float(np.sum((x - target) ** 2))

    restricted = principal_domain(f, g, "iwasawa", 0)
    assert restricted(np.array([-1e-9, 0.1, -0.15])) == math.inf
    assert restricted(np.array([2 * math.pi - 0.1, 0.1, -0.15])) == pytest.approx(0.0, abs=1e-24)
    geo = nelder_mead(f, g.identity(), g, 0.1)
    wall = nelder_mead(restricted, np.zeros(3), Rn(3), 0.1)
    assert np.linalg.norm(geo.x - target) < 1e-5
    # the restricted chart cannot cross θ = 0 and stops on that wall, far from the target
    assert abs(wall.x[0]) < 1e-6 and np.linalg.norm(g.from_coords(wall.x) - target) > 0.05
    with pytest.raises(ValueError, match="no chart"):
        principal_domain(f, g, "euler-zyx", 0)
    with pytest.raises(ValueError, match="index"):
        principal_domain(f, g, "iwasawa", 3)


def test_registration_comparison_recovers_a_known_motion_in_mm():
    image = downsample(data.ct_head(), 4)
    truth = SE2().exp([0.1, 3.0, -2.0])              # 5.7°, (3, −2) mm
    cmp = compare_registrations(image, [truth], "SE2", threshold=-500.0, success_mm=0.5,
                                levels=(1,))
    assert cmp.error_unit == "mm"
    head = np.argwhere(image.array > -500.0)
    x = (head - (np.array(image.shape) - 1) / 2) * np.array(image.spacing)
    for o in cmp.outcomes:
        m = o.result.matrix
        err = np.linalg.norm(x @ (m[:2, :2] - truth[:2, :2]).T + (m[:2, 2] - truth[:2, 2]),
                             axis=1).mean()
        assert o.error == pytest.approx(err, rel=1e-9)
        # 0.5 mm is a seventh of the 3.4 mm voxel: a registration that is not wrong
        assert o.success and err < 0.5


def test_bad_arguments():
    with pytest.raises(ValueError, match="n_trials"):
        compare_methods(SL2(), distance_problem, n_trials=0)
    with pytest.raises(ValueError, match="lower < upper"):
        principal_domain(lambda x: 0.0, SL2(), "iwasawa", 0, 1.0, 1.0)


def _seam_case(theta_deg):
    from liegeo.cases import make_case

    img = downsample(data.ct_head(), 3)                       # 67×67: seconds, not minutes
    th = math.radians(theta_deg)
    truth = np.eye(3)
    truth[:2, :2] = [[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]]
    truth[:2, :2] = truth[:2, :2] @ np.diag([math.exp(0.04), math.exp(-0.04)])
    return make_case(img, truth)


def test_register_in_one_period_unbounded_is_registers_local_method():
    from liegeo import register
    from liegeo.experiments import register_in_one_period

    fixed, moving, _ = _seam_case(-6.0)
    a = register(fixed, moving, "SL2", method="local", levels=(1,), seed=3, progress=False)
    b = register_in_one_period(fixed, moving, "SL2", lower=-math.inf, upper=math.inf, seed=3)
    # the same objective, start, steps and tolerance: the same steps, to the bit
    assert (a.nit, a.nfev) == (b.nit, b.nfev)
    np.testing.assert_array_equal(a.mi, b.mi)
    # register assembles its final matrix as S·M·S⁻¹ (S scales translations by the search's
    # length unit), which rounds the linear block by up to an ulp of its entries (≤ 1.1e-16
    # here); the steps themselves are identical to the bit (nit, nfev and the MI above)
    np.testing.assert_allclose(a.matrix, b.matrix, rtol=0, atol=4.5e-16)


def test_one_period_chart_cannot_cross_the_seam():
    from liegeo.experiments import register_in_one_period

    fixed, moving, truth = _seam_case(-6.0)                  # θ = −6° ≡ 354°
    res = register_in_one_period(fixed, moving, "SL2", seed=3)
    # every vertex ever visited has θ ∈ [0, 2π) (independently: QR of the 2×2 part)
    for rec in res.result.history:
        for q in rec.simplex:
            assert 0.0 <= q[0] < 2 * math.pi
    k, r = np.linalg.qr(res.matrix[:2, :2])
    k = k * np.sign(np.diag(r))
    theta = math.atan2(k[1, 0], k[0, 0])
    # it stops on the θ = 0 side of the wall, not at the true −6°
    assert theta > -1e-9 and abs(theta - math.radians(-6.0)) > math.radians(5)


def test_register_in_one_period_refuses_groups_with_translations():
    from liegeo.experiments import register_in_one_period

    fixed, moving, _ = _seam_case(3.0)
    with pytest.raises(ValueError, match="linear group"):
        register_in_one_period(fixed, moving, "SE2")
