"""GraphViz export of the diagrams a user meets (`stcpf-drake diagrams`)."""
from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

from .builder import build_diagram
from .scenario import load_scenario


def diagram_sources() -> dict[str, str]:
    """name -> GraphViz source, with Drake's system ids made stable: the coordination-only
    diagram of paper_simulation, the transport diagram of paper_experiment (top level,
    sub-diagrams collapsed) and one UAV of each, expanded."""
    coordination = build_diagram(load_scenario("paper_simulation"))
    transport = build_diagram(load_scenario("paper_experiment"))
    sources = {
        "paper_simulation": coordination.GetGraphvizString(max_depth=1),
        "paper_simulation_uav2": coordination.GetSubsystemByName("uav2").GetGraphvizString(),
        "paper_experiment": transport.GetGraphvizString(max_depth=1),
        "paper_experiment_uav1": transport.GetSubsystemByName("uav1").GetGraphvizString(),
    }
    return {name: stable_ids(text) for name, text in sources.items()}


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


def export_diagrams(out: Path) -> int:
    out.mkdir(parents=True, exist_ok=True)
    dot = shutil.which("dot")
    for name, text in diagram_sources().items():
        (out / f"{name}.dot").write_text(text)
        if dot:
            subprocess.run([dot, "-Tsvg", str(out / f"{name}.dot"), "-o", str(out / f"{name}.svg")],
                           check=True)
        print(f"wrote {out / name}.dot" + (" and .svg" if dot else ""))
    if not dot:
        print("GraphViz `dot` was not found, so no .svg was rendered. Install it (Debian: "
              "`apt-get install graphviz`) and run `stcpf-drake diagrams` again.", file=sys.stderr)
    return 0
