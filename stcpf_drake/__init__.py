"""stcpf-drake: self-triggered cooperative path following as a Drake hybrid diagram.

A few lines from a notebook:

    from stcpf_drake import load_scenario, simulate
    run = simulate(load_scenario("paper_simulation"))
    run.broadcasts[0]        # (t_k, gamma(t_k)) of UAV 1
"""
from .builder import build_diagram
from .provenance import __version__
from .results import load_outcome, load_run, run_scenario
from .scenario import Scenario, ScenarioError, bundled_scenarios, load_scenario
from .simulation import Run, simulate

__all__ = ["Run", "Scenario", "ScenarioError", "__version__", "build_diagram",
           "bundled_scenarios", "load_outcome", "load_run", "load_scenario", "run_scenario",
           "simulate"]
