"""diagrams/ holds what the code generates now."""
from pathlib import Path

import pytest

from stcpf_drake import build_diagram, load_scenario
from stcpf_drake.cli import main
from stcpf_drake.diagrams import diagram_sources, stable_ids

DIAGRAMS = Path(__file__).resolve().parent.parent / "diagrams"


SOURCES = diagram_sources()


@pytest.mark.parametrize("name", sorted(SOURCES))
def test_committed_diagrams_are_current(name):
    text = SOURCES[name]
    committed = DIAGRAMS / f"{name}.dot"
    assert committed.exists(), f"{committed} is missing: run `stcpf-drake diagrams`"
    assert committed.read_text() == text, \
        f"{committed} is out of date: the wiring changed; run `stcpf-drake diagrams`"


def test_ids_do_not_depend_on_what_was_built_before():
    first = diagram_sources()
    build_diagram(load_scenario("periodic"))          # more systems made in this process
    assert diagram_sources() == first


def test_a_renamed_system_changes_the_diagram():
    scenario = load_scenario("paper_simulation")
    diagram = build_diagram(scenario)
    before = stable_ids(diagram.GetGraphvizString(max_depth=1))
    diagram.GetSubsystemByName("network").set_name("radio")
    assert stable_ids(diagram.GetGraphvizString(max_depth=1)) != before


def test_export_writes_dot_files(tmp_path, capsys):
    assert main(["diagrams", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "paper_simulation.dot").read_text().startswith("digraph")


def test_without_graphviz_it_writes_dot_and_says_how_to_install(tmp_path, capsys, monkeypatch):
    import stcpf_drake.diagrams as diagrams
    monkeypatch.setattr(diagrams.shutil, "which", lambda name: None)
    assert main(["diagrams", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "paper_experiment.dot").exists()
    assert not list(tmp_path.glob("*.svg"))
    assert "apt-get install graphviz" in capsys.readouterr().err
