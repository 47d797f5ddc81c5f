"""Path following, Problem 1: an outer loop that turns the desired path into a velocity
command (as the vendor SDK receives it) and an inner loop that flies that velocity."""
from __future__ import annotations

import functools
import math
import typing

import numpy as np
from pydrake.systems.framework import LeafSystem

from ..compiled import compile_together
from ..physics.quadrotor import GRAVITY, QuadrotorModel

UAV_STATE = 13      # [qw qx qy qz x y z wx wy wz vx vy vz], world-frame velocities


def follow(p_d, tangent, rate, x, kp, v_max) -> list[float]:
    """The outer loop's velocity command of one UAV: v_cmd = (d p_d / d gamma)(d gamma/dt)
    + kp (p_d - p), clipped to v_max; `x` its state (UAV_STATE)."""
    v = [tangent[k] * rate + kp * (p_d[k] - x[4 + k]) for k in range(3)]
    speed = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    if speed > v_max:
        v = [c * (v_max / speed) for c in v]
    return v


class PathFollower(LeafSystem):
    """Outer loop of every UAV of a group, every `period` s (the 0.1 s of the experiment's
    control program): v_cmd = (d p_d / d gamma) * (d gamma / dt) + kp (p_d(gamma) - p),
    clipped to v_max (`follow`).

    Before its start (d gamma/dt = 0, gamma = 0) a UAV holds p_i^d(0). Inputs
    `desired_position` (3 a UAV), `tangent` (3), `gamma_rate` (1), `uav_state`
    (UAV_STATE); output `velocity_command` (3), UAV after UAV. One system for the group:
    a group of one is the paper's per-UAV block.
    """

    def __init__(self, n: int = 1, *, period: float, position_gain: float, max_speed: float):
        super().__init__()
        self._n, self._kp, self._v_max = n, position_gain, max_speed
        self._desired = self.DeclareVectorInputPort("desired_position", 3 * n)
        self._tangent = self.DeclareVectorInputPort("tangent", 3 * n)
        self._rate = self.DeclareVectorInputPort("gamma_rate", n)
        self._uav = self.DeclareVectorInputPort("uav_state", UAV_STATE * n)
        self._command = self.DeclareDiscreteState(3 * n)
        self.DeclareStateOutputPort("velocity_command", self._command)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)

    def _update(self, context, discrete_state):
        x = self._uav.Eval(context).tolist()
        p_d, tangent = self._desired.Eval(context).tolist(), self._tangent.Eval(context).tolist()
        rate = self._rate.Eval(context).tolist()
        out = []
        for i in range(self._n):
            out += follow(p_d[3 * i:3 * i + 3], tangent[3 * i:3 * i + 3], rate[i],
                          x[UAV_STATE * i:UAV_STATE * (i + 1)], self._kp, self._v_max)
        discrete_state.set_value(self._command, out)


class TrackerGains(typing.NamedTuple):
    """The inner loop's constants (`VelocityTracker`), as Python floats."""

    dt: float
    kv: float
    ki: float
    tan_tilt: float
    J: tuple
    kR: float
    kW: float
    mixer: tuple
    mass: float
    t_max: float


def track(g: TrackerGains, x, command, integral) -> tuple[tuple, tuple]:
    """One step of one UAV's inner loop (`VelocityTracker`): its four rotor thrusts and
    its velocity error integral, from its state `x` (UAV_STATE), the velocity `command`
    and the integral before. Scalar arithmetic, which Numba compiles (`track_rows`)."""
    w, qx, qy, qz = x[0], x[1], x[2], x[3]
    p, q, r, vx, vy, vz = x[7], x[8], x[9], x[10], x[11], x[12]
    cx, cy, cz = command[0], command[1], command[2]
    ix, iy, iz = integral[0], integral[1], integral[2]
    s = 2.0 / (w * w + qx * qx + qy * qy + qz * qz)
    R00, R01, R02 = 1 - s * (qy * qy + qz * qz), s * (qx * qy - w * qz), s * (qx * qz + w * qy)
    R10, R11, R12 = s * (qx * qy + w * qz), 1 - s * (qx * qx + qz * qz), s * (qy * qz - w * qx)
    R20, R21, R22 = s * (qx * qz - w * qy), s * (qy * qz + w * qx), 1 - s * (qx * qx + qy * qy)
    ox = R00 * p + R10 * q + R20 * r                         # body rates, R' omega
    oy = R01 * p + R11 * q + R21 * r
    oz = R02 * p + R12 * q + R22 * r
    ex, ey, ez = vx - cx, vy - cy, vz - cz
    dt, kv, ki = g.dt, g.kv, g.ki
    ix = min(max(ix + ex * dt, -10.0), 10.0)
    iy = min(max(iy + ey * dt, -10.0), 10.0)
    iz = min(max(iz + ez * dt, -10.0), 10.0)
    ax, ay = -kv * ex - ki * ix, -kv * ey - ki * iy
    az = max(-kv * ez - ki * iz + GRAVITY, 0.3 * GRAVITY)
    horizontal = math.hypot(ax, ay)
    if horizontal > g.tan_tilt * az:
        scale = g.tan_tilt * az / horizontal
        ax, ay = ax * scale, ay * scale
    m = g.mass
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
    kR, kW = g.kR, g.kW
    wx, wy, wz = -kR * ex - kW * ox, -kR * ey - kW * oy, -kR * ez - kW * oz
    (J00, J01, J02), (J10, J11, J12), (J20, J21, J22) = g.J
    jx, jy, jz = J00 * ox + J01 * oy + J02 * oz, J10 * ox + J11 * oy + J12 * oz, \
        J20 * ox + J21 * oy + J22 * oz
    thrust = fx * R02 + fy * R12 + fz * R22
    mx = J00 * wx + J01 * wy + J02 * wz + oy * jz - oz * jy
    my = J10 * wx + J11 * wy + J12 * wz + oz * jx - ox * jz
    mz = J20 * wx + J21 * wy + J22 * wz + ox * jy - oy * jx
    t_max = g.t_max
    (a0, b0, c0, d0), (a1, b1, c1, d1), (a2, b2, c2, d2), (a3, b3, c3, d3) = g.mixer
    return (min(max(a0 * thrust + b0 * mx + c0 * my + d0 * mz, 0.0), t_max),
            min(max(a1 * thrust + b1 * mx + c1 * my + d1 * mz, 0.0), t_max),
            min(max(a2 * thrust + b2 * mx + c2 * my + d2 * mz, 0.0), t_max),
            min(max(a3 * thrust + b3 * mx + c3 * my + d3 * mz, 0.0), t_max)), (ix, iy, iz)


def track_rows(g: TrackerGains, x, command, integral, out):
    """`track` of every UAV of a group: states `x` (UAV_STATE a UAV), commands and integrals
    (3 a UAV) to `out`, [the rotor thrusts (4 a UAV); the integrals (3 a UAV)]."""
    n = len(command) // 3
    for i in range(n):
        rotors, held = track(g, x[UAV_STATE * i:UAV_STATE * (i + 1)],
                             command[3 * i:3 * i + 3], integral[3 * i:3 * i + 3])
        for k in range(4):
            out[4 * i + k] = rotors[k]
        for k in range(3):
            out[4 * n + 3 * i + k] = held[k]


@functools.cache
def compiled_track_rows():
    """`track_rows` compiled by Numba (once a process, cached on disk beside this module),
    calling `track` compiled: the inner loop runs at every plant step."""
    return compile_together(globals(), ["track", "track_rows"]).track_rows


class VelocityTracker(LeafSystem):
    """Inner loop of every UAV of a group, every `period` s: tracks `velocity_command` on
    the rigid body (`track`).

    Its step is `track_rows`, compiled (`compiled_track_rows`): it runs at every plant step.
    A PI velocity loop gives the desired acceleration (tilt-limited); the thrust vector
    m (a + g e3) fixes the desired body z axis, yaw is held at 0, and a geometric SO(3)
    attitude controller (Lee, Leok and McClamroch 2010) gives the moments; the mixer
    turns [f, M] into four rotor thrusts within [0, T_max]. Cable tension and wind are
    disturbances that the integral term rejects. Geometric because it is free of the
    singularities of Euler angles and its gains map to a natural frequency directly.
    Inputs `velocity_command` (3 a UAV), `uav_state` (UAV_STATE a UAV); output `state`:
    [the rotor thrusts (4 a UAV); the velocity error integrals (3 a UAV)]. One system for
    the group: a group of one is the paper's per-UAV block.
    """

    def __init__(self, model: QuadrotorModel, n: int = 1, *, period: float,
                 velocity_gain: float, integral_gain: float, max_tilt_deg: float,
                 attitude_frequency: float, attitude_damping: float):
        super().__init__()
        self._n = n
        self._gains = TrackerGains(
            dt=period, kv=velocity_gain, ki=integral_gain,
            tan_tilt=math.tan(math.radians(max_tilt_deg)),
            J=tuple(tuple(row) for row in model.inertia.tolist()),
            kR=attitude_frequency ** 2, kW=2.0 * attitude_damping * attitude_frequency,
            mixer=tuple(tuple(row) for row in np.linalg.inv(model.allocation).tolist()),
            mass=model.mass, t_max=model.max_rotor_thrust)
        self._command = self.DeclareVectorInputPort("velocity_command", 3 * n)
        self._uav = self.DeclareVectorInputPort("uav_state", UAV_STATE * n)
        # One group, [rotor thrusts (4n); velocity error integrals (3n)]: one read and one
        # write a step.
        self._state = self.DeclareDiscreteState(
            np.concatenate([np.full(4 * n, model.mass * GRAVITY / 4.0), np.zeros(3 * n)]))
        self.DeclareStateOutputPort("state", self._state)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self._track_rows = compiled_track_rows()
        hover = np.tile(np.eye(1, UAV_STATE).ravel(), n)      # loaded now, not in the run
        self._track_rows(self._gains, hover, np.zeros(3 * n), np.zeros(3 * n),
                         np.empty(7 * n))

    def _update(self, context, discrete_state):
        self._track_rows(self._gains, self._uav.Eval(context), self._command.Eval(context),
                         context.get_discrete_state(self._state).value()[4 * self._n:],
                         discrete_state.get_mutable_vector(self._state).get_mutable_value())
