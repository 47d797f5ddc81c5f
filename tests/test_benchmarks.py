"""The benchmarks load against the package as it is (their runs are long: they are run by
hand, and their results files are committed)."""
import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

BENCH_DIR = Path(__file__).resolve().parent.parent / "benchmarks"
BENCHMARKS = sorted(BENCH_DIR.glob("bench_*.py"))


def _bench(name):
    spec = importlib.util.spec_from_file_location(name, BENCH_DIR / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("path", BENCHMARKS, ids=lambda p: p.stem)
def test_a_benchmark_loads_and_describes_itself(path):
    module = _bench(path.stem)
    assert callable(module.main) and f"python benchmarks/{path.name}" in module.__doc__


def test_the_transport_benchmark_refuses_a_baseline_that_stops_short():
    """A baseline run that a fault ends early is an error, not a shorter wall time."""
    from stcpf_drake import load_scenario
    bench = _bench("bench_transport")
    paper = load_scenario("paper_experiment", overrides={
        "faults.cable_breaks": "[{cable: 1, at: 1.0}]", "faults.on_cable_break": "stop"})
    with pytest.raises(RuntimeError, match="short of 160 s"):
        bench.time_diagram(bench.physics_and_control_diagram(paper), paper.duration, paper)


@pytest.mark.slow
def test_the_transport_benchmarks_baseline_flies_the_full_runs_mission():
    """The physics-and-control baseline (the team's gamma replayed from the coordination
    alone, held first-order between log samples) flies paper_experiment's 160 s as the
    full run does: every UAV ends within 0.1 mm of where the full run's ends (5e-6 m
    measured: the hold's error)."""
    from pydrake.systems.analysis import Simulator
    from stcpf_drake import load_scenario, simulate
    from stcpf_drake.physics.assembly import uav_bodies
    bench = _bench("bench_transport")
    paper = load_scenario("paper_experiment", overrides={"team.layout": "team"})
    diagram = bench.physics_and_control_diagram(paper)
    simulator = Simulator(diagram)
    simulator.AdvanceTo(paper.duration)
    plant = diagram.GetSubsystemByName("plant")
    context = plant.GetMyContextFromRoot(simulator.get_context())
    ends = np.array([body.EvalPoseInWorld(context).translation()
                     for body in uav_bodies(plant, paper.n)])
    full = simulate(paper).physics["uav_position"][:, :, -1]
    assert np.abs(ends - full).max() < 1e-4, np.abs(ends - full).max()


def test_the_sensitivity_study_perturbs_by_its_delta_and_measures_spreads():
    """benchmarks/sensitivity.py: each perturbation moves the scenario by `delta` in the
    one key it names, a figure's spread is the largest less the smallest of its runs, and
    a scenario run twice gives the same figures (so a spread is the perturbation's)."""
    import copy
    from stcpf_drake import load_scenario
    bench = _bench("sensitivity")
    assert callable(bench.main) and "python benchmarks/sensitivity.py" in bench.__doc__
    shipped = load_scenario("paper_experiment")
    perturbations = bench.perturbations(shipped, 1e-12)
    assert len(perturbations) == 1 + 9 + 2 + 3
    moved = copy.deepcopy(shipped)
    perturbations["UAV 2 y +1e-12 m"](moved)
    assert moved.transport.formation[1][1] - shipped.transport.formation[1][1] == \
        pytest.approx(1e-12, rel=1e-3)
    assert moved.transport.formation[0] == shipped.transport.formation[0]
    moved = copy.deepcopy(shipped)
    perturbations["UAV 3 start +1e-12 s"](moved)
    assert moved.team.start_times[2] - shipped.team.start_times[2] == pytest.approx(1e-12,
                                                                                   rel=1e-3)
    table = bench.spreads({"as shipped": {"a": 1.0, "b": 2, "c": None},
                           "x": {"a": 1.5, "b": 2, "c": None}, "y": {"a": 0.75, "b": 2}})
    assert table == {"a": {"shipped": 1.0, "min": 0.75, "max": 1.5, "spread": 0.75},
                     "b": {"shipped": 2, "min": 2, "max": 2, "spread": 0}}
    short = load_scenario("paper_simulation", overrides={"duration": "8"})
    assert bench.figures(short) == bench.figures(copy.deepcopy(short))   # runs repeat
