"""Benchmark of the least a witness-decided broadcast costs in pydrake, whatever its logic.

One Python LeafSystem with N states, held either as continuous state (their derivatives
set from a constant numpy vector: what the clocks and errors cost when integrated) or as
discrete state with no continuous state at all (the coordination's closed-form flows),
one witness t_next - t that crosses zero at evenly spaced
known instants, and an event handler that only schedules the next one; the Simulator set
up as the `scaling` study's runs are (RK2 at a fixed 0.1 s step, accuracy 1e-6) and
driven as `stcpf_drake.simulation.advance` drives a run (a step to each instant less
0.45 isolation window, a step past it that isolation ends at the instant, the event
applied at once: three Simulator steps an event). It prints, and rewrites
results/witness_floor.json: per N and kind of state, microseconds per event, events per
wall second and Simulator steps per event (median of --repeats), for the same number of
events as the 100-UAV ring of bench_scaling (3 227 in 60 s). No coordination logic runs:
the no-continuous-state figure is the floor under any per-event figure of bench_scaling
(`no_continuous_state_floor_us`, which bench_scaling measures again beside its cases).

    python benchmarks/bench_witness_floor.py [--sizes 3 100 1000] [--repeats 5]
"""
from __future__ import annotations

import argparse
import json
import statistics
import time
from importlib.metadata import version
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import (DiagramBuilder, EventStatus, LeafSystem,
                                       UnrestrictedUpdateEvent, WitnessFunctionDirection)

HERE = Path(__file__).resolve().parent
EVENTS, DURATION = 3227, 60.0
CONFIG = SimulatorConfig(integration_scheme="runge_kutta2", max_step_size=0.1, accuracy=1e-6)


class EmptyBroadcaster(LeafSystem):
    """N states (continuous, or discrete) and one witness that crosses zero every
    `period` s."""

    def __init__(self, n: int, period: float, continuous: bool = True):
        super().__init__()
        self._period = period
        self._rates = np.ones(n)
        if continuous:
            self.DeclareContinuousState(n)
        else:
            self.DeclareDiscreteState(n)
        self._next = self.DeclareDiscreteState([period])
        self.DeclareStateOutputPort("next_event", self._next)
        self._watched = [self.MakeWitnessFunction(
            "next event", WitnessFunctionDirection.kPositiveThenNonPositive,
            lambda context: context.get_discrete_state(self._next)[0] - context.get_time(),
            UnrestrictedUpdateEvent(self._fire))]

    def DoCalcTimeDerivatives(self, context, derivatives):
        derivatives.SetFromVector(self._rates)

    def DoGetWitnessFunctions(self, context):
        return self._watched

    def _fire(self, context, event, state):
        state.get_mutable_discrete_state(self._next).SetAtIndex(
            0, context.get_time() + self._period)
        return EventStatus.Succeeded()


def one(n: int, continuous: bool = True) -> dict:
    """Runs EVENTS events for N states; returns the figures."""
    builder = DiagramBuilder()
    system = builder.AddSystem(EmptyBroadcaster(n, DURATION / EVENTS, continuous))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    ApplySimulatorConfig(CONFIG, simulator)
    context = simulator.get_mutable_context()
    context.SetAccuracy(CONFIG.accuracy)
    hint = system.GetOutputPort("next_event")
    sub = system.GetMyContextFromRoot(context)
    lead = 0.45 * 0.01 * CONFIG.accuracy * CONFIG.max_step_size
    stop = None

    def monitor(root):
        if root.get_time() == stop:
            return EventStatus.ReachedTermination(diagram, "reached the event")
        return EventStatus.Succeeded()

    simulator.Initialize()
    start = time.perf_counter()
    while context.get_time() < DURATION:
        t, h = context.get_time(), hint.Eval(sub)[0]
        if h - lead > t + 1e-3 * lead:
            simulator.AdvanceTo(min(h - lead, DURATION))
            continue
        end = max(h, t) + lead
        stop = (t + end) / 2
        simulator.set_monitor(monitor)
        reached = simulator.AdvanceTo(min(end, DURATION))
        simulator.clear_monitor()
        stop = None
        if not reached.succeeded():
            simulator.AdvancePendingEvents()
    wall = time.perf_counter() - start
    events = simulator.get_num_unrestricted_updates()
    return {"n": n, "continuous": continuous, "events": events, "wall_time_s": wall,
            "us_per_event": 1e6 * wall / events, "events_per_wall_s": events / wall,
            "steps_per_event": simulator.get_num_steps_taken() / events}


def no_continuous_state_floor_us(n: int, repeats: int = 3) -> float:
    """The median microseconds of an empty event with N discrete states and no continuous
    state, measured now (bench_scaling's reference)."""
    return statistics.median(one(n, continuous=False)["us_per_event"] for _ in range(repeats))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[3, 100, 1000])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    runs = {(n, c): [] for n in args.sizes for c in (True, False)}
    for _ in range(args.repeats):
        for n, continuous in runs:
            runs[n, continuous].append(one(n, continuous))
    cases = []
    for (n, continuous), figures in runs.items():
        median = statistics.median(f["us_per_event"] for f in figures)
        cases.append({"n": n, "state": "continuous" if continuous else "discrete",
                      "events": figures[0]["events"], "us_per_event_median": median,
                      "us_per_event_all": [f["us_per_event"] for f in figures],
                      "events_per_wall_s": 1e6 / median,
                      "steps_per_event": figures[0]["steps_per_event"]})
    out = HERE / "results" / "witness_floor.json"
    out.write_text(json.dumps({"drake": version("drake"), "repeats": args.repeats,
                               "cases": cases}, indent=2) + "\n")
    print(f"an empty witness-decided event, {EVENTS} events, medians of {args.repeats}")
    for c in cases:
        print(f"N = {c['n']:5d}, {c['state']:10s} state: {c['us_per_event_median']:6.0f} us an event, "
              f"{c['events_per_wall_s']:6.0f} events a wall second, "
              f"{c['steps_per_event']:.2f} Simulator steps an event")
    print(f"wrote {out.relative_to(HERE.parent)}")


if __name__ == "__main__":
    main()
