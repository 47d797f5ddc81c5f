"""Benchmark of the transport: what the Python around the MultibodyPlant costs.

Prints, in one run, and rewrites results/transport.json (medians over --repeats, the runs
of every repeat interleaved so that a shared machine's noise falls on all alike):

- the plant-only floors: each team's plant (three quadrotors, and transport_six's six,
  the payload on the ground) with no Python system, its rotors driven by a C++ hover law
  (constant thrust m g / 4); every case is measured against the floor of its own team
  at its own plant step (the 8-bead flight against the three-UAV plant at the bead
  model's sub-step: its beads are the cables' system's state, not bodies of the plant);
- the physics and control side alone: the plant with the cables, the drag, the team's
  flight systems (the desired paths, path followers, velocity trackers and rotors, one
  of each as the team layout has them) and their loggers, the team's gamma replayed by
  a C++ source instead of the coordination;
- paper_experiment (160 s) in both layouts (per_uav: the paper's per-UAV sub-diagrams;
  team: the team's coordination one system, its flight one system of each kind; the same
  flight bit for bit), transport_six (140 s, six UAVs, team layout) and paper_experiment
  with 8-bead cables in both layouts: each as wall time, real-time factor and ratio to its
  floor; the coordination's share is the team layout's run less the physics and control;
- where a plant step of paper_experiment in the team layout goes (cProfile, by file);
- what runs after the flight in `stcpf-drake run`: the second simulation of the
  coordination (the other trigger check) and the figures;
- event-time accuracy: the broadcasts of the full run against the coordination alone
  (the physics feeds nothing back into gamma), and the integrator steps (none: the
  Diagram has no continuous state).

    python benchmarks/bench_transport.py [--repeats 3] [--cases NAME ...]

--cases times only the cases named (and the floors they are measured against) and prints
their medians, writing no results file: e.g. `--cases paper_experiment_8_beads_team_layout`.

What the plant step does to the flight's figures is benchmarks/step_study.py's.
"""
from __future__ import annotations

import argparse
import copy
import cProfile
import json
import pstats
import statistics
import tempfile
import time
from importlib.metadata import version
from pathlib import Path

import numpy as np
from pydrake.multibody.plant import ExternallyAppliedSpatialForceMultiplexer, Propeller
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, TrajectorySource, VectorLogSink
from pydrake.trajectories import PiecewisePolynomial

from stcpf_drake import load_scenario, simulate
from stcpf_drake.control.flight import add_flight, fly_in_plant
from stcpf_drake.builder import isolation_window
from stcpf_drake.physics import GRAVITY, add_transport_plant
from stcpf_drake.physics.assembly import add_physics
from stcpf_drake.physics.config import plant_config
from stcpf_drake.results import coordination_alone, other_check, run_scenario, write_results

HERE = Path(__file__).resolve().parent
BEADS = {"transport.cable.model": "!Beads {segments: 8}"}


def _rotors(builder, physics, hover_law):
    """Each UAV's Propeller, its command from hover_law(i) (an output port), its forces
    multiplexed into the plant."""
    plant = physics.plant
    mux = builder.AddSystem(ExternallyAppliedSpatialForceMultiplexer(len(physics.uavs)))
    for i in range(len(physics.uavs)):
        rotors = builder.AddSystem(Propeller(physics.rotors(i)))
        builder.Connect(hover_law(i), rotors.get_command_input_port())
        builder.Connect(plant.get_body_poses_output_port(), rotors.get_body_poses_input_port())
        builder.Connect(rotors.get_spatial_forces_output_port(), mux.get_input_port(i))
    builder.Connect(mux.get_output_port(), plant.get_applied_spatial_force_input_port())


def floor_diagram(scenario):
    """The scenario's plant alone (its team, the payload on the ground), its rotors at a
    constant m g / 4 (a C++ hover law)."""
    builder = DiagramBuilder()
    physics = add_transport_plant(builder, scenario, plant_config(
        scenario.transport, scenario.n, scenario.duration))
    hover = np.full(4, physics.model.mass * GRAVITY / 4.0)
    _rotors(builder, physics, lambda i: builder.AddSystem(
        ConstantVectorSource(hover)).get_output_port())
    return builder.Build()


def coordinated_clocks(scenario):
    """gamma(t) of the team under the coordination alone (the physics feeds nothing back
    into gamma), sampled at the log period: a first-order hold through the samples, a row
    a UAV."""
    run = simulate(coordination_alone(scenario))
    if run.status != "completed":
        raise RuntimeError(f"the coordination alone did not complete: {run.message}")
    return PiecewisePolynomial.FirstOrderHold(run.series["t"], run.series["gamma"])


def physics_and_control_diagram(scenario):
    """The transport's physics and the team's flight systems (as the team layout has them,
    one of each, `control.flight.add_flight`) without the coordination: the team's gamma
    and d gamma/dt from C++ TrajectorySources replaying the coordination's gamma(t)
    (`coordinated_clocks`), so that the team flies the mission as in the full run."""
    builder = DiagramBuilder()
    physics = add_physics(builder, scenario)
    gamma_of_t = coordinated_clocks(scenario)
    gamma, rate = (builder.AddSystem(TrajectorySource(trajectory))
                   for trajectory in (gamma_of_t, gamma_of_t.derivative(1)))
    uavs = list(range(1, scenario.n + 1))
    telemetry, ports = add_flight(builder, scenario, physics, uavs, gamma.get_output_port(),
                                  rate.get_output_port())
    for port in telemetry.values():
        log = builder.AddSystem(VectorLogSink(port.size(), scenario.output.log_period))
        builder.Connect(port, log.get_input_port())
    fly_in_plant(builder, physics, uavs, ports)
    return builder.Build()


def time_diagram(diagram, duration: float, scenario=None) -> float:
    """Wall time of AdvanceTo(duration); with a scenario, its Simulator settings. A run
    that ends early (a fault the cables' monitor found) is an error, not a shorter time."""
    simulator = Simulator(diagram)
    if scenario is not None:
        ApplySimulatorConfig(scenario.simulator, simulator)
        simulator.get_mutable_context().SetAccuracy(scenario.simulator.accuracy)
    simulator.Initialize()
    start = time.perf_counter()
    status = simulator.AdvanceTo(duration)
    wall = time.perf_counter() - start
    if simulator.get_context().get_time() < duration:
        raise RuntimeError(f"the run ended at t = {simulator.get_context().get_time():g} s, "
                           f"short of {duration:g} s: {status.message()}")
    return wall


def completed(scenario) -> float:
    """Wall time of `simulate(scenario)`, which must complete."""
    run = simulate(scenario)
    if run.status != "completed":
        raise RuntimeError(f"{run.status} at t = {run.t_end:g} s: {run.message}")
    return run.wall_time


def step_profile(scenario) -> dict[str, float]:
    """Microseconds a plant step of `simulate(scenario)`, by where the time goes (cProfile's
    own time of each function, summed by the file it is in; `Simulator (C++)` is the
    Simulator's own time: the plant, Drake's framework and its C++ systems). cProfile's
    hooks cost time of their own, so the Python shares read high."""
    profiler = cProfile.Profile()
    profiler.enable()
    run = simulate(scenario)
    profiler.disable()
    steps = scenario.duration / scenario.transport.plant.time_step
    by_place = {}
    for (path, _, name), (_, _, own, _, _) in pstats.Stats(profiler).stats.items():
        if "stcpf_drake" in path:
            place = path.split("stcpf_drake/")[-1]
        elif name.startswith("<built-in method pydrake.systems.analysis.AdvanceTo"):
            place = "Simulator (C++)"
        else:
            place = "pydrake's bindings, numpy and Python"
        by_place[place] = by_place.get(place, 0.0) + own
    del run
    return {place: 1e6 * seconds / steps for place, seconds in
            sorted(by_place.items(), key=lambda item: -item[1])}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--cases", nargs="+", metavar="NAME",
                        help="time only these cases and their floors; no results file")
    args = parser.parse_args()
    paper = load_scenario("paper_experiment")
    six = load_scenario("transport_six")
    beads = load_scenario("paper_experiment", overrides=BEADS)
    beads_team = load_scenario("paper_experiment", overrides={**BEADS, "team.layout": "team"})
    team = load_scenario("paper_experiment", overrides={"team.layout": "team"})
    # name: (simulated s, the floor it is measured against, the run)
    cases = {
        "floor": (paper.duration, None, lambda: time_diagram(floor_diagram(paper),
                                                             paper.duration)),
        "floor_six": (six.duration, None, lambda: time_diagram(floor_diagram(six),
                                                               six.duration)),
        "floor_beads": (beads.duration, None, lambda: time_diagram(floor_diagram(beads),
                                                                   beads.duration)),
        "physics_and_control": (paper.duration, "floor", lambda: time_diagram(
            physics_and_control_diagram(paper), paper.duration, paper)),
        "paper_experiment": (paper.duration, "floor", lambda: completed(paper)),
        "paper_experiment_team_layout": (paper.duration, "floor", lambda: completed(team)),
        "transport_six": (six.duration, "floor_six", lambda: completed(six)),
        "paper_experiment_8_beads": (beads.duration, "floor_beads",
                                     lambda: completed(beads)),
        "paper_experiment_8_beads_team_layout": (beads_team.duration, "floor_beads",
                                                 lambda: completed(beads_team)),
    }
    if args.cases:
        unknown = sorted(set(args.cases) - set(cases))
        if unknown:
            parser.error(f"no case {', '.join(unknown)}; the cases: {', '.join(cases)}")
        keep = set(args.cases) | {cases[name][1] or name for name in args.cases}
        cases = {name: case for name, case in cases.items() if name in keep}
    walls = {name: [] for name in cases}
    for _ in range(args.repeats):
        for name, (_, _, run) in cases.items():
            walls[name].append(run())
    results = {"drake": version("drake"), "plant_time_step_s": paper.transport.plant.time_step,
               "repeats": args.repeats, "runs": {}}
    for name, (duration, floor, _) in cases.items():
        wall = statistics.median(walls[name])
        results["runs"][name] = {
            "simulated_s": duration, "wall_time_s_median": wall, "wall_time_s_all": walls[name],
            "realtime_factor": duration / wall, "floor": floor or name,
            "ratio_to_floor": wall / statistics.median(walls[floor or name])}
    runs = results["runs"]
    print(f"medians of {args.repeats} runs, plant step "
          f"{paper.transport.plant.time_step * 1e3:g} ms")
    for name, r in runs.items():
        print(f"{name:36s} {r['simulated_s']:5.0f} s simulated: {r['wall_time_s_median']:6.2f} s "
              f"wall, {r['realtime_factor']:5.1f}x real time, {r['ratio_to_floor']:4.2f}x "
              f"{r['floor']}")
    if args.cases:
        return
    results["coordination_share_s"] = (runs["paper_experiment_team_layout"]["wall_time_s_median"]
                                       - runs["physics_and_control"]["wall_time_s_median"])
    results["per_plant_step_us"] = step_profile(team)

    run = simulate(paper)
    stats = run.statistics
    results["simulator_steps"] = stats["simulator_steps"]
    results["integrator_steps"] = stats["integrator_steps"]   # 0: no continuous state
    results["broadcasts"] = [len(b) for b in run.broadcasts]
    reference = simulate(coordination_alone(paper))
    results["isolation_window_s"] = isolation_window(paper)
    results["event_time_difference_to_coordination_alone_s"] = max(
        float(np.max(np.abs(a[:, 0] - b[:, 0]))) for a, b in zip(run.broadcasts,
                                                                   reference.broadcasts))
    start = time.perf_counter()
    simulate(other_check(paper))
    second = time.perf_counter() - start
    outcome = run_scenario(copy.deepcopy(paper))
    with tempfile.TemporaryDirectory() as folder:
        start = time.perf_counter()
        write_results(folder, outcome)
        files = time.perf_counter() - start
    results["after_the_flight_s"] = {"coordination_with_the_other_check": second,
                                     "files_and_figures": files}

    out = HERE / "results" / "transport.json"
    out.write_text(json.dumps(results, indent=2) + "\n")
    print(f"coordination's share of paper_experiment in the team layout: "
          f"{results['coordination_share_s']:.2f} s (less the physics and control side)")
    print("a plant step of paper_experiment in the team layout, under cProfile:")
    steps = results["per_plant_step_us"]
    for place, us in steps.items():
        if us >= 1.0:
            print(f"  {us:7.1f} us  {place}")
    print(f"  {sum(us for us in steps.values() if us < 1.0):7.1f} us  the rest")
    after = results["after_the_flight_s"]
    print(f"after the flight: the coordination again with the other trigger check "
          f"{after['coordination_with_the_other_check']:.2f} s; files and figures "
          f"{after['files_and_figures']:.2f} s")
    print(f"{results['simulator_steps']} Simulator steps, {results['integrator_steps']} "
          "integrator steps (the Diagram has no continuous state); broadcasts "
          f"{results['broadcasts']} within "
          f"{results['event_time_difference_to_coordination_alone_s']:.1e} s of the "
          f"coordination alone (isolation window {results['isolation_window_s']:.0e} s)")
    print(f"wrote {out.relative_to(HERE.parent)}")


if __name__ == "__main__":
    main()
