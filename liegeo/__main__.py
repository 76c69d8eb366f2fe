"""``liegeo`` (the console script) or ``python -m liegeo``: the command line, one subcommand
per module of :data:`COMMANDS`.

Each module has ``add_parser(subparsers)`` (adding its subcommand to an
argparse subparsers object) and ``main(args) -> int`` (running it on the
parsed arguments, returning the exit status).
"""

from __future__ import annotations

import argparse
import sys

from liegeo import __version__, cli_register, demo
from liegeo.reproduce import cli as reproduce_cli

#: The subcommand modules, in the order ``--help`` lists them.
COMMANDS = (demo, cli_register, reproduce_cli)


def build_parser(prog: str | None = None) -> argparse.ArgumentParser:
    """The command-line parser with every subcommand of :data:`COMMANDS`; ``prog`` (how the
    user called it) defaults to :func:`program_name`'s."""
    prog = program_name() if prog is None else prog
    parser = argparse.ArgumentParser(
        prog=prog,
        description="liegeo: geometric Nelder-Mead on Lie groups and mutual-information image "
                    f"registration. Run '{prog} COMMAND --help' for a command's options.")
    parser.add_argument("--version", action="version", version=f"liegeo {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in COMMANDS:
        before = set(sub.choices)
        module.add_parser(sub)
        for name in set(sub.choices) - before:      # the subcommand(s) it added
            sub.choices[name].set_defaults(main=module.main)
    return parser


def program_name() -> str:
    """``"python -m liegeo"`` when run so, else ``"liegeo"`` (the console script)."""
    return "python -m liegeo" if sys.argv[0].endswith("__main__.py") else "liegeo"


def main(argv: list[str] | None = None) -> int:
    """Parse ``argv`` (default ``sys.argv[1:]``) and run the chosen subcommand."""
    args = build_parser().parse_args(argv)
    return args.main(args)


if __name__ == "__main__":
    sys.exit(main())
