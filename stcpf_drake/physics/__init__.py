"""Physics of the tethered transport (Section V): MultibodyPlant, cables, wind."""
from .aero import AerodynamicDrag, wind_trajectory
from .cables import Cable, FloatingBodyIndex, TensionOnlyCables, quaternion_to_rotation
from .plant import (TransportPlant, add_transport_plant, cable_damping, cable_stiffness,
                    initial_positions, mission_path, payload_attachments)
from .quadrotor import GRAVITY, QuadrotorModel

__all__ = ["AerodynamicDrag", "Cable", "FloatingBodyIndex", "GRAVITY", "QuadrotorModel",
           "TensionOnlyCables", "TransportPlant", "add_transport_plant", "cable_damping",
           "cable_stiffness", "initial_positions", "mission_path", "payload_attachments",
           "quaternion_to_rotation", "wind_trajectory"]
