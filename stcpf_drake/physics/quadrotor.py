"""The rigid-body model of one DJI Matrice 210 class quadrotor, shared by the plant
(its inertia and rotors) and the controller (its mixer)."""
from __future__ import annotations

import dataclasses
import math

import numpy as np

GRAVITY = 9.81
CORE_FRACTION = 0.65          # of the mass in the central body; the rest in 4 motor pods
CORE_BOX = (0.40, 0.30, 0.25)  # m


@dataclasses.dataclass(frozen=True)
class QuadrotorModel:
    mass: float
    wheelbase: float            # motor to opposite motor, m
    max_takeoff_mass: float
    thrust_to_weight: float
    yaw_moment_ratio: float
    attachment: float           # cable attachment below the body origin, m

    @classmethod
    def from_config(cls, config) -> "QuadrotorModel":
        return cls(config.mass, config.wheelbase, config.max_takeoff_mass,
                   config.thrust_to_weight, config.yaw_moment_ratio, config.attachment)

    @property
    def arm(self) -> float:
        return 0.5 * self.wheelbase

    @property
    def rotor_positions(self) -> np.ndarray:
        """(4, 3) rotor centres in the body frame, X configuration: front-left, back-left,
        back-right, front-right."""
        a = self.arm / math.sqrt(2.0)
        return np.array([[a, a, 0.0], [-a, a, 0.0], [-a, -a, 0.0], [a, -a, 0.0]])

    @property
    def spin(self) -> np.ndarray:
        """+1 for a rotor whose drag torque is about +z (diagonal pairs alike)."""
        return np.array([1.0, -1.0, 1.0, -1.0])

    @property
    def max_rotor_thrust(self) -> float:
        """Thrust limit per rotor: the MTOW times the thrust-to-weight ratio, over four."""
        return self.thrust_to_weight * self.max_takeoff_mass * GRAVITY / 4.0

    @property
    def inertia(self) -> np.ndarray:
        """Central body as a solid box plus four point-mass motor pods on the arms."""
        m_core, m_pod = CORE_FRACTION * self.mass, (1 - CORE_FRACTION) * self.mass / 4.0
        x, y, z = CORE_BOX
        core = m_core / 12.0 * np.diag([y * y + z * z, x * x + z * z, x * x + y * y])
        pods = sum(m_pod * (np.dot(r, r) * np.eye(3) - np.outer(r, r))
                   for r in self.rotor_positions)
        return core + pods

    @property
    def allocation(self) -> np.ndarray:
        """A with [f, Mx, My, Mz] = A @ rotor thrusts."""
        r = self.rotor_positions
        return np.vstack([np.ones(4), r[:, 1], -r[:, 0], self.spin * self.yaw_moment_ratio])

    def lift_margin(self, payload_share: float) -> float:
        """How much more than (mass + payload_share) g the four rotors can give, as a ratio."""
        return 4 * self.max_rotor_thrust / ((self.mass + payload_share) * GRAVITY)
