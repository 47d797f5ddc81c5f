"""Benchmark of onboard runs: one process per UAV on this machine, packets over LCM.

Prints and rewrites results/onboard.json:
- for N in --sizes (teams of `team.generate`: a ring, starts spread over 5 s, the law of
  paper_simulation), `stcpf-drake launch` at --rate 1 (real time) for --duration s, in
  turn, stopping at the first team in which a UAV misses its real-time budget: its
  Simulator fell behind the wall clock, or it published a broadcast after its instant
  t_k, by more than --budget wall s; or it joined late or did not complete;
- for every team run, the network's latency (the receiver's arrival less the sender's
  publication, wall clock, every packet taken) as median, 90th and 99th percentiles and
  max, the entry delay (publication to the receiver's inbox, the receiver's scheduling
  included) and the publication lag (t_k to publication), all in wall ms.

    python benchmarks/bench_onboard.py [--sizes 3 6 10 20] [--duration 20] [--budget 0.05]
"""
from __future__ import annotations

import argparse
import csv
import json
import os
import tempfile
import time
import uuid
from importlib.metadata import version
from pathlib import Path

import numpy as np

from stcpf_drake.onboard.launch import launch
from stcpf_drake.onboard.process import Link

HERE = Path(__file__).resolve().parent


def overrides(n: int, duration: float) -> dict:
    return {"team.generate": f"{{size: {n}, graph: ring, start_spread: 5.0, seed: 0}}",
            "duration": str(duration), "output.compare_continuous": "false"}


def distribution(values_s) -> dict:
    """Count, median, 90th and 99th percentiles and max, in ms."""
    v = 1e3 * np.asarray(values_s, dtype=float)
    if not len(v):
        return {"count": 0}
    return {"count": int(len(v)), "median_ms": float(np.median(v)),
            "p90_ms": float(np.percentile(v, 90)), "p99_ms": float(np.percentile(v, 99)),
            "max_ms": float(v.max())}


def team_run(n: int, duration: float, budget: float, folder: Path) -> dict:
    link = Link(channel=f"STCPF_BENCH_{uuid.uuid4().hex[:8]}")
    began = time.perf_counter()
    with open(os.devnull, "w") as quiet:
        outcome = launch("paper_simulation", folder, overrides=overrides(n, duration), rate=1.0,
                         link=link, stream=quiet)
    wall = time.perf_counter() - began
    latency, entry, lags, uavs = [], [], [], []
    for i in range(1, n + 1):
        own = json.loads((folder / f"uav{i}" / "summary.json").read_text())
        with open(folder / f"uav{i}" / "packets.csv") as f:
            rows = [r for r in csv.DictReader(f)]
        epoch = own["epoch"]
        taken = [r for r in rows if r["verdict"] == "accepted"
                 and float(r["arrival"]) - epoch >= own["running_from"]]
        latency += [float(r["arrival"]) - float(r["sent_wall"]) for r in taken]
        entry += [float(r["entered"]) - (float(r["sent_wall"]) - epoch) for r in taken]
        first = {}
        for r in rows:
            if r["verdict"] == "own":
                first.setdefault(r["k"], float(r["sent_wall"]) - epoch - float(r["t_k"]))
        lags += list(first.values())
        lag = max(first.values(), default=0.0)
        reasons = []
        if own["status"] != "completed":
            reasons.append(own["status"])
        if own["late"]:
            reasons.append(f"joined late at t = {own['joined_at']:.3f} s")
        if own["behind_wall_clock_s"] > budget:
            reasons.append(f"behind the wall clock by {1e3 * own['behind_wall_clock_s']:.1f} ms")
        if lag > budget:
            reasons.append(f"a broadcast published {1e3 * lag:.1f} ms after its instant")
        uavs.append({"uav": i, "behind_wall_clock_ms": 1e3 * own["behind_wall_clock_s"],
                     "max_publication_lag_ms": 1e3 * lag, "missed": reasons})
    missed = [u for u in uavs if u["missed"]]
    return {"n": n, "status": outcome.summary["status"], "wall_time_s": wall,
            "broadcasts": int(sum(outcome.summary["broadcasts"])),
            "latency": distribution(latency), "entry_delay": distribution(entry),
            "publication_lag": distribution(lags),
            "max_behind_wall_clock_ms": max(u["behind_wall_clock_ms"] for u in uavs),
            "max_publication_lag_ms": max(u["max_publication_lag_ms"] for u in uavs),
            "clock_skew_max_abs_ms": None if outcome.summary["onboard"]["clock_skew_s"][
                "max_abs"] is None else 1e3 * outcome.summary["onboard"]["clock_skew_s"]["max_abs"],
            "missed": {f"uav{u['uav']}": u["missed"] for u in missed}}


def show(run: dict):
    lat, entry = run["latency"], run["entry_delay"]
    print(f"N = {run['n']:3d}: {run['status']}, {run['broadcasts']} broadcasts, "
          f"{run['wall_time_s']:.1f} s wall; latency median {lat['median_ms']:.2f} ms, "
          f"p99 {lat['p99_ms']:.2f} ms, max {lat['max_ms']:.2f} ms ({lat['count']} packets); "
          f"entry delay p99 {entry['p99_ms']:.2f} ms; behind the wall clock at most "
          f"{run['max_behind_wall_clock_ms']:.1f} ms; publication lag at most "
          f"{run['max_publication_lag_ms']:.1f} ms"
          + ("" if not run["missed"] else f"; MISSED: {run['missed']}"))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[3, 6, 10, 20])
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--budget", type=float, default=0.05,
                        help="wall s a UAV may lag the wall clock or its broadcast instants")
    args = parser.parse_args()
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.sizes:
            run = team_run(n, args.duration, args.budget, Path(tmp) / f"n{n}")
            show(run)
            runs.append(run)
            if run["missed"]:
                break
    fine = [r["n"] for r in runs if not r["missed"]]
    first_miss = next((r["n"] for r in runs if r["missed"]), None)
    print(f"real time at --rate 1 with a {1e3 * args.budget:.0f} ms budget: "
          f"{max(fine) if fine else 'no'} UAVs"
          + (f"; N = {first_miss} missed" if first_miss else
             " (the largest size tried; none missed)"))
    out = {"drake": version("drake"), "lcm": version("lcm"), "cpus": os.cpu_count(),
           "rate": 1.0, "duration_s": args.duration, "budget_s": args.budget,
           "sizes_tried": [r["n"] for r in runs], "largest_in_real_time": max(fine, default=None),
           "first_miss": first_miss, "runs": runs}
    (HERE / "results").mkdir(exist_ok=True)
    (HERE / "results" / "onboard.json").write_text(json.dumps(out, indent=2) + "\n")
    print(f"wrote {HERE / 'results' / 'onboard.json'}")


if __name__ == "__main__":
    main()
