"""Fail if a notebook under notebooks/ (solutions/ included) or an instructor notebook under
assignments/source/ is stored with outputs or execution counts.

Notebooks are stored clean (STYLE.md); `nbstripout notebooks/*.ipynb notebooks/solutions/*.ipynb
assignments/source/*.ipynb` fixes one.
"""

import json
import pathlib
import sys

FOLDERS = ("notebooks", "assignments/source")
paths = sorted(p for folder in FOLDERS for p in pathlib.Path(folder).rglob("*.ipynb"))
dirty = []
for path in paths:
    cells = json.loads(path.read_text())["cells"]
    if any(c.get("outputs") or c.get("execution_count") for c in cells if c["cell_type"] == "code"):
        dirty.append(str(path))
if dirty:
    sys.exit("notebooks stored with outputs (run nbstripout on them): " + " ".join(dirty))
print(f"notebooks clean: {len(paths)} checked")
