"""Builds the Drake Diagram of a scenario.

Top level: one sub-diagram per UAV (`uav1`, `uav2`, ...), the `network`
between them, the `schedule` of the next self-triggered broadcast and the
team's `telemetry` multiplexer feeding the `log`; with
`transport`, also the MultibodyPlant `plant` and its `scene_graph`, the
`cables`, the `drag` of the `wind`, and their sums.
Inside `uav{i}`: `mission_clock` (eq. 2; `clock_state` splits its state into
gamma_i and the drift D_i), `broadcaster` (eq. 5, or periodic, or continuous; it
records its broadcasts in its state), `consensus` (eq. 4, and the start of eq. 2);
with transport, the `desired_path` (eq. 1), the `path_follower` (outer loop),
the `velocity_tracker` (inner loop) and the `rotors` (Drake's Propeller).
"""
from __future__ import annotations

import math

from pydrake.multibody.plant import ExternallyAppliedSpatialForceMultiplexer
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import Demultiplexer, Multiplexer, VectorLogSink

from .control.flight import FLIGHT_TELEMETRY, add_flight
from .coordination import (ConsensusLaw, ContinuousBroadcaster, ControlTickBroadcaster,
                           DynamicTriggeredBroadcaster,
                           ExponentialThreshold, IdealNetwork, LossyNetwork, mission_clock,
                           PeriodicBroadcaster, SelfTriggeredBroadcaster, SeybothThreshold,
                           TriggerSchedule)
from .coordination.packet import PACKET_SIZE
from .graph import CommunicationGraph
from .physics import TransportPlant
from .physics.assembly import add_physics
from .scenario import Scenario, validate

# What the team's log holds of each UAV, in order.
TELEMETRY = {"gamma": 1, "mu_affine": 2, "started": 1, "packet": PACKET_SIZE, "error": 1}


def telemetry_fields(scenario: Scenario) -> dict[str, int]:
    """The signals the team's log holds of each UAV, and their sizes, in order."""
    fields = dict(TELEMETRY)
    if scenario.coordination.protocol == "continuous":
        del fields["error"]
    if scenario.transport is not None:
        fields.update(FLIGHT_TELEMETRY)
    return fields


def make_threshold(scenario: Scenario, l_ii: float):
    """The threshold law of eq. (5) selected by coordination.trigger."""
    tr = scenario.coordination.trigger
    if tr.law == "seyboth":
        return SeybothThreshold(tr.c0, tr.c1, tr.rate)
    return ExponentialThreshold(tr.alpha, tr.beta, l_ii, restarting=tr.law == "restarting_clock")


def make_broadcaster(scenario: Scenario, uav: int, l_ii: float):
    c = scenario.coordination
    t_start = scenario.team.start_times[uav - 1]
    silent = min([f.at for f in scenario.faults.radio_failures if f.uav == uav],
                 default=math.inf)
    if c.protocol == "continuous":
        return ContinuousBroadcaster(uav)
    if c.protocol == "periodic":
        return PeriodicBroadcaster(uav, t_start, c.period, silent_from=silent)
    if c.trigger.law == "dynamic":
        tr = c.trigger
        return DynamicTriggeredBroadcaster(
            uav, t_start, int(l_ii), sigma=tr.sigma, theta=tr.theta, delta=tr.delta,
            beta=tr.beta, eta0=tr.eta0, dwell=tr.dwell, silent_from=silent)
    if c.trigger.check == "control_tick":
        return ControlTickBroadcaster(uav, t_start, make_threshold(scenario, l_ii), c.trigger.tick,
                                      silent_from=silent)
    ch = c.chattering
    return SelfTriggeredBroadcaster(
        uav, t_start, make_threshold(scenario, l_ii), dwell=c.trigger.dwell,
        max_rate=ch.max_rate, window=ch.window, action=ch.action, chatter_dwell=ch.dwell,
        horizon=scenario.duration, max_step=scenario.simulator.max_step_size, scheduled=True,
        silent_from=silent)


def make_network(scenario: Scenario, graph: CommunicationGraph):
    """The network of scenario.network: ideal, or with delay and loss."""
    net = scenario.network
    if net.model == "ideal":
        return IdealNetwork(graph)
    return LossyNetwork(graph, delay=net.delay, jitter=net.jitter, loss=net.loss,
                        burst=net.burst, seed=net.seed)


def make_uav(scenario: Scenario, graph: CommunicationGraph, uav: int,
             physics: TransportPlant | None = None) -> Diagram:
    """The sub-diagram `uav{i}`: coordination (clock, broadcaster, consensus) and, with
    physics, the path following and the rotors of UAV i.

    Inputs `inbox` (neighbours' packets) and, with physics, `uav_state` and
    `body_poses`; outputs `packet`, `gamma`, `mu_affine`, the other `telemetry_fields`
    and, with physics, `rotor_forces`.
    """
    builder = DiagramBuilder()
    neighbours = graph.neighbours(uav)
    clock = builder.AddNamedSystem("mission_clock", mission_clock())
    state = builder.AddNamedSystem("clock_state", Demultiplexer(2))   # gamma_i, D_i
    broadcaster = builder.AddNamedSystem(
        "broadcaster", make_broadcaster(scenario, uav, float(len(neighbours))))
    consensus = builder.AddNamedSystem("consensus", ConsensusLaw(
        scenario.coordination.k, len(neighbours), scenario.team.start_times[uav - 1]))
    builder.Connect(consensus.GetOutputPort("rate_affine"), clock.get_input_port())
    builder.Connect(clock.get_output_port(), state.get_input_port())
    gamma = state.get_output_port(0)
    builder.Connect(gamma, broadcaster.GetInputPort("gamma"))
    if broadcaster.HasInputPort("drift"):
        builder.Connect(state.get_output_port(1), broadcaster.GetInputPort("drift"))
    if broadcaster.HasInputPort("mu_affine"):
        builder.Connect(consensus.GetOutputPort("mu_affine"),
                        broadcaster.GetInputPort("mu_affine"))
    builder.Connect(broadcaster.GetOutputPort("packet"), consensus.GetInputPort("own_packet"))
    inbox = builder.ExportInput(consensus.GetInputPort("inbox"), "inbox")
    if broadcaster.HasInputPort("inbox"):
        builder.ConnectInput(inbox, broadcaster.GetInputPort("inbox"))
    if broadcaster.HasInputPort("team_next_broadcast"):
        builder.ExportInput(broadcaster.GetInputPort("team_next_broadcast"),
                            "team_next_broadcast")
        builder.ExportOutput(broadcaster.GetOutputPort("next_trigger"), "next_trigger")
    sources = {"gamma": gamma, "started": consensus.GetOutputPort("started"),
               "mu_affine": consensus.GetOutputPort("mu_affine"),
               "packet": broadcaster.GetOutputPort("packet")}
    if broadcaster.HasOutputPort("error"):
        sources["error"] = broadcaster.GetOutputPort("error")

    if physics is not None:
        sources.update(add_flight(builder, scenario, physics, uav, gamma,
                                  consensus.GetOutputPort("gamma_rate")))

    for name in telemetry_fields(scenario):   # packet, gamma, mu_affine among them
        builder.ExportOutput(sources[name], name)
    diagram = builder.Build()
    diagram.set_name(f"uav{uav}")
    return diagram


def _add_telemetry(builder: DiagramBuilder, scenario: Scenario, members: list[Diagram]):
    """One `telemetry` multiplexer of every UAV's `telemetry_fields`, UAV after UAV, and
    its `log` (every Simulator step, or every output.log_period s). One log for the team,
    not one per UAV: a Context's cost to change time grows with its number of systems."""
    fields = telemetry_fields(scenario)
    telemetry = builder.AddNamedSystem(
        "telemetry", Multiplexer(list(fields.values()) * len(members)))
    for i, member in enumerate(members):
        for k, name in enumerate(fields):
            builder.Connect(member.GetOutputPort(name),
                            telemetry.get_input_port(i * len(fields) + k))
    log = builder.AddNamedSystem("log", VectorLogSink(
        telemetry.get_output_port().size(), scenario.output.log_period))
    builder.Connect(telemetry.get_output_port(), log.get_input_port())


def build_diagram(scenario: Scenario, meshcat=None, winch=None) -> Diagram:
    """The Diagram of a scenario: `uav1`..`uavN`, the `network` and, with `transport`,
    the physics (and its Meshcat replay if a Meshcat is given; `winch`: see add_physics)."""
    validate(scenario)
    graph = scenario.graph()
    builder = DiagramBuilder()
    physics = None
    if scenario.transport is not None:
        physics = add_physics(builder, scenario, meshcat, winch)
    network = builder.AddNamedSystem("network", make_network(scenario, graph))
    forces, members = [], []
    for uav in range(1, graph.n + 1):
        member = builder.AddSystem(make_uav(scenario, graph, uav, physics))
        members.append(member)
        builder.Connect(network.GetOutputPort(f"uav{uav}_inbox"), member.GetInputPort("inbox"))
        builder.Connect(member.GetOutputPort("packet"), network.GetInputPort(f"uav{uav}_packet"))
        if physics is not None:
            plant = physics.plant
            instance = plant.GetModelInstanceByName(f"uav{uav}")
            builder.Connect(plant.get_state_output_port(instance),
                            member.GetInputPort("uav_state"))
            builder.Connect(plant.get_body_poses_output_port(), member.GetInputPort("body_poses"))
            forces.append(member.GetOutputPort("rotor_forces"))
    if members[0].HasInputPort("team_next_broadcast"):
        schedule = builder.AddNamedSystem("schedule", TriggerSchedule(len(members)))
        for uav, member in enumerate(members, start=1):
            builder.Connect(member.GetOutputPort("next_trigger"),
                            schedule.GetInputPort(f"uav{uav}_next_trigger"))
            builder.Connect(schedule.GetOutputPort("next_broadcast"),
                            member.GetInputPort("team_next_broadcast"))
    _add_telemetry(builder, scenario, members)
    if physics is not None:
        mux = builder.AddNamedSystem("rotor_forces",
                                     ExternallyAppliedSpatialForceMultiplexer(len(forces)))
        for k, port in enumerate(forces):
            builder.Connect(port, mux.get_input_port(k))
        builder.Connect(mux.get_output_port(), physics.plant.get_applied_spatial_force_input_port())
    diagram = builder.Build()
    diagram.set_name("stcpf_transport" if physics is not None else "stcpf_coordination")
    return diagram
