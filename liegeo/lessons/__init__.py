"""Small helpers used by the course notebooks (one module per group of notebooks).

``liegeo.lessons.groups_lessons`` serves notebooks 01–02 (groups, exponentials,
geodesics, means, projections). Imported on demand: it loads matplotlib.
"""
