"""Notebook 02 (geodesics, means, projections): objectives first, thin cells, its figures, and
the numbers it prints checked against independent computations (scipy, the quartic (21)).

The executed copy comes from tests/notebook_runner.py (one run per session).
"""

import re

import numpy as np
import pytest
from notebook_runner import PNG, cell, count, course_outputs, executed, text
from scipy.linalg import logm
from scipy.spatial.transform import Rotation

NAME = "02_geodesics_means_projections.ipynb"


def _cell(marker: str):
    return cell(executed(NAME), marker)


def _stdout(marker: str) -> str:
    return text(_cell(marker))


def _after(text: str, label: str) -> float:
    """The first number printed after ``label``."""
    m = re.search(re.escape(label) + r"\s*([-+]?\d+\.?\d*(?:e[-+]?\d+)?)", text)
    assert m, f"{label!r} not printed"
    return float(m.group(1))


def _iwasawa(th, a, b):
    """Rot(θ) diag(eᵃ, e⁻ᵃ) [[1, b], [0, 1]], built by hand."""
    K = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    return K @ np.diag([np.exp(a), np.exp(-a)]) @ np.array([[1.0, b], [0.0, 1.0]])


@pytest.mark.slow
def test_notebook_02_teaches_with_thin_cells_and_figures():
    course_outputs(executed(NAME))
    for marker in ("pl = so3_ball(", "ax.loglog(spreads, gap", "for ax, group, B in",
                   'projection="3d"'):
        assert count(_cell(marker), PNG) == 1, marker
    assert "ShootingError:" in _stdout('kind="riemannian")\nexcept ShootingError')
    assert "NoRealLogError:" in _stdout('kind="riemannian")\nexcept ShootingError')
    assert "ValueError:" in _stdout('method="normalize")\nexcept ValueError')


@pytest.mark.slow
def test_notebook_02_so3_distance_and_constant_speed():
    text = _stdout("Slerp([0.0, 1.0]")
    u = np.array([0.8, 0.6, 0.0])
    R1 = Rotation.from_rotvec(1.6 * u + [0, 0, 0.6])
    R2 = Rotation.from_rotvec(-2.3 * u - [0, 0, 0.4])
    d = np.sqrt(2) * (R1.inv() * R2).magnitude()
    # printed with repr precision
    assert _after(text, "d(R1, R2) =") == pytest.approx(d, abs=1e-12)
    steps = [float(x) for x in text.split("steps, d(γ(t_k), γ(t_k+1)):")[1].split("[")[1]
             .split("]")[0].split()]
    # 8 equal steps, printed to 8 decimals
    assert np.allclose(steps, d / 8, rtol=0, atol=1e-8)
    assert _after(text, "max |liegeo − scipy Slerp| =") < 1e-12   # rounding of 3×3 products


@pytest.mark.slow
def test_notebook_02_extrinsic_mean_is_scipy_and_close_to_karcher():
    text = _stdout("ax.loglog(spreads, gap")
    # the same projection computed two ways (SVD, quaternion eigenvector): rounding only
    assert _after(text, "over all spreads:") < 1e-12
    costs = _stdout("def chordal(R)")
    ext = [float(x) for x in re.findall(r"= (\d+\.\d+)", costs.splitlines()[0])]
    kar = [float(x) for x in re.findall(r"= (\d+\.\d+)", costs.splitlines()[1])]
    assert ext[0] < kar[0] and kar[1] < ext[1], "each mean minimises its own cost"


@pytest.mark.slow
def test_notebook_02_proposition_1_matches_the_quartic():
    text = _stdout('"SLSQP"')
    A = _iwasawa(0.3, 0.6, 0.8) @ np.diag([2.5, 1.0])
    s1, s2 = np.linalg.svd(A, compute_uv=False)
    # det A > 0: X = U diag(d, 1/d) Vᵀ with d a positive real root of (21)
    roots = np.roots([1.0, -s1, 0.0, s2, -1.0])
    d = roots[(abs(roots.imag) < 1e-12) & (roots.real > 0)].real
    best = min((s1 - x) ** 2 + (s2 - 1 / x) ** 2 for x in d)
    optimal = _after(text, "optimal  : ‖A − X‖² =")
    assert optimal == pytest.approx(best, abs=1e-9)          # printed to 10 decimals
    assert _after(text, "SLSQP    : ‖A − X‖² =") >= optimal - 1e-9
    assert _after(text, "normalize: ‖A − X‖² =") > 10 * optimal


@pytest.mark.slow
def test_notebook_02_sl2_lengths():
    text = _stdout('"Riemannian (shooting)": sl2.geodesic')
    A2 = _iwasawa(1.0, 0.8, 0.5)
    sub = _after(text, "sl2.distance (subgroup length):")
    riem = _after(text, "sl2.riemannian_distance:")
    # the subgroup curve exp(tX) has constant speed ‖X‖_F, X = logm(A2) (scipy)
    assert sub == pytest.approx(np.linalg.norm(logm(A2).real), abs=1e-10)
    assert riem < sub - 0.1, "the Riemannian geodesic is clearly shorter here"
    measured = [float(x) for x in re.findall(r"measured length (\d+\.\d+)", text)]
    # polylines of 101 samples: exact for the subgroup curve, O(h²) short for the other
    assert measured[0] == pytest.approx(sub, abs=1e-4)
    assert measured[1] == pytest.approx(riem, abs=1e-3)


def test_notebook_02_geodesic_crosses_a_half_turn_between_the_marked_points():
    """The text: the geodesic from R1 to R2 passes through a half turn, t = 0.3 before it
    and t = 0.85 after it. Checked with scipy's Slerp on the notebook's R1, R2."""
    from scipy.spatial.transform import Slerp

    u = np.array([0.8, 0.6, 0.0])
    ends = Rotation.from_rotvec([1.6 * u + [0, 0, 0.6], -2.3 * u - [0, 0, 0.4]])
    t = np.linspace(0.0, 1.0, 2001)
    angle = Slerp([0.0, 1.0], ends)(t).magnitude()
    top = t[np.argmax(angle)]
    # 2000 steps along a curve that turns by 2.27 rad (d/√2): samples 1.1e-3 rad apart
    assert angle.max() == pytest.approx(np.pi, abs=1.2e-3)
    assert 0.3 < top < 0.85


@pytest.mark.slow
def test_notebook_02_near_det_1_the_two_projections_have_different_constants():
    """‖A − X‖²/ε² at det A = 1 + ε: measured by the notebook, against first-order theory
    (normalisation ‖B‖²/n², nearest point 1/‖B⁻¹‖²) and a brute-force minimiser (SLSQP)."""
    from scipy.optimize import minimize

    from liegeo import SL2, SL3
    out = _stdout("def constants(group, B")
    B2, B3 = SL2().from_coords([0.3, 0.6, 0.8]), SL3().from_coords(
        [0.2, -0.1, 0.4, 0.3, -0.2, 0.5, 0.0, 0.3])
    eps = 1e-3
    for label, B in (("SL(2), B plotted", B2), ("SL(3), B plotted", B3)):
        line = next(ln for ln in out.splitlines() if ln.startswith(label))
        cheap, opt = _after(line, "normalisation"), _after(line, "Proposition 1")
        n = len(B)
        assert cheap == pytest.approx(np.sum(B ** 2) / n ** 2, rel=2e-3)   # O(ε) terms, ε=1e-4
        A = B * np.r_[1 + eps, np.ones(n - 1)]
        cons = {"type": "eq", "fun": lambda x, n=n: np.linalg.det(x.reshape(n, n)) - 1.0}
        brute = minimize(lambda x, A=A: np.sum((x - A.ravel()) ** 2), B.ravel(), method="SLSQP",
                         constraints=[cons], options={"ftol": 1e-16, "maxiter": 500})
        # the brute-force nearest point at ε = 1e-3: the constant to O(ε) and solver precision
        assert opt == pytest.approx(brute.fun / eps ** 2, rel=2e-2)
        assert cheap > 1.5 * opt, "the normalisation is further away for this B"
    line = next(ln for ln in out.splitlines() if ln.startswith("SL(2), B a rotation"))
    # B orthogonal: ‖B‖‖B⁻¹‖ = n, the two constants agree (both 1/2 for n = 2)
    assert _after(line, "normalisation") == pytest.approx(0.5, abs=2e-3)
    assert _after(line, "Proposition 1") == pytest.approx(0.5, abs=2e-3)
