"""Every notebook runs top to bottom (so the paper's figures and tables cannot rot), with
``CKM_NOTEBOOK_SMOKE=1``: a notebook that runs a whole trial runs its first seconds."""

import os
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOKS = sorted((Path(__file__).parent.parent / "notebooks").glob("*.ipynb"))


def test_the_notebooks_folder_holds_notebooks():
    assert NOTEBOOKS, "notebooks/ holds no notebook: nothing would be checked"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_notebook_runs(path, monkeypatch):
    monkeypatch.setitem(os.environ, "CKM_NOTEBOOK_SMOKE", "1")  # the kernel inherits it
    nb = nbformat.read(path, as_version=4)
    NotebookClient(
        nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(path.parent)}}
    ).execute()
    errors = [
        o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []) if o.output_type == "error"
    ]
    assert not errors
