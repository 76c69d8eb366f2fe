"""``python -m liegeo demo``: see :mod:`liegeo.demo`; ``python -m liegeo reproduce …``:
see :mod:`liegeo.reproduce.cli` (a minimal hook until the subcommand rewrite lands)."""

import sys

if len(sys.argv) > 1 and sys.argv[1] == "reproduce":
    from liegeo.reproduce.cli import standalone

    sys.exit(standalone(sys.argv[1:]))

from liegeo.demo import main

sys.exit(main())
