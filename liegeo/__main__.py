"""``python -m liegeo demo``: see :mod:`liegeo.demo`."""

import sys

from liegeo.demo import main

sys.exit(main())
