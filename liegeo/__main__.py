"""``liegeo`` (the console script) or ``python -m liegeo``: the command line, one subcommand
per module of :data:`COMMANDS`.

Each module has ``add_parser(subparsers)`` (adding its subcommand to an
argparse subparsers object) and ``main(args) -> int`` (running it on the
parsed arguments, returning the exit status).
"""

from __future__ import annotations

import argparse
import os
import sys

from liegeo import __version__, cli_batch, cli_register, demo
from liegeo.reproduce import cli as reproduce_cli

#: The subcommand modules, in the order ``--help`` lists them.
COMMANDS = (demo, cli_register, cli_batch, reproduce_cli)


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


#: Subcommands that leave without the interpreter's teardown (:func:`console`): after a
#: registration it took 1.0–1.4 s here (under load; 0.1 s with ``os._exit``), longer than
#: the registration of a 1 M-voxel pair. Their outputs are written and closed by then;
#: ``reproduce`` is not among them (its worker processes are shut down at exit).
FAST_EXIT = ("register",)


def console(argv: list[str] | None = None) -> None:
    """The ``liegeo`` console script and ``python -m liegeo``: :func:`main`, then exit with
    its status — for :data:`FAST_EXIT` subcommands at once (streams flushed, no teardown)."""
    argv = sys.argv[1:] if argv is None else argv
    try:
        status = main(argv)
        sys.stdout.flush()
    except BrokenPipeError:         # e.g. `liegeo register … | head -1`: no traceback
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        status = 1                  # what Python's documentation recommends for SIGPIPE
    if argv and argv[0] in FAST_EXIT:
        sys.stderr.flush()
        os._exit(status)
    sys.exit(status)


if __name__ == "__main__":
    console()
