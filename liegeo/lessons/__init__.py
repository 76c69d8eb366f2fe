"""Small helpers used by the course notebooks (one module per group of notebooks).

``liegeo.lessons.start_here`` serves notebook 00 (setup check, Lie-group primer pictures);
``liegeo.lessons.groups_lessons`` notebooks 01–02 (groups, exponentials, geodesics, means,
projections); ``liegeo.lessons.nelder_mead_lessons`` notebook 03 (boundary crossings, a real
shrink, both contractions). Imported on demand: they load matplotlib or ipywidgets.
"""
