"""liegeo.lessons.exercises: a check cell prints the answer only after a prediction, and
judges the prediction against the computed value."""

import numpy as np
import pytest

from liegeo.lessons.exercises import NOT_YET, PREDICTION_RTOL, reveal, unanswered


def test_the_placeholder_hides_the_answer(capsys):
    assert reveal(..., 3.25, "the gap") is None
    assert capsys.readouterr().out.strip() == NOT_YET
    assert reveal({"a": 1.0, "b": ...}, {"a": 1.0, "b": 2.0}, "two") is None
    out = capsys.readouterr().out
    assert out.strip() == NOT_YET and "2.0" not in out
    assert unanswered([1, [2, ...]]) and not unanswered({"a": 1, "b": [2, 3]})


def test_a_prediction_is_judged_and_the_answer_shown(capsys):
    assert reveal(3.2, 3.25, "the gap") is True            # within 2 %
    assert "the gap: 3.25  (you: 3.2, right)" in capsys.readouterr().out
    assert reveal(3.25 * (1 + 3 * PREDICTION_RTOL), 3.25, "the gap") is False
    assert "not quite" in capsys.readouterr().out
    assert reveal(0.0, 1e-12, "a gap", atol=1e-9) is True     # "zero" predicted for rounding
    assert reveal([0, 0, -0.1], np.array([0.0, 0.0, -0.1]), "log R") is True
    assert reveal({"x": True, "y": False}, {"x": True, "y": True}, "invariant") is False
    out = capsys.readouterr().out
    assert "x: True  (you: True, right)" in out and "y: True  (you: False, not quite)" in out


def test_a_dict_prediction_must_answer_every_question():
    with pytest.raises(ValueError, match=r"predict one value for each of \['x', 'y'\]"):
        reveal({"x": True}, {"x": True, "y": True}, "invariant")


# ------------------------------------------------------------ implementation checks
# Correct implementations written here (not taken from the solutions) and wrong ones: each
# check must accept the first and reject the second.
def _coefficients(delta):
    if abs(delta) < 1e-8:
        return 1 + delta / 2, 1 + delta / 6
    r = np.sqrt(abs(delta))
    return (np.cosh(r), np.sinh(r) / r) if delta > 0 else (np.cos(r), np.sin(r) / r)


def test_check_exp_sl2(capsys):
    from liegeo.lessons.exercises import check_exp_sl2
    assert check_exp_sl2(_coefficients) is True
    assert check_exp_sl2(lambda d: (_coefficients(d)[0], 1.0)) is False      # c1 forgotten
    assert check_exp_sl2(lambda d: (_ for _ in ()).throw(NotImplementedError)) is None
    assert "Not done yet" in capsys.readouterr().out


def test_check_left_invariance():
    from scipy.linalg import logm

    from liegeo.lessons.exercises import check_left_invariance
    assert check_left_invariance(
        lambda A, B: np.linalg.norm(np.real(logm(np.linalg.inv(A) @ B)))) is True
    assert check_left_invariance(lambda A, B: np.linalg.norm(A - B)) is False   # chordal


def test_check_projections():
    from liegeo import SL3
    from liegeo.lessons.exercises import check_sl2_projection, check_sln_projection

    def quartic(A):
        U, (s1, s2), Vt = np.linalg.svd(A)
        d = [r.real for r in np.roots([1, -s1, 0, s2, -1]) if abs(r.imag) < 1e-9 and r.real > 0]
        d = min(d, key=lambda d: (s1 - d) ** 2 + (s2 - 1 / d) ** 2)
        return U @ np.diag([d, 1 / d]) @ Vt

    assert check_sl2_projection(quartic) is True
    assert check_sl2_projection(lambda A: A / np.sqrt(np.linalg.det(A))) is False  # (24)–(25)
    sl3 = SL3()
    # liegeo against itself passes; the normalisation, which is not the nearest, does not
    assert check_sln_projection(sl3.project, sl3) is True
    assert check_sln_projection(lambda A: A / np.cbrt(np.linalg.det(A)), sl3) is False


def test_check_extrinsic_mean_and_se2_reflection():
    from liegeo import SE2, nelder_mead
    from liegeo.lessons.exercises import check_extrinsic_mean, check_se2_reflection
    from liegeo.viz import first_record

    def mean(Rs):
        U, _, Vt = np.linalg.svd(np.mean(Rs, axis=0))
        return U @ np.diag([1, 1, np.linalg.det(U @ Vt)]) @ Vt

    assert check_extrinsic_mean(mean) is True
    assert check_extrinsic_mean(lambda Rs: Rs[0]) is False
    se2 = SE2()
    target = se2.exp_at(se2.identity(), [0.4, 3.0, -2.0])
    run = nelder_mead(lambda T: se2.distance(target, T) ** 2, se2.identity(), se2,
                      steps=[0.3, 2.0, 2.0], maxiter=5)
    record = first_record(run, "reflect")

    def reflect(c, w, straight_rotation=False):
        out = np.eye(3)
        out[:2, :2] = (2 * c[:2, :2] - w[:2, :2]) if straight_rotation else \
            c[:2, :2] @ w[:2, :2].T @ c[:2, :2]
        out[:2, 2] = 2 * c[:2, 2] - w[:2, 2]
        return out

    assert check_se2_reflection(reflect, record) is True
    # the vector-space formula on the rotation block leaves the group: not the recorded point
    assert check_se2_reflection(lambda c, w: reflect(c, w, True), record) is False
