"""One UAV's flight inside its sub-diagram: the desired path (eq. 1), the path follower
and velocity tracker (Problem 1) and the rotors."""
from __future__ import annotations

from pydrake.multibody.plant import Propeller
from pydrake.systems.framework import DiagramBuilder, OutputPort
from pydrake.systems.primitives import Demultiplexer

from ..coordination.config import Continuous
from ..mission import desired_path
from ..physics.plant import TransportPlant, mission_path
from .follower import PathFollower, VelocityTracker

# What the team's log holds of each UAV's flight: p_i^d (3), the velocity command (3), the
# rotor thrusts (4).
FLIGHT_TELEMETRY = ("position", "velocity_command", "rotor_thrusts")


def add_flight(builder: DiagramBuilder, scenario, physics: TransportPlant, uav: int,
               gamma: OutputPort, gamma_rate: OutputPort) -> tuple[dict, dict]:
    """Adds UAV `uav`'s desired path, path follower, velocity tracker and rotors, driven by
    its mission time `gamma` and its rate; exports the inputs `uav_state` and `body_poses`
    and the output `rotor_forces`. Returns the FLIGHT_TELEMETRY sources, and the indices
    of what it exported by name."""
    transport, control = scenario.transport, scenario.transport.control
    desired = builder.AddNamedSystem("desired_path", desired_path(
        mission_path(transport), transport.formation[uav - 1],
        continuous_diagram=isinstance(scenario.coordination, Continuous)
        or transport.plant.time_step == 0))
    split = builder.AddNamedSystem("desired_split", Demultiplexer([3, 3]))   # p_i^d, tangent
    follower = builder.AddNamedSystem("path_follower", PathFollower(
        period=control.period, position_gain=control.position_gain,
        max_speed=control.max_speed))
    tracker = builder.AddNamedSystem("velocity_tracker", VelocityTracker(
        physics.model, period=control.inner_period, velocity_gain=control.velocity_gain,
        integral_gain=control.velocity_integral_gain, max_tilt_deg=control.max_tilt_deg,
        attitude_frequency=control.attitude_frequency,
        attitude_damping=control.attitude_damping))
    thrusts = builder.AddNamedSystem("tracker_state", Demultiplexer([4, 3]))  # thrusts, integral
    rotors = builder.AddNamedSystem("rotors", Propeller(physics.rotors(uav - 1)))
    builder.Connect(gamma, desired.get_input_port())
    builder.Connect(desired.get_output_port(), split.get_input_port())
    builder.Connect(split.get_output_port(0), follower.GetInputPort("desired_position"))
    builder.Connect(split.get_output_port(1), follower.GetInputPort("tangent"))
    builder.Connect(gamma_rate, follower.GetInputPort("gamma_rate"))
    builder.Connect(follower.GetOutputPort("velocity_command"),
                    tracker.GetInputPort("velocity_command"))
    builder.Connect(tracker.GetOutputPort("state"), thrusts.get_input_port())
    builder.Connect(thrusts.get_output_port(0), rotors.get_command_input_port())
    state = builder.ExportInput(follower.GetInputPort("uav_state"), "uav_state")
    builder.ConnectInput(state, tracker.GetInputPort("uav_state"))
    exported = {"uav_state": state,
                "body_poses": builder.ExportInput(rotors.get_body_poses_input_port(),
                                                  "body_poses"),
                "rotor_forces": builder.ExportOutput(rotors.get_spatial_forces_output_port(),
                                                     "rotor_forces")}
    return {"position": split.get_output_port(0),
            "velocity_command": follower.GetOutputPort("velocity_command"),
            "rotor_thrusts": thrusts.get_output_port(0)}, exported
