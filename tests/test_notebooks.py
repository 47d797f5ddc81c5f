"""Every notebook runs top to bottom, on shortened parameters."""
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOKS = Path(__file__).resolve().parent.parent / "notebooks"
SHORT = {
    "hybrid_events": "DURATION = 30.0\nDWELL_DURATION = 10.0",
    "experiment": "DURATION = 60.0\nMESHCAT = True",
    "tradeoff": "import os\nGRID = 2\nK_VALUES = [0.5, 1.0]\nWORKERS = 2",
}


@pytest.mark.parametrize("name", sorted(SHORT))
def test_notebook_runs(name, tmp_path):
    notebook = nbformat.read(NOTEBOOKS / f"{name}.ipynb", as_version=4)
    parameters = [c for c in notebook.cells if "parameters" in c.metadata.get("tags", [])]
    assert len(parameters) == 1, "one cell tagged `parameters`"
    parameters[0].source = SHORT[name]
    NotebookClient(notebook, timeout=300, kernel_name="python3",
                   resources={"metadata": {"path": str(tmp_path)}}).execute()
    printed = "".join(o.get("text", "") for c in notebook.cells if c.cell_type == "code"
                      for o in c.get("outputs", []))
    assert "1." in printed and "Error" not in printed
