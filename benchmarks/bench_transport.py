"""Benchmark of the transport: what the Python around the MultibodyPlant costs.

Prints, in one run, and rewrites results/transport.json (medians over --repeats, the runs
of every repeat interleaved so that a shared machine's noise falls on all alike):

- the plant-only floor: the same plant (three quadrotors, the payload on the ground) with
  no Python system, its rotors driven by a C++ hover law (constant thrust m g / 4);
- the physics and control side alone: the plant with the cables, the drag, the path
  followers, the velocity trackers, the desired paths and the loggers, each UAV's gamma
  replayed by a C++ source instead of the coordination; and the same with gamma from the
  coordination's mission clocks (closed form, mu_i replayed and held at the log period);
- paper_experiment (160 s) and transport_six (140 s) with massless cables, and
  paper_experiment with 8-bead cables: each as wall time, real-time factor and ratio to
  the floor; the coordination's share is paper_experiment less the physics and control;
  paper_experiment is also run in the team layout (one set of coordination systems for
  the three UAVs, each UAV's flight in a sub-diagram of its own; transport_six, of six
  UAVs, runs in it by default), which flies the same flight bit for bit;
- what runs after the flight in `stcpf-drake run`: the second simulation of the
  coordination (the other trigger check) and the figures;
- event-time accuracy: the broadcasts of the full run against the coordination alone
  (the physics feeds nothing back into gamma), and the integrator steps (none: the
  Diagram has no continuous state).

    python benchmarks/bench_transport.py [--repeats 3] [--step-study]

--step-study also runs paper_experiment at a 5 ms plant step and compares the flights.
"""
from __future__ import annotations

import argparse
import copy
import json
import statistics
import tempfile
import time
from importlib.metadata import version
from pathlib import Path

import numpy as np
from pydrake.multibody.plant import ExternallyAppliedSpatialForceMultiplexer, Propeller
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (ConstantVectorSource, TrajectorySource, VectorLogSink,
                                        ZeroOrderHold)
from pydrake.trajectories import PiecewisePolynomial

from stcpf_drake import load_scenario, simulate
from stcpf_drake.control.flight import add_flight
from stcpf_drake.builder import isolation_window
from stcpf_drake.coordination import MissionClocks, make_groups
from stcpf_drake.physics import GRAVITY, add_transport_plant
from stcpf_drake.physics.assembly import add_physics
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
    """The plant alone, its rotors at a constant m g / 4 (a C++ hover law)."""
    builder = DiagramBuilder()
    physics = add_transport_plant(builder, scenario)
    hover = np.full(4, physics.model.mass * GRAVITY / 4.0)
    _rotors(builder, physics, lambda i: builder.AddSystem(
        ConstantVectorSource(hover)).get_output_port())
    return builder.Build()


def coordinated_clocks(scenario):
    """gamma_i(t) of the coordination alone (the physics feeds nothing back into gamma),
    sampled at the log period: per UAV a first-order hold through the samples."""
    run = simulate(coordination_alone(scenario))
    if run.status != "completed":
        raise RuntimeError(f"the coordination alone did not complete: {run.message}")
    t = run.series["t"]
    return [PiecewisePolynomial.FirstOrderHold(t, gamma[None, :]) for gamma in run.series["gamma"]]


def physics_and_control_diagram(scenario, clocks=False):
    """The transport's physics and flight systems without the coordination: each UAV's
    gamma_i and d gamma_i/dt from a C++ TrajectorySource replaying the coordination's
    gamma_i(t) (`coordinated_clocks`), so that the team flies the mission as in the full
    run. With `clocks`, gamma_i comes from the coordination's own mission clock
    (`MissionClocks` of the UAV's group of one, eq. 2, in closed form), its mu_i the
    replayed rate less 1, and its packet (gamma_i(s), s, 1) and mu_i's date s held by C++
    ZeroOrderHolds at the log period (so the clock integrates mu_i from each sample s and
    its inputs change at the log period, not at every step)."""
    builder = DiagramBuilder()
    physics = add_physics(builder, scenario)
    plant = physics.plant
    forces = []
    groups = make_groups(scenario.graph(), scenario.team.start_times, "per_uav")
    period = scenario.output.log_period
    for uav, gamma_of_t in enumerate(coordinated_clocks(scenario), start=1):
        sub = DiagramBuilder()
        rate_of_t = gamma_of_t.derivative(1)
        rate = sub.AddSystem(TrajectorySource(rate_of_t))
        if clocks:
            clock = sub.AddSystem(MissionClocks(groups[uav - 1]))
            t = rate_of_t.get_segment_times()
            mu = PiecewisePolynomial.ZeroOrderHold(t, np.vstack([
                [rate_of_t.value(s)[0, 0] - 1.0 for s in t], np.zeros(len(t))]))
            now = PiecewisePolynomial.FirstOrderHold([t[0], t[-1]], [[t[0], t[-1]]])
            packet = PiecewisePolynomial.FirstOrderHold(t, np.vstack([
                [gamma_of_t.value(s)[0, 0] for s in t], t, np.ones(len(t))]))
            for name, source, width in (("mu_affine", mu, 2), ("mu_since", now, 1),
                                        ("packets", packet, 3)):
                held = sub.AddSystem(ZeroOrderHold(period, width))   # held at the log period
                sub.Connect(sub.AddSystem(TrajectorySource(source)).get_output_port(),
                            held.get_input_port())
                sub.Connect(held.get_output_port(), clock.GetInputPort(name))
            zero = sub.AddSystem(ConstantVectorSource([0.0]))   # the integrals from s
            for name in ("mu_area", "sampled_area"):
                sub.Connect(zero.get_output_port(), clock.GetInputPort(name))
            gamma = clock.GetOutputPort("gamma")
        else:
            gamma = sub.AddSystem(TrajectorySource(gamma_of_t)).get_output_port()
        telemetry, _ = add_flight(sub, scenario, physics, uav, gamma, rate.get_output_port())
        for name, port in telemetry.items():
            log = sub.AddSystem(VectorLogSink(port.size(), scenario.output.log_period))
            sub.Connect(port, log.get_input_port())
        member = builder.AddSystem(sub.Build())
        builder.Connect(plant.get_state_output_port(plant.GetModelInstanceByName(f"uav{uav}")),
                        member.GetInputPort("uav_state"))
        builder.Connect(plant.get_body_poses_output_port(), member.GetInputPort("body_poses"))
        forces.append(member.GetOutputPort("rotor_forces"))
    mux = builder.AddSystem(ExternallyAppliedSpatialForceMultiplexer(len(forces)))
    for k, port in enumerate(forces):
        builder.Connect(port, mux.get_input_port(k))
    builder.Connect(mux.get_output_port(), plant.get_applied_spatial_force_input_port())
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


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--step-study", action="store_true")
    args = parser.parse_args()
    paper = load_scenario("paper_experiment")
    six = load_scenario("transport_six")
    beads = load_scenario("paper_experiment", overrides=BEADS)
    team = load_scenario("paper_experiment", overrides={"team.layout": "team"})
    cases = {
        "floor": (paper.duration, lambda: time_diagram(floor_diagram(paper), paper.duration)),
        "physics_and_control": (paper.duration, lambda: time_diagram(
            physics_and_control_diagram(paper), paper.duration, paper)),
        "physics_and_control_with_clocks": (paper.duration, lambda: time_diagram(
            physics_and_control_diagram(paper, clocks=True), paper.duration, paper)),
        "paper_experiment": (paper.duration, lambda: completed(paper)),
        "paper_experiment_team_layout": (paper.duration, lambda: completed(team)),
        "transport_six": (six.duration, lambda: completed(six)),
        "paper_experiment_8_beads": (beads.duration, lambda: completed(beads)),
    }
    walls = {name: [] for name in cases}
    for _ in range(args.repeats):
        for name, (_, run) in cases.items():
            walls[name].append(run())
    floor = statistics.median(walls["floor"])
    results = {"drake": version("drake"), "plant_time_step_s": paper.transport.plant.time_step,
               "repeats": args.repeats, "runs": {}}
    for name, (duration, _) in cases.items():
        wall = statistics.median(walls[name])
        results["runs"][name] = {
            "simulated_s": duration, "wall_time_s_median": wall, "wall_time_s_all": walls[name],
            "realtime_factor": duration / wall,
            "ratio_to_floor": wall / floor * paper.duration / duration}
    runs = results["runs"]
    results["coordination_share_s"] = (runs["paper_experiment"]["wall_time_s_median"]
                                       - runs["physics_and_control"]["wall_time_s_median"])
    results["coordination_share_clocks_s"] = (
        runs["physics_and_control_with_clocks"]["wall_time_s_median"]
        - runs["physics_and_control"]["wall_time_s_median"])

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

    if args.step_study:
        fine = copy.deepcopy(paper)
        fine.transport.plant.time_step = fine.transport.control.inner_period = 0.005
        fine_run = simulate(fine)
        results["time_step_5ms"] = {
            "wall_time_s": fine_run.wall_time,
            "max_uav_position_difference_m": float(np.max(np.abs(
                fine_run.physics["uav_position"] - run.physics["uav_position"]))),
            "max_payload_position_difference_m": float(np.max(np.abs(
                fine_run.physics["payload_position"] - run.physics["payload_position"])))}

    out = HERE / "results" / "transport.json"
    out.write_text(json.dumps(results, indent=2) + "\n")
    print(f"medians of {args.repeats} runs, plant step {paper.transport.plant.time_step * 1e3:g} ms")
    for name, r in runs.items():
        print(f"{name:26s} {r['simulated_s']:5.0f} s simulated: {r['wall_time_s_median']:6.2f} s "
              f"wall, {r['realtime_factor']:5.1f}x real time, {r['ratio_to_floor']:4.2f}x the "
              "floor (per simulated second)")
    print(f"coordination's share of paper_experiment: {results['coordination_share_s']:.2f} s "
          "(paper_experiment less the physics and control side), of which "
          f"{results['coordination_share_clocks_s']:.2f} s the mission clocks' Python at every "
          "plant step (the physics and control with the mission clocks)")
    after = results["after_the_flight_s"]
    print(f"after the flight: the coordination again with the other trigger check "
          f"{after['coordination_with_the_other_check']:.2f} s; files and figures "
          f"{after['files_and_figures']:.2f} s")
    print(f"{results['simulator_steps']} Simulator steps, {results['integrator_steps']} "
          "integrator steps (the Diagram has no continuous state); broadcasts "
          f"{results['broadcasts']} within "
          f"{results['event_time_difference_to_coordination_alone_s']:.1e} s of the "
          f"coordination alone (isolation window {results['isolation_window_s']:.0e} s)")
    if args.step_study:
        f = results["time_step_5ms"]
        print(f"5 ms plant step: {f['wall_time_s']:.1f} s wall; UAV positions within "
              f"{f['max_uav_position_difference_m']:.2f} m of the 10 ms run, payload within "
              f"{f['max_payload_position_difference_m']:.2f} m")
    print(f"wrote {out.relative_to(HERE.parent)}")


if __name__ == "__main__":
    main()
