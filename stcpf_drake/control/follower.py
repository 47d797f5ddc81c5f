"""Path following, Problem 1: an outer loop that turns the desired path into a velocity
command (as the vendor SDK receives it) and an inner loop that flies that velocity."""
from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import LeafSystem

from ..physics.cables import cross, quaternion_to_rotation
from ..physics.quadrotor import GRAVITY, QuadrotorModel

UAV_STATE = 13      # [qw qx qy qz x y z wx wy wz vx vy vz], world-frame velocities


class PathFollower(LeafSystem):
    """Outer loop, every `period` s (the 0.1 s of the experiment's control program):
    v_cmd = (d p_d / d gamma) * (d gamma / dt) + kp (p_d(gamma) - p), clipped to v_max.

    Before its start (d gamma/dt = 0, gamma = 0) a UAV holds p_i^d(0). Inputs
    `desired_position`, `tangent`, `gamma_rate`, `uav_state`; output `velocity_command`.
    """

    def __init__(self, *, period: float, position_gain: float, max_speed: float):
        super().__init__()
        self._kp, self._v_max = position_gain, max_speed
        self._desired = self.DeclareVectorInputPort("desired_position", 3)
        self._tangent = self.DeclareVectorInputPort("tangent", 3)
        self._rate = self.DeclareVectorInputPort("gamma_rate", 1)
        self._uav = self.DeclareVectorInputPort("uav_state", UAV_STATE)
        self._command = self.DeclareDiscreteState(3)
        self.DeclareStateOutputPort("velocity_command", self._command)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)

    def _update(self, context, discrete_state):
        p = self._uav.Eval(context)[4:7]
        v = self._tangent.Eval(context) * self._rate.Eval(context)[0] \
            + self._kp * (self._desired.Eval(context) - p)
        speed = np.linalg.norm(v)
        if speed > self._v_max:
            v *= self._v_max / speed
        discrete_state.set_value(self._command, v)


def vee(m: np.ndarray) -> np.ndarray:
    return np.array([m[2, 1], m[0, 2], m[1, 0]])


class VelocityTracker(LeafSystem):
    """Inner loop, every `period` s: tracks `velocity_command` on the rigid body.

    A PI velocity loop gives the desired acceleration (tilt-limited); the thrust vector
    m (a + g e3) fixes the desired body z axis, yaw is held at 0, and a geometric SO(3)
    attitude controller (Lee, Leok and McClamroch 2010) gives the moments; the mixer
    turns [f, M] into four rotor thrusts within [0, T_max]. Cable tension and wind are
    disturbances that the integral term rejects. Geometric because it is free of the
    singularities of Euler angles and its gains map to a natural frequency directly.
    Inputs `velocity_command`, `uav_state`; output `rotor_thrusts`.
    """

    def __init__(self, model: QuadrotorModel, *, period: float, velocity_gain: float,
                 integral_gain: float, max_tilt_deg: float, attitude_frequency: float,
                 attitude_damping: float):
        super().__init__()
        self._model, self._dt = model, period
        self._kv, self._ki = velocity_gain, integral_gain
        self._tan_tilt = math.tan(math.radians(max_tilt_deg))
        self._J = model.inertia
        self._kR = attitude_frequency ** 2
        self._kW = 2.0 * attitude_damping * attitude_frequency
        self._mixer = np.linalg.inv(model.allocation)
        self._t_max = model.max_rotor_thrust
        self._command = self.DeclareVectorInputPort("velocity_command", 3)
        self._uav = self.DeclareVectorInputPort("uav_state", UAV_STATE)
        self._integral = self.DeclareDiscreteState(3)
        self._thrusts = self.DeclareDiscreteState(np.full(4, model.mass * GRAVITY / 4.0))
        self.DeclareStateOutputPort("rotor_thrusts", self._thrusts)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)

    def _update(self, context, discrete_state):
        x = self._uav.Eval(context)
        R = quaternion_to_rotation(x[0:4])
        omega = R.T @ x[7:10]                       # body rates
        error = x[10:13] - self._command.Eval(context)
        integral = context.get_discrete_state(self._integral).value() + error * self._dt
        integral = np.minimum(np.maximum(integral, -10.0), 10.0)
        a = -self._kv * error - self._ki * integral
        a[2] = max(a[2] + GRAVITY, 0.3 * GRAVITY)
        horizontal = math.hypot(a[0], a[1])
        if horizontal > self._tan_tilt * a[2]:
            a[:2] *= self._tan_tilt * a[2] / horizontal
        force = self._model.mass * a
        b3 = force / math.sqrt(force @ force)
        b2 = np.array([0.0, b3[2], -b3[1]])          # b3 x [1, 0, 0]
        b2 /= math.sqrt(b2 @ b2)
        R_d = np.array([cross(b2, b3), b2, b3]).T
        e_R = 0.5 * vee(R_d.T @ R - R.T @ R_d)
        moment = self._J @ (-self._kR * e_R - self._kW * omega) \
            + cross(omega, self._J @ omega)
        wrench = np.array([force @ R[:, 2], moment[0], moment[1], moment[2]])
        rotors = np.minimum(np.maximum(self._mixer @ wrench, 0.0), self._t_max)
        discrete_state.set_value(self._integral, integral)
        discrete_state.set_value(self._thrusts, rotors)
