"""Fail if a notebook under notebooks/ (solutions/ included) is stored with outputs or
execution counts.

Notebooks are stored clean (STYLE.md); `nbstripout notebooks/*.ipynb notebooks/solutions/*.ipynb`
fixes one.
"""

import json
import pathlib
import sys

dirty = []
for path in sorted(pathlib.Path("notebooks").rglob("*.ipynb")):
    cells = json.loads(path.read_text())["cells"]
    if any(c.get("outputs") or c.get("execution_count") for c in cells if c["cell_type"] == "code"):
        dirty.append(str(path))
if dirty:
    sys.exit("notebooks stored with outputs (run nbstripout on them): " + " ".join(dirty))
print(f"notebooks clean: {len(list(pathlib.Path('notebooks').rglob('*.ipynb')))} checked")
