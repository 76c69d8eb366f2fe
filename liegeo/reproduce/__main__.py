"""``python -m liegeo.reproduce table1 ...`` (the same as ``python -m liegeo reproduce ...``)."""

import sys

from liegeo.reproduce.cli import standalone

sys.exit(standalone())
