"""The reproduction's figures (PNG), drawn from the rows and MI curves of the experiments.

Geometric runs are solid, local-coordinate runs dashed (:data:`liegeo.viz.style.RUN_LINESTYLES`);
within one trial both methods share a colour.
"""

from __future__ import annotations

import pathlib
from collections.abc import Sequence

import numpy as np

from liegeo.reproduce.results import select
from liegeo.viz.style import OKABE_ITO, RUN_LINESTYLES

#: Colour of each method in the aggregate panels.
METHOD_COLORS = {"geometric": OKABE_ITO["blue"], "local": OKABE_ITO["vermillion"]}

#: Floor of the MI gap on a log axis (nats): below the noise of a converged run.
GAP_FLOOR = 1e-7

#: Paper figure of each Table I group's convergence plot.
CONVERGENCE_FIGURE = {"SL2": "fig2", "SE3": "fig4", "SL3": "fig5"}

#: What the paper's figure of each group showed (its Section IV text).
PAPER_ITERATIONS = {"SL2": "paper: 256 (SL(2)) vs 305 (R³) iterations",
                    "SE3": "paper: 70 (SE(3)) vs 78 (R⁶) iterations",
                    "SL3": "paper: SL(3) faster than R⁸ (no count given)"}


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: pathlib.Path) -> pathlib.Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    _plt().close(fig)
    return path


def padded(curves: Sequence[np.ndarray]) -> np.ndarray:
    """``(n_curves, max_len)``: each curve continued by its last value (a stopped run stays put)."""
    n = max(len(c) for c in curves)
    return np.array([np.concatenate([c, np.full(n - len(c), c[-1])]) for c in curves])


def first_image(rows: Sequence[dict]) -> list[dict]:
    """The rows of the first image that appears in ``rows`` (a convergence figure's image)."""
    return select(rows, image=rows[0]["image"]) if rows else []


def representative_trial(rows: Sequence[dict]) -> int:
    """The trial whose two iteration counts are jointly nearest their medians (rank distance)."""
    trials = sorted({r["trial"] for r in rows})
    score = np.zeros(len(trials))
    for m in ("geometric", "local"):
        nit = np.array([select(rows, trial=t, method=m)[0]["nit"] for t in trials], dtype=float)
        score += np.abs(nit - np.median(nit)) / (np.std(nit) + 1e-12)
    return trials[int(np.argmin(score))]


def convergence(rows: Sequence[dict], curves: Sequence[np.ndarray], group: str,
                path: pathlib.Path) -> pathlib.Path:
    """Figs. 2/4/5: MI vs iteration of a representative trial, and the median gap with IQR.

    ``rows``/``curves`` are one group's Table I rows in the paper's setting and
    their MI curves. The right panel plots, per trial, the gap
    ``best final MI of the trial − MI(iteration)`` (nats, log axis).
    """
    plt = _plt()
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4), layout="constrained")
    by_row = {(r["trial"], r["method"]): c for r, c in zip(rows, curves, strict=True)}
    k = representative_trial(rows)
    for m in ("geometric", "local"):
        c = by_row[(k, m)]
        ax.plot(np.arange(len(c)), c, RUN_LINESTYLES[m], color=OKABE_ITO["blue"],
                label=f"{m}: {len(c)} iterations")
    ax.set(xlabel="iteration", ylabel="MI of the best vertex (nats)",
           title=f"{group}, trial {k} (representative)")
    ax.legend(title=PAPER_ITERATIONS[group], fontsize="small", title_fontsize="small")
    trials = sorted({r["trial"] for r in rows})
    best = {t: max(by_row[(t, m)][-1] for m in ("geometric", "local")) for t in trials}
    for m in ("geometric", "local"):
        gaps = padded([np.maximum(best[t] - by_row[(t, m)], GAP_FLOOR) for t in trials])
        q1, med, q3 = np.percentile(gaps, [25, 50, 75], axis=0)
        it = np.arange(gaps.shape[1])
        bx.fill_between(it, q1, q3, color=METHOD_COLORS[m], alpha=0.2, lw=0)
        bx.semilogy(it, med, RUN_LINESTYLES[m], color=METHOD_COLORS[m],
                    label=f"{m}: median, IQR band")
    bx.set(xlabel="iteration", ylabel="best final MI − MI (nats)",
           title=f"{group}: all {len(trials)} Table I trials (paper setting)")
    bx.legend(fontsize="small")
    return _save(fig, path)


def injectivity(studies: dict, path: pathlib.Path) -> pathlib.Path:
    """Fig. 1: the injectivity studies side by side."""
    plt = _plt()
    fig, axes = plt.subplots(1, len(studies), figsize=(6.5 * len(studies), 4.4),
                             layout="constrained", squeeze=False)
    for ax, study in zip(axes[0], studies.values(), strict=True):
        study.plot(ax)
        ax.legend(fontsize="x-small", loc="upper left")
    return _save(fig, path)


def _strip(ax, values_by_label: dict, title: str, ylabel: str) -> None:
    """One column of points per label; failures (``ok`` False) hollow."""
    rng = np.random.default_rng(0)                 # jitter only
    for i, (values, ok, color) in enumerate(values_by_label.values()):
        x = i + rng.uniform(-0.15, 0.15, len(values))
        ok = np.asarray(ok, dtype=bool)
        ax.scatter(x[ok], values[ok], s=14, color=color, label=None)
        ax.scatter(x[~ok], values[~ok], s=18, facecolors="none", edgecolors=color)
        if len(values):
            ax.hlines(np.median(values), i - 0.3, i + 0.3, color="k", lw=1.5)
    ax.set_xticks(range(len(values_by_label)), list(values_by_label), fontsize="small")
    ax.set(title=title, ylabel=ylabel)


_SEAM_VARIANTS = {"geometric": ("geometric", "unbounded"),
                  "local\n(θ unbounded)": ("local", "unbounded"),
                  "local\n(θ ∈ [0, 2π))": ("local", "one-period")}


def _seam_strip(ax, seam: Sequence[dict], title: str) -> None:
    colours = [OKABE_ITO["blue"], OKABE_ITO["vermillion"], OKABE_ITO["reddish_purple"]]
    data = {}
    for (label, (m, dom)), col in zip(_SEAM_VARIANTS.items(), colours, strict=True):
        chosen = select(seam, method=m, domain=dom)
        data[label] = (np.array([r["nit"] for r in chosen], float), [r["success"] for r in chosen],
                       col)
    _strip(ax, data, title, "iterations (hollow: failed)")


def _gimbal_errors(ax, gimbal: Sequence[dict]) -> None:
    """Cumulative distributions of the gimbal-lock errors, with the 0.1/0.5/1 mm thresholds."""
    from liegeo.reproduce.verdicts import GIMBAL_THRESHOLDS_MM

    for m in ("geometric", "local"):
        err = np.sort([r["error"] for r in select(gimbal, method=m)])
        if len(err):
            ax.step(err, np.arange(1, len(err) + 1) / len(err), where="post",
                    color=METHOD_COLORS[m], linestyle=RUN_LINESTYLES[m], label=m)
    for t in GIMBAL_THRESHOLDS_MM:
        ax.axvline(t, color="0.6", lw=0.8, ls=":")
    ax.set(xscale="log", xlabel="mean displacement error (mm)", ylabel="fraction of runs below",
           title="SE(3) at gimbal lock: errors (dotted: 0.1, 0.5, 1 mm)", ylim=(0, 1.05))
    ax.legend(fontsize="small", loc="upper left")


def singularities(rows: Sequence[dict], curves: Sequence[np.ndarray], path: pathlib.Path,
                  table1_rows: Sequence[dict] = ()) -> pathlib.Path:
    """Fig. 3 (SL(2) at the θ seam: the wall, which fails by construction, and the paper's
    reading) and gimbal lock (SE(3): iterations, and the error distributions)."""
    plt = _plt()
    fig, axes = plt.subplots(2, 2, figsize=(13, 8.5), layout="constrained")
    seam = select(rows, group="SL2")
    _seam_strip(axes[0, 0], [r for r in seam if r.get("variant", "wall") == "wall"
                             and r["truth_angle_deg"] < 0],
                "SL(2) from θ = 0, truth across the seam:\nθ ∈ [0, 2π) fails by construction")
    _seam_strip(axes[0, 1], select(seam, variant="near-seam"),
                "SL(2), paper's reading: truth near 0 ≡ 2π, start on its side\n"
                "(paper: R³ needed 86 % more)")
    gimbal = select(rows, group="SE3")
    data = {}
    for m in ("geometric", "local"):
        chosen = select(gimbal, method=m)
        data[f"{m}\n(pitch ≈ ±90°)"] = (np.array([r["nit"] for r in chosen], float),
                                        [r["success"] for r in chosen], METHOD_COLORS[m])
        away = select(table1_rows, group="SE3", setting="paper", method=m)
        if away:
            data[f"{m}\n(Table I)"] = (np.array([r["nit"] for r in away], float),
                                      [r["success"] for r in away], METHOD_COLORS[m])
    _strip(axes[1, 0], data, "SE(3): gimbal lock vs away from it", "iterations (hollow: failed)")
    _gimbal_errors(axes[1, 1], gimbal)
    return _save(fig, path)


def sweep(rows: Sequence[dict], path: pathlib.Path) -> pathlib.Path:
    """Iterations saved (local − geometric over the trials both methods solve: mean, 95 %
    bootstrap CI; filled: resolved after Holm's correction) and success rates vs size."""
    from liegeo.reproduce.verdicts import sweep_cells

    plt = _plt()
    plan = [("SE3", "rotation", "rotation (degrees)"), ("SL2", "rotation", "rotation θ (degrees)"),
            ("SL2", "stretch", "stretch a (log factor)")]
    cells = sweep_cells(rows)
    fig, axes = plt.subplots(2, 3, figsize=(14, 7), layout="constrained", sharex="col")
    for j, (group, kind, xlabel) in enumerate(plan):
        chosen = select(rows, group=group, sweep=kind)
        sizes = sorted({r["size"] for r in chosen})
        ax = axes[0, j]
        ax.axhline(0, color="0.6", lw=0.8)
        for c in (c for c in cells if (c.group, c.kind) == (group, kind) and c.paired):
            m = -c.paired.mean_difference
            lo, hi = -c.paired.ci_mean_difference[1], -c.paired.ci_mean_difference[0]
            filled = c.key in ("saves", "costs")
            ax.errorbar([c.size], [m], yerr=[[m - lo], [hi - m]], fmt="o", capsize=3,
                        color=OKABE_ITO["bluish_green"],
                        markerfacecolor=OKABE_ITO["bluish_green"] if filled else "white")
        ax.set(title=f"{group}, {kind} (trials both solve; filled: Holm-resolved)",
               ylabel="iterations saved by geometric\n(local − geometric)")
        ax.title.set_fontsize("small")
        bx = axes[1, j]
        for m in ("geometric", "local"):
            rate = [np.mean([r["success"] for r in select(chosen, size=s, method=m)])
                    for s in sizes]
            bx.plot(sizes, rate, "o" + RUN_LINESTYLES[m], color=METHOD_COLORS[m], label=m)
        bx.set(xlabel=xlabel, ylabel="success rate", ylim=(-0.05, 1.05))
        bx.legend(fontsize="small")
    return _save(fig, path)


def per_image(rows: Sequence[dict], path: pathlib.Path) -> pathlib.Path:
    """Table I per image and pooled: iterations saved (%, 95 % CI) of every image (circles;
    filled: resolved) and pooled over the images (black diamonds, hierarchical bootstrap),
    one panel per group, one row per setting; the paper's saving dotted."""
    from liegeo.reproduce.verdicts import PAPER_TABLE1, SETTING_ORDER, cell_verdict

    plt = _plt()
    groups = [g for g in PAPER_TABLE1 if select(rows, group=g)]
    fig, axes = plt.subplots(1, max(1, len(groups)), figsize=(4.6 * max(1, len(groups)), 4.8),
                             layout="constrained", squeeze=False, sharey=True)
    palette = [OKABE_ITO[c] for c in ("blue", "vermillion", "bluish_green", "reddish_purple",
                                      "orange", "sky_blue")]
    for ax, group in zip(axes[0], groups, strict=False):
        images = list(dict.fromkeys(r["image"] for r in select(rows, group=group)))
        ticks = []
        for j, setting in enumerate(SETTING_ORDER):
            v = cell_verdict(rows, group, setting)
            if v is None:
                continue
            ticks.append((j, setting))
            for i, im in enumerate(v.images):
                y = j + 0.12 * (i + 1)
                lo, hi = im.paired.ci_percent_saved
                c = palette[images.index(im.image) % len(palette)]
                ax.errorbar([im.paired.percent_saved_mean], [y], xerr=[[im.paired.
                            percent_saved_mean - lo], [hi - im.paired.percent_saved_mean]],
                            fmt="o", color=c, markerfacecolor=c if im.sign else "white",
                            capsize=2, label=im.image if j == 0 else None)
            lo, hi = v.pooled.ci_percent_saved
            m = v.pooled.percent_saved_mean
            ax.errorbar([m], [j], xerr=[[m - lo], [hi - m]], fmt="D", color="k", capsize=3,
                        label="pooled" if j == 0 else None)
        ax.axvline(0, color="0.6", lw=0.8)
        ax.axvline(PAPER_TABLE1[group]["nit"], color="0.3", lw=0.8, ls=":", label="paper")
        ax.set_yticks([t for t, _ in ticks], [s for _, s in ticks])
        ax.set(title=f"{group}: iterations saved by geometric", xlabel="saved % (95 % CI)")
        ax.invert_yaxis()
        ax.legend(fontsize="x-small", loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=3)
    return _save(fig, path)


def trial_curves(rows: Sequence[dict], curves: Sequence[np.ndarray], ax=None, max_trials: int = 4):
    """MI per iteration of the first trials of ``rows``: one colour per trial, geometric solid,
    local dashed. Returns the Axes."""
    plt = _plt()
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 3.8), layout="constrained")
    palette = [OKABE_ITO[c] for c in ("blue", "vermillion", "bluish_green", "reddish_purple",
                                      "orange", "sky_blue")]
    trials = sorted({r["trial"] for r in rows})[:max_trials]
    for row, c in zip(rows, curves, strict=True):
        if row["trial"] in trials and row["domain"] == "unbounded":
            colour = palette[trials.index(row["trial"]) % len(palette)]
            ax.plot(np.arange(len(c)), c, RUN_LINESTYLES[row["method"]], color=colour,
                    label=f"trial {row['trial']} {row['method']} ({len(c)} it)")
    ax.set(xlabel="iteration", ylabel="MI of the best vertex (nats)")
    ax.legend(fontsize="x-small", ncol=2)
    return ax
