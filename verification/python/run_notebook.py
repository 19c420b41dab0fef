#!/usr/bin/env python3
"""Executes a notebook with nbclient (the CTest test python_notebook; docs/python.md).

    run_notebook.py NOTEBOOK WORKDIR

Every cell must run without an error, and at least one must display a PNG (the chart). The
executed copy (with outputs) goes to WORKDIR; the committed notebook has no outputs.
"""
import os
import sys
import time

import nbformat
from nbclient import NotebookClient


def main():
    path, work = sys.argv[1], sys.argv[2]
    os.makedirs(work, exist_ok=True)
    nb = nbformat.read(path, as_version=4)
    stored = [c for c in nb.cells if c.cell_type == "code" and (c.get("outputs") or c.get("execution_count"))]
    if stored:
        print(f"{path}: {len(stored)} code cell(s) carry outputs; commit it without them "
              f"(jupyter nbconvert --clear-output --inplace)", file=sys.stderr)
        return 1
    t0 = time.monotonic()
    client = NotebookClient(nb, timeout=240, kernel_name="python3",
                            resources={"metadata": {"path": work}})
    client.execute()  # raises CellExecutionError naming the cell and its traceback
    dt = time.monotonic() - t0
    nbformat.write(nb, os.path.join(work, os.path.basename(path)))
    pngs = sum(1 for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
               if "image/png" in o.get("data", {}))
    if pngs == 0:
        print(f"{path}: no cell displayed a chart", file=sys.stderr)
        return 1
    print(f"{path}: {len(nb.cells)} cells executed in {dt:.1f} s, {pngs} chart(s); "
          f"executed copy in {work}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
