"""``liegeo`` (the console script) or ``python -m liegeo``: the command line, one subcommand
per module of :func:`commands`.

Each module has ``add_parser(subparsers)`` (adding its subcommand to an
argparse subparsers object) and ``main(args) -> int`` (running it on the
parsed arguments, returning the exit status). A command that a running
``liegeo serve`` takes (:mod:`liegeo.cli_server`) is handed to it before anything
else is imported.
"""

from __future__ import annotations

import os
import sys

from liegeo import __version__, cli_server

#: typing.TYPE_CHECKING without importing typing (18 ms before a command is served)
TYPE_CHECKING = False
if TYPE_CHECKING:
    import argparse


def commands() -> tuple:
    """The subcommand modules, in the order ``--help`` lists them (imported when the parser
    is built: a command that a server runs imports none of them)."""
    from liegeo import cli_batch, cli_register, demo
    from liegeo.reproduce import cli as reproduce_cli

    return demo, cli_register, cli_batch, reproduce_cli, cli_server


def build_parser(prog: str | None = None) -> argparse.ArgumentParser:
    """The command-line parser with every subcommand of :func:`commands`; ``prog`` (how the
    user called it) defaults to :func:`program_name`'s. Each parse carries :func:`run` as
    ``run_command`` (how ``serve`` runs the commands it takes, without importing this
    module)."""
    import argparse  # here: a command that a server runs needs none

    prog = program_name() if prog is None else prog
    parser = argparse.ArgumentParser(
        prog=prog,
        description="liegeo: geometric Nelder-Mead on Lie groups and mutual-information image "
                    f"registration. Run '{prog} COMMAND --help' for a command's options.")
    parser.add_argument("--version", action="version", version=f"liegeo {__version__}")
    parser.set_defaults(run_command=run)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in commands():
        before = set(sub.choices)
        module.add_parser(sub)
        for name in set(sub.choices) - before:      # the subcommand(s) it added
            sub.choices[name].set_defaults(main=module.main)
    return parser


def program_name() -> str:
    """``"python -m liegeo"`` when run so, else ``"liegeo"`` (the console script)."""
    return "python -m liegeo" if sys.argv[0].endswith("__main__.py") else "liegeo"


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    """Parse ``argv`` (default ``sys.argv[1:]``) and run the chosen subcommand; ``prog`` as
    in :func:`build_parser`."""
    args = build_parser(prog).parse_args(argv)
    return args.main(args)


def run(argv: list[str], prog: str | None = None) -> int:
    """:func:`main`, its standard output flushed; a reader that left (``liegeo register …
    | head -1``) ends it with status 1 and no traceback."""
    try:
        status = main(argv, prog)
        sys.stdout.flush()
    except BrokenPipeError:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        status = 1                  # what Python's documentation recommends for SIGPIPE
    return status


#: Subcommands that leave without the interpreter's teardown (:func:`console`): after a
#: registration it took 1.0–1.4 s here (under load; 0.1 s with ``os._exit``), longer than
#: the registration of a 1 M-voxel pair. Their outputs are written and closed by then;
#: ``reproduce`` is not among them (its worker processes are shut down at exit).
FAST_EXIT = ("register",)


def console(argv: list[str] | None = None) -> None:
    """The ``liegeo`` console script and ``python -m liegeo``: the command in a running
    ``liegeo serve`` if it takes it (:func:`liegeo.cli_server.forward`), else :func:`run`
    here; then exit with its status — for :data:`FAST_EXIT` subcommands at once (streams
    flushed, no teardown)."""
    argv = sys.argv[1:] if argv is None else argv
    status = cli_server.forward(argv, program_name())
    if status is not None:
        sys.exit(status)
    status = run(argv)
    if argv and argv[0] in FAST_EXIT:
        sys.stderr.flush()
        os._exit(status)
    sys.exit(status)


if __name__ == "__main__":
    console()
