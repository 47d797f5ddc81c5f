"""Benchmark of the coordination layer on the Section IV team.

Prints and rewrites results/coordination.json: for `paper_simulation` and `seyboth`
(its 700 broadcasts; at most 3 repeats), the median wall time (the Simulator's run, and
with building the Diagram and collecting the logs) with and without step hints (without
them, `simulate(hints=False)`, a bare `Simulator.AdvanceTo` dates each event by the
witness isolation alone), broadcasts per second of simulated time and of wall time, and
the largest event-time error against the exact event-driven solution of
tests/exact_reference.py.

    python benchmarks/bench_coordination.py [--repeats 7]
"""
from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import time
from importlib.metadata import version
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))

from exact_reference import solve, threshold_of  # noqa: E402

from stcpf_drake import load_scenario, simulate  # noqa: E402


def event_time_error(run) -> float:
    s = run.scenario
    exact, _ = solve(s.team.start_times, s.team.edges, s.coordination.k, s.duration,
                     threshold_of(s.coordination.trigger))
    worst = 0.0
    for got, want in zip(run.broadcasts, exact):
        want = np.array(want)
        if len(got) != len(want):
            return float("inf")
        worst = max(worst, float(np.max(np.abs(got[:, 0] - want[:, 0]))))
    return worst


def measure(name: str, repeats: int) -> dict:
    scenario = load_scenario(name)
    simulate(scenario)                                   # warm-up (imports, first calls)
    results = {"repeats": repeats}
    for label, hints in (("hints", True), ("no_hints", False)):
        runs, totals = [], []
        for _ in range(repeats):
            start = time.perf_counter()
            runs.append(simulate(scenario, hints=hints))
            totals.append(time.perf_counter() - start)
        walls = [r.wall_time for r in runs]
        run = runs[0]
        events = sum(len(b) for b in run.broadcasts)
        results[label] = {
            "wall_time_s_median": statistics.median(walls),
            "wall_time_s_min": min(walls),
            "wall_time_s_max": max(walls),
            "with_build_s_median": statistics.median(totals),
            "broadcasts": [len(b) for b in run.broadcasts],
            "broadcasts_per_simulated_s": events / run.t_end,
            "broadcasts_per_wall_s": events / statistics.median(walls),
            "max_event_time_error_s": event_time_error(run),
            "derivative_evaluations": run.statistics["derivative_evaluations"],
            "simulator_steps": run.statistics["simulator_steps"],
        }
        r = results[label]
        print(f"{name} ({label}): median {r['wall_time_s_median']:.3f} s wall "
              f"(min {r['wall_time_s_min']:.3f}, max {r['wall_time_s_max']:.3f}, "
              f"{repeats} runs; {r['with_build_s_median']:.3f} s with building the "
              f"Diagram); broadcasts {r['broadcasts']}, "
              f"{r['broadcasts_per_simulated_s']:.2f} per simulated s, "
              f"{r['broadcasts_per_wall_s']:.0f} per wall s; "
              f"max event-time error {r['max_event_time_error_s']:.1e} s; "
              f"{r['derivative_evaluations']} derivative evaluations", flush=True)
    results["speedup_from_hints"] = (results["no_hints"]["wall_time_s_median"]
                                     / results["hints"]["wall_time_s_median"])
    print(f"{name}: step hints speed the run up {results['speedup_from_hints']:.1f}x")
    return results


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    results = {"machine": f"{platform.machine()}, {platform.python_version()}",
               "drake": version("drake"),
               "paper_simulation": measure("paper_simulation", args.repeats),
               "seyboth": measure("seyboth", min(args.repeats, 3))}
    out = HERE / "results" / "coordination.json"
    out.write_text(json.dumps(results, indent=2) + "\n")
    print(f"wrote {out.relative_to(HERE.parent)}")


if __name__ == "__main__":
    main()
