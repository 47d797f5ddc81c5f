"""Builds the Drake Diagram of a scenario.

Top level: one sub-diagram per UAV (`uav1`, `uav2`, ...) and the `network`
between them. Inside `uav{i}`: `mission_clock` (eq. 2), `broadcaster`
(eq. 5, or periodic, or continuous), `consensus` (eq. 4) and the `telemetry`
multiplexer feeding the `log`.
"""
from __future__ import annotations

from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import Multiplexer, VectorLogSink

from .coordination import (ConsensusLaw, ContinuousBroadcaster, ExponentialThreshold,
                           IdealNetwork, MissionClock, PeriodicBroadcaster,
                           SelfTriggeredBroadcaster, SeybothThreshold)
from .coordination.packet import PACKET_SIZE
from .graph import CommunicationGraph
from .scenario import Scenario, validate

# What the per-UAV log holds, in order; "error" is absent under continuous communication.
TELEMETRY = {"gamma": 1, "mu_affine": 2, "started": 1, "packet": PACKET_SIZE, "error": 1}


def telemetry_fields(scenario: Scenario) -> dict[str, int]:
    """The signals in each UAV's log and their sizes, in order."""
    if scenario.coordination.protocol == "continuous":
        return {k: v for k, v in TELEMETRY.items() if k != "error"}
    return dict(TELEMETRY)


def make_threshold(scenario: Scenario, l_ii: float):
    """The threshold law of eq. (5) selected by coordination.trigger."""
    tr = scenario.coordination.trigger
    if tr.law == "seyboth":
        return SeybothThreshold(tr.c0, tr.c1, tr.rate)
    return ExponentialThreshold(tr.alpha, tr.beta, l_ii, restarting=tr.law == "restarting_clock")


def make_broadcaster(scenario: Scenario, uav: int, l_ii: float):
    c = scenario.coordination
    t_start = scenario.team.start_times[uav - 1]
    if c.protocol == "continuous":
        return ContinuousBroadcaster(uav)
    if c.protocol == "periodic":
        return PeriodicBroadcaster(uav, t_start, c.period)
    ch = c.chattering
    return SelfTriggeredBroadcaster(
        uav, t_start, make_threshold(scenario, l_ii), dwell=c.trigger.dwell,
        max_rate=ch.max_rate, window=ch.window, action=ch.action, chatter_dwell=ch.dwell)


def make_uav_coordination(scenario: Scenario, graph: CommunicationGraph, uav: int) -> Diagram:
    """The coordination sub-diagram `uav{i}`: clock, broadcaster, consensus, log.

    Input `inbox` (neighbours' packets); outputs `packet`, `gamma`, `mu_affine`.
    """
    builder = DiagramBuilder()
    neighbours = graph.neighbours(uav)
    clock = builder.AddNamedSystem(
        "mission_clock", MissionClock(scenario.team.start_times[uav - 1]))
    broadcaster = builder.AddNamedSystem(
        "broadcaster", make_broadcaster(scenario, uav, float(len(neighbours))))
    consensus = builder.AddNamedSystem(
        "consensus", ConsensusLaw(scenario.coordination.k, len(neighbours)))
    builder.Connect(clock.GetOutputPort("gamma"), broadcaster.GetInputPort("gamma"))
    builder.Connect(consensus.GetOutputPort("mu_affine"), clock.GetInputPort("mu_affine"))
    if broadcaster.HasInputPort("mu_affine"):
        builder.Connect(consensus.GetOutputPort("mu_affine"),
                        broadcaster.GetInputPort("mu_affine"))
    builder.Connect(broadcaster.GetOutputPort("packet"), consensus.GetInputPort("own_packet"))
    builder.ExportInput(consensus.GetInputPort("inbox"), "inbox")
    builder.ExportOutput(broadcaster.GetOutputPort("packet"), "packet")
    builder.ExportOutput(clock.GetOutputPort("gamma"), "gamma")
    builder.ExportOutput(consensus.GetOutputPort("mu_affine"), "mu_affine")

    fields = telemetry_fields(scenario)
    telemetry = builder.AddNamedSystem("telemetry", Multiplexer(list(fields.values())))
    sources = {"gamma": clock, "started": clock, "mu_affine": consensus,
               "packet": broadcaster, "error": broadcaster}
    for port, name in enumerate(fields):
        builder.Connect(sources[name].GetOutputPort(name), telemetry.get_input_port(port))
    log = builder.AddNamedSystem(
        "log", VectorLogSink(sum(fields.values()), scenario.output.log_period))
    builder.Connect(telemetry.get_output_port(), log.get_input_port())
    if scenario.coordination.protocol != "continuous":
        # Every broadcast starts a Simulator step, so a per-step log sees them all.
        packets = builder.AddNamedSystem("broadcast_log", VectorLogSink(PACKET_SIZE, 0.0))
        builder.Connect(broadcaster.GetOutputPort("packet"), packets.get_input_port())

    diagram = builder.Build()
    diagram.set_name(f"uav{uav}")
    return diagram


def build_diagram(scenario: Scenario) -> Diagram:
    """The coordination Diagram of a scenario: `uav1`..`uavN` and the `network`."""
    validate(scenario)
    graph = scenario.graph()
    builder = DiagramBuilder()
    network = builder.AddNamedSystem("network", IdealNetwork(graph))
    for uav in range(1, graph.n + 1):
        team_member = builder.AddSystem(make_uav_coordination(scenario, graph, uav))
        builder.Connect(network.GetOutputPort(f"uav{uav}_inbox"),
                        team_member.GetInputPort("inbox"))
        builder.Connect(team_member.GetOutputPort("packet"),
                        network.GetInputPort(f"uav{uav}_packet"))
    diagram = builder.Build()
    diagram.set_name("stcpf_coordination")
    return diagram
