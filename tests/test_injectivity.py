"""The injectivity study (paper Fig. 1): errors, failure accounting, the figure."""

import matplotlib.image
import numpy as np
import pytest

from liegeo import injectivity_study


def test_sl2_paper_study_is_at_machine_precision():
    r = injectivity_study("SL2")                                  # 2000 lines, t ∈ [−1.5, 1.5]
    assert r.errors.shape == (2000, 61) and r.t[30] == 0.0
    assert r.n_failures == 0 and not r.algebra_failed.any()
    # entries of A reach e^1.5·(1 + 1.5): 1e-13 is ~50 ulps of them.
    assert np.max(r.max_error) < 1e-13
    assert np.max(r.algebra_max_error) < 1e-13
    assert np.max(r.mean_error) < 1e-14
    np.testing.assert_allclose(np.linalg.norm(r.directions, axis=1), 1.0, rtol=1e-15)


def test_sl2_paper_diagonal_line():
    r = injectivity_study("SL2", directions=[[1.0, 1.0, 1.0]], extent=1.5, n_points=301)
    np.testing.assert_array_equal(r.t[[0, -1]], [-1.5, 1.5])     # (−1.5,−1.5,−1.5) … (1.5,…)
    assert r.n_failures == 0 and np.max(r.max_error) < 1e-13     # as above


def iwasawa_sl2(q):
    th, a, b = q
    R = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    return R @ np.diag([np.exp(a), np.exp(-a)]) @ np.array([[1.0, b], [0.0, 1.0]])


def test_sl2_failures_are_counted_where_trace_is_at_most_minus_two():
    r = injectivity_study("SL2", n_lines=300, extent=4.0, n_points=41, seed=3)
    expected = np.array([[np.trace(iwasawa_sl2(t * u)) <= -2 for t in r.t]
                         for u in r.directions])
    assert expected.sum() > 100                                   # the study reaches them
    np.testing.assert_array_equal(r.failed, expected)
    assert r.n_failures == expected.sum()
    assert np.all(np.isnan(r.errors[r.failed])) and not np.any(np.isnan(r.errors[~r.failed]))
    for q in r.failure_coords[:20]:
        assert np.trace(iwasawa_sl2(q)) <= -2


def test_sl3_study_small():
    r = injectivity_study("SL3", n_lines=60, n_points=15, seed=1)
    assert r.errors.shape == (60, 15)
    assert r.n_failures == 0
    assert np.max(r.max_error) < 1e-12                            # ISS log: ~100 ulps of e^2.6
    assert np.max(r.algebra_max_error) < 1e-12


def test_sl3_failures_match_negative_real_eigenvalues():
    r = injectivity_study("SL3", n_lines=40, n_points=9, extent=4.0, seed=2)
    from liegeo import SL3
    A = SL3().from_coords(r.t[None, :, None] * r.directions[:, None, :])
    lam = np.linalg.eigvals(A)
    expected = np.any((lam.imag == 0) & (lam.real < 0), axis=-1)
    assert expected.any()
    np.testing.assert_array_equal(r.failed, expected)


def test_plot_renders_a_readable_figure(png_dir):
    r = injectivity_study("SL2", n_lines=300, extent=3.0, n_points=61)
    assert r.n_failures > 0                                       # so the markers are drawn
    path = r.save_figure(png_dir / "injectivity_sl2.png")
    img = matplotlib.image.imread(path)
    assert img.shape[0] > 300 and img.shape[1] > 500
    assert img[..., :3].std() > 0.05                              # not a blank canvas
    ax = r.plot()
    assert "line parameter" in ax.get_xlabel() and ax.get_title().startswith("SL2")
    assert len(ax.get_legend().get_texts()) == 6
    r3 = injectivity_study("SL3", n_lines=50, n_points=31)
    r3.save_figure(png_dir / "injectivity_sl3.png")


def test_bad_group():
    with pytest.raises(ValueError, match="needs SL2"):
        injectivity_study("SO3")


def test_the_study_detects_a_wrong_logarithm():
    """The study must report a defect where there is one, so that its tiny numbers above
    mean something (which matrices it builds is checked by the failure test above)."""
    from liegeo import SL2

    class SkewedLog(SL2):
        """log off by the stretch 1e-6·diag(1, −1): exp(log A) is then off by ~1e-6·|A|."""

        def _log_matrix(self, A):
            X, ok = super()._log_matrix(A)
            return X + 1e-6 * np.diag([1.0, -1.0]), ok

    r = injectivity_study(SkewedLog(), n_lines=20, n_points=11, seed=4)
    nonzero = r.t != 0
    # ‖exp(X + E) − exp(X)‖ ≈ ‖A E‖ ≥ 1e-6·σ_min(A) ≥ 1e-6·e^-2.6 for these A.
    assert np.all(r.mean_error[nonzero] > 5e-8) and np.all(r.max_error < 1e-4)


def test_plot_names_the_direction_length_of_the_papers_diagonal_line():
    # The paper's line from (−1.5,−1.5,−1.5) to (1.5,1.5,1.5) has u = (1, 1, 1), |u| = √3.
    diagonal = injectivity_study("SL2", directions=[[1.0, 1.0, 1.0]], extent=1.5, n_points=5)
    assert "|u| = 1.73" in diagonal.plot().get_xlabel()
    random = injectivity_study("SL2", n_lines=3, n_points=5)
    assert "|u| = 1)" in random.plot().get_xlabel()
