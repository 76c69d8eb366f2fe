"""Reproduce the paper's Section IV on MI registration, with statistics.

``python -m liegeo reproduce {table1,fig1,fig2,fig3,fig4,fig5,singularities,sweep,all}``
(:mod:`liegeo.reproduce.cli`). The pieces, each small:

* :mod:`~liegeo.reproduce.draws` — seeded known transforms from stated ranges;
* :mod:`~liegeo.reproduce.trials` — one (trial, method) registration → one CSV row;
* :mod:`~liegeo.reproduce.backends` — trials in parallel (joblib loky, or Dask);
* :mod:`~liegeo.reproduce.experiments` — Table I, singularities, sweep, Fig. 1;
* :mod:`~liegeo.reproduce.stats` — paired differences, bootstrap CIs, Wilcoxon;
* :mod:`~liegeo.reproduce.results` — CSV / MI-curve files;
* :mod:`~liegeo.reproduce.figures`, :mod:`~liegeo.reproduce.report`,
  :mod:`~liegeo.reproduce.summary`, :mod:`~liegeo.reproduce.writeup` — figures,
  tables, ``summary.md`` and ``docs/REPRODUCTION.md``, all from the CSVs.
"""
