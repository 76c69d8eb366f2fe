"""The "verdicts and why" of the write-up: decisions from :mod:`~liegeo.reproduce.verdicts`,
words from ``phrases.toml`` (:func:`~liegeo.reproduce.phrases.say`); no sentence is built here
beyond joining lists.
"""

from __future__ import annotations

import math

import numpy as np

from liegeo.reproduce import stats, verdicts
from liegeo.reproduce.phrases import say
from liegeo.reproduce.results import pair_by_trial, select


def _list(items: list[str]) -> str:
    return ", ".join(items) if items else say("table1.none")


def _p(p: float) -> str:
    return "–" if math.isnan(p) else (f"{p:.2g}" if p >= 1e-4 else "<1e-4")


def _ci(p, fmt: str = "+.1f") -> str:
    lo, hi = p.ci_percent_saved
    return f"{p.percent_saved_mean:{fmt}} % [{lo:{fmt}}, {hi:{fmt}}]"


def chart_distortion(group: str, eps: float = 1e-6, at=None) -> np.ndarray:
    """Singular values of the chart's differential, in the group's exponential coordinates.

    ``d(log(x₀⁻¹ · from_coords(q)))/dq`` at ``q₀`` by central differences, with
    ``x₀ = from_coords(q₀)``: all 1, the chart is the geometric method's coordinates to
    first order; spread, it distorts a simplex built there; a value near 0, the chart is
    near a singularity (gimbal lock).

    Parameters
    ----------
    group : str
        A group name (``"SE3"``, ``"SL2"``, …).
    eps : float
        Central-difference step, in the chart's units.
    at : array_like, optional
        The chart point ``q₀`` (default: the identity's coordinates).
    """
    from liegeo.groups import by_name

    g = by_name(group)
    q0 = g.to_coords(g.identity()) if at is None else np.asarray(at, dtype=float)
    x0_inv = g.inverse(g.from_coords(q0))

    def f(q):
        return np.asarray(g.log(g.compose(x0_inv, g.from_coords(q))), dtype=float).ravel()

    d = np.array([(f(q0 + eps * e) - f(q0 - eps * e)) / (2 * eps) for e in np.eye(g.dim)]).T
    return np.linalg.svd(d, compute_uv=False)


#: A chart counts as distorted at the identity when its singular values spread beyond this.
DISTORTED = 1.01


def _and(items: list[str]) -> str:
    """``a``, ``a and b``, ``a, b and c``."""
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def _saving_words(paired) -> str:
    """What the iteration rows of one cell say: resolved more, or a mean saving not resolved."""
    mean = paired.percent_saved_mean
    if verdicts.sign_paired(paired) < 0:
        return say("chart.more", mean=mean)
    return say("chart.unresolved" if mean > 0 else "chart.no_saving", mean=mean)


def chart_paragraph(rows: list[dict]) -> str:
    """What the chart's distortion at the identity does and does not explain (paper setting,
    every image's trials together)."""
    from liegeo.reproduce import report

    sign, distorted = {}, {}
    for group in verdicts.PAPER_TABLE1:
        st = report.table1_stats(rows, group, "paper")
        if st:
            sign[group] = verdicts.sign_paired(st["nit"])
            sv = chart_distortion(group)
            distorted[group] = sv.max() / sv.min() > DISTORTED
    if not sign:
        return ""
    words = "; ".join(f"{g} {sv.min():.3f}–{sv.max():.3f}" for g, sv in
                      ((g, chart_distortion(g)) for g in verdicts.PAPER_TABLE1))
    text = say("chart.intro", words=words, saves=_list([g for g in sign if sign[g] > 0]))
    no_gain = [g for g in sign if distorted[g] and sign[g] <= 0]
    if no_gain:
        cells = [f"{g} ({_saving_words(report.table1_stats(rows, g, 'paper')['nit'])})"
                 for g in no_gain]
        text += say("chart.no_gain_one" if len(cells) == 1 else "chart.no_gain_many",
                    groups=_and(cells))
    flat_costs = [g for g in sign if sign[g] < 0 and not distorted[g]]
    if flat_costs:
        text += say("chart.flat_costs", groups=_list(flat_costs))
    return text


def verdict_words(v: verdicts.CellVerdict) -> str:
    """A cell's verdict, in the template's words."""
    return say(f"verdict.{v.key}")


def cell_bullet(v: verdicts.CellVerdict) -> str:
    """One Table I cell: pooled, per image, the paper's number, the resolvable saving."""
    lo, hi = v.pooled.ci_percent_saved
    per = "; ".join(say("table1.per_image", image=im.image, saved=im.paired.percent_saved_mean,
                        lo=im.paired.ci_percent_saved[0], hi=im.paired.ci_percent_saved[1],
                        verdict=say(f"verdict.{verdicts.SIGN_KEY[im.sign]}"))
                    for im in v.images)
    paper_words = say("verdict.paper_inside" if v.paper_inside else "verdict.paper_outside",
                      paper=v.paper)
    return say("table1.cell", group=v.group, setting=v.setting, n_images=v.pooled.n_images,
               n=v.pooled.n, saved=v.pooled.percent_saved_mean, lo=lo, hi=hi,
               verdict=verdict_words(v), paper_words=paper_words, per_image=per,
               resolvable=v.resolvable, paper=v.paper)


def iterations_paragraph(rows: list[dict]) -> str:
    """Where the pooled iteration saving is resolved, reversed, not resolved, image-dependent."""
    keys: dict[str, list[str]] = {"saves": [], "costs": [], "not_resolved": [],
                                  "depends_on_image": []}
    for v in verdicts.table1_verdicts(rows):
        keys[v.key].append(f"{v.group}/{v.setting} ({v.pooled.percent_saved_mean:+.1f} %)")
    text = say("table1.overview", saves=_list(keys["saves"]), costs=_list(keys["costs"]),
               not_resolved=_list(keys["not_resolved"]), depends=_list(keys["depends_on_image"]),
               rules=say("rules.resolved"))
    if keys["depends_on_image"]:
        text += " " + say("table1.depends_detail", cells=_list(keys["depends_on_image"]))
    return text


def diameter_paragraph(rows: list[dict]) -> str:
    """The one stopping rule at work: median final diameters of the two methods."""
    words = []
    for group in verdicts.PAPER_TABLE1:
        for setting in verdicts.SETTING_ORDER:
            if select(rows, group=group, setting=setting):
                ratio = verdicts.diameter_ratio(rows, group, setting)
                words.append(f"{group}/{setting} {ratio:.2f}")
    return say("table1.diameter", ratios=_list(words)) if words else ""


def power_paragraph(rows: list[dict]) -> str:
    """The smallest pooled saving resolvable at 80 % power, beside the paper's saving."""
    words = [f"{v.group}/{v.setting} {v.resolvable:.1f} (paper {v.paper})"
             for v in verdicts.table1_verdicts(rows)]
    return say("power.paragraph", words=_list(words)) if words else ""


def cost_paragraph(rows: list[dict]) -> str:
    """Time saved (pooled) and the seconds per evaluation of each method, paper setting."""
    words, per_eval, spread = [], [], 0.0
    for group in verdicts.PAPER_TABLE1:
        v = verdicts.cell_verdict(rows, group, "paper", "seconds")
        if v is None:
            continue
        lo, hi = v.pooled.ci_percent_saved
        words.append(f"{group} {v.pooled.percent_saved_mean:+.1f} % [{lo:+.1f}, {hi:+.1f}] "
                     f"(paper {v.paper:+.1f} %)")
        part = select(rows, group=group, setting="paper")
        per = {m: float(np.median([r["seconds"] / r["nfev"] for r in select(part, method=m)]))
               for m in ("geometric", "local")}
        per_eval.append(f"{group} {1e3 * per['geometric']:.2f} vs {1e3 * per['local']:.2f} ms")
        spread = max(spread, 100 * abs(per["geometric"] / per["local"] - 1))
    if not words:
        return ""
    return say("time.paragraph", words="; ".join(words), per_eval="; ".join(per_eval),
               spread=spread)


def settings_paragraph(rows: list[dict]) -> str:
    """Does the pooled iteration verdict change between the settings?"""
    from liegeo.reproduce.trials import DEFAULT_IMAGES, LONG_XTOL_MM

    same, changed = [], []
    for group in verdicts.PAPER_TABLE1:
        keys = {v.key for v in verdicts.table1_verdicts(select(rows, group=group))}
        if keys:
            (same if len(keys) == 1 else changed).append(group)
    text = say("settings.same", same=_list(same), changed=_list(changed))
    image = DEFAULT_IMAGES[2][0]
    long = select(rows, group="SL2", setting="long", image=image)
    if long:
        nit = {m: float(np.median([r["nit"] for r in select(long, method=m)]))
               for m in ("geometric", "local")}
        text += "\n\n" + say("settings.long", long_xtol=LONG_XTOL_MM, image=image,
                             nit_local=nit["local"], nit_geo=nit["geometric"])
    return text


def search_paragraph(rows: list[dict]) -> str:
    """The long setting's tolerance search (``long_search.csv``): median iterations per
    tolerance and how many runs converged."""
    if not rows:
        return ""
    words = []
    for xtol in sorted({r["xtol_mm"] for r in rows}, reverse=True):
        part = [r for r in rows if r["xtol_mm"] == xtol]
        words.append(f"{xtol:g} mm {np.median([r['nit'] for r in part]):.0f} "
                     f"({sum(r['converged'] for r in part)}/{len(part)})")
    from liegeo.reproduce.trials import DEFAULT_IMAGES

    n = len({r["trial"] for r in rows})
    return say("settings.search", image=DEFAULT_IMAGES[2][0], n=n, words="; ".join(words))


def why_paragraph(rows: list[dict]) -> str:
    """The why experiment: per group, which the saving follows."""
    found = {g: verdicts.why_verdict(rows, g) for g in verdicts.PAPER_TABLE1}
    found = {g: v for g, v in found.items() if v is not None}
    if not found:
        return ""
    lines = [say("why.intro", n=min(v.own.n for v in found.values()))]
    for group, v in found.items():
        lines.append(say("why.row", group=group, own=_ci(v.own), steps_geo=_ci(v.steps[0]),
                         steps_chart=_ci(v.steps[1]), simplex_geo=_ci(v.simplex[0]),
                         simplex_loc=_ci(v.simplex[1]), verdict=say(f"why.{v.key}")))
        if verdicts.same_start_simplex(rows, group):
            lines.append(say("why.same_simplex", group=group))
    if "SL2" in found and "SL3" in found:
        sv = {g: chart_distortion(g) for g in ("SL2", "SL3")}
        saves = {g: found[g].key != "no_saving" for g in ("SL2", "SL3")}
        phrase = ("why.contrast" if saves["SL2"] != saves["SL3"] else
                  "why.contrast_alike" if saves["SL2"] else "why.contrast_neither")
        lines.append(say(phrase,
                         sl2_sv=f"{sv['SL2'].min():.3f}–{sv['SL2'].max():.3f}",
                         sl3_sv=f"{sv['SL3'].min():.3f}–{sv['SL3'].max():.3f}",
                         sl2=say(f"why.short_{found['SL2'].key}"),
                         sl3=say(f"why.short_{found['SL3'].key}"),
                         sl2_saved=found["SL2"].own.percent_saved_mean,
                         sl3_saved=found["SL3"].own.percent_saved_mean))
    return "\n".join(lines)


def _rate(rows: list[dict]) -> float:
    return 100 * float(np.mean([r["success"] for r in rows])) if rows else math.nan


def seam_paragraph(rows: list[dict]) -> str:
    """Fig. 3: the wall (fails by construction) and the paper's reading (near the seam)."""
    from liegeo.reproduce.draws import NEAR_SEAM_START_DEG

    seam = select(rows, group="SL2")
    variants = {"geo": ("geometric", "unbounded"), "unb": ("local", "unbounded"),
                "one": ("local", "one-period")}
    parts = []
    wall = [r for r in select(seam, variant="wall") if r["truth_angle_deg"] < 0]
    if wall:
        rates = {k: _rate(select(wall, method=m, domain=d)) for k, (m, d) in variants.items()}
        parts.append(say("seam.wall", n=len(select(wall, method="geometric")), **rates))
    near = select(seam, variant="near-seam")
    if near:
        runs = {k: select(near, method=m, domain=d) for k, (m, d) in variants.items()}
        rates = {k: _rate(v) for k, v in runs.items()}
        ok = set.intersection(*({r["trial"] for r in v if r["success"]} for v in runs.values()))
        nit = {k: [r for r in v if r["trial"] in ok] for k, v in runs.items()}
        g, one = pair_by_trial(nit["geo"], nit["one"], "nit")
        _, unb = pair_by_trial(nit["geo"], nit["unb"], "nit")
        if len(g):
            parts.append(say("seam.reading", start=f"{NEAR_SEAM_START_DEG[0]:g}–"
                             f"{NEAR_SEAM_START_DEG[1]:g}°", n=len(runs["geo"]), both=len(g),
                             nit_geo=g.mean(), nit_one=one.mean(), nit_unb=unb.mean(),
                             more_one=100 * (one.mean() - g.mean()) / g.mean(),
                             more_unb=100 * (unb.mean() - g.mean()) / g.mean(),
                             p_one=_p(stats.wilcoxon_p(g, one)), **rates))
    if parts:
        parts.append(say("seam.covering"))
    return "\n\n".join(parts)


def _rates_at(rows: list[dict]) -> str:
    return " / ".join(f"{100 * p:.0f} %" for p, _ in verdicts.success_at(rows).values())


def _quartiles(rows: list[dict]) -> str:
    q = np.percentile([r["error"] for r in rows], [25, 50, 75])
    return " / ".join(f"{x:.3g}" for x in q)


def gimbal_paragraph(rows: list[dict], table1_rows: list[dict] | None = None) -> str:
    """Gimbal lock: success at several error thresholds and the error quartiles of both
    (``table1_rows``: accepted for the callers that pass Table I's rows; not needed)."""
    gimbal = select(rows, group="SE3")
    if not gimbal:
        return ""
    geo, loc = select(gimbal, method="geometric"), select(gimbal, method="local")
    ok = {r["trial"] for r in geo if r["success"]} & {r["trial"] for r in loc if r["success"]}
    g, lc = pair_by_trial([r for r in geo if r["trial"] in ok],
                          [r for r in loc if r["trial"] in ok], "nit")
    return say("gimbal.paragraph", n=len(geo), geo=_rates_at(geo), loc=_rates_at(loc),
               geo_q=_quartiles(geo), loc_q=_quartiles(loc), both=len(g),
               nit_geo=g.mean() if len(g) else math.nan,
               nit_loc=lc.mean() if len(lc) else math.nan)


def sweep_paragraph(rows: list[dict]) -> str:
    """The sweep's resolved cells (both-succeed trials, Holm-corrected)."""
    cells = verdicts.sweep_cells(rows)
    if not cells:
        return ""
    by = {k: [say("sweep.cell", group=c.group, kind=c.kind, size=c.size,
                  saved=c.paired.percent_saved_mean) if c.paired else
              say("sweep.cell_plain", group=c.group, kind=c.kind, size=c.size)
              for c in cells if c.key == k]
          for k in ("saves", "costs", "both_fail", "too_few")}
    return say("sweep.paragraph", n=max(c.n for c in cells),
               cells=sum(c.paired is not None for c in cells), saves=_list(by["saves"]),
               costs=_list(by["costs"]), both_fail=_list(by["both_fail"]),
               too_few=_list(by["too_few"]), min_both=verdicts.MIN_BOTH)


def discussion(done: dict[str, list[dict]]) -> str:
    """All paragraphs that the finished experiments support."""
    parts = []
    if "table1" in done:
        rows = done["table1"]
        parts += [iterations_paragraph(rows) + chart_paragraph(rows), diameter_paragraph(rows),
                  power_paragraph(rows),
                  cost_paragraph(rows), settings_paragraph(rows)]
    if "long_search" in done:
        parts.append(search_paragraph(done["long_search"]))
    if "why" in done:
        parts.append(why_paragraph(done["why"]))
    if "singularities" in done:
        parts += [seam_paragraph(done["singularities"]), gimbal_paragraph(done["singularities"])]
    if "sweep" in done:
        parts.append(sweep_paragraph(done["sweep"]))
    parts.append(say("doc.not_said"))
    return "\n\n".join(p for p in parts if p)
