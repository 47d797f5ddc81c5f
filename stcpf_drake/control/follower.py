"""Path following, Problem 1: an outer loop that turns the desired path into a velocity
command (as the vendor SDK receives it) and an inner loop that flies that velocity."""
from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import LeafSystem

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
        x = self._uav.Eval(context)
        p_d, tangent = self._desired.Eval(context).tolist(), self._tangent.Eval(context).tolist()
        rate = self._rate.Eval(context)[0]
        v = [tangent[k] * rate + self._kp * (p_d[k] - x[4 + k]) for k in range(3)]
        speed = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
        if speed > self._v_max:
            v = [c * (self._v_max / speed) for c in v]
        discrete_state.set_value(self._command, v)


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
        self._J = [tuple(row) for row in model.inertia.tolist()]
        self._kR = attitude_frequency ** 2
        self._kW = 2.0 * attitude_damping * attitude_frequency
        self._mixer = [tuple(row) for row in np.linalg.inv(model.allocation).tolist()]
        self._mass, self._t_max = model.mass, model.max_rotor_thrust
        self._command = self.DeclareVectorInputPort("velocity_command", 3)
        self._uav = self.DeclareVectorInputPort("uav_state", UAV_STATE)
        self._integral = self.DeclareDiscreteState(3)
        self._thrusts = self.DeclareDiscreteState(np.full(4, model.mass * GRAVITY / 4.0))
        self.DeclareStateOutputPort("rotor_thrusts", self._thrusts)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)

    def _update(self, context, discrete_state):
        """One step of the inner loop, on Python floats (3-vectors as numpy arrays cost more
        than they compute)."""
        x = self._uav.Eval(context).tolist()
        command = self._command.Eval(context).tolist()
        previous = context.get_discrete_state(self._integral).value().tolist()
        w, qx, qy, qz = x[0:4]
        s = 2.0 / (w * w + qx * qx + qy * qy + qz * qz)
        R = ((1 - s * (qy * qy + qz * qz), s * (qx * qy - w * qz), s * (qx * qz + w * qy)),
             (s * (qx * qy + w * qz), 1 - s * (qx * qx + qz * qz), s * (qy * qz - w * qx)),
             (s * (qx * qz - w * qy), s * (qy * qz + w * qx), 1 - s * (qx * qx + qy * qy)))
        omega = [R[0][j] * x[7] + R[1][j] * x[8] + R[2][j] * x[9] for j in range(3)]  # body
        error = [x[10 + k] - command[k] for k in range(3)]
        integral = [min(max(previous[k] + error[k] * self._dt, -10.0), 10.0) for k in range(3)]
        a = [-self._kv * error[k] - self._ki * integral[k] for k in range(3)]
        a[2] = max(a[2] + GRAVITY, 0.3 * GRAVITY)
        horizontal = math.hypot(a[0], a[1])
        if horizontal > self._tan_tilt * a[2]:
            scale = self._tan_tilt * a[2] / horizontal
            a[0], a[1] = a[0] * scale, a[1] * scale
        force = [self._mass * c for c in a]
        norm = math.sqrt(force[0] * force[0] + force[1] * force[1] + force[2] * force[2])
        b3 = [c / norm for c in force]
        norm = math.sqrt(b3[2] * b3[2] + b3[1] * b3[1])
        b2 = (0.0, b3[2] / norm, -b3[1] / norm)                 # b3 x [1, 0, 0], unit
        b1 = (b2[1] * b3[2] - b2[2] * b3[1], b2[2] * b3[0], -b2[1] * b3[0])   # b2 x b3
        R_d = (b1, b2, b3)                                      # the columns of R_d

        def m(i, j):                                            # (R_d' R)_ij
            return R_d[i][0] * R[0][j] + R_d[i][1] * R[1][j] + R_d[i][2] * R[2][j]
        e_R = (0.5 * (m(2, 1) - m(1, 2)), 0.5 * (m(0, 2) - m(2, 0)), 0.5 * (m(1, 0) - m(0, 1)))
        J = self._J
        wanted = [-self._kR * e_R[k] - self._kW * omega[k] for k in range(3)]
        J_w = [J[i][0] * wanted[0] + J[i][1] * wanted[1] + J[i][2] * wanted[2] for i in range(3)]
        J_o = [J[i][0] * omega[0] + J[i][1] * omega[1] + J[i][2] * omega[2] for i in range(3)]
        wrench = (force[0] * R[0][2] + force[1] * R[1][2] + force[2] * R[2][2],
                  J_w[0] + omega[1] * J_o[2] - omega[2] * J_o[1],
                  J_w[1] + omega[2] * J_o[0] - omega[0] * J_o[2],
                  J_w[2] + omega[0] * J_o[1] - omega[1] * J_o[0])
        rotors = [min(max(r[0] * wrench[0] + r[1] * wrench[1] + r[2] * wrench[2]
                          + r[3] * wrench[3], 0.0), self._t_max) for r in self._mixer]
        discrete_state.set_value(self._integral, integral)
        discrete_state.set_value(self._thrusts, rotors)
