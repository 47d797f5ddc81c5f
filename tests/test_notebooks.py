"""Every notebook runs top to bottom: on shortened parameters (fast), and at its own
defaults with `jupyter nbconvert --execute` (slow); the experiment shows Figs. 7-13."""
import shutil
import subprocess
import sys
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOKS = Path(__file__).resolve().parent.parent / "notebooks"
SHORT = {
    "hybrid_events": "DURATION = 30.0\nDWELL_DURATION = 10.0",
    "experiment": "DURATION = 60.0\nMESHCAT = True\nSTUDY_DELAYS = [0.0]\nSTUDY_DRAWS = 2\n"
                  "WORKERS = 2",
    "tradeoff": "import os\nGRID = 2\nK_VALUES = [0.5, 1.0]\nWORKERS = 2\nTUNE_TRIALS = 6",
}
FIGURES_7_TO_13 = 6          # Figs. 7, 8, 9-10 (one figure), 11, 12, 13
# What a notebook must print, from figures known apart from it: paper_simulation's counts
# (held to the exact solution in test_laws), 10 Hz broadcasting's 280 + 260 + 230 over the
# 30 s from starts at 2, 4 and 7 s, and the experiment's witness counts (physics-free: the
# coordination alone gives them, test_paper_experiment).
PRINTS = {"hybrid_events": ["completed broadcasts per UAV: [18, 19, 12]"],
          "tradeoff": ["Periodic broadcasting (0.1 s) uses 770 broadcasts"],
          "experiment": []}
PRINTS_AT_DEFAULTS = {"experiment": ["Broadcasts 59 / 73 / 33"]}


def check_outputs(name, notebook, defaults=False):
    code = [c for c in notebook.cells if c.cell_type == "code"]
    outputs = [o for c in code for o in c.get("outputs", [])]
    assert not [o for o in outputs if o.output_type == "error"]
    printed = "".join(o.get("text", "") for o in outputs)
    assert "Error" not in printed and "Traceback" not in printed
    for line in PRINTS[name] + (PRINTS_AT_DEFAULTS.get(name, []) if defaults else []):
        assert line in printed, f"{name} does not print {line!r}"
    assert "IProgress not found" not in printed       # tqdm's notebook progress bar: unused
    if name == "experiment":
        figures = [c for c in code if "figure" in c.metadata.get("tags", [])]
        assert len(figures) == FIGURES_7_TO_13
        for cell in figures:
            images = [o for o in cell.outputs if "image/png" in o.get("data", {})]
            assert len(images) == 1, cell.source


@pytest.mark.parametrize("name", sorted(SHORT))
def test_notebook_runs(name, tmp_path):
    notebook = nbformat.read(NOTEBOOKS / f"{name}.ipynb", as_version=4)
    parameters = [c for c in notebook.cells if "parameters" in c.metadata.get("tags", [])]
    assert len(parameters) == 1, "one cell tagged `parameters`"
    parameters[0].source = SHORT[name]
    NotebookClient(notebook, timeout=300, kernel_name="python3",
                   resources={"metadata": {"path": str(tmp_path)}}).execute()
    check_outputs(name, notebook)


@pytest.mark.parametrize("name", sorted(SHORT))
def test_notebooks_are_committed_without_outputs(name):
    notebook = nbformat.read(NOTEBOOKS / f"{name}.ipynb", as_version=4)
    for cell in notebook.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(SHORT))
def test_notebook_runs_at_its_defaults_with_nbconvert(name, tmp_path):
    source = tmp_path / f"{name}.ipynb"
    shutil.copy(NOTEBOOKS / source.name, source)        # its results go beside it
    done = subprocess.run([sys.executable, "-m", "jupyter", "nbconvert", "--to", "notebook",
                           "--execute", "--ExecutePreprocessor.timeout=1800",
                           "--output", "executed.ipynb", str(source)],
                          capture_output=True, text=True, cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-3000:]
    check_outputs(name, nbformat.read(tmp_path / "executed.ipynb", as_version=4),
                  defaults=True)
