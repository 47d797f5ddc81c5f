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
    Inputs `velocity_command`, `uav_state`; output `state`: [rotor thrusts (4); the
    velocity error integral (3)].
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
        # One group, [rotor thrusts (4); velocity error integral (3)]: one read and one
        # write a step.
        self._state = self.DeclareDiscreteState(
            np.concatenate([np.full(4, model.mass * GRAVITY / 4.0), np.zeros(3)]))
        self.DeclareStateOutputPort("state", self._state)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)

    def _update(self, context, discrete_state):
        """One step of the inner loop, on Python floats (3-vectors as numpy arrays cost more
        than they compute)."""
        w, qx, qy, qz, _, _, _, p, q, r, vx, vy, vz = self._uav.Eval(context).tolist()
        cx, cy, cz = self._command.Eval(context).tolist()
        ix, iy, iz = context.get_discrete_state(self._state).value().tolist()[4:7]
        s = 2.0 / (w * w + qx * qx + qy * qy + qz * qz)
        R00, R01, R02 = 1 - s * (qy * qy + qz * qz), s * (qx * qy - w * qz), s * (qx * qz + w * qy)
        R10, R11, R12 = s * (qx * qy + w * qz), 1 - s * (qx * qx + qz * qz), s * (qy * qz - w * qx)
        R20, R21, R22 = s * (qx * qz - w * qy), s * (qy * qz + w * qx), 1 - s * (qx * qx + qy * qy)
        ox = R00 * p + R10 * q + R20 * r                         # body rates, R' omega
        oy = R01 * p + R11 * q + R21 * r
        oz = R02 * p + R12 * q + R22 * r
        ex, ey, ez = vx - cx, vy - cy, vz - cz
        dt, kv, ki = self._dt, self._kv, self._ki
        ix = min(max(ix + ex * dt, -10.0), 10.0)
        iy = min(max(iy + ey * dt, -10.0), 10.0)
        iz = min(max(iz + ez * dt, -10.0), 10.0)
        ax, ay = -kv * ex - ki * ix, -kv * ey - ki * iy
        az = max(-kv * ez - ki * iz + GRAVITY, 0.3 * GRAVITY)
        horizontal = math.hypot(ax, ay)
        if horizontal > self._tan_tilt * az:
            scale = self._tan_tilt * az / horizontal
            ax, ay = ax * scale, ay * scale
        m = self._mass
        fx, fy, fz = m * ax, m * ay, m * az
        norm = math.sqrt(fx * fx + fy * fy + fz * fz)
        b3x, b3y, b3z = fx / norm, fy / norm, fz / norm
        norm = math.sqrt(b3z * b3z + b3y * b3y)
        b2y, b2z = b3z / norm, -b3y / norm                       # b3 x [1, 0, 0], unit
        b1x, b1y, b1z = b2y * b3z - b2z * b3y, b2z * b3x, -b2y * b3x   # b2 x b3
        # e_R = vee(R_d' R - R' R_d) / 2, R_d = [b1 b2 b3]
        ex = 0.5 * ((b3x * R01 + b3y * R11 + b3z * R21) - (b2y * R12 + b2z * R22))
        ey = 0.5 * ((b1x * R02 + b1y * R12 + b1z * R22) - (b3x * R00 + b3y * R10 + b3z * R20))
        ez = 0.5 * ((b2y * R10 + b2z * R20) - (b1x * R01 + b1y * R11 + b1z * R21))
        kR, kW = self._kR, self._kW
        wx, wy, wz = -kR * ex - kW * ox, -kR * ey - kW * oy, -kR * ez - kW * oz
        (J00, J01, J02), (J10, J11, J12), (J20, J21, J22) = self._J
        jx, jy, jz = J00 * ox + J01 * oy + J02 * oz, J10 * ox + J11 * oy + J12 * oz, \
            J20 * ox + J21 * oy + J22 * oz
        thrust = fx * R02 + fy * R12 + fz * R22
        mx = J00 * wx + J01 * wy + J02 * wz + oy * jz - oz * jy
        my = J10 * wx + J11 * wy + J12 * wz + oz * jx - ox * jz
        mz = J20 * wx + J21 * wy + J22 * wz + ox * jy - oy * jx
        t_max = self._t_max
        discrete_state.set_value(self._state, [
            min(max(a * thrust + b * mx + c * my + d * mz, 0.0), t_max)
            for a, b, c, d in self._mixer] + [ix, iy, iz])
