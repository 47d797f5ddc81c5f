"""The transport's physics in a Diagram: the plant, the cables, the wind and its drag,
their loggers, the replay, the fault monitor, and the reading of the logged physics."""
from __future__ import annotations

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder, EventStatus
from pydrake.systems.primitives import Adder, TrajectorySource, VectorLogSink

from .aero import AerodynamicDrag, wind_trajectory
from .cables import TensionOnlyCables
from .plant import TransportPlant, add_transport_plant, cable_damping, cable_stiffness

EXPLODING_SPEED = 200.0


def add_physics(builder: DiagramBuilder, scenario, meshcat=None) -> TransportPlant:
    """The plant, the cables, the wind and its drag, the loggers of the physics and, given a
    Meshcat, its replay."""
    physics = add_transport_plant(builder, scenario)
    plant, transport = physics.plant, scenario.transport
    nq, nv = plant.num_positions(), plant.num_velocities()
    cables = builder.AddNamedSystem("cables", TensionOnlyCables(
        physics.cables, nq=nq, nv=nv, length=transport.cable.length,
        stiffness=cable_stiffness(transport.cable), damping=cable_damping(transport),
        period=transport.plant.time_step,
        breaks={b.cable - 1: b.at for b in scenario.faults.cable_breaks},
        stop_on_break=scenario.faults.on_cable_break == "stop"))
    wind = builder.AddNamedSystem("wind", TrajectorySource(
        wind_trajectory(transport.wind, scenario.duration)))
    drag = builder.AddNamedSystem("drag", AerodynamicDrag(
        physics.uav_index + [physics.payload_index],
        [transport.wind.uav_drag_area] * len(physics.uavs) + [transport.wind.payload_drag_area],
        nq=nq, nv=nv))
    disturbances = builder.AddNamedSystem("disturbances", Adder(2, nv))
    builder.Connect(plant.get_state_output_port(), cables.GetInputPort("state"))
    builder.Connect(plant.get_state_output_port(), drag.GetInputPort("state"))
    builder.Connect(wind.get_output_port(), drag.GetInputPort("wind"))
    builder.Connect(cables.GetOutputPort("generalized_forces"), disturbances.get_input_port(0))
    builder.Connect(drag.GetOutputPort("generalized_forces"), disturbances.get_input_port(1))
    builder.Connect(disturbances.get_output_port(),
                    plant.get_applied_generalized_force_input_port())
    period = scenario.output.log_period
    for name, port in (("plant_log", plant.get_state_output_port()),
                       ("tension_log", cables.GetOutputPort("tensions")),
                       ("stretch_log", cables.GetOutputPort("stretch"))):
        sink = builder.AddNamedSystem(name, VectorLogSink(port.size(), period))
        builder.Connect(port, sink.get_input_port())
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
    (3, T) and "payload_quaternion" (4, T); "tension" and "stretch" (N, T); "cable_events":
    (k, 3) rows of (t, cable, taut) for every slack/taut switch; "cable_broken_at" (N): when
    each cable broke (NaN: never)."""
    plant = diagram.GetSubsystemByName("plant")
    log = diagram.GetSubsystemByName("plant_log").FindLog(context)
    t, x = log.sample_times(), log.data()
    nq = plant.num_positions()
    out = {"t": t}
    positions, velocities = [], []
    for body in uav_bodies(plant, scenario.n):
        q, v = body.floating_positions_start(), body.floating_velocities_start_in_v()
        positions.append(x[q + 4:q + 7])
        velocities.append(x[nq + v + 3:nq + v + 6])
    out["uav_position"], out["uav_velocity"] = np.array(positions), np.array(velocities)
    payload = plant.GetBodyByName("payload")
    q = payload.floating_positions_start()
    out["payload_position"], out["payload_quaternion"] = x[q + 4:q + 7], x[q:q + 4]
    for name in ("tension", "stretch"):
        out[name] = diagram.GetSubsystemByName(f"{name}_log").FindLog(context).data()
    modes = diagram.GetSubsystemByName("cable_event_log").FindLog(context)
    taut, times = modes.data(), modes.sample_times()
    events = [(times[k], i + 1, taut[i, k]) for k in range(1, taut.shape[1])
              for i in range(taut.shape[0]) if taut[i, k] != taut[i, k - 1]]
    out["cable_events"] = np.array(events, dtype=float).reshape(-1, 3)
    cables = diagram.GetSubsystemByName("cables")
    out["cable_broken_at"] = np.array(cables.GetOutputPort("broken").Eval(
        cables.GetMyContextFromRoot(context)))
    return out


def fault_monitor(scenario, diagram: Diagram, faults: list[str]):
    """A Simulator monitor that ends the run, naming what, who and when, if a UAV flies
    below transport.min_altitude, a cable stretches past its breaking strain, or the
    plant's state stops being finite. `faults` receives the message."""
    transport = scenario.transport
    plant = diagram.GetSubsystemByName("plant")
    cables = diagram.GetSubsystemByName("cables")
    heights = [body.floating_positions_start() + 6 for body in uav_bodies(plant, scenario.n)]
    breaking = transport.cable.breaking_strain * transport.cable.length

    def monitor(root_context):
        t = root_context.get_time()
        x = plant.get_state_output_port().Eval(plant.GetMyContextFromRoot(root_context))
        what = None
        if not np.all(np.isfinite(x)):
            what = f"the plant state is not finite at t = {t:.3f} s"
        elif np.max(np.abs(x[plant.num_positions():])) > EXPLODING_SPEED:
            what = (f"the plant state is exploding at t = {t:.3f} s: a speed above "
                    f"{EXPLODING_SPEED:g} (m/s or rad/s)")
        else:
            for i, k in enumerate(heights, start=1):
                if x[k] < transport.min_altitude:
                    what = (f"UAV {i} is at z = {x[k]:.3f} m, below transport.min_altitude = "
                            f"{transport.min_altitude} m, at t = {t:.3f} s")
                    break
            sub = cables.GetMyContextFromRoot(root_context)
            stretch = cables.GetOutputPort("stretch").Eval(sub)
            whole = np.isnan(cables.GetOutputPort("broken").Eval(sub))
            for i, (s, intact) in enumerate(zip(stretch, whole), start=1):
                if what is None and intact and s > breaking:
                    what = (f"cable {i} is stretched {s:.3f} m, past its breaking strain "
                            f"({transport.cable.breaking_strain:g} of {transport.cable.length} m), "
                            f"at t = {t:.3f} s")
        if what is None:
            return EventStatus.Succeeded()
        faults.append(what)
        return EventStatus.ReachedTermination(diagram, what)
    return monitor
