"""Bad input to the unvalidated (hot-path) geometry and to the algebra: a named error, never a
silent NaN or a bare numpy error."""

import numpy as np
import pytest

from liegeo import (
    SE2,
    SE3,
    SL2,
    SL3,
    SO2,
    SO3,
    NoRealLogError,
    NotInGroupError,
    Rn,
    Sim2,
    Sim3,
    injectivity_study,
)

GROUPS = [SO2(), SO3(), SE2(), SE3(), SL2(), SL3(), Rn(3), Sim2(), Sim3()]
IDS = [g.name for g in GROUPS]


def nonfinite(g, value):
    x = g.identity().copy()
    x.flat[0] = value
    return x


@pytest.mark.parametrize("g", GROUPS, ids=IDS)
@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_distance_and_geodesic_name_a_non_finite_element(g, value):
    e, bad = g.identity(), nonfinite(g, value)
    for call in (lambda: g.distance(e, bad), lambda: g.distance(bad, e),
                 lambda: g.geodesic(e, bad, 0.5), lambda: g.geodesic(bad, e, [0.0, -1.0])):
        with pytest.raises(NotInGroupError, match=rf"{g.name}: element has 1 non-finite entry"):
            call()


@pytest.mark.parametrize("g", GROUPS, ids=IDS)
def test_distance_and_geodesic_name_a_wrong_shape(g):
    wrong = np.zeros(tuple(s + 1 for s in g.shape))
    with pytest.raises(NotInGroupError, match=rf"{g.name}: element must have shape"):
        g.distance(g.identity(), wrong)
    with pytest.raises(NotInGroupError, match=rf"{g.name}: element must have shape"):
        g.geodesic(wrong, g.identity(), 0.5)


@pytest.mark.parametrize("g", GROUPS, ids=IDS)
def test_geodesic_with_a_non_finite_parameter(g):
    with pytest.raises(ValueError, match="curve parameter"):
        g.geodesic(g.identity(), g.identity(), np.nan)


def test_singular_matrix_in_sl_distance_is_named():
    with pytest.raises(NotInGroupError, match=r"SL3: not a group element: \|det − 1\| = 1"):
        SL3().distance(np.eye(3), np.zeros((3, 3)))
    with pytest.raises(NotInGroupError, match=r"SL2: not a group element: \|det − 1\| = 1"):
        SL2().geodesic(np.zeros((2, 2)), np.eye(2), 0.5)
    # A valid pair without a real logarithm still says so (not hidden by the diagnosis).
    with pytest.raises(NoRealLogError, match="no real logarithm"):
        SL2().distance(np.eye(2), np.diag([-2.0, -0.5]))


@pytest.mark.parametrize("g", [SO2(), SO3(), SE2(), SE3()], ids=lambda g: g.name)
def test_vee_refuses_a_matrix_outside_the_lie_algebra(g):
    v = np.linspace(0.3, 0.9, g.dim)
    np.testing.assert_allclose(g.vee(g.hat(v)), v, rtol=0, atol=0)
    k = g.shape[0] - (1 if isinstance(g, (SE2, SE3)) else 0)
    sym = g.hat(v)
    sym[0, 0] = 0.5                                     # a symmetric part of size 0.5
    with pytest.raises(ValueError, match=rf"{g.name}: not in the Lie algebra: ‖X \+ Xᵀ‖_F = 1"):
        g.vee(sym)
    if k < g.shape[0]:
        twist = g.hat(v)
        twist[-1, 0] = 0.25
        with pytest.raises(ValueError, match="last row of a twist must be zero"):
            g.vee(twist)
    # Rounding-level asymmetry (1e-15) is accepted, as SL(n).vee accepts rounding in the trace.
    near = g.hat(v)
    near[0, 0] = 1e-15
    g.vee(near)


@pytest.mark.parametrize("g", [SL2(), SL3()], ids=["SL2", "SL3"])
def test_sl_mean_names_bad_point_arrays(g):
    with pytest.raises(NotInGroupError, match=rf"{g.name}.mean needs points of shape \(N,"):
        g.mean(g.identity())
    with pytest.raises(NotInGroupError, match="with N >= 1"):
        g.mean(np.zeros((0,) + g.shape))


def test_random_refuses_a_nan_scale():
    with pytest.raises(ValueError, match="scale must be a number, None or inf"):
        SO3().random(0, scale=np.nan)


@pytest.mark.parametrize("kwargs, match", [
    (dict(n_lines=0), "n_lines must be a positive integer"),
    (dict(n_lines=2.5), "n_lines must be a positive integer"),
    (dict(n_points=1), "n_points must be an integer >= 2"),
    (dict(extent=np.nan), "extent must be a positive finite"),
    (dict(extent=-1.0), "extent must be a positive finite"),
    (dict(directions=[[0.0, 0.0, 0.0]]), "finite and non-zero"),
    (dict(directions=[[np.nan, 1.0, 0.0]]), "finite and non-zero"),
    (dict(directions=[1.0, 1.0]), r"shape \(k, 3\)"),
])
def test_injectivity_study_refuses_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        injectivity_study("SL2", **kwargs)


def test_public_names_and_exception_types():
    import liegeo

    for name in ("SO2", "SE2", "SO3", "SE3", "SL2", "SL3", "Rn", "NotInGroupError",
                 "NoRealLogError", "injectivity_study", "nelder_mead", "NelderMeadResult",
                 "IterationRecord", "Trial"):
        assert name in liegeo.__all__ and hasattr(liegeo, name)
    assert issubclass(NotInGroupError, ValueError) and issubclass(NoRealLogError, ValueError)
