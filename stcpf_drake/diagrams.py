"""GraphViz export of the diagrams a user meets (`stcpf-drake diagrams [SCENARIO]`)."""
from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

from pydrake.systems.framework import Diagram

from .builder import build_diagram
from .scenario import Scenario, load_scenario, scenario_path


def scenario_sources(name: str, scenario: Scenario, uav: int = 1) -> dict[str, str]:
    """name -> GraphViz source, Drake's system ids made stable: the scenario's Diagram (top
    level, sub-diagrams collapsed) as `name`, and, expanded, UAV `uav`'s sub-diagram as
    name_uav<uav> (team.layout per_uav) and the team's as name_inside (where the team's coordination is a
    sub-diagram: a lossy network's)."""
    diagram = build_diagram(scenario)
    out = {name: stable_ids(diagram.GetGraphvizString(max_depth=1))}
    for inside, key in (("team", f"{name}_inside"), (f"uav{uav}", f"{name}_uav{uav}")):
        if diagram.HasSubsystemNamed(inside) and isinstance(
                diagram.GetSubsystemByName(inside), Diagram):      # not the team's one system
            out[key] = stable_ids(diagram.GetSubsystemByName(inside).GetGraphvizString())
    return out


def diagram_sources() -> dict[str, str]:
    """The diagrams committed in diagrams/: the coordination of paper_simulation in both
    layouts (with its UAV 2; in the team layout one system, and on a lossy network the
    team's sub-diagram), the transport of paper_experiment (and its UAV 1), that of
    transport_six in the team layout (the team's flight systems beside its one
    system) and that of online_path (its `path_relay`)."""
    team = load_scenario("paper_simulation", overrides={"team.layout": "team"})
    lossy = load_scenario("paper_simulation", overrides={"team.layout": "team",
                                                         "network": "!Lossy {loss: 0.1}"})
    return scenario_sources("paper_simulation", load_scenario("paper_simulation"), uav=2) \
        | scenario_sources("paper_simulation_team", team) \
        | scenario_sources("paper_simulation_team_lossy", lossy) \
        | scenario_sources("paper_experiment", load_scenario("paper_experiment"), uav=1) \
        | scenario_sources("transport_six", load_scenario("transport_six"), uav=1) \
        | scenario_sources("online_path", load_scenario("online_path"))


def stable_ids(dot: str) -> str:
    """Renumbers Drake's system ids (`_26`, `cluster26...`, `s9`), which count every system
    made in the process, in their order of appearance, and sorts each run of edges (Drake
    orders them by id)."""
    ids = {}

    def renumber(match):
        return match.group(1) + ids.setdefault(match.group(2), str(len(ids)))
    lines = re.sub(r"(?<![A-Za-z0-9])(_|s|clusters|cluster)(\d+)", renumber, dot).split("\n")
    out, edges = [], []
    for line in lines + [""]:
        if " -> " in line:
            edges.append(line)
            continue
        out += sorted(edges) + [line]
        edges = []
    return "\n".join(out[:-1])


def export_diagrams(out: Path, scenario: str | Path | None = None,
                    overrides: dict[str, str] | None = None) -> int:
    """Writes the .dot files (and .svg, with GraphViz) of `scenario` (a bundled name or a
    file, with `overrides`), or of the committed diagrams if None, into `out`."""
    if out.exists() and not out.is_dir():
        from .results import FolderError
        raise FolderError(f"{out} is a file, not a folder; give another --out")
    sources = diagram_sources() if scenario is None else scenario_sources(
        scenario_path(scenario).stem, load_scenario(scenario, overrides=overrides))
    out.mkdir(parents=True, exist_ok=True)
    dot = shutil.which("dot")
    for name, text in sources.items():
        (out / f"{name}.dot").write_text(text)
        if dot:
            subprocess.run([dot, "-Tsvg", str(out / f"{name}.dot"), "-o", str(out / f"{name}.svg")],
                           check=True)
        print(f"wrote {out / name}.dot" + (" and .svg" if dot else ""))
    if not dot:
        print("GraphViz `dot` was not found, so no .svg was rendered. Install it (Debian: "
              "`apt-get install graphviz`) and run `stcpf-drake diagrams` again.", file=sys.stderr)
    return 0
