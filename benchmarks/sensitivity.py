"""How far each printed figure moves under a perturbation of round-off size.

Another CPU (another libm, another SIMD path through numpy, OpenBLAS or the contact
solver) gives results that differ from this machine's in their last bits; a figure that a
transient amplifies from there can move in its printed digits. This script runs each
scenario whose figures the docs print and the tests assert, once as shipped and once under
each of a few perturbations of 1e-12 (each of the first three UAVs' formation offsets
along x, y and z, hence its initial position and desired path, by 1e-12 m; the start
altitude by 1e-12 m; the mean wind by 1e-12 m/s; each of three start times by 1e-12 s)
and, in processes of their own, as shipped with numpy's AVX-512 loops disabled and with
OpenBLAS's kernels for an older core. It prints, for every figure, its value as shipped
and its spread (the largest less the smallest over all the runs). The ranges the tests
accept (tests/test_paper_experiment.py, SECTION_V) are set from these spreads, and a test
there holds them to the committed results.

    python benchmarks/sensitivity.py [--scenarios paper_experiment transport_six ...]
        [--delta 1e-12]

It rewrites results/sensitivity.json (about 3 minutes on a 2-core machine, most of it the
two transport scenarios).
"""
from __future__ import annotations

import argparse
import copy
import json
import os
import subprocess
import sys
import time
from importlib.metadata import version
from pathlib import Path

import numpy as np

from stcpf_drake import load_scenario, simulate
from stcpf_drake.analysis.metrics import summary
from stcpf_drake.analysis.transport import lift_off_time, transport_summary
from stcpf_drake.coordination.config import SelfTriggered
from stcpf_drake.results import other_check

HERE = Path(__file__).resolve().parent
TRANSPORT = ["paper_experiment", "transport_six"]
COORDINATION = ["paper_simulation", "seyboth", "periodic", "continuous", "as_printed",
                "as_printed_dwell", "experiment_timing"]
STEADY_AFTER_S = 5.0     # "steady flight": this long after lift-off
EARLY_S = 60.0           # broadcasts counted up to this time as well


def perturbations(scenario, delta: float) -> dict:
    """name -> a function that perturbs a copy of the scenario in place by `delta`."""
    def offset(uav, axis):
        def apply(s):
            s.transport.formation[uav][axis] += delta
        return apply

    def start(uav):
        def apply(s):
            s.team.start_times[uav] += delta
        return apply

    def altitude(s):
        s.transport.path.start_altitude += delta

    def wind(s):
        s.transport.wind.mean[0] += delta

    out = {"as shipped": lambda s: None}
    if scenario.transport is not None:
        out |= {f"UAV {i + 1} {'xyz'[axis]} +{delta:g} m": offset(i, axis)
                for i in range(min(3, scenario.n)) for axis in range(3)}
        out |= {f"start altitude +{delta:g} m": altitude, f"wind +{delta:g} m/s": wind}
    out |= {f"UAV {i + 1} start +{delta:g} s": start(i) for i in range(min(3, scenario.n))}
    return out


# Another CPU, as far as one machine can stand for it: numpy without its AVX-512 loops,
# OpenBLAS's kernels for an older core. Each runs the scenario as shipped in a process of
# its own with the variable set.
ENVIRONMENTS = {"NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL AVX512_SPR",
                "OPENBLAS_CORETYPE": "Prescott"}


def transport_figures(run) -> dict[str, float]:
    """The figures of summary.json's `transport` that the docs print, flat, and the
    statistics of the cable tension beside its maximum."""
    tr = transport_summary(run)
    out = {"lift_off_time_s": tr["lift_off_time_s"], "last_finish_time_s": max(tr["finish_time_s"])}
    for key in ("path_following_error_m", "formation_error_m"):
        for stat in ("max", "rms"):
            for i, v in enumerate(tr[key][stat]):
                out[f"{key}.{stat}[{i + 1}]"] = v
            out[f"{key}.{stat}, largest"] = max(tr[key][stat])
    tension, t = run.physics["tension"], run.physics["t"]
    lift = lift_off_time(run)
    out["cable_tension_max_N"] = tr["cable_tension_max_N"]
    out["cable_tension_p99_N"] = float(np.percentile(tension, 99))
    out["cable_tension_p99.9_N"] = float(np.percentile(tension, 99.9))
    out["cable_tension_max_steady_N"] = float(tension[:, t >= lift + STEADY_AFTER_S].max())
    out["cable_tension_mean_steady_N"] = float(tension[:, t >= lift + STEADY_AFTER_S].mean())
    return out


def coordination_figures(run, prefix: str = "") -> dict[str, float]:
    """Broadcasts per UAV (and, in a run longer than EARLY_S, those before it), their
    total, final gamma, the disagreement over the last 10 % and the time the run ended, as
    summary.json has them."""
    s = summary(run)
    out = {}
    if None not in s["broadcasts"]:          # the continuous protocol has no broadcasts
        out |= {f"{prefix}broadcasts[{i + 1}]": b for i, b in enumerate(s["broadcasts"])}
        out[f"{prefix}broadcasts, total"] = sum(s["broadcasts"])
    if None not in s["broadcasts"] and run.scenario.duration > EARLY_S:
        for i, events in enumerate(run.broadcasts):
            out[f"{prefix}broadcasts before {EARLY_S:g} s[{i + 1}]"] = \
                int(np.sum(np.asarray(events)[:, 0] < EARLY_S)) if len(events) else 0
    out |= {f"{prefix}final_gamma[{i + 1}]": g for i, g in enumerate(s["final_gamma"])}
    out[f"{prefix}max_disagreement"] = s["max_disagreement"]
    out[f"{prefix}sim_time_s"] = s["sim_time_s"]
    return out


def figures(scenario) -> dict[str, float]:
    run = simulate(scenario)
    out = coordination_figures(run)
    if scenario.transport is not None:
        out |= transport_figures(run)
        if isinstance(scenario.coordination, SelfTriggered):
            out |= coordination_figures(simulate(other_check(scenario)), "other check: ")
    return out


def study(name: str, delta: float) -> dict:
    """Every figure of one scenario under every perturbation: its value as shipped, its
    smallest, largest and spread."""
    shipped = load_scenario(name)
    runs = {}
    for label, perturb in perturbations(shipped, delta).items():
        scenario = copy.deepcopy(shipped)
        perturb(scenario)
        runs[label] = figures(scenario)
    for variable, value in ENVIRONMENTS.items():
        done = subprocess.run([sys.executable, __file__, "--figures-of", name],
                              env=os.environ | {variable: value}, capture_output=True,
                              text=True, check=True)
        runs[f"{variable}={value}"] = json.loads(done.stdout.splitlines()[-1])
    return {"perturbations": list(runs), "moved": [label for label, r in runs.items()
                                                   if r != runs["as shipped"]],
            "figures": spreads(runs), "runs": runs}


def spreads(runs: dict[str, dict[str, float]]) -> dict[str, dict[str, float]]:
    """Per figure of the run "as shipped": its value there, and its smallest, largest and
    spread (largest less smallest) over every run that has it."""
    table = {}
    for key, shipped in runs["as shipped"].items():
        values = [r[key] for r in runs.values() if r.get(key) is not None]
        if values:
            table[key] = {"shipped": shipped, "min": min(values), "max": max(values),
                          "spread": max(values) - min(values)}
    return table


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", nargs="+", default=TRANSPORT + COORDINATION)
    parser.add_argument("--delta", type=float, default=1e-12)
    parser.add_argument("--out", type=Path, default=HERE / "results" / "sensitivity.json")
    parser.add_argument("--figures-of", metavar="NAME",
                        help="print one scenario's figures as shipped, as JSON, and stop")
    args = parser.parse_args(argv)
    if args.figures_of:
        print(json.dumps(figures(load_scenario(args.figures_of))))
        return {}
    wall = time.perf_counter()
    results = {}
    for name in args.scenarios:
        results[name] = study(name, args.delta)
        print(f"\n{name} ({len(results[name]['perturbations'])} runs: "
              f"{', '.join(results[name]['perturbations'])}; some figure moved in "
              f"{len(results[name]['moved'])} of them)")
        print(f"  {'figure':44s} {'as shipped':>14s} {'spread':>10s}")
        for key, row in results[name]["figures"].items():
            print(f"  {key:44s} {row['shipped']:14.6g} {row['spread']:10.2g}")
    document = {"delta": args.delta, "stcpf_drake": version("stcpf_drake"),
                "drake": version("drake"), "wall_time_s": time.perf_counter() - wall,
                "scenarios": results}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(document, indent=1) + "\n")
    print(f"\nwrote {args.out} in {document['wall_time_s']:.0f} s")
    return document


if __name__ == "__main__":
    main()
