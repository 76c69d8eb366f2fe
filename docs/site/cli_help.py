"""The ``python -m liegeo`` parser as the site's command-line page shows it.

sphinx-argparse reads descriptions and epilogs as reStructuredText; a subcommand whose
parser keeps its text as written (``argparse.RawDescriptionHelpFormatter``: aligned columns,
line breaks) gets that text as a literal block instead, so the page shows what ``--help``
prints.
"""

import argparse
import textwrap

from liegeo.__main__ import build_parser


def _literal(text: str | None) -> str | None:
    return None if not text else "::\n\n" + textwrap.indent(text, "    ")


def parser() -> argparse.ArgumentParser:
    """``liegeo.__main__.build_parser()`` with raw-formatted texts as literal blocks."""
    top = build_parser()
    todo = [top]
    while todo:
        p = todo.pop()
        if issubclass(p.formatter_class, argparse.RawDescriptionHelpFormatter):
            p.description, p.epilog = _literal(p.description), _literal(p.epilog)
        for action in p._actions:
            if isinstance(action, argparse._SubParsersAction):
                todo += list(action.choices.values())
    return top
