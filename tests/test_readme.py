"""The README's example runs and prints what the README says it prints."""

import contextlib
import io
import pathlib
import re

README = pathlib.Path(__file__).resolve().parent.parent / "README.md"


def test_readme_so3_example_runs_and_converges():
    block = re.search(r"```python\n(.*?)```", README.read_text(), flags=re.S).group(1)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(block, "README.md", "exec"), {})
    first, second = out.getvalue().splitlines()
    # the xtol stop fired and the distance to the target is below xtol (1e-6)
    assert first.startswith("xtol:") and float(first.split()[-1]) < 1e-6
    assert second.split(" | ")[0] in ("reflect", "expand", "contract_outside",
                                      "contract_inside", "shrink")


def test_readme_opens_with_the_two_commands():
    lines = README.read_text().splitlines()
    block = lines[lines.index("```sh") + 1:lines.index("```sh") + 3]
    assert [line.split("#")[0].strip() for line in block] == ["make lab", "make test"]
