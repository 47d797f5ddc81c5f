"""The benchmarks load against the package as it is (their runs are long: they are run by
hand, and their results files are committed)."""
import importlib.util
import sys
from pathlib import Path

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
@pytest.mark.parametrize("clocks", [False, True], ids=["replayed_gamma", "mission_clocks"])
def test_the_transport_benchmarks_baselines_fly_the_whole_mission(clocks):
    """The physics-and-control baselines fly paper_experiment's 160 s, as the full run
    does (time_diagram raises if they stop short)."""
    from stcpf_drake import load_scenario
    bench = _bench("bench_transport")
    paper = load_scenario("paper_experiment")
    assert bench.time_diagram(bench.physics_and_control_diagram(paper, clocks=clocks),
                              paper.duration, paper) > 0.0
