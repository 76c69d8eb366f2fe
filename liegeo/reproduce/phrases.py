"""The write-up's sentences: ``phrases.toml``, read once, filled with computed numbers.

:func:`say` ``("table1.cell", group="SL2", …)`` returns the template's text for
that key formatted with the numbers given (``str.format``). A missing key or a
placeholder that is not given raises ``KeyError`` naming it, so a template edit
that breaks the document fails its test instead of printing braces.
"""

from __future__ import annotations

import functools
import pathlib
import tomllib

#: The template file, beside this module (shipped as package data).
TEMPLATE = pathlib.Path(__file__).with_name("phrases.toml")


@functools.lru_cache(maxsize=1)
def phrases() -> dict[str, dict[str, str]]:
    """``{section: {name: text}}`` of :data:`TEMPLATE`."""
    with TEMPLATE.open("rb") as fh:
        return tomllib.load(fh)


def say(key: str, **numbers) -> str:
    """The sentence ``"section.name"`` of the template, formatted with ``numbers``."""
    section, _, name = key.partition(".")
    table = phrases()
    if section not in table or name not in table[section]:
        raise KeyError(f"no phrase {key!r} in {TEMPLATE.name}")
    try:
        return table[section][name].format(**numbers)
    except KeyError as err:
        raise KeyError(f"phrase {key!r} needs {err.args[0]!r}, which the code did not give"
                       ) from None
