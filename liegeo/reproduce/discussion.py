"""The "verdicts and why" of the write-up, computed from the rows (no number typed by hand).

Each paragraph states what the intervals say and then the mechanism that the
rows themselves support (cost per evaluation, success at the seam, the
settings); where a cause is only a hypothesis it says so.
"""

from __future__ import annotations

import numpy as np

from liegeo.reproduce import report
from liegeo.reproduce.results import pair_by_trial, select

#: A geometric evaluation (with its share of the step) counts as dearer above this ratio.
COST_MARGIN = 1.05

#: A difference counts as resolved when its 95 % interval excludes 0 *and* the Wilcoxon
#: signed-rank test agrees at this level (the two can disagree on few trials).
ALPHA = 0.05


def _sign(paired) -> int:
    """+1 / −1 when the percent saved is resolved above / below 0, else 0."""
    lo, hi = paired.ci_percent_saved
    if paired.wilcoxon_p >= ALPHA:
        return 0
    return 1 if lo > 0 else (-1 if hi < 0 else 0)


def _list(items: list[str]) -> str:
    return ", ".join(items) if items else "none"


def _and(items: list[str]) -> str:
    """``a``, ``a and b``, ``a, b and c``."""
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def _saving_words(paired) -> str:
    """What the iteration rows of one cell say: resolved more, or a mean saving not resolved."""
    mean = paired.percent_saved_mean
    if _sign(paired) < 0:
        return f"significantly more iterations, {mean:+.1f} % saved on average"
    if mean > 0:
        return f"{mean:+.1f} % saved on average, not resolved by the intervals"
    return f"{mean:+.1f} % saved on average: no saving"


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


def _distortion_words() -> str:
    words = []
    for group in report.PAPER_TABLE1:
        sv = chart_distortion(group)
        words.append(f"{group} {sv.min():.3f}–{sv.max():.3f}")
    return "; ".join(words)


def iterations_paragraph(rows: list[dict]) -> str:
    """Where the iteration saving of Table I is resolved, reversed or not resolved."""
    groups = {1: [], -1: [], 0: []}
    for group in report.PAPER_TABLE1:
        for setting in ("paper", "ours"):
            st = report.table1_stats(rows, group, setting)
            if st:
                s = st["nit"]
                groups[_sign(s)].append(
                    f"{group}/{setting} ({s.percent_saved_mean:+.1f} %)")
    return ("**Iterations away from singularities (Table I).** The geometric method needs "
            f"significantly fewer iterations in: {_list(groups[1])}; significantly more in: "
            f"{_list(groups[-1])}; no difference resolved in: {_list(groups[0])}. "
            "(Resolved: the 95 % bootstrap interval of the percent saved excludes 0 and the "
            "Wilcoxon p-value is below 0.05; the paper: 8.6 / 16.9 / 14.1 %.)"
            + chart_paragraph(rows))


#: A chart counts as distorted at the identity when its singular values spread beyond this.
DISTORTED = 1.01


def chart_paragraph(rows: list[dict]) -> str:
    """What the chart's distortion at the identity does and does not explain (paper setting)."""
    sign, distorted = {}, {}
    for group in report.PAPER_TABLE1:
        st = report.table1_stats(rows, group, "paper")
        if st:
            sign[group] = _sign(st["nit"])
            sv = chart_distortion(group)
            distorted[group] = sv.max() / sv.min() > DISTORTED
    saves = [g for g in sign if sign[g] > 0]
    flat_costs = [g for g in sign if sign[g] < 0 and not distorted[g]]
    distorted_no_gain = [g for g in sign if distorted[g] and sign[g] <= 0]
    text = (" The singular values of each chart's differential at the identity, in the "
            "group's exponential coordinates, are " + _distortion_words() + ": Euler angles "
            "agree with the group's coordinates to first order, the Iwasawa charts shear and "
            "stretch the start simplex from the first step. In the paper setting the "
            f"geometric method saves iterations in: {_list(saves)}.")
    if distorted_no_gain:
        words = [f"{g} ({_saving_words(report.table1_stats(rows, g, 'paper')['nit'])})"
                 for g in distorted_no_gain]
        verb = "has" if len(words) == 1 else "have"
        text += (f" The distortion alone does not predict that: {_and(words)} {verb} the same "
                 "kind of chart and no resolved saving.")
    if flat_costs:
        text += (f" Where the chart is isometric at the identity ({_list(flat_costs)}) the "
                 "geometric method needed *more* iterations: its extrinsic-mean centroid and "
                 "geodesic trial points differ from the chart's straight lines only at second "
                 "order, yet over a hundred iterations such differences change the count; these "
                 "runs show the size of the effect, not its cause.")
    return text


def cost_paragraph(rows: list[dict]) -> str:
    """Time follows evaluations × cost per evaluation: measured per method and group."""
    parts, time_words, ratios = [], [], {}
    for group, paper in report.PAPER_TABLE1.items():
        part = select(rows, group=group, setting="paper")
        if not part:
            continue
        per = {m: float(np.median([r["seconds"] / r["nfev"] for r in select(part, method=m)]))
               for m in ("geometric", "local")}
        parts.append(f"{group} {1e3 * per['geometric']:.2f} vs {1e3 * per['local']:.2f} ms")
        ratios[group] = per["geometric"] / per["local"]
        st = report.table1_stats(rows, group, "paper")["seconds"]
        time_words.append(f"{group} {report.saved_with_ci(st, '+.1f')} "
                          f"(paper {paper['seconds']:+.1f} %)")
    if not parts:
        return ""
    return ("**Time.** Time saved, paper setting: " + "; ".join(time_words) + ". Seconds per "
            "MI evaluation, including the simplex step that produced it (median over runs, "
            "geometric vs local): " + "; ".join(parts) + ". " + _cost_reading(ratios))


def _cost_reading(ratios: dict[str, float]) -> str:
    dear = [g for g, r in ratios.items() if r > COST_MARGIN]
    head = ("A geometric step adds exp/log, the extrinsic mean and a projection to every "
            "trial point. ")
    if dear:
        return (head + f"Here that overhead shows in {_list(dear)} (more than "
                f"{100 * (COST_MARGIN - 1):.0f} % dearer per evaluation): with a sampled MI "
                "(2¹⁴–2¹⁵ voxels) an evaluation is cheap enough for it to matter, so a saving "
                "in iterations becomes a smaller saving — or a loss — in seconds. See "
                "docs/PERFORMANCE.md for what a step costs.")
    return (head + "Here it is within a few percent of an evaluation's cost in every group, so "
            "time follows the number of evaluations; the time intervals are wide because "
            "wall-clock time on a shared machine is noisy.")


def settings_paragraph(rows: list[dict]) -> str:
    """Does the verdict on iterations change between the paper's setting and ours?"""
    changed = []
    for group in report.PAPER_TABLE1:
        signs = {}
        for setting in ("paper", "ours"):
            st = report.table1_stats(rows, group, setting)
            if st:
                signs[setting] = _sign(st["nit"])
        if len(signs) == 2 and signs["paper"] != signs["ours"]:
            changed.append(group)
    if not changed:
        return ("**The two settings.** The iteration verdict is the same with one cubic level "
                "and plain bins (paper) and with our pyramid and the Parzen-window MI, in "
                "every group.")
    from liegeo.registration import FINE_STEP

    return ("**The two settings.** The iteration verdict differs between one cubic level "
            f"with plain bins (paper) and our pyramid with the Parzen-window MI for: "
            f"{_list(changed)}. The pyramid adds a coarse, linearly interpolated level and "
            f"restarts the fine level's simplex from the coarse answer with {FINE_STEP / 2:g} "
            "of the coarse level's step; the Parzen window smooths the objective. Each changes "
            "the search's path, and these runs do not tell which one moves the verdict.")


def seam_paragraph(rows: list[dict]) -> str:
    """Fig. 3: what happens when the true θ is across the seam of a one-period chart."""
    seam = [r for r in select(rows, group="SL2") if r["truth_angle_deg"] < 0]
    if not seam:
        return ""
    rate = {}
    for m, dom in (("geometric", "unbounded"), ("local", "unbounded"), ("local", "one-period")):
        chosen = select(seam, method=m, domain=dom)
        rate[(m, dom)] = 100 * float(np.mean([r["success"] for r in chosen])) if chosen else 0
    g, loc = pair_by_trial(select(seam, method="geometric"),
                           select(seam, method="local", domain="unbounded"), "nit")
    n = len(select(seam, method="geometric"))
    return ("**Fig. 3, the θ seam.** With the true θ just below 0 ≡ 2π and the start at "
            f"θ = 0 (n = {n} trials), success: geometric "
            f"{rate[('geometric', 'unbounded')]:.0f} %, local with "
            f"θ unbounded {rate[('local', 'unbounded')]:.0f} %, local with θ kept in [0, 2π) "
            f"{rate[('local', 'one-period')]:.0f} %. A chart kept in one period cannot step "
            "from θ = 0 to θ = −ε: the optimum is at the far end of its interval, so the local "
            "search stops against the wall instead of converging slowly — a failure, not the "
            "paper's \"86 % slower\". An unbounded θ (register's chart: a covering of the "
            f"circle) has no seam at all: mean iterations {g.mean():.1f} (geometric) vs "
            f"{loc.mean():.1f} (local, unbounded). The singularity is a property of the chart "
            "one chooses; the geometric method does not need that choice.")


def _success(rows: list[dict]) -> str:
    return f"{100 * float(np.mean([r['success'] for r in rows])):.0f} %" if rows else "–"


def gimbal_paragraph(rows: list[dict], table1_rows: list[dict]) -> str:
    """Gimbal lock: success and iterations of both methods, against Table I's SE(3)."""
    gimbal = select(rows, group="SE3")
    if not gimbal:
        return ""
    geo, loc = select(gimbal, method="geometric"), select(gimbal, method="local")
    away = select(table1_rows, group="SE3", setting="paper")
    both = [t for t in {r["trial"] for r in geo}
            if select(geo, trial=t)[0]["success"] and select(loc, trial=t)
            and select(loc, trial=t)[0]["success"]]
    g, lc = pair_by_trial([r for r in geo if r["trial"] in both],
                          [r for r in loc if r["trial"] in both], "nit")
    text = ("**Gimbal lock.** With the true pitch within 5° of ±90° and the start a few degrees "
            f"away, success: geometric {_success(geo)}, local (Euler z-y-x) {_success(loc)} "
            f"(n = {len(geo)}); away from the lock (Table I, SE(3), paper setting): "
            f"{_success(select(away, method='geometric'))} and "
            f"{_success(select(away, method='local'))}.")
    if len(g):
        text += (f" On the {len(g)} trials both solved, mean iterations {g.mean():.1f} "
                 f"(geometric) vs {lc.mean():.1f} (local).")
    return text + (" Near the lock yaw and roll turn about nearly one axis: the Euler simplex "
                   "is almost flat on SO(3) in one direction, which can stop it before the "
                   "optimum. The geometric simplex does not see the chart.")


def sweep_paragraph(rows: list[dict]) -> str:
    """Where success falls off, and whether any size resolves a saving."""
    parts = []
    for group, kind in (("SE3", "rotation"), ("SL2", "rotation"), ("SL2", "stretch")):
        cell = select(rows, group=group, sweep=kind)
        if not cell:
            continue
        sizes = sorted({r["size"] for r in cell})
        ok = {m: [s for s in sizes if np.mean([r["success"] for r in
                                              select(cell, size=s, method=m)]) >= 0.5]
              for m in ("geometric", "local")}
        resolved = []
        for size in sizes:
            st = stats_for(cell, size)
            if _sign(st):
                resolved.append(f"{size:g} ({st.percent_saved_mean:+.0f} %)")
        parts.append(f"{group} {kind}: at least half the trials succeed up to "
                     f"{max(ok['geometric'], default=float('nan')):g} (geometric) and "
                     f"{max(ok['local'], default=float('nan')):g} (local); a saving or loss "
                     f"in iterations is resolved at: {_list(resolved)}")
    if not parts:
        return ""
    return ("**Sweep.** " + "; ".join(parts) + ". Past the capture range of a registration "
            "started at the identity both methods stop in a wrong maximum of MI, and their "
            "iteration counts no longer compare like with like (see the success panels).")


def stats_for(cell: list[dict], size: float):
    """Paired iteration statistics of one sweep size."""
    from liegeo.reproduce import stats

    g, lc = pair_by_trial(select(cell, size=size, method="geometric"),
                          select(cell, size=size, method="local"), "nit")
    return stats.paired(g, lc)


def discussion(done: dict[str, list[dict]]) -> str:
    """All paragraphs that the finished experiments support."""
    parts = []
    if "table1" in done:
        rows = done["table1"]
        parts += [iterations_paragraph(rows), cost_paragraph(rows), settings_paragraph(rows)]
    if "singularities" in done:
        parts.append(seam_paragraph(done["singularities"]))
        parts.append(gimbal_paragraph(done["singularities"], done.get("table1", [])))
    if "sweep" in done:
        parts.append(sweep_paragraph(done["sweep"]))
    parts.append("**What the paper does not say**, so that we had to choose (and a different "
                 "choice could move the numbers): its stopping ε, start simplex and step "
                 "sizes, the ranges its 50 transforms were drawn from, whether MI used all "
                 "voxels, and how time was measured. Our choices are listed under "
                 "*Conditions*; every one is the same for both methods.")
    return "\n\n".join(p for p in parts if p)
