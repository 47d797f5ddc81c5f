"""Every bundled coordination scenario at its full length, from the command line, gives the
figures the README prints for it (the transport ones: tests/test_paper_experiment.py)."""
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from stcpf_drake import bundled_scenarios, load_scenario

pytestmark = pytest.mark.slow

README = Path(__file__).resolve().parent.parent / "README.md"
TRANSPORT = {"paper_experiment", "transport_six"}      # run by test_paper_experiment.py


def readme_table() -> dict[str, list[str]]:
    """The rows of the README's table under `## What it reproduces`, by scenario name."""
    text = README.read_text().split("## What it reproduces", 1)[1]
    rows = {}
    for line in text.splitlines():
        match = re.match(r"\| `(\w+)`[^|]*\|(.*)\|\s*$", line)
        if match:
            rows[match.group(1)] = [cell.strip() for cell in match.group(2).split("|")]
        elif rows and not line.startswith("|"):
            break
    return rows


ROWS = readme_table()


def test_the_readme_table_names_every_bundled_coordination_scenario():
    assert set(ROWS) == set(bundled_scenarios()) - TRANSPORT
    assert all(load_scenario(name).transport is not None for name in TRANSPORT)


@pytest.mark.parametrize("name", sorted(set(bundled_scenarios()) - TRANSPORT))
def test_a_bundled_scenario_gives_its_readme_figures_from_the_command_line(name, tmp_path):
    out = tmp_path / name
    done = subprocess.run([sys.executable, "-m", "stcpf_drake.cli", "run", name, "--out",
                           str(out)], capture_output=True, text=True)
    assert "Traceback" not in done.stderr, done.stderr[-3000:]
    summary = json.loads((out / "summary.json").read_text())
    counts, gamma, spread = ROWS[name]
    if counts.startswith("stops at t ="):                 # its documented stop
        assert done.returncode == 3 and summary["status"] == "stopped"
        stop = float(re.search(r"t = ([\d.]+) s", counts).group(1))
        assert round(summary["sim_time_s"], 3) == stop
        return
    assert done.returncode == 0, done.stderr[-3000:]
    assert summary["status"] == "completed"
    if counts != "—":
        assert " / ".join(map(str, summary["broadcasts"])) == counts.split(" (")[0]
    printed = [float(v) for v in re.findall(r"\d+\.\d+", gamma)]
    if "(all three)" in gamma:
        printed *= 3
    decimals = len(gamma.split(",")[0].split(" ")[0].split(".")[1])
    assert [round(g, decimals) for g in summary["final_gamma"]] == printed
    assert f"{summary['max_disagreement']:.2g}" == f"{float(spread):.2g}"
