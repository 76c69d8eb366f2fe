"""How the notebooks are being run: full size for students, small for tests.

``LIEGEO_FAST=1`` (set by ``tests/conftest.py`` and by the notebook runners)
asks the notebooks for small sizes and static 3-D pictures; it never skips a cell.
"""

import os


def fast_mode() -> bool:
    """True when the environment variable ``LIEGEO_FAST`` is set to ``1``.

    Examples
    --------
    In a notebook cell::

        n_trials = 5 if fast_mode() else 50
    """
    return os.environ.get("LIEGEO_FAST", "0") == "1"
