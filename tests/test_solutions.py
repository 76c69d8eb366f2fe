"""The worked solutions (notebooks/solutions/NN_solutions.ipynb): one for every course notebook
that sets exercises, each runs top to bottom with thin cells and nothing on stderr, and the
numbers each prints are checked here against independent computations (numpy, scipy's expm,
logm and Rotation, the Nelder–Mead rules written out again).

Executed by tests/notebook_runner.py (one run per session, ``LIEGEO_FAST=1``).
"""

import csv
import pathlib
import re

import nbformat
import numpy as np
import pytest
from notebook_runner import (
    NOTEBOOK_DIR,
    PNG,
    SOLUTION_DIR,
    cell,
    checked_outputs,
    count,
    executed,
    text,
)
from scipy.linalg import expm, logm
from scipy.spatial.transform import Rotation

#: Course notebooks whose exercises are solved here.
SOLVED = {"01": "01_groups_and_exponentials", "01b": "01b_special_linear_and_charts",
          "02": "02_geodesics_means_projections", "03": "03_nelder_mead_step_by_step",
          "04": "04_geometric_vs_local", "05": "05_registration", "06": "06_registration_errors"}


def _run(nn: str) -> nbformat.NotebookNode:
    return executed(f"solutions/{nn}_solutions.ipynb")


def _out(nn: str, marker: str) -> str:
    return text(cell(_run(nn), marker))


def _after(s: str, label: str) -> float:
    m = re.search(re.escape(label) + r"\s*([-+]?\d+\.?\d*(?:e[-+]?\d+)?)", s)
    assert m, f"{label!r} not printed in:\n{s}"
    return float(m.group(1))


def _floats(s: str) -> list[float]:
    return [float(x) for x in re.findall(r"[-+]?\d+\.\d*(?:e[-+]?\d+)?", s)]


def test_every_notebook_with_exercises_has_a_solution_notebook_that_links_back():
    for path in sorted(NOTEBOOK_DIR.glob("[0-9][0-9]*_*.ipynb")):
        nb = nbformat.read(path, as_version=4)
        sets_exercises = any("Exercise" in c.source for c in nb.cells if c.cell_type == "markdown")
        nn = path.name.split("_")[0]
        if not sets_exercises:
            continue
        solution = SOLUTION_DIR / f"{nn}_solutions.ipynb"
        assert solution.exists(), f"{path.name} sets exercises but {solution.name} is missing"
        first = nbformat.read(solution, as_version=4).cells[0].source
        assert f"(../{path.name})" in first, f"{solution.name} does not link to {path.name}"


@pytest.mark.slow
@pytest.mark.parametrize("nn", sorted(SOLVED))
def test_solution_notebook_runs_cleanly(nn):
    nb = _run(nn)
    checked_outputs(nb)


# ------------------------------------------------------------------------------ 01b
CANDIDATES = {"rotation by 1 rad": [[np.cos(1), -np.sin(1)], [np.sin(1), np.cos(1)]],
              "diag(2, 0.5)": [[2, 0], [0, 0.5]], "reflection diag(1, −1)": [[1, 0], [0, -1]],
              "−I": [[-1, 0], [0, -1]], "[[1, 1], [1, 1]]": [[1, 1], [1, 1]],
              "[[2, 1], [1, 1]]": [[2, 1], [1, 1]], "shear [[1, 0.3], [0, 1]]": [[1, 0.3], [0, 1]]}


def _line(s: str, start: str) -> str:
    return next(ln for ln in s.splitlines() if ln.startswith(start + " "))


@pytest.mark.slow
def test_01b_membership_and_real_logs():
    out = _out("01b", "verdict = \"in SL(2)\"")
    for name, m in CANDIDATES.items():
        line = _line(out, name)
        det = np.linalg.det(m)
        assert _after(line, "det =") == pytest.approx(det, abs=5e-5)      # 4 decimals
        assert line.endswith("not in SL(2)") != (abs(det - 1) <= 1e-8), line
    out = _out("01b", "sl2.try_log(np.stack(")
    for name, m in CANDIDATES.items():
        m = np.array(m, float)
        if abs(np.linalg.det(m) - 1) > 1e-8:
            continue
        line = _line(out, name)
        # independent: −I = expm(π J), J the rotation generator; otherwise scipy's logm real
        real = (np.allclose(m, -np.eye(2)) and np.allclose(expm(np.pi * np.array(
            [[0.0, -1.0], [1.0, 0.0]])), m)) or np.abs(np.imag(logm(m))).max() < 1e-12
        assert ("real log: True" in line) == real, line
        assert _after(line, "tr =") == pytest.approx(np.trace(m), abs=5e-5)
    assert "−diag(2, 0.5): tr = −2.5, real log: False" in out


# ------------------------------------------------------------------------------ 01
@pytest.mark.slow
def test_01_screw_and_line_agree_only_along_the_axis():
    out = _out("01", "translation across the axis")

    def twist(v):
        X = np.zeros((4, 4))
        w = np.array(v[:3])
        X[:3, :3] = [[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]]
        X[:3, 3] = v[3:]
        return X

    for name, v in (("translation along the axis", [0, 0, np.pi / 2, 0, 0, 10.0]),
                    ("no rotation", [0, 0, 0, 40.0, 0, 10.0]),
                    ("translation across the axis", [0, 0, np.pi / 2, 40.0, 0, 10.0])):
        straight = np.eye(4)
        straight[:3, :3] = Rotation.from_rotvec(v[:3]).as_matrix()
        straight[:3, 3] = v[3:]
        gap = np.linalg.norm(expm(twist(v)) - straight)
        printed = _after(_line(out, name), "=")
        # printed to 4 significant digits; expm and liegeo's closed form differ by rounding
        assert printed == pytest.approx(gap, rel=1e-3, abs=1e-12), name


@pytest.mark.slow
def test_01_log_of_a_turn_by_2pi_minus_0_1():
    out = _out("01", "2 * np.pi - 0.1")
    w = _floats(out.split("log R =")[1].split("angle")[0])
    np.testing.assert_allclose(w, Rotation.from_rotvec([0, 0, 2 * np.pi - 0.1]).as_rotvec(),
                               atol=5e-9)                    # numpy's 8 printed decimals
    assert _after(out, "angle =") == pytest.approx(0.1, abs=1e-12)
    assert "same matrix as 0.1 rad about −z: True" in out


# ------------------------------------------------------------------------------ 02
def _dist_sl2(A, B):
    """‖logm(A⁻¹B)‖_F with scipy (the length of the subgroup curve)."""
    return np.linalg.norm(np.real(logm(np.linalg.solve(A, B))))


def _iwasawa(th, a, b):
    K = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    return K @ np.diag([np.exp(a), np.exp(-a)]) @ np.array([[1.0, b], [0.0, 1.0]])


@pytest.mark.slow
def test_02_normal_generators_and_invariances():
    out = _out("02", "A2_sym = sl2.exp(")
    norm = np.sqrt(2 * (0.8**2 + 0.3**2))
    assert _after(out, "subgroup  :") == pytest.approx(norm, abs=1e-12)
    # shooting converges to the same curve; its length to the solver's tolerance
    assert _after(out, "Riemannian:") == pytest.approx(norm, abs=1e-8)
    out = _out("02", "d(A1 G, A2 G) =")
    A1, A2, G = np.eye(2), _iwasawa(1.0, 0.8, 0.5), _iwasawa(0.2, 0.7, -0.4)
    K = _iwasawa(0.9, 0.0, 0.0)
    assert _after(out, "d(A1, A2)     =") == pytest.approx(_dist_sl2(A1, A2), abs=1e-10)
    assert _after(out, "d(G A1, G A2) =") == pytest.approx(_dist_sl2(A1, A2), abs=1e-10)
    right = _after(out, "d(A1 G, A2 G) =")
    assert right == pytest.approx(_dist_sl2(A1 @ G, A2 @ G), abs=1e-10)
    assert abs(right - _dist_sl2(A1, A2)) > 0.05, "the text: not right-invariant"
    assert _after(out, "d(A1 K, A2 K) =") == pytest.approx(_dist_sl2(A1 @ K, A2 @ K), abs=1e-10)
    assert _dist_sl2(A1 @ K, A2 @ K) == pytest.approx(_dist_sl2(A1, A2), abs=1e-10)


@pytest.mark.slow
def test_02_uniform_cloud_means_are_far_apart():
    out = _out("02", "catch_warnings")
    assert _after(out, "‖M‖_F of the arithmetic mean:") < np.sqrt(3) / 2
    assert _after(out, "d(extrinsic, Karcher) =") > 0.1     # not the spread³-small gap
    # the Karcher mean satisfies its own condition (the iteration's tolerance)
    assert _after(out, "at the Karcher mean =") < 1e-6


@pytest.mark.slow
def test_02_normalisation_gives_back_b_but_is_not_the_nearest():
    out = _out("02", "normalize(cB) − B")
    assert _after(out, "‖normalize(cB) − B‖ =") < 1e-12
    to_b, to_opt = _after(out, "‖A − B‖²       ="), _after(out, "‖A − optimal‖² =")
    assert to_opt < to_b - 1e-3, "Proposition 1 finds a nearer element"
    assert _after(out, "det(optimal) =") == pytest.approx(1.0, abs=1e-12)


# ------------------------------------------------------------------------------ 03
def _rule(fv, fr, second):
    """The Nelder–Mead decision (MATH.md §3), written out again: (next move, operation)."""
    f1, fn, fw = fv[0], fv[-2], fv[-1]
    if fr < f1:
        return "expand", "expand" if second < fr else "reflect"
    if fr < fn:
        return "reflect", "reflect"
    if fr < fw:
        return "contract_outside", "contract_outside" if second <= fr else "shrink"
    return "contract_inside", "contract_inside" if second < fw else "shrink"


@pytest.mark.slow
def test_03_every_answer_follows_from_the_printed_numbers():
    nb = _run("03")
    out = text([c for c in nb.cells if c.cell_type == "code" and "explain(" in c.source
                and "def explain" not in c.source])
    blocks = re.split(r"\n(?=\S)", out.strip())
    assert len(blocks) == 6, out
    operations = set()
    for block in blocks:
        fv = _floats(block.split("f(x_1..x_w) =")[1].split("]")[0])
        fr = _after(block, "f(x_r) =")
        second = _after(block, ": f =") if "then tried" in block else None
        move, op = _rule(fv, fr, second)
        assert f"move after the reflection: {move};" in block, block
        assert f"the iteration did: {op}" in block, block
        operations.add(op)
    assert "shrink" in operations


# ------------------------------------------------------------------------------ 04
def _csv(path: pathlib.Path) -> list[dict]:
    """A reproduction CSV read with the csv module (not liegeo's reader); numbers as floats."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        for key in ("trial", "nit", "nfev", "seconds", "error", "start_error", "size",
                    "truth_angle_deg", "final_diameter_mm"):
            r[key] = float(r[key]) if r.get(key) not in (None, "") else np.nan
    return rows


def _folder_04() -> pathlib.Path:
    m = re.search(r"results in (\S+)", _out("04", "RunOptions("))
    assert m, "the solution prints where its CSVs are"
    return pathlib.Path(m.group(1))


def _diff(rows, key, **equal):
    """Paired geometric − local of ``key`` by trial, from plain dict rows."""
    chosen = [r for r in rows if all(str(r[k]) == str(v) for k, v in equal.items())]
    by = {m: {r["trial"]: r[key] for r in chosen if r["method"] == m}
          for m in ("geometric", "local")}
    trials = sorted(set(by["geometric"]) & set(by["local"]))
    return np.array([by["geometric"][t] - by["local"][t] for t in trials])


@pytest.mark.slow
def test_04_the_one_period_chart_ends_on_the_wall_across_the_seam():
    out = _out("04", "sing = select(experiments.singularities(")
    rows = [r for r in _csv(_folder_04() / "singularities.csv")
            if r["group"] == "SL2" and r["variant"] == "wall"]        # the start θ = 0
    lines = re.findall(r"trial (\d+): true θ = ([-+]\d+\.\d+)° \((across the seam|inside \[0, 2π\))"
                       r"\); error \(mm\): one-period (\d+\.\d+), unbounded (\d+\.\d+), geometric "
                       r"(\d+\.\d+), start (\d+\.\d+)", out)
    assert len(lines) == len({r["trial"] for r in rows}) >= 2, out
    across = 0
    for k, theta, side, one, free, geo, start in lines:
        mine = {(r["method"], r["domain"]): r for r in rows if r["trial"] == float(k)}
        ref = mine["local", "one-period"]
        assert float(theta) == pytest.approx(ref["truth_angle_deg"], abs=5e-3)   # 2 decimals
        for printed, key in ((one, ("local", "one-period")), (free, ("local", "unbounded")),
                             (geo, ("geometric", "unbounded"))):
            assert float(printed) == pytest.approx(mine[key]["error"], abs=5e-4)  # 3 decimals
        assert float(start) == pytest.approx(ref["start_error"], abs=5e-4)
        assert (side == "across the seam") == (ref["truth_angle_deg"] < 0)
        if ref["truth_angle_deg"] < 0:
            across += 1
            # the wall: the restricted search does not undo the rotation the others undo
            assert float(one) > max(float(free), float(geo)) and float(one) > 0.5
    assert across, "seed 0 draws a truth across the seam; without one this proves nothing"


@pytest.mark.slow
def test_04_more_trials_paired_differences_recomputed_from_the_csv():
    out = _out("04", "sign changed: ")
    few_n = int(_after(_out("04", "RunOptions("), "trials per group:"))
    rows = _csv(_folder_04() / "more" / "table1.csv")
    lines = re.findall(r"^(\w+) (paper|ours): (\d+) trials Δnit = ([-+]\d+\.\d+); (\d+) trials "
                       r"Δnit = ([-+]\d+\.\d+), 95 % CI \[([-+]\d+\.\d+), ([-+]\d+\.\d+)\] "
                       r"\((below 0|above 0|contains 0)\); sign changed: (True|False)$", out, re.M)
    assert len(lines) == 2 * len({r["group"] for r in rows}) >= 2, out
    for group, setting, n_few, few, n_all, mean, lo, hi, verdict, changed in lines:
        d = _diff(rows, "nit", group=group, setting=setting)
        d_few = _diff([r for r in rows if r["trial"] < few_n], "nit", group=group,
                      setting=setting)
        assert (int(n_few), int(n_all)) == (len(d_few), len(d)) and len(d) > len(d_few)
        assert float(mean) == pytest.approx(d.mean(), abs=5e-3)            # 2 decimals
        assert float(few) == pytest.approx(d_few.mean(), abs=5e-3)
        # a percentile-bootstrap interval of a mean lies within the range of the differences
        assert d.min() - 5e-3 <= float(lo) <= float(hi) <= d.max() + 5e-3
        expected = "below 0" if float(hi) < 0 else "above 0" if float(lo) > 0 else "contains 0"
        assert verdict == expected
        assert (changed == "True") == (np.sign(d_few.mean()) != np.sign(d.mean()))


@pytest.mark.slow
def test_04_pairs_per_image_and_the_smallest_p_they_allow():
    out = _out("04", "a per-image verdict possible")
    rows = _csv(_folder_04() / "more" / "table1.csv")
    lines = re.findall(r"^(\w+) (\w+), (section 2|this run): (\d+) pairs per setting, smallest "
                       r"two-sided Wilcoxon p = (\d\.\d+), a per-image verdict possible: "
                       r"(True|False)$", out, re.M)
    assert len(lines) == 2 * len({(r["group"], r["image"]) for r in rows}) >= 6, out
    few_n = int(_after(_out("04", "RunOptions("), "trials per group:"))
    for group, image, label, n, p, possible in lines:
        mine = rows
        if label == "section 2":         # section 2 runs max(trials, 2 per image) trials
            n_images = len({r["image"] for r in rows if r["group"] == group})
            mine = [r for r in rows if r["trial"] < max(few_n, 2 * n_images)]
        d = _diff(mine, "nit", group=group, setting="paper", image=image)
        assert int(n) == len(d) >= 2
        # all n differences of one sign: the exact two-sided tail 2/2ⁿ (4 decimals printed)
        assert float(p) == pytest.approx(2 / 2 ** int(n), abs=5e-5)
        assert (possible == "True") == (2 / 2 ** int(n) < 0.05)


@pytest.mark.slow
def test_04_both_methods_stop_below_one_tolerance():
    from liegeo.registration.options import XTOL_MM
    from liegeo.reproduce.trials import FAST_XTOL_MM, LONG_XTOL_MM
    out = _out("04", "runs converged, all of them below")
    rows = _csv(_folder_04() / "more" / "table1.csv")
    lines = re.findall(r"^(\w+) (paper|ours|long): median final diameter geometric (\S+) mm, "
                       r"local (\S+) mm, ratio (\d+\.\d+); tolerance (\S+) mm; (\d+)/(\d+) runs "
                       r"converged, all of them below it: (True|False)$", out, re.M)
    assert len(lines) == 3 * len({r["group"] for r in rows}) >= 3, out
    fast = _after(_out("04", "RunOptions("), "trials per group:") == 2     # the fast-mode run
    for group, setting, geo, loc, ratio, tol, k, n, below in lines:
        mine = [r for r in rows if r["group"] == group and r["setting"] == setting]
        med = {m: np.median([r["final_diameter_mm"] for r in mine if r["method"] == m])
               for m in ("geometric", "local")}
        assert float(geo) == pytest.approx(med["geometric"], rel=5e-3)   # 3 significant digits
        assert float(loc) == pytest.approx(med["local"], rel=5e-3)
        assert float(ratio) == pytest.approx(med["geometric"] / med["local"], abs=5e-3)
        expected = LONG_XTOL_MM if setting == "long" else FAST_XTOL_MM if fast else XTOL_MM
        assert float(tol) == pytest.approx(expected, rel=1e-6)
        done = [r for r in mine if r["converged"] == "True"]
        assert (int(k), int(n)) == (len(done), len(mine))
        truth = all(r["final_diameter_mm"] < expected for r in done)
        assert (below == "True") == truth and truth, "a converged run stopped above its tolerance"


@pytest.mark.slow
def test_04_sweep_savings_recomputed_from_the_csv():
    from scipy.stats import wilcoxon
    c = cell(_run("04"), "swept = experiments.sweep(OPTS)")
    assert count(c, PNG) == 1
    rows = _csv(_folder_04() / "sweep.csv")
    lines = re.findall(r"^(SE3|SL2) (rotation|stretch) (\d+\.?\d*): (\d+) trials, iterations saved "
                       r"([-+]\d+\.\d+), 95 % CI \[([-+]\d+\.\d+), ([-+]\d+\.\d+)\], Wilcoxon p = "
                       r"(\d\.\d+), resolved: (True|False)$", text(c), re.M)
    assert len(lines) == len({(r["group"], r["sweep"], r["size"]) for r in rows}) >= 3
    for group, kind, size, n, saved, lo, hi, p, resolved in lines:
        chosen = [r for r in rows if r["group"] == group and r["sweep"] == kind
                  and r["size"] == pytest.approx(float(size))]
        saved_by_trial = -_diff(chosen, "nit")                        # local − geometric
        assert int(n) == len(saved_by_trial)
        assert float(saved) == pytest.approx(saved_by_trial.mean(), abs=5e-3)
        assert saved_by_trial.min() - 5e-3 <= float(lo) <= float(hi) <= saved_by_trial.max() + 5e-3
        if np.any(saved_by_trial != 0):
            # scipy's two-sided signed-rank test on the same differences (3 decimals printed)
            assert float(p) == pytest.approx(wilcoxon(saved_by_trial).pvalue, abs=5e-4)
        assert (resolved == "True") == ((float(lo) > 0 or float(hi) < 0) and float(p) < 0.05)
        if int(n) < 6:
            assert resolved == "False", "fewer than 6 pairs cannot reach p < 0.05"
    table = re.findall(r"^(\d) pairs: smallest two-sided Wilcoxon p = (\d\.\d+)$",
                       _out("04", "from scipy.stats import wilcoxon"), re.M)
    assert [int(n) for n, _ in table] == list(range(2, 9))
    for n, p in table:
        assert float(p) == pytest.approx(2 / 2 ** int(n), abs=5e-6)    # exact tail, 5 decimals


@pytest.mark.slow
def test_04_seconds_per_evaluation_recomputed_from_the_csv():
    out = _out("04", "evaluations per iteration")
    rows = _csv(_folder_04() / "more" / "table1.csv")
    lines = re.findall(r"^(\w+) (geometric|local)\s*: median (\d+\.\d) iterations, (\d+\.\d+) "
                       r"evaluations per iteration, (\d+\.\d+) ms per evaluation$", out, re.M)
    assert len(lines) == 2 * len({r["group"] for r in rows}) >= 2, out
    for group, method, nit, per_it, ms in lines:
        mine = [r for r in rows if r["group"] == group and r["method"] == method]
        assert float(nit) == pytest.approx(np.median([r["nit"] for r in mine]), abs=0.05)
        assert float(per_it) == pytest.approx(
            np.median([r["nfev"] / r["nit"] for r in mine]), abs=5e-3)
        assert float(ms) == pytest.approx(
            1e3 * np.median([r["seconds"] / r["nfev"] for r in mine]), abs=5e-4)


# ------------------------------------------------------------------------------ 05
@pytest.mark.slow
def test_05_bins_trade_smoothness_for_a_sharp_peak():
    out = _out("05", "for bins in (8, 32, 128)")
    rows = {int(m.group(1)): tuple(float(m.group(k)) for k in (2, 3, 4, 5))
            for m in re.finditer(r"(\d+) bins: peak at s = ([-+]\d\.\d+) rad, MI = (\d\.\d+)"
                                 r" nats, sharpness (\d\.\d+), noise on the slope (\d\.\d+)", out)}
    assert sorted(rows) == [8, 32, 128]
    for bins, (peak, mi, _, _) in rows.items():
        assert peak == 0.0, "the peak is at the truth"
        assert mi <= np.log(bins) + 1e-4, "MI ≤ H ≤ log(bins)"
    assert rows[128][1] > rows[8][1], "more bins, higher peak"
    assert rows[128][2] > rows[8][2], "more bins, sharper peak"
    assert rows[128][3] > rows[8][3], "more bins, noisier slope"


@pytest.mark.slow
def test_05_a_40_degree_truth_is_not_found_from_the_identity():
    out = _out("05", "far_truth = true_transform_2d(40.0")
    assert _after(out, "error mean") > 10.0, "the head's size, not a fraction of a voxel"
    peaks = _floats(out.split("local maxima of MI along θ (rad):")[1].split("highest")[0])
    assert any(abs(p) < 0.06 for p in peaks), "a local maximum at the identity"
    assert _after(out, "highest:") == pytest.approx(np.radians(40.0), abs=0.1)  # 0.05 grid
    # register's default start (identity or moments, the better) does find it: half a voxel
    assert _after(out.split("default start")[1], "error mean") < 0.5 * 0.862


@pytest.mark.slow
def test_05_fewer_samples_larger_error_and_inverted_contrast_registers():
    out = _out("05", "for sampling in (256, 2**15)")
    few = _after(out.split("sampling=256:")[1], "error mean")
    many = _after(out.split("sampling=32768:")[1], "error mean")
    assert few > many
    out = _out("05", "intensity_map=lambda a: 255 - a")
    assert _after(out, "error mean") < 0.2          # a fifth of a 1 mm voxel, as T1/PD
    at_truth = _after(out, "mean squared difference at the truth:")
    ssd = {f"{s}{a}": _after(out, f"mean squared difference at the truth {s} {a} rad:")
           for s in "−+" for a in ("0.1", "0.5")}
    # what the solution's text says of these numbers
    assert ssd["−0.1"] > at_truth > ssd["+0.1"], "−0.1 raises the SSD, +0.1 lowers it"
    assert max(ssd["−0.5"], ssd["+0.5"]) < at_truth, "half a radian away: lower on both sides"
    assert count(cell(_run("05"), "intensity_map=lambda a: 255 - a"), PNG) == 1
