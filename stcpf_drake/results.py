"""Running a scenario end to end and saving what it produced.

`run_scenario` runs the scenario (and, for Fig. 4, the continuous protocol on
the same team) and `write_results` saves, each file atomically (written
beside its place, then renamed):

- events.csv       one row per broadcast: uav, time, gamma
- summary.json     the figures of merit and the scenario as loaded
- timeseries.npz   t, gamma, gamma_hat, mu, error, threshold, started (N x T)
- scenario.yaml    the scenario as loaded, ready to run again
- fig4_gamma.png, fig5_broadcasts.png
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

from .analysis.metrics import summary
from .scenario import Scenario
from .simulation import Run, simulate


@dataclasses.dataclass
class Outcome:
    run: Run
    reference: Run | None       # the continuous protocol on the same team, for Fig. 4
    summary: dict


def continuous_reference(scenario: Scenario) -> Scenario:
    """The same team under the continuous protocol (3), k_c = k."""
    reference = copy.deepcopy(scenario)
    reference.coordination.protocol = "continuous"
    return reference


def run_scenario(scenario: Scenario, out_dir: str | Path | None = None, *,
                 progress: Callable[[float, float], None] | None = None) -> Outcome:
    """Runs a scenario and, if out_dir is given, writes its results there."""
    run = simulate(scenario, progress=progress)
    reference = None
    if scenario.output.compare_continuous and scenario.coordination.protocol != "continuous":
        reference = simulate(continuous_reference(scenario))
    result = summary(run)
    if reference is not None:
        result["continuous_reference"] = {
            "final_gamma": [float(g) for g in reference.final_gamma],
            "max_disagreement": summary(reference)["max_disagreement"],
        }
    result["scenario"] = yaml_load(data=scenario.to_yaml())
    outcome = Outcome(run, reference, result)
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
    if run.scenario.output.figures:
        from .analysis.plots import figure_broadcasts, figure_gamma
        import matplotlib.pyplot as plt
        for name, fig in (("fig4_gamma.png", figure_gamma(run, outcome.reference)),
                          ("fig5_broadcasts.png", figure_broadcasts(run))):
            buffer = io.BytesIO()
            fig.savefig(buffer, format="png", dpi=120)
            plt.close(fig)
            _atomic_write(out / name, buffer.getvalue())
    # Written last: a summary.json present means the rest is complete.
    _atomic_write(out / "summary.json", (json.dumps(outcome.summary, indent=2) + "\n").encode())
    return out
