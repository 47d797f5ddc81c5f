"""Physics of the tethered transport (Section V): MultibodyPlant, cables, wind."""
from .aero import Drag, add_drag, wind_trajectory
from .cables import (BeadCables, BeadChains, Cable, FloatingBodyIndex, Rope, TensionOnlyCables,
                     quaternion_to_rotation, unit_quaternions)
from .plant import (TransportPlant, add_transport_plant, axial_stiffness, cable_damping,
                    cable_stiffness, initial_positions, mission_path, payload_attachments,
                    resting_height, rope)
from .quadrotor import GRAVITY, QuadrotorModel

__all__ = ["BeadCables", "BeadChains", "Cable", "FloatingBodyIndex", "GRAVITY",
           "QuadrotorModel", "Rope", "TensionOnlyCables", "TransportPlant", "Drag", "add_drag",
           "add_transport_plant", "axial_stiffness", "cable_damping", "cable_stiffness",
           "initial_positions", "mission_path", "payload_attachments", "quaternion_to_rotation",
           "resting_height", "rope", "unit_quaternions", "wind_trajectory"]
