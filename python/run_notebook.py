"""Executes notebooks with nbclient (CI): fails on the first cell that raises.

Usage: python python/run_notebook.py docs/notebooks/paper.ipynb [...]
"""

import os
import sys
from pathlib import Path

import nbformat
from nbclient import NotebookClient


def main(paths):
    os.environ.setdefault("MPLBACKEND", "Agg")
    for p in map(Path, paths):
        nb = nbformat.read(p, as_version=4)
        NotebookClient(
            nb, timeout=900, kernel_name="python3", resources={"metadata": {"path": str(p.parent)}}
        ).execute()
        n = sum(1 for c in nb.cells if c.cell_type == "code")
        print(f"{p}: {n} code cells executed")


if __name__ == "__main__":
    main(sys.argv[1:])
