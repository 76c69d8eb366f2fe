"""``python -m liegeo``: the command line, one subcommand per module of :data:`COMMANDS`.

Each module has ``add_parser(subparsers)`` (adding its subcommand to an
argparse subparsers object) and ``main(args) -> int`` (running it on the
parsed arguments, returning the exit status).
"""

from __future__ import annotations

import argparse
import sys

from liegeo import __version__, cli_batch, cli_register, demo
from liegeo.reproduce import cli as reproduce_cli

#: The subcommand modules, in the order ``--help`` lists them.
COMMANDS = (demo, cli_register, cli_batch, reproduce_cli)


def build_parser() -> argparse.ArgumentParser:
    """The ``python -m liegeo`` parser with every subcommand of :data:`COMMANDS`."""
    parser = argparse.ArgumentParser(
        prog="python -m liegeo",
        description="liegeo: geometric Nelder-Mead on Lie groups and mutual-information image "
                    "registration. Run 'python -m liegeo COMMAND --help' for a command's "
                    "options.")
    parser.add_argument("--version", action="version", version=f"liegeo {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in COMMANDS:
        before = set(sub.choices)
        module.add_parser(sub)
        for name in set(sub.choices) - before:      # the subcommand(s) it added
            sub.choices[name].set_defaults(main=module.main)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Parse ``argv`` (default ``sys.argv[1:]``) and run the chosen subcommand."""
    args = build_parser().parse_args(argv)
    return args.main(args)


if __name__ == "__main__":
    sys.exit(main())
