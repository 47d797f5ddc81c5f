"""The transport's physics in a Diagram: the plant, the cables (which also watch for the
transport's faults, and apply the wind's drag), their loggers, the replay, and the reading of
the logged physics."""
from __future__ import annotations

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import VectorLogSink

from .aero import Drag, GustField, cable_drag_area
from .cables import (BeadCables, BeadChains, Faults, TensionOnlyCables,
                     WitnessedTensionOnlyCables, attachment, unit_quaternions)
from .config import Massless, plant_config, stepping
from .plant import TransportPlant, add_transport_plant, rope
from .reel import add_rest_lengths


def _cables(physics: TransportPlant, scenario):
    """The cable system of transport.cable.model, its beads at rest at the plant's start
    (in the wind then)."""
    plant, transport = physics.plant, scenario.transport
    nq, nv = plant.num_positions(), plant.num_velocities()
    faults = Faults(tuple(b.floating_positions_start() + 6 for b in physics.uavs),
                    transport.min_altitude)
    drag = Drag.of(physics.uav_index + [physics.payload_index], [transport.wind.uav_drag_area]
                   * len(physics.uavs) + [transport.wind.payload_drag_area], nq)
    wind, cable_area = GustField.of(transport.wind), cable_drag_area(transport.wind,
                                                                      transport.cable)
    common = dict(nq=nq, nv=nv, drag=drag, wind=wind, cable_area=cable_area,
                  breaks={b.cable - 1: b.at for b in scenario.faults.cable_breaks},
                  stop_on_break=scenario.faults.on_cable_break == "stop")
    cable = transport.cable
    steps = stepping(transport, len(physics.uavs), scenario.duration)
    if isinstance(cable.model, Massless) and transport.plant.time_step == 0.0:
        return WitnessedTensionOnlyCables(physics.cables, rope(transport), faults, **common)
    if isinstance(cable.model, Massless):
        return TensionOnlyCables(physics.cables, rope(transport), faults,
                                 period=transport.plant.time_step, **common)
    x = plant.GetPositionsAndVelocities(plant.CreateDefaultContext()).tolist()
    ends = np.array([[attachment(c.uav.frame(x, nq), c.p_uav)[:3],
                      attachment(c.payload.frame(x, nq), c.p_payload)[:3]]
                     for c in physics.cables])
    chains = BeadChains(len(physics.cables), cable.model.segments, steps.rope,
                        wind=wind, cable_area=cable_area)
    L = np.full(len(physics.cables), cable.initial_length)
    initial = chains.relax(ends, chains.straight(ends, L), L)
    return BeadCables(physics.cables, steps.rope, faults, beads=cable.model.segments,
                      period=steps.step, initial=initial, **common)


def add_physics(builder: DiagramBuilder, scenario, meshcat=None, winch=None) -> TransportPlant:
    """The plant, the cables (with the wind's drag) and their rest lengths, the loggers of
    the physics and, given a Meshcat, its replay. The rest lengths come from the scenario's
    schedule, or from `winch(builder, plant, cables)`, which adds a user's own systems and
    returns the output port (N lengths) that drives the cables' `rest_lengths`."""
    physics = add_transport_plant(builder, scenario, plant_config(
        scenario.transport, len(scenario.transport.formation), scenario.duration))
    plant, transport = physics.plant, scenario.transport
    cables = builder.AddNamedSystem("cables", _cables(physics, scenario))
    lengths = add_rest_lengths(builder, transport.cable, len(physics.uavs), scenario.duration) \
        if winch is None else winch(builder, plant, cables)
    builder.Connect(lengths, cables.GetInputPort("rest_lengths"))
    builder.Connect(plant.get_state_output_port(), cables.GetInputPort("state"))
    builder.Connect(cables.GetOutputPort("generalized_forces"),
                    plant.get_applied_generalized_force_input_port())
    period = scenario.output.log_period
    for name, port in (("plant_log", plant.get_state_output_port()),
                       ("tension_log", cables.GetOutputPort("tensions")),
                       ("stretch_log", cables.GetOutputPort("stretch")),
                       ("rest_length_log", lengths),
                       ("chain_log", cables.GetOutputPort("chain"))):
        sink = builder.AddNamedSystem(name, VectorLogSink(port.size(), period))
        builder.Connect(port, sink.get_input_port())
    # The plant's state at every plant step (every Simulator step with a continuous plant):
    # the lift-off and the payload's swing, whatever the log period.
    steps = builder.AddNamedSystem("step_log", VectorLogSink(
        plant.num_multibody_states(), plant.time_step()))
    builder.Connect(plant.get_state_output_port(), steps.get_input_port())
    transitions = builder.AddNamedSystem("cable_event_log", VectorLogSink(
        cables.GetOutputPort("taut").size(), 0.0))
    builder.Connect(cables.GetOutputPort("taut"), transitions.get_input_port())
    if meshcat is not None:
        from ..visualization import add_replay
        add_replay(builder, physics, cables, meshcat, transport)
    return physics


def uav_bodies(plant, n: int):
    """The rigid bodies of UAVs 1..n."""
    return [plant.GetBodyByName("body", plant.GetModelInstanceByName(f"uav{i}"))
            for i in range(1, n + 1)]


def collect_physics(scenario, diagram: Diagram, context) -> dict[str, np.ndarray]:
    """The logged physics: "t"; "uav_position" (N, 3, T) and "uav_velocity"; "payload_position"
    (3, T) and "payload_quaternion" (4, T, [w, x, y, z], unit norm: `unit_quaternions`
    of the plant's state); "tension" (N, T) at the UAVs and
    "tension_payload" at the payload; "stretch" and "rest_length" (N, T); "chain"
    (N, nodes, 3, T): every cable's nodes from the UAV's attachment to the payload's (its
    beads between); "cable_events": (k, 3) rows of (t, cable, taut) for every switch of a
    cable between slack and taut (taut: every piece taut), t the plant step it switched
    at; "segment_switches": the switches of single pieces; "cable_broken_at" (N): when each
    cable broke (NaN: never);
    "tension_max", "tension_max_at" and "tension_min" (2N, at the UAVs then at the payload):
    the extremes over every plant step, which no log period moves; "step_t",
    "uav_step_position" (N, 3, S), "payload_step_position" and "payload_step_quaternion":
    the positions at every plant step."""
    plant = diagram.GetSubsystemByName("plant")
    log = diagram.GetSubsystemByName("plant_log").FindLog(context)
    t, x = log.sample_times(), log.data()
    nq, n = plant.num_positions(), scenario.n
    out = {"t": t}
    positions, velocities = [], []
    for body in uav_bodies(plant, n):
        q, v = body.floating_positions_start(), body.floating_velocities_start_in_v()
        positions.append(x[q + 4:q + 7])
        velocities.append(x[nq + v + 3:nq + v + 6])
    out["uav_position"], out["uav_velocity"] = np.array(positions), np.array(velocities)
    payload = plant.GetBodyByName("payload")
    q = payload.floating_positions_start()
    out["payload_position"] = x[q + 4:q + 7]
    out["payload_quaternion"] = unit_quaternions(x[q:q + 4])
    steps = diagram.GetSubsystemByName("step_log").FindLog(context)
    s = steps.data()
    out["step_t"] = steps.sample_times()
    out["uav_step_position"] = np.array([s[body.floating_positions_start() + 4:
                                           body.floating_positions_start() + 7]
                                         for body in uav_bodies(plant, n)])
    out["payload_step_position"] = s[q + 4:q + 7]
    out["payload_step_quaternion"] = unit_quaternions(s[q:q + 4])

    def logged(name):
        return diagram.GetSubsystemByName(name).FindLog(context).data()
    tension = logged("tension_log")
    out["tension"], out["tension_payload"] = tension[:n], tension[n:]
    out["stretch"], out["rest_length"] = logged("stretch_log"), logged("rest_length_log")
    chain = logged("chain_log")
    out["chain"] = chain.reshape(n, -1, 3, chain.shape[-1])
    modes = diagram.GetSubsystemByName("cable_event_log").FindLog(context)
    times = modes.sample_times()
    pieces = modes.data().reshape(n, -1, len(times))
    taut = pieces.min(axis=1)
    # A Simulator step's updates happen at its start and its per-step log at its end: the
    # switch that sample k shows happened at the update of sample k - 1's time.
    events = [(times[k - 1], i + 1, taut[i, k]) for k in range(1, taut.shape[1])
              for i in range(n) if taut[i, k] != taut[i, k - 1]]
    out["cable_events"] = np.array(events, dtype=float).reshape(-1, 3)
    out["segment_switches"] = np.abs(np.diff(pieces, axis=-1)).sum(axis=(1, 2))
    cables = diagram.GetSubsystemByName("cables")
    own = cables.GetMyContextFromRoot(context)
    out["cable_broken_at"] = np.array(cables.GetOutputPort("broken").Eval(own))
    extremes = np.array(cables.GetOutputPort("tension_extremes").Eval(own)).reshape(3, -1)
    out["tension_max"], out["tension_max_at"], out["tension_min"] = extremes
    return out
