"""Running many scenarios at once, in local processes.

Each run needs only its scenario (sent as YAML text), not a Drake object, so a run is a
plain function of a string and any process pool can take it.
"""
from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor

from .analysis.metrics import summary
from .scenario import Scenario, load_scenario
from .simulation import simulate


def run_yaml(scenario_yaml: str) -> dict:
    """Simulates the scenario written in `scenario_yaml` and returns its summary."""
    return summary(simulate(load_scenario(None, data=scenario_yaml)))


def run_many(scenarios: list[Scenario], workers: int | None = None) -> list[dict]:
    """The summaries of `scenarios`, in order, computed by `workers` processes
    (default: one per core)."""
    texts = [s.to_yaml() for s in scenarios]
    workers = workers or os.cpu_count() or 1
    if workers == 1:
        return [run_yaml(t) for t in texts]
    with ProcessPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(run_yaml, texts))
