"""Tables and verdicts of the write-up on hand-made rows with known answers (no registration)."""

import numpy as np

from liegeo.reproduce import report
from liegeo.reproduce.discussion import chart_distortion, iterations_paragraph
from liegeo.reproduce.summary import trials_of


def _rows(group, setting, geo, loc, seconds=(1.0, 1.0)):
    rows = []
    for k, (g, lc) in enumerate(zip(geo, loc, strict=True)):
        for method, nit, sec in (("geometric", g, seconds[0]), ("local", lc, seconds[1])):
            rows.append({"experiment": "table1", "group": group, "setting": setting,
                         "method": method, "domain": "unbounded", "trial": k, "sweep": "",
                         "size": float("nan"), "nit": int(nit), "nfev": int(2 * nit),
                         "seconds": sec * nit, "error": 0.01, "converged": True,
                         "success": True, "start_error": 5.0, "truth_angle_deg": 5.0})
    return rows


def test_table1_markdown_and_verdicts_on_known_savings():
    rng = np.random.default_rng(0)
    local = rng.integers(180, 220, 40)
    rows = (_rows("SE3", "paper", local, local)                          # no difference
            + _rows("SL2", "paper", local - 30, local)                   # geometric saves
            + _rows("SL3", "paper", local + 30, local))                  # geometric costs
    table = report.table1_markdown(rows)
    saved = 100 * 30 / local.mean()
    assert f"| SL2 | paper | 40 | iterations | {local.mean() - 30:.1f} | {local.mean():.1f} |" \
        in table
    assert f"{saved:.1f} [{saved:.1f}, {saved:.1f}]" in table or f"{saved:.1f} [" in table
    words = iterations_paragraph(rows)
    assert "fewer iterations in: SL2/paper" in words
    assert "more in: SL3/paper" in words
    assert "not resolved" not in words and "no difference resolved in: SE3/paper" in words
    assert trials_of(rows) == "SE3: 40, SL2: 40, SL3: 40 trials"


def test_chart_distortion_euler_is_isometric_iwasawa_is_not():
    # Euler z-y-x angles at the identity are the rotation vector's components, permuted:
    # the differential is orthogonal, all singular values 1 (translation: the identity).
    assert np.allclose(chart_distortion("SE3"), 1.0, atol=1e-6)
    # Iwasawa at 0: A ≈ I + θJ + aH + bE12 with J = [[0,−1],[1,0]], H = diag(1,−1),
    # E12 = (S − J)/2, S = [[0,1],[1,0]]; liegeo's sl(2) basis is (J, H, S), so the
    # coordinates are (θ − b/2, a, b/2): the differential below, derived by hand.
    hand = np.array([[1, 0, -0.5], [0, 1, 0], [0, 0, 0.5]])
    np.testing.assert_allclose(chart_distortion("SL2"),
                               np.linalg.svd(hand, compute_uv=False), atol=1e-6)


def test_chart_paragraph_follows_the_numbers_and_the_grammar():
    from liegeo.reproduce.discussion import chart_paragraph
    rng = np.random.default_rng(1)
    local = rng.integers(180, 220, 40)
    noisy = local - 3 + rng.integers(-60, 61, 40)         # a mean saving the tests cannot resolve
    rows = (_rows("SE3", "paper", local, local) + _rows("SL2", "paper", noisy, local)
            + _rows("SL3", "paper", local + 30, local))   # SL3: significantly more
    text = chart_paragraph(rows)
    sl2 = report.table1_stats(rows, "SL2", "paper")["nit"].percent_saved_mean
    assert sl2 > 0, "the hand-made SL2 rows save on average"
    assert (f"SL2 ({sl2:+.1f} % saved on average, not resolved by the intervals) and SL3 "
            "(significantly more iterations") in text
    assert "have the same kind of chart and no resolved saving" in text
    assert " has the same kind" not in text and "no saving." not in text
    one = chart_paragraph(_rows("SE3", "paper", local, local)
                          + _rows("SL3", "paper", local + 30, local))
    assert "SL3 (significantly more iterations" in one and "has the same kind of chart" in one


def test_chart_distortion_at_a_point_goes_singular_at_gimbal_lock():
    # Euler z-y-x at pitch θ: the rotation block has singular values 1 and √(1 ± sin θ)
    for pitch in (0.3, 1.2, 1.55):
        sv = chart_distortion("SE3", at=[0.4, pitch, -0.2, 1.0, 2.0, 3.0])
        np.testing.assert_allclose(sorted(sv), sorted([np.sqrt(1 - np.sin(pitch)), 1, 1, 1, 1,
                                                       np.sqrt(1 + np.sin(pitch))]), atol=1e-6)
