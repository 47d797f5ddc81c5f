"""Benchmark of the coordination layer on large teams, in both layouts.

For ring and random geometric teams of N = 3, 10, 30, 100, 300 and 1000 UAVs (the
coordination alone, paper_simulation's law, starts spread over 5 s, RK2 at a fixed step,
which is exact for the clocks, and the team's log at 10 Hz, as in the bundled `scaling`
study), it prints and rewrites results/scaling.json: wall time of the Simulator's run,
broadcasts, broadcasts per wall second, microseconds per broadcast and that figure as a multiple of
the no-continuous-state floor (bench_witness_floor.py: an empty witness-decided event of
N discrete states, measured in the same process just before the case), Simulator steps
per broadcast and the run's peak memory (each case runs in a process of its own), in the
`team` layout; and the `per_uav` layout beside it up to N = 100, with the ratio of their
costs per broadcast. Random geometric graphs have a radius of 1.6 sqrt(ln(N + 1) / N), about
the connectivity threshold (the first connected seed from 3 on); the 1000-UAV one runs a
shorter duration (--short), and so do the per_uav runs of 100 UAVs: the table says so.

    python benchmarks/bench_scaling.py [--sizes 3 10 30 100 300 1000] [--duration 60]
    python benchmarks/bench_scaling.py --witness-calls 100 ring 10

`--witness-calls N GRAPH DURATION` runs that team in the team layout once with a counter on
its system's witness and prints the evaluations and Simulator steps a broadcast (no
timing: the counter costs time of its own).
"""
from __future__ import annotations

import argparse
import json
import math
import platform
import resource
import subprocess
import sys
from importlib.metadata import version
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))


def team(n: int, graph: str, duration: float, layout: str):
    from stcpf_drake import ScenarioError, load_scenario
    radius = min(1.5, 1.6 * math.sqrt(math.log(n + 1) / n))
    for seed in range(3, 100):
        try:
            return load_scenario("paper_simulation", data=(
                f"duration: {duration}\nteam: {{layout: {layout}, generate: {{size: {n}, "
                f"graph: {graph}, radius: {radius}, seed: {seed}, start_spread: 5.0}}}}\n"
                "output: {compare_continuous: false, log_period: 0.1}\n"
                "simulator: {integration_scheme: runge_kutta2}"))
        except ScenarioError:
            if graph != "random_geometric":
                raise
    raise RuntimeError(f"no connected random geometric graph of {n} UAVs")


def one(n: int, graph: str, duration: float, layout: str) -> dict:
    """Runs one case in this process and returns its figures."""
    from bench_witness_floor import no_continuous_state_floor_us
    from stcpf_drake import simulate
    floor = no_continuous_state_floor_us(n)
    scenario = team(n, graph, duration, layout)
    run = simulate(scenario)
    events = sum(len(b) for b in run.broadcasts)
    return {"n": n, "graph": graph, "layout": layout, "duration_s": duration,
            "mean_degree": 2 * len(scenario.team.edges) / n, "status": run.status,
            "wall_time_s": run.wall_time, "broadcasts": events,
            "broadcasts_per_wall_s": events / run.wall_time,
            "us_per_broadcast": 1e6 * run.wall_time / events,
            "steps_per_broadcast": run.statistics["simulator_steps"] / events,
            "floor_us": floor, "over_floor": 1e6 * run.wall_time / events / floor,
            "peak_memory_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}


def witness_calls(n: int, graph: str, duration: float) -> dict:
    """How often Drake asks the team system's witness a broadcast, and its steps."""
    from stcpf_drake import simulate
    from stcpf_drake.coordination.team import TeamCoordination
    calls = [0]
    witness = TeamCoordination._witness

    def counted(self, context):
        calls[0] += 1
        return witness(self, context)
    TeamCoordination._witness = counted
    run = simulate(team(n, graph, duration, "team"))
    events = sum(len(b) for b in run.broadcasts)
    return {"n": n, "graph": graph, "broadcasts": events,
            "witness_calls_per_broadcast": calls[0] / events,
            "steps_per_broadcast": run.statistics["simulator_steps"] / events}


def measure(n: int, graph: str, duration: float, layout: str) -> dict:
    """`one` in a fresh process, so that its peak memory is its own."""
    done = subprocess.run([sys.executable, __file__, "--one", str(n), graph, str(duration),
                           layout], capture_output=True, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[3, 10, 30, 100, 300, 1000])
    parser.add_argument("--duration", type=float, default=60.0)
    parser.add_argument("--short", type=float, default=10.0,
                        help="duration of the 1000-UAV random geometric team and of the "
                             "per_uav runs of 100 UAVs")
    parser.add_argument("--one", nargs=4, help=argparse.SUPPRESS)
    parser.add_argument("--witness-calls", nargs=3, metavar=("N", "GRAPH", "DURATION"),
                        help="count the witness evaluations a broadcast of one team")
    args = parser.parse_args()
    if args.witness_calls:
        n, graph, duration = args.witness_calls
        print(json.dumps(witness_calls(int(n), graph, float(duration))))
        return
    if args.one:
        n, graph, duration, layout = args.one
        print(json.dumps(one(int(n), graph, float(duration), layout)))
        return
    rows = []
    header = (f"{'graph':>16} {'N':>5} {'layout':>8} {'sim s':>6} {'wall s':>8} "
              f"{'broadcasts':>10} {'per wall s':>10} {'us each':>8} {'x floor':>7} "
              f"{'steps each':>10} "
              f"{'peak MiB':>8} {'per_uav / team':>14}")
    print(header)
    for graph in ("ring", "random_geometric"):
        for n in args.sizes:
            short = graph == "random_geometric" and n >= 1000
            duration = args.short if short else args.duration
            cases = [measure(n, graph, duration, "team")]
            if n <= 100:
                cases.append(measure(n, graph, args.short if n >= 100 else args.duration,
                                     "per_uav"))
            ratio = cases[1]["us_per_broadcast"] / cases[0]["us_per_broadcast"] \
                if len(cases) > 1 else None
            cases[0]["per_uav_over_team"] = ratio
            for case in cases:
                rows.append(case)
                shown = f"{ratio:.2f}" if case is cases[0] and ratio else ""
                print(f"{graph:>16} {n:5d} {case['layout']:>8} {case['duration_s']:6g} "
                      f"{case['wall_time_s']:8.2f} {case['broadcasts']:10d} "
                      f"{case['broadcasts_per_wall_s']:10.0f} {case['us_per_broadcast']:8.0f} "
                      f"{case['over_floor']:7.1f} "
                      f"{case['steps_per_broadcast']:10.2f} {case['peak_memory_mib']:8.0f} "
                      f"{shown:>14}", flush=True)
    team_rows = [r for r in rows if r["layout"] == "team"]
    costs = [r["us_per_broadcast"] for r in team_rows]
    spread = max(costs) / min(costs)
    print(f"team layout: the cost per broadcast spans {min(costs):.0f} to {max(costs):.0f} us "
          f"({spread:.2f}x) over sizes and graphs")
    out = HERE / "results" / "scaling.json"
    out.write_text(json.dumps({
        "machine": f"{platform.machine()}, {platform.python_version()}",
        "drake": version("drake"), "duration_s": args.duration, "short_s": args.short,
        "cases": rows, "team_cost_spread": spread}, indent=2) + "\n")
    print(f"wrote {out.relative_to(HERE.parent)}")


if __name__ == "__main__":
    main()
