"""The plant step's share of the flight's figures: `paper_experiment` flown at plant steps
of 10 (its default), 5, 2 and 1 ms, the inner loop at the step where it is shorter than
its own 10 ms, and what each run reports beside the finest.

Prints, and rewrites results/step_study.json: per step, the lift-off, the peak tension at
the UAVs and when, the slack/taut switches, the steady tension at the UAVs (the median
over 100-140 s), the path-following and formation errors' maxima, the payload's largest
swing, the broadcasts, and the UAVs' and payload's largest distance from the 1 ms run's
positions over the flight.

    python benchmarks/step_study.py        # about 30 s on 2 cores
"""
from __future__ import annotations

import copy
import json
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from stcpf_drake import load_scenario, simulate
from stcpf_drake.analysis.transport import transport_summary

HERE = Path(__file__).resolve().parent
STEPS = (0.01, 0.005, 0.002, 0.001)


def fly(step: float):
    """The figures and positions of paper_experiment at a plant step of `step` s."""
    scenario = load_scenario("paper_experiment")
    scenario.output.compare_continuous = False
    flown = copy.deepcopy(scenario)
    flown.transport.plant.time_step = step
    flown.transport.control.inner_period = min(step, scenario.transport.control.inner_period)
    began = time.perf_counter()
    run = simulate(flown)
    wall = time.perf_counter() - began
    summary = transport_summary(run)
    p = run.physics
    steady = (p["t"] >= 100.0) & (p["t"] <= 140.0)
    figures = {
        "wall_time_s": wall,
        "lift_off_time_s": summary["lift_off_time_s"],
        "cable_tension_max_N": summary["cable_tension_max_N"],
        "cable_tension_max_at_s": summary["cable_tension_max_at_s"],
        "cable_events": summary["cable_events"],
        "steady_tension_N": float(np.median(p["tension"][:, steady])),
        "path_following_error_max_m": max(summary["path_following_error_m"]["max"]),
        "formation_error_max_m": max(summary["formation_error_m"]["max"]),
        "payload_swing_max_deg": summary["payload_swing_max_deg"],
        "broadcasts": [len(b) for b in run.broadcasts]}
    return step, figures, p["t"], p["uav_position"], p["payload_position"]


def main():
    with ProcessPoolExecutor(max_workers=2) as pool:
        flights = {step: rest for step, *rest in pool.map(fly, STEPS)}
    _, t_fine, uav_fine, payload_fine = flights[min(STEPS)]
    results = {}
    for step in STEPS:
        figures, t, uav, payload = flights[step]
        same = np.isin(t, t_fine)            # the log's times (every 50 ms) in both
        fine = np.isin(t_fine, t)
        figures["uav_position_difference_to_1ms_m"] = float(np.max(np.abs(
            uav[:, :, same] - uav_fine[:, :, fine])))
        figures["payload_position_difference_to_1ms_m"] = float(np.max(np.abs(
            payload[:, same] - payload_fine[:, fine])))
        results[f"{step * 1e3:g} ms"] = figures
    out = HERE / "results" / "step_study.json"
    out.write_text(json.dumps(results, indent=2) + "\n")
    print(f"{'step':>6} {'lift-off':>9} {'peak N':>7} {'at s':>7} {'switches':>8} "
          f"{'steady N':>8} {'path m':>7} {'form. m':>7} {'swing':>6} {'UAVs m':>7} "
          f"{'payload m':>9} {'wall s':>6}")
    for name, f in results.items():
        print(f"{name:>6} {f['lift_off_time_s']:9.2f} {f['cable_tension_max_N']:7.1f} "
              f"{f['cable_tension_max_at_s']:7.2f} {f['cable_events']:8d} "
              f"{f['steady_tension_N']:8.3f} {f['path_following_error_max_m']:7.3f} "
              f"{f['formation_error_max_m']:7.3f} {f['payload_swing_max_deg']:6.2f} "
              f"{f['uav_position_difference_to_1ms_m']:7.3f} "
              f"{f['payload_position_difference_to_1ms_m']:9.3f} {f['wall_time_s']:6.1f}")
    print(f"broadcasts at every step: {sorted({tuple(f['broadcasts']) for f in results.values()})}")
    print(f"wrote {out.relative_to(HERE.parent)}")


if __name__ == "__main__":
    main()
