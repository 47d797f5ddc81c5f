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
A third case ("coordination's systems") wires empty systems with the ports, state, caches
and witness of the five systems of clocks, broadcaster, consensus law, network and
schedule as `add_coordination` wires them (the team layout's shape where the network is
lossy), an N-UAV ring's links: what the systems' boundaries cost an event before any of
their work; a fourth ("team system"), the one system of the team layout on the ideal
network (`TeamCoordination`), empty.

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
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import (DiagramBuilder, EventStatus, LeafSystem,
                                       UnrestrictedUpdateEvent, ValueProducer,
                                       WitnessFunctionDirection)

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


def _vector_output(system, name, size, inputs, extra=()):
    """An output of zeros that Drake recomputes when `inputs` (ports) or `extra`
    (tickets) change."""
    zeros = np.zeros(size)
    return system.DeclareVectorOutputPort(
        name, size, lambda context, output: output.SetFromVector(zeros),
        prerequisites_of_calc={port.ticket() for port in inputs} | set(extra))


class EmptyClock(LeafSystem):
    """The mission clocks' ports (`MissionClocks`), every output zeros."""

    def __init__(self, n: int):
        super().__init__()
        inputs = [self.DeclareVectorInputPort(name, size) for name, size in (
            ("mu_affine", 2 * n), ("mu_since", n), ("mu_area", n), ("packets", 3 * n),
            ("sampled_area", n))]
        _vector_output(self, "gamma", n, inputs, {self.time_ticket()})


class EmptyConsensus(LeafSystem):
    """The consensus law's ports (`ConsensusLaw`): one cache entry of the packets, three
    outputs from it."""

    def __init__(self, n: int, links: int):
        super().__init__()
        inputs = [self.DeclareVectorInputPort(name, size) for name, size in (
            ("own_packets", 3 * n), ("own_areas", n), ("inbox", 5 * links))]
        flow = self.DeclareCacheEntry(
            "mu flow", ValueProducer(allocate=lambda: AbstractValue.Make(np.zeros(4 * n)),
                                     calc=lambda context, value: [p.Eval(context)
                                                                  for p in inputs]),
            {p.ticket() for p in inputs})
        for name, size in (("mu_affine", 2 * n), ("mu_since", n), ("mu_area", n)):
            _vector_output(self, name, size, [], {flow.ticket()})


class EmptyNetwork(LeafSystem):
    """The ideal network's ports (`IdealNetwork`): the inbox from the packets."""

    def __init__(self, n: int, links: int):
        super().__init__()
        inputs = [self.DeclareVectorInputPort(name, size) for name, size in (
            ("packets", 3 * n), ("estimate_area", n))]
        _vector_output(self, "inbox", 5 * links, inputs)


class EmptySchedule(LeafSystem):
    """The schedule's ports (`TriggerSchedule`): the team's next event."""

    def __init__(self):
        super().__init__()
        port = self.DeclareVectorInputPort("next_broadcast", 1)
        for name in ("next_broadcast", "next_event"):
            self.DeclareVectorOutputPort(
                name, 1, lambda context, output: output.SetFromVector(port.Eval(context)),
                prerequisites_of_calc={port.ticket()})


class ShapedBroadcaster(EmptyBroadcaster):
    """`EmptyBroadcaster` with a triggered broadcaster's ports, state and caches
    (`TriggeredBroadcaster`): packets and samples in discrete state, a foresight and a
    watch recomputed after each event, the witness read from the watch, and an event that
    writes one row's packet."""

    def __init__(self, n: int, period: float):
        super().__init__(n, period, continuous=False)
        inputs = [self.DeclareVectorInputPort(name, size) for name, size in (
            ("gamma", n), ("mu_affine", 2 * n), ("mu_since", n), ("mu_area", n),
            ("team_next_broadcast", 1))]
        self._packets = self.DeclareDiscreteState(3 * n)
        self._areas = self.DeclareDiscreteState(2 * n)
        self.DeclareStateOutputPort("packets", self._packets)
        for name in ("estimate_area", "sampled_area"):
            _vector_output(self, name, n, [], {self.discrete_state_ticket(self._areas)})
        state = {self.discrete_state_ticket(i) for i in (self._packets, self._areas, self._next)}
        self._foresight = self.DeclareCacheEntry(
            "foresight", ValueProducer(
                allocate=lambda: AbstractValue.Make(0.0), calc=lambda context, value: (
                    [p.Eval(context) for p in inputs[1:4]], value.set_value(
                        float(context.get_discrete_state(self._next)[0])))),
            state | {p.ticket() for p in inputs[1:4]})
        self.DeclareVectorOutputPort(
            "next_broadcast", 1, lambda context, output: output.SetAtIndex(
                0, self._foresight.Eval(context)), prerequisites_of_calc={
                self._foresight.ticket()})
        self._watch = self.DeclareCacheEntry(
            "watch", ValueProducer(
                allocate=lambda: AbstractValue.Make(0.0), calc=lambda context, value: (
                    inputs[4].Eval(context), value.set_value(self._foresight.Eval(context)))),
            {self._foresight.ticket(), inputs[4].ticket()})
        self._watched = [self.MakeWitnessFunction(
            "next event", WitnessFunctionDirection.kPositiveThenNonPositive,
            lambda context: self._watch.Eval(context) - context.get_time(),
            UnrestrictedUpdateEvent(self._fire))]
        _vector_output(self, "error", n, [], {self.time_ticket(), self._foresight.ticket()})

    def _fire(self, context, event, state):
        packets = state.get_mutable_discrete_state(self._packets)
        packets.SetAtIndex(2, packets.value()[2] + 1.0)
        return super()._fire(context, event, state)


def shaped(builder: DiagramBuilder, n: int, links: int):
    """The team layout's coordination wired as `builder.add_coordination` wires it, every
    system empty; returns the broadcaster and the port of the run loop's hints."""
    clock = builder.AddSystem(EmptyClock(n))
    broadcaster = builder.AddSystem(ShapedBroadcaster(n, DURATION / EVENTS))
    consensus = builder.AddSystem(EmptyConsensus(n, links))
    network = builder.AddSystem(EmptyNetwork(n, links))
    schedule = builder.AddSystem(EmptySchedule())
    for name in ("mu_affine", "mu_since", "mu_area"):
        for system in (clock, broadcaster):
            builder.Connect(consensus.GetOutputPort(name), system.GetInputPort(name))
    for a, out, b, into in (
            (clock, "gamma", broadcaster, "gamma"),
            (broadcaster, "packets", clock, "packets"),
            (broadcaster, "sampled_area", clock, "sampled_area"),
            (broadcaster, "packets", consensus, "own_packets"),
            (broadcaster, "estimate_area", consensus, "own_areas"),
            (broadcaster, "packets", network, "packets"),
            (broadcaster, "estimate_area", network, "estimate_area"),
            (network, "inbox", consensus, "inbox"),
            (broadcaster, "next_broadcast", schedule, "next_broadcast"),
            (schedule, "next_broadcast", broadcaster, "team_next_broadcast")):
        builder.Connect(a.GetOutputPort(out), b.GetInputPort(into))
    return broadcaster, schedule.GetOutputPort("next_event")


class EmptyTeam(LeafSystem):
    """The team system's ports, state, cache and witness (`TeamCoordination`): one state
    vector of 29 entries a row, its outputs (gamma and e_i on time and the state, the
    others on the state), the watch recomputed after each event, the witness read from the
    state (and the watch at the event), and an event that writes one row's packet and the
    next event."""

    def __init__(self, n: int, period: float):
        super().__init__()
        self._period = period
        x0 = np.zeros(29 * n + 1)
        x0[-1] = period
        self._state = self.DeclareDiscreteState(x0)
        state = {self.discrete_state_ticket(self._state)}
        for name, size, tickets in (("gamma", n, {self.time_ticket()}),
                                    ("gamma_rate", n, {self.time_ticket()}),
                                    ("started", n, {self.time_ticket()}),
                                    ("mu_affine", 2 * n, set()), ("packets", 3 * n, set()),
                                    ("error", n, {self.time_ticket()}),
                                    ("dwell_imposed_at", n, set())):
            _vector_output(self, name, size, [], state | tickets)
        self.DeclareVectorOutputPort(
            "next_event", 1, lambda context, output: output.SetAtIndex(0, self._soonest(
                context)), prerequisites_of_calc=state)
        self._watch = self.DeclareCacheEntry(
            "watch", ValueProducer(allocate=lambda: AbstractValue.Make(0.0),
                                   calc=lambda context, value: value.set_value(
                                       self._soonest(context))), state)
        self._watched = [self.MakeWitnessFunction(
            "next event", WitnessFunctionDirection.kPositiveThenNonPositive, self._witness,
            UnrestrictedUpdateEvent(self._fire))]

    def _soonest(self, context) -> float:
        return float(context.get_discrete_state(self._state).value()[-1])

    def _witness(self, context) -> float:
        ahead = self._soonest(context) - context.get_time()
        return ahead if ahead > 0.0 else self._watch.Eval(context) - context.get_time()

    def DoGetWitnessFunctions(self, context):
        return self._watched

    def _fire(self, context, event, state):
        x = state.get_mutable_discrete_state(self._state).get_mutable_value()
        x[2] += 1.0
        x[-1] = context.get_time() + self._period
        return EventStatus.Succeeded()


def one(n: int, continuous: bool = True, shape: bool = False, team: bool = False) -> dict:
    """Runs EVENTS events for N states; returns the figures. With `shape`, the systems
    of the coordination's team layout where the network is lossy (a ring's links), every
    one empty; with `team`, the team system alone, empty."""
    builder = DiagramBuilder()
    if team:
        system = builder.AddSystem(EmptyTeam(n, DURATION / EVENTS))
        hint = system.GetOutputPort("next_event")
    elif shape:
        system, hint = shaped(builder, n, 2 * n)
    else:
        system = builder.AddSystem(EmptyBroadcaster(n, DURATION / EVENTS, continuous))
        hint = system.GetOutputPort("next_event")
    diagram = builder.Build()
    simulator = Simulator(diagram)
    ApplySimulatorConfig(CONFIG, simulator)
    context = simulator.get_mutable_context()
    context.SetAccuracy(CONFIG.accuracy)
    sub = hint.get_system().GetMyContextFromRoot(context)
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
    return {"n": n, "continuous": continuous and not (shape or team), "shape": shape,
            "team": team,
            "events": events, "wall_time_s": wall,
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
    kinds = {"continuous": {"continuous": True}, "discrete": {"continuous": False},
             "coordination's systems": {"shape": True}, "team system": {"team": True}}
    runs = {(n, kind): [] for n in args.sizes for kind in kinds}
    for _ in range(args.repeats):
        for n, kind in runs:
            runs[n, kind].append(one(n, **kinds[kind]))
    cases = []
    for (n, kind), figures in runs.items():
        median = statistics.median(f["us_per_event"] for f in figures)
        cases.append({"n": n, "state": kind,
                      "events": figures[0]["events"], "us_per_event_median": median,
                      "us_per_event_all": [f["us_per_event"] for f in figures],
                      "events_per_wall_s": 1e6 / median,
                      "steps_per_event": figures[0]["steps_per_event"]})
    out = HERE / "results" / "witness_floor.json"
    out.write_text(json.dumps({"drake": version("drake"), "repeats": args.repeats,
                               "cases": cases}, indent=2) + "\n")
    print(f"an empty witness-decided event, {EVENTS} events, medians of {args.repeats}")
    for c in cases:
        print(f"N = {c['n']:5d}, {c['state']:22s}: {c['us_per_event_median']:6.0f} us an event, "
              f"{c['events_per_wall_s']:6.0f} events a wall second, "
              f"{c['steps_per_event']:.2f} Simulator steps an event")
    print(f"wrote {out.relative_to(HERE.parent)}")


if __name__ == "__main__":
    main()
