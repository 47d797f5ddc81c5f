"""stcpf-drake: self-triggered cooperative path following as a Drake hybrid diagram.

A few lines from a notebook:

    from stcpf_drake import load_scenario, simulate
    run = simulate(load_scenario("paper_simulation"))
    run.broadcasts[0]        # (t_k, gamma(t_k)) of UAV 1
"""
from .builder import Built, Coordination, add_coordination, build, build_diagram
from .provenance import __version__
from .results import load_outcome, load_run, run_scenario
from .scenario import Scenario, ScenarioError, bundled_scenarios, load_scenario
from .simulation import Run, advance, make_simulator, simulate

__all__ = ["Built", "Coordination", "Run", "Scenario", "ScenarioError", "__version__",
           "add_coordination", "advance", "build",
           "build_diagram", "bundled_scenarios", "load_outcome", "load_run", "load_scenario",
           "make_simulator", "run_scenario", "simulate"]
