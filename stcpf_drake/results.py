"""Running a scenario end to end and saving what it produced.

`run_scenario` runs the scenario (and, for Fig. 4, the continuous protocol on
the same team) and `write_results` saves, each file atomically (written
beside its place, then renamed):

- events.csv       one row per broadcast: uav, time, gamma
- summary.json     the figures of merit and the scenario as loaded
- timeseries.npz   t, gamma, gamma_hat, mu, error, threshold, started (N x T)
- scenario.yaml    the scenario as loaded, ready to run again
- fig4_gamma.png, fig5_broadcasts.png

and for a transport scenario also

- physics.npz      positions, velocities, desired positions, velocity commands, rotor
                   thrusts, cable tensions and stretch, payload pose (see collect_physics)
- cable_events.csv one row per slack/taut switch: time, cable, taut
- table1.md        Table I: broadcasts per UAV against 10 Hz continuous broadcasting
- fig7_path_derivative.png ... fig13_formation_error.png, fig14_cables.png
- replay.html      the Meshcat replay (with transport.meshcat: true)

and on a lossy network, packets.csv: every packet on every link, sent, lost or delivered,
its delay, and whether the receiver discarded it as older than the one it held.
"""
from __future__ import annotations

import copy
import dataclasses
import io
import json
import os
from pathlib import Path
from typing import Callable

import numpy as np
from pydrake.common.yaml import yaml_load

from .analysis.metrics import max_disagreement, summary
from .analysis.transport import transport_summary
from .scenario import Scenario
from .simulation import Run, simulate


@dataclasses.dataclass
class Outcome:
    run: Run
    reference: Run | None       # the continuous protocol on the same team, for Fig. 4
    summary: dict
    replay_html: str | None = None


def continuous_reference(scenario: Scenario) -> Scenario:
    """The same team under the continuous protocol (3), k_c = k, on the ideal network
    (continuous communication has no packets to delay or lose), with no physics."""
    reference = copy.deepcopy(scenario)
    reference.coordination.protocol = "continuous"
    reference.network = type(scenario.network)()
    reference.transport = None
    reference.faults.cable_breaks = []
    return reference


def other_check(scenario: Scenario) -> Scenario:
    """The coordination alone, its trigger checked the other way (witness <-> control
    tick): the physics feeds nothing back into gamma, so this gives the other counts."""
    other = copy.deepcopy(scenario)
    other.transport = None
    trigger = other.coordination.trigger
    trigger.check = "control_tick" if trigger.check == "witness" else "witness"
    return other


def run_scenario(scenario: Scenario, out_dir: str | Path | None = None, *,
                 progress: Callable[[float, float], None] | None = None) -> Outcome:
    """Runs a scenario and, if out_dir is given, writes its results there."""
    meshcat = None
    if scenario.transport is not None and scenario.transport.meshcat:
        from .visualization import make_meshcat
        meshcat = make_meshcat()
    run = simulate(scenario, progress=progress, meshcat=meshcat)
    whole = run.status != "interrupted"
    reference = None
    if whole and scenario.output.compare_continuous and \
            scenario.coordination.protocol != "continuous":
        reference = simulate(continuous_reference(scenario))
    result = summary(run)
    if reference is not None:
        result["continuous_reference"] = {
            "final_gamma": [float(g) for g in reference.final_gamma],
            "max_disagreement": max_disagreement(reference),
        }
    if scenario.transport is not None:
        result["transport"] = transport_summary(run)
        if whole and scenario.coordination.protocol == "self_triggered":
            other = simulate(other_check(scenario))
            result["broadcasts_by_check"] = {
                scenario.coordination.trigger.check: result["broadcasts"],
                other.scenario.coordination.trigger.check: [len(b) for b in other.broadcasts]}
    if scenario.network.model == "lossy":
        from .analysis.network import packet_summary
        result["packets"] = packet_summary(run)
    result["scenario"] = yaml_load(data=scenario.to_yaml())
    outcome = Outcome(run, reference, result, meshcat.StaticHtml() if meshcat else None)
    if out_dir is not None:
        write_results(out_dir, outcome)
    return outcome


def _atomic_write(path: Path, data: bytes):
    temporary = path.with_name(f".{path.name}.partial")
    with open(temporary, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(temporary, path)


def events_csv(run: Run) -> str:
    lines = ["uav,time,gamma"]
    for i, events in enumerate(run.broadcasts, start=1):
        if events is not None:
            lines += [f"{i},{float(t)!r},{float(g)!r}" for t, g in events]
    return "\n".join(lines) + "\n"


def cable_events_csv(run: Run) -> str:
    lines = ["time,cable,taut"]
    lines += [f"{float(t)!r},{int(c)},{int(k)}" for t, c, k in run.physics["cable_events"]]
    return "\n".join(lines) + "\n"


def table_one_markdown(summary: dict) -> str:
    lines = ["| UAV | mission duration (s) | 10 Hz continuous | self-triggered | reduction "
             "| paper: duration (s) | paper: broadcasts |", "|---|---|---|---|---|---|---|"]
    for row in summary["transport"]["table_I"]:
        reduction = "" if row["reduction"] is None else f"{100 * row['reduction']:.1f} %"
        lines.append(f"| {row['uav']} | {row['duration_s']:.1f} | {row['continuous_10Hz']} | "
                     f"{row['self_triggered']} | {reduction} | {row['paper_duration_s']} | "
                     f"{row['paper_broadcasts']} |")
    return "\n".join(lines) + "\n"


def _save_figures(out: Path, figures):
    import matplotlib.pyplot as plt
    for name, make in figures:
        fig = make()
        buffer = io.BytesIO()
        fig.savefig(buffer, format="png", dpi=120)
        plt.close(fig)
        _atomic_write(out / name, buffer.getvalue())


def write_results(out_dir: str | Path, outcome: Outcome) -> Path:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    run = outcome.run
    _atomic_write(out / "events.csv", events_csv(run).encode())
    arrays = dict(run.series)
    if outcome.reference is not None:
        arrays["continuous_t"] = outcome.reference.series["t"]
        arrays["continuous_gamma"] = outcome.reference.series["gamma"]
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    _atomic_write(out / "timeseries.npz", buffer.getvalue())
    _atomic_write(out / "scenario.yaml", run.scenario.to_yaml().encode())
    if run.physics is not None:
        buffer = io.BytesIO()
        np.savez_compressed(buffer, **run.physics)
        _atomic_write(out / "physics.npz", buffer.getvalue())
        _atomic_write(out / "cable_events.csv", cable_events_csv(run).encode())
        _atomic_write(out / "table1.md", table_one_markdown(outcome.summary).encode())
    if run.scenario.network.model == "lossy":
        from .analysis.network import COLUMNS, packet_log
        rows = [",".join(COLUMNS)] + [",".join(repr(float(v)) for v in r) for r in packet_log(run)]
        _atomic_write(out / "packets.csv", ("\n".join(rows) + "\n").encode())
    if outcome.replay_html is not None:
        _atomic_write(out / "replay.html", outcome.replay_html.encode())
    if run.scenario.output.figures:
        from .analysis import plots, transport_plots as tp
        figures = [("fig4_gamma.png", lambda: plots.figure_gamma(run, outcome.reference)),
                   ("fig5_broadcasts.png", lambda: plots.figure_broadcasts(run))]
        if run.physics is not None:
            figures = [("fig7_path_derivative.png", lambda: tp.figure_path_derivative(run)),
                       ("fig8_path_3d.png", lambda: tp.figure_path_3d(run)),
                       ("fig9_10_consensus.png", lambda: tp.figure_consensus(run)),
                       ("fig11_mu.png", lambda: tp.figure_mu(run)),
                       ("fig12_broadcasts.png", lambda: plots.figure_broadcasts(run)),
                       ("fig13_formation_error.png", lambda: tp.figure_errors(run)),
                       ("fig14_cables.png", lambda: tp.figure_cables(run))]
        _save_figures(out, figures)
    # Written last: a summary.json present means the rest is complete.
    _atomic_write(out / "summary.json", (json.dumps(outcome.summary, indent=2) + "\n").encode())
    return out
