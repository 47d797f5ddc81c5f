"""Benchmark of the whole transport, paper_experiment (160 s, MultibodyPlant).

Prints and rewrites results/transport.json:
- the median wall time of the 160 s run (and the real-time factor);
- the cost split under cProfile: Drake's C++ (plant, framework), and the Python of the
  coordination, the controllers, the cables and drag, and the run loop;
- how many integrator steps went to witness isolation;
- event-time accuracy: the isolation window, and the broadcasts of the full run against
  the coordination alone (the physics feeds nothing back into gamma);
- the plant's time step: 10 ms against 5 ms (wall time, largest difference in position);
- a continuous plant (time_step 0, error control) over the first seconds, for comparison.

    python benchmarks/bench_transport.py [--repeats 3]
"""
from __future__ import annotations

import argparse
import copy
import cProfile
import json
import pstats
import statistics
import time
from importlib.metadata import version
from pathlib import Path

import numpy as np

from stcpf_drake import load_scenario, simulate
from stcpf_drake.simulation import isolation_window

HERE = Path(__file__).resolve().parent
GROUPS = {"coordination": "stcpf_drake/coordination", "controllers": "stcpf_drake/control",
          "mission reference": "stcpf_drake/mission", "cables, drag": "stcpf_drake/physics",
          "run loop, logs": "stcpf_drake/simulation"}


def timed(scenario):
    start = time.perf_counter()
    run = simulate(scenario)
    return run, time.perf_counter() - start


def cost_split(scenario) -> dict:
    profile = cProfile.Profile()
    profile.enable()
    simulate(scenario)
    profile.disable()
    stats = pstats.Stats(profile).stats
    total = sum(v[2] for v in stats.values())      # tottime of every function
    split = {name: 0.0 for name in GROUPS}
    split["Drake C++ (plant, rotors, framework) and bindings"] = 0.0
    for (filename, _, function), value in stats.items():
        group = next((g for g, folder in GROUPS.items() if folder in filename), None)
        if group is None:
            group = "Drake C++ (plant, rotors, framework) and bindings" \
                if "pydrake" in filename or filename == "~" else "numpy and other Python"
            split.setdefault(group, 0.0)
        split[group] += value[2]
    return {k: v / total for k, v in sorted(split.items(), key=lambda kv: -kv[1])}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    scenario = load_scenario("paper_experiment")
    results = {"scenario": "paper_experiment", "drake": version("drake"),
               "plant_time_step_s": scenario.transport.plant.time_step}
    runs = [timed(scenario) for _ in range(args.repeats)]
    run = runs[0][0]
    walls = [w for _, w in runs]
    results["wall_time_s_median"] = statistics.median(walls)
    results["wall_time_s_all"] = walls
    results["realtime_factor"] = scenario.duration / statistics.median(walls)
    stats = run.statistics
    results["simulator_steps"] = stats["simulator_steps"]
    results["isolation_integrator_steps"] = stats["integrator_steps"] - stats["simulator_steps"]
    results["broadcasts"] = [len(b) for b in run.broadcasts]
    results["cost_split"] = cost_split(scenario)

    alone = copy.deepcopy(scenario)
    alone.transport = None
    reference = simulate(alone)
    results["isolation_window_s"] = isolation_window(scenario)
    results["event_time_difference_to_coordination_alone_s"] = max(
        float(np.max(np.abs(a[:, 0] - b[:, 0]))) for a, b in zip(run.broadcasts,
                                                                   reference.broadcasts))

    fine = copy.deepcopy(scenario)
    fine.transport.plant.time_step = fine.transport.control.inner_period = 0.005
    fine_run, fine_wall = timed(fine)
    results["time_step_5ms"] = {
        "wall_time_s": fine_wall,
        "max_uav_position_difference_m": float(np.max(np.abs(
            fine_run.physics["uav_position"] - run.physics["uav_position"]))),
        "max_payload_position_difference_m": float(np.max(np.abs(
            fine_run.physics["payload_position"] - run.physics["payload_position"])))}

    continuous = copy.deepcopy(scenario)
    continuous.duration = 2.0
    continuous.team.start_times = [1.0, 1.5, 1.9]
    continuous.transport.plant.time_step = 0.0
    continuous.transport.plant.stiction_tolerance = 1e-2
    continuous.simulator.accuracy = 1e-3
    _, continuous_wall = timed(continuous)
    short = copy.deepcopy(continuous)
    short.transport.plant = copy.deepcopy(scenario.transport.plant)
    short.simulator = copy.deepcopy(scenario.simulator)
    _, discrete_wall = timed(short)
    results["continuous_plant_first_2s"] = {
        "wall_time_s": continuous_wall, "discrete_plant_wall_time_s": discrete_wall,
        "slowdown": continuous_wall / discrete_wall,
        "settings": "time_step 0, point contact, stiction_tolerance 1e-2, accuracy 1e-3"}

    out = HERE / "results" / "transport.json"
    out.write_text(json.dumps(results, indent=2) + "\n")
    print(f"paper_experiment, 160 s: median {results['wall_time_s_median']:.2f} s wall over "
          f"{args.repeats} runs ({results['realtime_factor']:.1f}x real time), "
          f"plant time step {results['plant_time_step_s'] * 1000:g} ms; "
          f"broadcasts {results['broadcasts']}")
    print("cost split (cProfile, share of Python-visible time): " + "; ".join(
        f"{k} {100 * v:.0f} %" for k, v in results["cost_split"].items()))
    print(f"witness isolation: {results['isolation_integrator_steps']} extra integrator steps "
          f"over {results['simulator_steps']} Simulator steps")
    print(f"events: isolation window {results['isolation_window_s']:.0e} s; broadcasts within "
          f"{results['event_time_difference_to_coordination_alone_s']:.1e} s of the "
          "coordination alone")
    f = results["time_step_5ms"]
    print(f"5 ms plant step: {f['wall_time_s']:.1f} s wall; UAV positions within "
          f"{f['max_uav_position_difference_m']:.2f} m of the 10 ms run, payload within "
          f"{f['max_payload_position_difference_m']:.2f} m")
    c = results["continuous_plant_first_2s"]
    print(f"continuous plant, first 2 s: {c['wall_time_s']:.1f} s wall against "
          f"{c['discrete_plant_wall_time_s']:.2f} s discrete ({c['slowdown']:.0f}x slower)")
    print(f"wrote {out.relative_to(HERE.parent)}")


if __name__ == "__main__":
    main()
