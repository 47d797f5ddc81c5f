"""Benchmarks of large teams and sweeps.

Prints and rewrites results/scaling.json:
- the coordination alone for N UAVs on a random geometric graph (radius about the
  connectivity threshold, starts spread over 5 s; RK2 at a fixed step, exact for the
  clocks, and the team's log at 10 Hz, as in the bundled `scaling` study): wall time,
  broadcasts, broadcasts per wall second and the cost per broadcast, for N in --sizes,
  with the mean neighbourhood size and the cost ratios to the smallest team;
- the cost of one change of time on each Diagram (`SetTime`, in microseconds), and the
  Simulator steps and eq. (5) witness evaluations per broadcast;
- a 64-point sweep (paper_simulation over 8 alpha x 8 beta) with 1 and 2 workers.

    python benchmarks/bench_scaling.py [--sizes 3 10 30 100] [--duration 60]
"""
from __future__ import annotations

import argparse
import json
import math
import tempfile
import time
from pathlib import Path

from stcpf_drake import ScenarioError, build_diagram, load_scenario, simulate
from stcpf_drake.coordination import SelfTriggeredBroadcaster
from stcpf_drake.sweep import run_sweep

HERE = Path(__file__).resolve().parent
SWEEP = """
base: paper_simulation
overrides: {output.compare_continuous: false}
grid:
  coordination.trigger.alpha: [0.2, 0.3, 0.4, 0.5, 0.6, 0.8, 1.0, 1.2]
  coordination.trigger.beta: [0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0]
"""


def team(n: int, duration: float):
    """n UAVs on a random geometric graph of radius 1.6 sqrt(ln(n + 1) / n) (about the
    connectivity threshold), the first connected seed from 3 on."""
    radius = min(1.5, 1.6 * math.sqrt(math.log(n + 1) / n))
    for seed in range(3, 100):
        try:
            return load_scenario("paper_simulation", data=(
                f"duration: {duration}\nteam: {{generate: {{size: {n}, graph: random_geometric, "
                f"radius: {radius}, seed: {seed}, start_spread: 5.0}}}}\n"
                "output: {compare_continuous: false, log_period: 0.1}\n"
                "simulator: {integration_scheme: runge_kutta2}"))
        except ScenarioError:
            continue
    raise RuntimeError(f"no connected random geometric graph of {n} UAVs")


def set_time_cost(scenario, calls: int = 200, repeats: int = 5) -> float:
    """Microseconds per Context.SetTime on the scenario's Diagram (best of `repeats`): every
    step and integrator stage changes time, and the change reaches every system's context,
    so this is the part of an event's cost that grows with N whatever the neighbourhood."""
    context = build_diagram(scenario).CreateDefaultContext()
    best = math.inf
    for _ in range(repeats):
        start = time.perf_counter()
        for k in range(calls):
            context.SetTime(1.0 + 1e-3 * k)
        best = min(best, (time.perf_counter() - start) / calls)
    return 1e6 * best


class WitnessCount:
    """Counts the evaluations of the eq. (5) witnesses while in force."""

    def __init__(self):
        self.calls = 0
        self._original = SelfTriggeredBroadcaster._witness

    def __enter__(self):
        original = self._original

        def counted(broadcaster, context):
            self.calls += 1
            return original(broadcaster, context)
        SelfTriggeredBroadcaster._witness = counted
        return self

    def __exit__(self, *exc):
        SelfTriggeredBroadcaster._witness = self._original


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[3, 10, 30, 100])
    parser.add_argument("--duration", type=float, default=60.0)
    args = parser.parse_args()
    results = {"duration_s": args.duration, "teams": []}
    for n in args.sizes:
        scenario = team(n, args.duration)
        set_time_us = set_time_cost(scenario)
        with WitnessCount() as witnesses:
            start = time.perf_counter()
            run = simulate(scenario)
            wall = time.perf_counter() - start
        events = sum(len(b) for b in run.broadcasts)
        degree = 2 * len(scenario.team.edges) / n
        row = {"n": n, "mean_degree": degree, "wall_time_s": wall, "broadcasts": events,
               "broadcasts_per_wall_s": events / wall, "ms_per_broadcast": 1000 * wall / events,
               "status": run.status, "set_time_us": set_time_us,
               "witness_evaluations_per_broadcast": witnesses.calls / events,
               "simulator_steps": run.statistics["simulator_steps"],
               "derivative_evaluations": run.statistics["derivative_evaluations"]}
        results["teams"].append(row)
        print(f"N = {n:3d} (mean degree {degree:.1f}): {wall:7.2f} s wall for {args.duration:g} s, "
              f"{events} broadcasts, {row['broadcasts_per_wall_s']:.0f} per wall s, "
              f"{row['ms_per_broadcast']:.2f} ms per broadcast, "
              f"{row['simulator_steps'] / events:.1f} Simulator steps and "
              f"{witnesses.calls / events:.1f} witness evaluations per broadcast, "
              f"SetTime {set_time_us:.0f} us", flush=True)
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "sweep.yaml"
        path.write_text(SWEEP)
        sweeps = {}
        for workers in (1, 2):
            start = time.perf_counter()
            run_sweep(path, Path(folder) / f"w{workers}", workers=workers,
                      stream=open("/dev/null", "w"))
            sweeps[workers] = time.perf_counter() - start
    results["sweep_64"] = {"workers_1_s": sweeps[1], "workers_2_s": sweeps[2],
                           "speedup": sweeps[1] / sweeps[2]}
    print(f"64-point sweep: {sweeps[1]:.1f} s with 1 worker, {sweeps[2]:.1f} s with 2 "
          f"({sweeps[1] / sweeps[2]:.2f}x)")
    first, last = results["teams"][0], results["teams"][-1]
    print(f"cost per broadcast grows {last['ms_per_broadcast'] / first['ms_per_broadcast']:.1f}x "
          f"from N = {first['n']} to N = {last['n']}; the mean degree grows "
          f"{last['mean_degree'] / first['mean_degree']:.1f}x")
    out = HERE / "results" / "scaling.json"
    out.write_text(json.dumps(results, indent=2) + "\n")
    print(f"wrote {out.relative_to(HERE.parent)}")


if __name__ == "__main__":
    main()
