"""The write-up's decisions on hand-made rows with known answers, and its template's integrity."""

import re
import string

import numpy as np
import pytest

from liegeo.reproduce import verdicts
from liegeo.reproduce.phrases import TEMPLATE, phrases, say


def _row(group, setting, image, k, method, nit, **extra):
    row = {"experiment": "table1", "group": group, "setting": setting, "method": method,
           "domain": "unbounded", "variant": "", "image": image, "trial": k, "sweep": "",
           "size": float("nan"), "nit": int(nit), "nfev": int(2 * nit), "seconds": 0.01 * nit,
           "error": 0.01, "converged": True, "success": True, "start_error": 5.0,
           "truth_angle_deg": 5.0, "final_diameter_mm": 0.004}
    return {**row, **extra}


def _cell(image, saving, n, first=0, group="SL2", setting="paper", seed=0):
    """n trials on one image where geometric needs ``saving`` % fewer iterations (± noise)."""
    rng = np.random.default_rng(seed)
    rows = []
    for k in range(first, first + n):
        local = rng.integers(90, 110)
        geo = round(local * (1 - saving / 100)) + int(rng.integers(-2, 3))
        rows += [_row(group, setting, image, k, "geometric", geo),
                 _row(group, setting, image, k, "local", local)]
    return rows


def test_images_that_agree_give_the_pooled_verdict():
    rows = _cell("a", 15, 17) + _cell("b", 15, 17, first=17, seed=1)
    v = verdicts.cell_verdict(rows, "SL2", "paper")
    assert v.key == "saves" and [im.sign for im in v.images] == [1, 1]
    # 15 % saved, ±2 iterations of noise: an interval of about ±0.6 points excludes 16.9
    assert v.paper == 16.9 and not v.paper_inside
    assert v.pooled.n_images == 2 and v.pooled.n == 34
    rows = _cell("a", 17, 17) + _cell("b", 17, 17, first=17, seed=1)
    assert verdicts.cell_verdict(rows, "SL2", "paper").paper_inside


def test_opposite_resolved_images_depend_on_the_image():
    rows = _cell("a", 15, 17) + _cell("b", -15, 17, first=17, seed=1)
    v = verdicts.cell_verdict(rows, "SL2", "paper")
    assert [im.sign for im in v.images] == [1, -1]
    assert v.key == "depends_on_image" and set(v.disagreeing) == {"a", "b"}


def test_non_overlapping_intervals_depend_on_the_image_even_of_one_sign():
    # 5 % and 30 % savings, both resolved, intervals far apart (noise ±2 iterations)
    rows = _cell("a", 5, 20) + _cell("b", 30, 20, first=20, seed=1)
    v = verdicts.cell_verdict(rows, "SL2", "paper")
    assert [im.sign for im in v.images] == [1, 1]
    assert v.key == "depends_on_image"


def test_no_difference_is_not_resolved_and_the_resolvable_saving_is_stated():
    rows = _cell("a", 0, 17) + _cell("b", 0, 17, first=17, seed=1)
    v = verdicts.cell_verdict(rows, "SL2", "paper")
    assert v.key == "not_resolved"
    # ±2 iterations of noise on ~100: a saving of a few points is resolvable
    assert 0 < v.resolvable < 5


def _why_rows(group, nits):
    """nits: {(method, variant): iterations}, the same on 12 trials (plus a small jitter)."""
    rows = []
    for k in range(12):
        for (method, variant), nit in nits.items():
            rows.append(_row(group, "paper", "a", k, method, nit + (k % 3), experiment="why",
                             variant=variant))
    return rows


def test_why_tells_the_simplex_from_the_steps():
    # the saving goes with the start simplex: from the geometric simplex both need 80,
    # from the chart's both need 100
    rows = _why_rows("SL3", {("geometric", "own-simplex"): 80, ("local", "own-simplex"): 100,
                             ("geometric", "swapped-simplex"): 100,
                             ("local", "swapped-simplex"): 80})
    assert verdicts.why_verdict(rows, "SL3").key == "simplex"
    # the saving goes with the steps: the geometric method needs 80 from either simplex
    rows = _why_rows("SL3", {("geometric", "own-simplex"): 80, ("local", "own-simplex"): 100,
                             ("geometric", "swapped-simplex"): 80,
                             ("local", "swapped-simplex"): 100})
    assert verdicts.why_verdict(rows, "SL3").key == "steps"
    rows = _why_rows("SL2", {("geometric", "own-simplex"): 100, ("local", "own-simplex"): 100,
                             ("geometric", "swapped-simplex"): 100,
                             ("local", "swapped-simplex"): 100})
    assert verdicts.why_verdict(rows, "SL2").key == "no_saving"


def _sweep(size, geo_ok, loc_ok, n=20, saving=0.0):
    rows = []
    for k in range(n):
        for method, ok in (("geometric", geo_ok), ("local", loc_ok)):
            nit = 100 - (saving if method == "geometric" else 0) + (k % 4)
            rows.append(_row("SE3", "paper", "a", k, method, nit, experiment="sweep",
                             sweep="rotation", size=size, success=ok))
    return rows


def test_sweep_compares_both_succeed_trials_and_a_double_failure_is_no_saving():
    rows = _sweep(5.0, True, True, saving=20) + _sweep(90.0, False, False, saving=20)
    cells = {c.size: c for c in verdicts.sweep_cells(rows)}
    assert cells[5.0].key == "saves" and cells[5.0].both == 20
    assert cells[90.0].key == "both_fail" and cells[90.0].paired is None
    # one cell tested: Holm changes nothing
    assert cells[5.0].p_holm == pytest.approx(cells[5.0].paired.wilcoxon_p)


def test_success_at_several_thresholds():
    rows = [{"error": e} for e in (0.05, 0.2, 0.7, 2.0)]
    rates = verdicts.success_at(rows)
    assert [rates[t][0] for t in (0.1, 0.5, 1.0)] == [0.25, 0.5, 0.75]


def test_every_phrase_is_used_and_every_placeholder_is_a_name():
    code = "".join(p.read_text() for p in TEMPLATE.parent.glob("*.py"))
    keys = {"no_saving", "simplex", "steps", "both", "not_explained"}
    dynamic = {"verdict": {"saves", "costs", "not_resolved", "depends_on_image"},
               "why": keys | {f"short_{k}" for k in keys}}
    for section, entries in phrases().items():
        for name, text in entries.items():
            used = f'"{section}.{name}"' in code or f"'{section}.{name}'" in code or \
                name in dynamic.get(section, ())
            assert used, f"{section}.{name} is never said"
            for _, field, _, _ in string.Formatter().parse(text):
                assert field is None or re.fullmatch(r"[a-z_0-9]+", field), (section, field)


def test_say_names_a_missing_phrase_or_number():
    with pytest.raises(KeyError, match="no phrase"):
        say("table1.nothing")
    with pytest.raises(KeyError, match="needs 'paper'"):
        say("verdict.paper_inside")
    assert say("verdict.paper_inside", paper=16.9) == "the paper's 16.9 % is inside the interval"


def test_identical_swapped_runs_mean_one_start_simplex():
    same = _why_rows("SE3", {("geometric", "own-simplex"): 90, ("local", "own-simplex"): 92,
                             ("geometric", "swapped-simplex"): 90,
                             ("local", "swapped-simplex"): 92})
    assert verdicts.same_start_simplex(same, "SE3")
    other = _why_rows("SL2", {("geometric", "own-simplex"): 90, ("local", "own-simplex"): 92,
                              ("geometric", "swapped-simplex"): 91,
                              ("local", "swapped-simplex"): 92})
    assert not verdicts.same_start_simplex(other, "SL2")


def test_the_sl2_sl3_contrast_explains_only_a_saving_that_was_resolved():
    from liegeo.reproduce.discussion import why_paragraph

    alike = {("geometric", "own-simplex"): 100, ("local", "own-simplex"): 100,
             ("geometric", "swapped-simplex"): 100, ("local", "swapped-simplex"): 100}
    saving = {("geometric", "own-simplex"): 80, ("local", "own-simplex"): 100,
              ("geometric", "swapped-simplex"): 100, ("local", "swapped-simplex"): 80}
    neither = why_paragraph(_why_rows("SL2", alike) + _why_rows("SL3", alike))
    assert "neither resolves a saving" in neither and "no mechanism to explain" in neither
    assert "costs the local search more" not in neither       # no saving, nothing to contrast
    both = why_paragraph(_why_rows("SL2", saving) + _why_rows("SL3", saving))
    assert "costs the local search more on one group" in both
    one = why_paragraph(_why_rows("SL2", alike) + _why_rows("SL3", saving))
    assert "a saving on one only" in one and "SL(3) follows the start simplex" in one


def test_the_time_paragraph_states_how_far_the_seconds_per_evaluation_differ():
    from liegeo.reproduce.discussion import cost_paragraph

    rows = _cell("a", 0.0, 20, group="SE3") + _cell("b", 0.0, 20, first=20, group="SE3")
    # the same iterations and evaluations, the geometric runs' seconds 15 % higher: noise
    rows = [{**r, "seconds": r["seconds"] * (1.15 if r["method"] == "geometric" else 1.0)}
            for r in rows]
    text = cost_paragraph(rows)
    # per evaluation 0.01·nit / (2·nit) s: 5 ms, the geometric runs' 5.75 ms
    assert "SE3 5.75 vs 5.00 ms" in text and "(up to 15 %)" in text
