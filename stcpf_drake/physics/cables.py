"""Tension-only cables between the quadrotors and the payload: massless, or chains of beads.

Both models read the plant's state and each cable's rest length L(t) (the `rest_lengths`
input, so a winch can drive it) and give the plant the generalized forces of the ropes.
The per-step arithmetic is on floats in plain functions (3-vectors of numpy arrays cost
more than they compute), compiled by Numba (`compiled_cables`).
"""
from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import (EventStatus, LeafSystem, UnrestrictedUpdateEvent,
                                       ValueProducer, WitnessFunctionDirection)

from ..compiled import compile_together
# wind_at: called by add_drag, compiled with it (compiled_cables)
from .aero import Drag, GustField, add_drag, cable_drag, wind_at  # noqa: F401
from .quadrotor import GRAVITY

EXPLODING_SPEED = 200.0
ROW = 25        # the floats of a massless cable's row (`massless_cables`)
NOTHING = EventStatus.Severity.kDidNothing


def unit_quaternions(q) -> np.ndarray:
    """Quaternions [w, x, y, z] (4, ...) scaled to unit norm. A discrete MultibodyPlant
    steps a floating body's quaternion without renormalising it (its poses use it
    normalised), so the state's drifts off unit norm: 1.0059 over the 160 s flight."""
    q = np.asarray(q, dtype=float)
    return q / np.linalg.norm(q, axis=0)


def quaternion_to_rotation(q) -> np.ndarray:
    """R from a unit quaternion [w, x, y, z] (Drake's floating-joint order)."""
    w, x, y, z = q / math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


@dataclasses.dataclass(frozen=True)
class FloatingBodyIndex:
    """Where a floating body's [qw qx qy qz x y z] and [wx wy wz vx vy vz] (world) sit in
    the plant's state [q; v]."""

    q: int
    v: int          # into v, i.e. the state index is nq + v

    def frame(self, x, nq: int) -> tuple:
        """`body_frame` of this body in the plant's state `x`."""
        return body_frame(x, self.q, nq + self.v)


def body_frame(x, q: int, v: int) -> tuple:
    """A floating body's rotation (9 floats, row after row), position, angular velocity
    and velocity (world), from the plant's state `x` where its [qw qx qy qz x y z] start
    at q and its [wx wy wz vx vy vz] at v."""
    w, a, b, c = x[q], x[q + 1], x[q + 2], x[q + 3]
    s = 2.0 / (w * w + a * a + b * b + c * c)
    return ((1 - s * (b * b + c * c), s * (a * b - w * c), s * (a * c + w * b),
             s * (a * b + w * c), 1 - s * (a * a + c * c), s * (b * c - w * a),
             s * (a * c - w * b), s * (b * c + w * a), 1 - s * (a * a + b * b)),
            (x[q + 4], x[q + 5], x[q + 6]), (x[v], x[v + 1], x[v + 2]),
            (x[v + 3], x[v + 4], x[v + 5]))


def attachment(frame: tuple, p: tuple) -> tuple:
    """World position and velocity of the body-fixed point p and its lever arm R p, nine
    floats, from the body's `frame` (FloatingBodyIndex.frame)."""
    R, o, w, v = frame
    rx = R[0] * p[0] + R[1] * p[1] + R[2] * p[2]
    ry = R[3] * p[0] + R[4] * p[1] + R[5] * p[2]
    rz = R[6] * p[0] + R[7] * p[1] + R[8] * p[2]
    return (o[0] + rx, o[1] + ry, o[2] + rz, v[0] + w[1] * rz - w[2] * ry,
            v[1] + w[2] * rx - w[0] * rz, v[2] + w[0] * ry - w[1] * rx, rx, ry, rz)


@dataclasses.dataclass(frozen=True)
class Cable:
    uav: FloatingBodyIndex
    payload: FloatingBodyIndex
    p_uav: tuple        # attachment in the UAV's frame
    p_payload: tuple    # attachment in the payload's frame


@dataclasses.dataclass(frozen=True)
class Rope:
    """The rope's material: EA (N), the damping per unit length eta (N s: a piece of length
    l is a damper of eta / l), the linear density (kg/m) and the breaking strain."""

    axial_stiffness: float
    damping: float
    density: float
    breaking_strain: float


@dataclasses.dataclass(frozen=True)
class Faults:
    """What ends a run, checked at every plant step: a UAV below `min_altitude` (its height
    at these state indices), a speed above EXPLODING_SPEED, a non-finite state."""

    heights: tuple
    min_altitude: float


def add_wrench(tau, v: int, r, f):
    """Adds the force f applied at lever arm r (world) to the generalized forces tau, on the
    body whose [wx wy wz vx vy vz] start at v of the plant's velocities."""
    tau[v] += r[1] * f[2] - r[2] * f[1]
    tau[v + 1] += r[2] * f[0] - r[0] * f[2]
    tau[v + 2] += r[0] * f[1] - r[1] * f[0]
    tau[v + 3] += f[0]
    tau[v + 4] += f[1]
    tau[v + 5] += f[2]


def sag_of(weight, u_z, d):
    """b of `sagging_tension`: w^2 d^3 / 24, w = weight sqrt(1 - u_z^2) the rope's weight
    per metre across a chord of length d whose unit vector's height is u_z."""
    return weight * weight * (1.0 - u_z * u_z) * d * d * d / 24.0


def sagging_tension(d, length, a, b):
    """The static tension T of a rope of rest length L and compliance a = L / EA whose ends
    are d apart, and dT/dd. A rope with weight sags: by the small-sag elastic catenary
    (Irvine 1981), a T = d - L + b / T^2, b = w^2 d^3 / 24 with w its weight per metre
    across the chord, its length stretched by T less what the sag takes up (Newton's
    method from below, where the left side's concavity keeps it there). A weightless rope
    (b = 0): max(0, (d - L) / a)."""
    c = d - length
    if b == 0.0:
        return (c / a, 1.0 / a) if c > 0.0 else (0.0, 0.0)
    if c >= 0.0:
        t = max(c / a, (b / a) ** (1.0 / 3.0))
    else:
        t = min((b / (2.0 * a)) ** (1.0 / 3.0), math.sqrt(b / (-2.0 * c)))
    for _ in range(100):
        step = (a * t - b / (t * t) - c) / (a + 2.0 * b / (t * t * t))
        t -= step
        if abs(step) <= 1e-14 * t:
            break
    return t, (1.0 + 3.0 * b / (d * t * t)) / (a + 2.0 * b / (t * t * t))


def taut_excess(d, length, a, b, weight):
    """How much the ends of a rope (as `sagging_tension`'s) are further apart than where it
    would pull its own `weight` W: d - L - a W + b / W^2, positive while it pulls more
    than it weighs (its sag then at most an eighth of its length): its taut mode. For a
    weightless rope d - L. Continuous in the state, so a witness can watch it."""
    excess = d - length - a * weight
    return excess + b / (weight * weight) if weight > 0.0 else excess


NO_FAULT, NOT_FINITE, EXPLODING, TOO_LOW, STRAINED = 0, 1, 2, 3, 4


def fault_of(x, nq, heights, min_altitude, strains, whole, breaking_strain):
    """The first fault of a plant step, as (kind, index): the state not finite, a speed
    above EXPLODING_SPEED, UAV `index` below min_altitude (its height at x[heights[index]]),
    whole cable `index` past its breaking strain (`strains`: each cable's largest); or
    (NO_FAULT, -1)."""
    if not math.isfinite(sum(x)):
        return NOT_FINITE, -1
    speeds = x[nq:]
    if max(speeds) > EXPLODING_SPEED or -min(speeds) > EXPLODING_SPEED:
        return EXPLODING, -1
    for i in range(len(heights)):
        if x[heights[i]] < min_altitude:
            return TOO_LOW, i
    for i in range(len(strains)):
        if whole[i] and strains[i] > breaking_strain:
            return STRAINED, i
    return NO_FAULT, -1


def massless_cables(x, nq, body_q, body_v, ends, p_ends, lengths, taut, whole, by_mode,
                    stiffness, damping, weight, t, wind, position, velocity, force, area,
                    winds, end_drag, cable_area, heights, min_altitude, breaking_strain,
                    extremes, rows, tensions, tau, flags):
    """A plant step of the massless ropes (`TensionOnlyCables`): per cable its row into
    `rows` (d, d', the unit vector UAV -> payload, the UAV's attachment and the payload's,
    nine floats each as `attachment` gives them, its stretch and `taut_excess`), its
    tensions at the UAV and at the payload into `tensions` (2N), and the ropes' pull, then
    the wind's drag on the bodies (`aero.add_drag` of the field `wind` at time t on the
    `Drag` rows `position`, `velocity`, `force`, `area`, each body's wind into `winds`) and
    on the cables (`add_ropes_drag`: `end_drag`, `cable_area`) added into the generalized
    forces `tau`. A rope of `weight` per metre pulls along its chord with the
    tension of `sagging_tension`, damped as its stretch changes (`damping` per unit length
    on its strain rate), and hangs half its weight on each end. Bodies by index (`body_q`,
    `body_v`: where each starts in q and v), each frame made once; `ends` the two bodies of
    each cable, `p_ends` its two attachment points in their frames. And what the step's
    update must write, into `flags`: whether a mode switched (`taut_excess` against
    `taut`), whether a tension passed the `extremes` so far
    (`CableSystem._record_extremes`), and the step's fault (`fault_of`: kind, index), so
    that a step that writes nothing costs no more."""
    frames = [body_frame(x, body_q[k], nq + body_v[k]) for k in range(len(body_q))]
    n = len(lengths)
    for c in range(n):
        a = attachment(frames[ends[c, 0]], (p_ends[c, 0], p_ends[c, 1], p_ends[c, 2]))
        b = attachment(frames[ends[c, 1]], (p_ends[c, 3], p_ends[c, 4], p_ends[c, 5]))
        dx, dy, dz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
        d = math.sqrt(dx * dx + dy * dy + dz * dz)
        u = (dx / d, dy / d, dz / d)
        d_dot = u[0] * (b[3] - a[3]) + u[1] * (b[4] - a[4]) + u[2] * (b[5] - a[5])
        rows[c, 0], rows[c, 1], rows[c, 2], rows[c, 3], rows[c, 4] = d, d_dot, u[0], u[1], u[2]
        for k in range(9):
            rows[c, 5 + k], rows[c, 14 + k] = a[k], b[k]
        length = lengths[c]
        compliance = length / stiffness
        sag = sag_of(weight, u[2], d)
        static, slope = sagging_tension(d, length, compliance, sag)
        rows[c, 23] = compliance * static if static > 0.0 else d - length
        rows[c, 24] = taut_excess(d, length, compliance, sag, weight * length)
        pull = 0.0
        # a weightless rope kinks at d = L: a continuous plant pulls in its witnessed mode
        if whole[c] and (taut[c] > 0.5 or not by_mode or weight > 0.0):
            pull = max(0.0, static + damping / stiffness * slope * d_dot)
        half = 0.5 * weight * length if whole[c] else 0.0
        f = (pull * u[0], pull * u[1], pull * u[2] - half)      # on the UAV, toward the payload
        g = (-pull * u[0], -pull * u[1], -pull * u[2] - half)   # on the payload
        tensions[c] = math.sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2])
        tensions[n + c] = math.sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2])
        if tensions[c] > 0.0:
            add_wrench(tau, body_v[ends[c, 0]], (a[6], a[7], a[8]), f)
            add_wrench(tau, body_v[ends[c, 1]], (b[6], b[7], b[8]), g)
    add_drag(x, t, wind, position, velocity, force, area, winds, tau)
    add_ropes_drag(rows, lengths, winds, end_drag, cable_area, body_v, ends, tau)
    flags[0], flags[1] = 0, 0
    strains = np.empty(n)
    for c in range(n):
        if (1.0 if rows[c, 24] > 0.0 else 0.0) != taut[c]:
            flags[0] = 1
        for k in (c, n + c):                  # at the UAV, at the payload
            if tensions[k] > extremes[k] or tensions[k] < extremes[4 * n + k]:
                flags[1] = 1
        strains[c] = rows[c, 23] / lengths[c]
    flags[2], flags[3] = fault_of(x, nq, heights, min_altitude, strains, whole,
                                  breaking_strain)


def add_ropes_drag(rows, lengths, winds, end_drag, cable_area, body_v, ends, tau):
    """Adds to `tau` the wind's cross-flow drag on every cable (`aero.cable_drag`), straight
    along its chord (`rows`, as `massless_cables` writes them) and L long, in the air's
    velocity relative to its middle: the mean of its two ends' winds (`winds` at the
    `end_drag` rows) less the mean of their velocities. A massless cable passes it on to
    the bodies at its ends, half to each, at their attachments; `cable_area` is
    rho Cd D / 2 (kg/m^2). A cable with an end of no drag row (-1) takes none."""
    for c in range(len(lengths)):
        i, j = end_drag[c, 0], end_drag[c, 1]
        if cable_area == 0.0 or i < 0 or j < 0:
            continue
        fx, fy, fz = cable_drag(
            0.5 * (winds[i, 0] + winds[j, 0] - rows[c, 8] - rows[c, 17]),
            0.5 * (winds[i, 1] + winds[j, 1] - rows[c, 9] - rows[c, 18]),
            0.5 * (winds[i, 2] + winds[j, 2] - rows[c, 10] - rows[c, 19]),
            rows[c, 2], rows[c, 3], rows[c, 4], cable_area * lengths[c])
        half = (0.5 * fx, 0.5 * fy, 0.5 * fz)
        add_wrench(tau, body_v[ends[c, 0]], (rows[c, 11], rows[c, 12], rows[c, 13]), half)
        add_wrench(tau, body_v[ends[c, 1]], (rows[c, 20], rows[c, 21], rows[c, 22]), half)


def cholesky3(S, f):
    """The lower Cholesky factor l of the symmetric positive definite 3 x 3 S (its lower
    triangle read) into f: l00, l10, l11, l20, l21, l22."""
    f[0] = math.sqrt(S[0, 0])
    f[1] = S[1, 0] / f[0]
    f[2] = math.sqrt(S[1, 1] - f[1] * f[1])
    f[3] = S[2, 0] / f[0]
    f[4] = (S[2, 1] - f[3] * f[1]) / f[2]
    f[5] = math.sqrt(S[2, 2] - f[3] * f[3] - f[4] * f[4])


def cholesky3_solve(f, r0, r1, r2):
    """S^-1 r (three floats), S = l l' of `cholesky3`'s factor f."""
    z0 = r0 / f[0]
    z1 = (r1 - f[1] * z0) / f[2]
    z2 = (r2 - f[3] * z0 - f[4] * z1) / f[5]
    x2 = z2 / f[5]
    x1 = (z1 - f[4] * x2) / f[2]
    return (z0 - f[1] * x1 - f[3] * x2) / f[0], x1, x2


def chain_linear_step(taut, u, d, d_dot, closing, rest, mass, stiffness, damping, h,
                      velocities, load, v1, force):
    """One linearly implicit step of a chain's pieces `taut` (the others pull nothing),
    (M + h C + h^2 K) dv = h (f + h K v) over its n beads: their velocities after it into
    v1 (n, 3), and into `force` (n + 1, 3) the force of every piece on the node before it
    over the step (its pull plus its Jacobians times the step's relative displacement and
    velocity change: the impulse the beads receive). Per piece its length d, d', unit
    vector u and `closing` velocity (the node after less the node before), all of rest
    length `rest`; `velocities` (n + 2, 3) the nodes' at the step's start (the ends' through
    it); `load` (n, 3) the beads' other forces. A taut piece's Jacobians are
    K = alpha I + beta u u' (alpha = k (1 - l/d), beta = k l/d, k = EA / l) and C = c u u'
    (c = eta / l): the matrix is block tridiagonal (3 x 3 blocks, symmetric positive
    definite), solved by block Cholesky, bead after bead (the Thomas algorithm), O(n)."""
    n = load.shape[0]
    k, c = stiffness / rest, damping / rest
    alpha, beta, viscous = np.empty(n + 1), np.empty(n + 1), np.empty(n + 1)
    pull, w = np.empty((n + 1, 3)), np.empty((n + 1, 3))
    G = np.empty((n + 1, 3, 3))                     # every piece's h C + h^2 K
    for s in range(n + 1):
        ks, cs = (k, c) if taut[s] else (0.0, 0.0)
        alpha[s], beta[s], viscous[s] = ks * (1.0 - rest / d[s]), ks * rest / d[s], cs
        t = max(0.0, ks * (d[s] - rest) + cs * d_dot[s])
        for a in range(3):
            pull[s, a] = t * u[s, a]
            w[s, a] = alpha[s] * closing[s, a] + beta[s] * d_dot[s] * u[s, a]   # K (v' - v)
            for b in range(3):
                G[s, a, b] = (h * cs + h * h * beta[s]) * u[s, a] * u[s, b]
            G[s, a, a] += h * h * alpha[s]
    # Bead i's diagonal block is m I + G_i + G_i+1, its coupling to bead i + 1 -G_i+1.
    # Forward: S_i = A_ii - G_i S_i-1^-1 G_i, q_i = S_i^-1 (b_i + G_i q_i-1), and
    # Z_i+1 = S_i^-1 G_i+1; back: dv_i = q_i + Z_i+1 dv_i+1.
    factor, S = np.empty(6), np.empty((3, 3))
    q, Z, dv = np.empty((n, 3)), np.empty((n, 3, 3)), np.empty((n, 3))
    y = np.empty(3)
    for i in range(n):
        for a in range(3):
            y[a] = h * (pull[i + 1, a] - pull[i, a] + load[i, a]) + h * h * (w[i + 1, a]
                                                                            - w[i, a])
            for b in range(3):
                S[a, b] = G[i, a, b] + G[i + 1, a, b]
            S[a, a] += mass
        if i > 0:
            for a in range(3):
                for b in range(3):
                    S[a, b] -= G[i, a, 0] * Z[i, 0, b] + G[i, a, 1] * Z[i, 1, b] \
                        + G[i, a, 2] * Z[i, 2, b]
                y[a] += G[i, a, 0] * q[i - 1, 0] + G[i, a, 1] * q[i - 1, 1] \
                    + G[i, a, 2] * q[i - 1, 2]
        cholesky3(S, factor)
        q[i, 0], q[i, 1], q[i, 2] = cholesky3_solve(factor, y[0], y[1], y[2])
        if i + 1 < n:
            for b in range(3):
                Z[i + 1, 0, b], Z[i + 1, 1, b], Z[i + 1, 2, b] = cholesky3_solve(
                    factor, G[i + 1, 0, b], G[i + 1, 1, b], G[i + 1, 2, b])
    for i in range(n - 1, -1, -1):
        for a in range(3):
            dv[i, a] = q[i, a]
            if i + 1 < n:
                dv[i, a] += Z[i + 1, a, 0] * dv[i + 1, 0] + Z[i + 1, a, 1] * dv[i + 1, 1] \
                    + Z[i + 1, a, 2] * dv[i + 1, 2]
            v1[i, a] = velocities[i + 1, a] + dv[i, a]
    # per piece, the relative displacement over the step (the ends moving at their given
    # velocities) and the change of its closing speed
    r, change = np.empty(3), np.empty(3)
    for s in range(n + 1):
        for a in range(3):
            after = velocities[n + 1, a] if s == n else v1[s, a]
            before = velocities[0, a] if s == 0 else v1[s - 1, a]
            r[a] = h * (after - before)
            change[a] = (dv[s, a] if s < n else 0.0) - (dv[s - 1, a] if s > 0 else 0.0)
        along = beta[s] * (u[s, 0] * r[0] + u[s, 1] * r[1] + u[s, 2] * r[2]) + viscous[s] * (
            u[s, 0] * change[0] + u[s, 1] * change[1] + u[s, 2] * change[2])
        for a in range(3):
            force[s, a] = pull[s, a] + alpha[s] * r[a] + along * u[s, a]


def chain_step(nodes, velocities, length, h, attached, stiffness, damping, density, gravity,
               t, wind, cable_area, x1, v1, top, bottom):
    """A step h of one chain of `BeadChains`: from its nodes (n + 2, 3: the UAV's
    attachment, the n beads, the payload's) and their velocities at the step's start (the
    ends' through the step) and its rest `length` L, the beads' positions and velocities
    after it into x1, v1 (n, 3) and the rope's force on the body at each end into top and
    bottom (3). `attached` False cuts the piece at the UAV, which then carries nothing.

    A piece taut at the step's start whose linear step would push (its force along it
    negative: a fast closing) is slack for the step, and the step solved again: a rope never
    pushes, and the bodies get the impulse the beads got. Each piece's weight and the
    wind's cross-flow drag on it (`cable_drag` of its rest length, `cable_area` rho Cd D / 2
    a metre, along its chord in the air's velocity relative to its middle: the field `wind`
    at time t there, less its two nodes' mean velocity) are half on each of its nodes, the
    end nodes' on the bodies; a bead stays above the ground (z >= 0)."""
    n = nodes.shape[0] - 2
    rest = length / (n + 1)
    mass = density * rest
    d, d_dot = np.empty(n + 1), np.empty(n + 1)
    u, closing = np.empty((n + 1, 3)), np.empty((n + 1, 3))
    taut = np.empty(n + 1, dtype=np.bool_)
    for s in range(n + 1):
        dx, dy, dz = (nodes[s + 1, 0] - nodes[s, 0], nodes[s + 1, 1] - nodes[s, 1],
                      nodes[s + 1, 2] - nodes[s, 2])
        d[s] = math.sqrt(dx * dx + dy * dy + dz * dz)
        u[s, 0], u[s, 1], u[s, 2] = dx / d[s], dy / d[s], dz / d[s]
        for a in range(3):
            closing[s, a] = velocities[s + 1, a] - velocities[s, a]
        d_dot[s] = u[s, 0] * closing[s, 0] + u[s, 1] * closing[s, 1] + u[s, 2] * closing[s, 2]
        taut[s] = d[s] > rest
    taut[0] = taut[0] and attached
    load = np.zeros((n, 3))
    for i in range(n):
        load[i, 2] = -mass * gravity
    half = 0.5 * mass * gravity
    top[0], top[1], top[2] = 0.0, 0.0, -half
    bottom[0], bottom[1], bottom[2] = 0.0, 0.0, -half
    for s in range(n + 1 if cable_area > 0.0 else 0):
        w0, w1, w2 = wind_at(0.5 * (nodes[s, 0] + nodes[s + 1, 0]),
                             0.5 * (nodes[s, 1] + nodes[s + 1, 1]),
                             0.5 * (nodes[s, 2] + nodes[s + 1, 2]), t, wind)
        drag = cable_drag(w0 - 0.5 * (velocities[s, 0] + velocities[s + 1, 0]),
                          w1 - 0.5 * (velocities[s, 1] + velocities[s + 1, 1]),
                          w2 - 0.5 * (velocities[s, 2] + velocities[s + 1, 2]),
                          u[s, 0], u[s, 1], u[s, 2], cable_area * rest)
        for a in range(3):
            if s > 0:
                load[s - 1, a] += 0.5 * drag[a]
            else:
                top[a] += 0.5 * drag[a]
            if s < n:
                load[s, a] += 0.5 * drag[a]
            else:
                bottom[a] += 0.5 * drag[a]
    force = np.empty((n + 1, 3))
    pushing = True
    while pushing:
        chain_linear_step(taut, u, d, d_dot, closing, rest, mass, stiffness, damping, h,
                          velocities, load, v1, force)
        pushing = False
        for s in range(n + 1):
            if taut[s] and u[s, 0] * force[s, 0] + u[s, 1] * force[s, 1] \
                    + u[s, 2] * force[s, 2] < 0.0:
                taut[s], pushing = False, True
    for i in range(n):
        for a in range(3):
            x1[i, a] = nodes[i + 1, a] + h * v1[i, a]
        if x1[i, 2] < 0.0:
            x1[i, 2], v1[i, 2] = 0.0, max(v1[i, 2], 0.0)
    for a in range(3):
        top[a] = top[a] + force[0, a] if attached else 0.0
        bottom[a] -= force[n, a]


def bead_cables(x, nq, body_q, body_v, ends, p_ends, lengths, beads, whole, h, stiffness,
                damping, density, gravity, t, wind, position, velocity, force, area, winds,
                cable_area, heights, min_altitude, breaking_strain, taut, extremes, chain,
                stepped, modes, tensions, stretch, strains, tau, flags):
    """A plant step of the bead chains (`BeadCables`): every cable's chain stepped
    (`chain_step`) between its attachments as the plant's state `x` has them (its nodes,
    ends and beads, into `chain`), the beads' positions then velocities of all cables read
    from `beads` and written into `stepped` (its layout), the rope's force on the bodies at
    its ends (with the wind's drag on its pieces) and the wind's drag on the bodies
    (`add_drag`) added into `tau`; each cable's tensions at the UAV and at the payload (the
    magnitudes of those forces) into `tensions` (2N), and of its pieces after the step (the
    ends moved on at their velocities) the modes (1: longer than their rest length) into
    `modes`, its length in use less L into `stretch` and its largest strain into
    `strains`. Bodies and ends as `massless_cables` has them. And what the step's
    update must write besides the beads, into `flags`: whether a piece's mode switched
    (against `taut`), whether a tension passed the `extremes` so far, and the step's fault
    (`fault_of`: kind, index)."""
    frames = [body_frame(x, body_q[k], nq + body_v[k]) for k in range(len(body_q))]
    N = len(lengths)
    n = beads.size // (6 * N)
    half = 3 * N * n
    nodes, velocities = np.empty((n + 2, 3)), np.empty((n + 2, 3))
    x1, v1, top, bottom = np.empty((n, 3)), np.empty((n, 3)), np.empty(3), np.empty(3)
    flags[0] = 0
    for c in range(N):
        a = attachment(frames[ends[c, 0]], (p_ends[c, 0], p_ends[c, 1], p_ends[c, 2]))
        b = attachment(frames[ends[c, 1]], (p_ends[c, 3], p_ends[c, 4], p_ends[c, 5]))
        for k in range(3):
            nodes[0, k], velocities[0, k] = a[k], a[3 + k]
            nodes[n + 1, k], velocities[n + 1, k] = b[k], b[3 + k]
            for i in range(n):
                nodes[i + 1, k] = beads[3 * (c * n + i) + k]
                velocities[i + 1, k] = beads[half + 3 * (c * n + i) + k]
        for i in range(n + 2):
            for k in range(3):
                chain[3 * (c * (n + 2) + i) + k] = nodes[i, k]
        chain_step(nodes, velocities, lengths[c], h, whole[c], stiffness, damping, density,
                   gravity, t, wind, cable_area, x1, v1, top, bottom)
        for i in range(n):
            for k in range(3):
                stepped[3 * (c * n + i) + k] = x1[i, k]
                stepped[half + 3 * (c * n + i) + k] = v1[i, k]
        add_wrench(tau, body_v[ends[c, 0]], (a[6], a[7], a[8]), (top[0], top[1], top[2]))
        add_wrench(tau, body_v[ends[c, 1]], (b[6], b[7], b[8]),
                   (bottom[0], bottom[1], bottom[2]))
        tensions[c] = math.sqrt(top[0] * top[0] + top[1] * top[1] + top[2] * top[2])
        tensions[N + c] = math.sqrt(bottom[0] * bottom[0] + bottom[1] * bottom[1]
                                    + bottom[2] * bottom[2])
        rest = lengths[c] / (n + 1)
        total, strains[c] = 0.0, -math.inf
        for s in range(n + 1):
            p = (a[0] + h * a[3], a[1] + h * a[4], a[2] + h * a[5]) if s == 0 else \
                (x1[s - 1, 0], x1[s - 1, 1], x1[s - 1, 2])
            q = (b[0] + h * b[3], b[1] + h * b[4], b[2] + h * b[5]) if s == n else \
                (x1[s, 0], x1[s, 1], x1[s, 2])
            piece = math.sqrt((q[0] - p[0]) ** 2 + (q[1] - p[1]) ** 2 + (q[2] - p[2]) ** 2)
            total += piece
            strains[c] = max(strains[c], piece / rest - 1.0)
            modes[c * (n + 1) + s] = 1.0 if piece > rest else 0.0
            if modes[c * (n + 1) + s] != taut[c * (n + 1) + s]:
                flags[0] = 1
        stretch[c] = total - lengths[c]
    add_drag(x, t, wind, position, velocity, force, area, winds, tau)
    flags[1] = 0
    for k in range(2 * N):
        if tensions[k] > extremes[k] or tensions[k] < extremes[4 * N + k]:
            flags[1] = 1
    flags[2], flags[3] = fault_of(x, nq, heights, min_altitude, strains, whole,
                                  breaking_strain)


@functools.cache
def compiled_cables():
    """The cables' plant steps, `massless_cables` and `bead_cables`, compiled by Numba
    (once a process, cached on disk), with the frames, attachments, wrenches, drag and
    chain steps they call: they run at every plant step (and `chain_step` at every step
    of `BeadChains.relax`)."""
    return compile_together(globals(), ["body_frame", "attachment", "add_wrench", "wind_at",
                                        "add_drag", "cable_drag", "add_ropes_drag",
                                        "fault_of", "sag_of", "sagging_tension",
                                        "taut_excess", "massless_cables", "cholesky3",
                                        "cholesky3_solve", "chain_linear_step", "chain_step",
                                        "bead_cables"])


class CableSystem(LeafSystem):
    """What both cable models share: the `state` and `rest_lengths` inputs, the ends of
    every cable, the wind (`GustField`: it depends on the time alone) and its drag, injected
    breaks, the fault checks and the slack/taut bookkeeping.

    Outputs `generalized_forces` (for the plant's applied generalized force input: the
    ropes' pull and the wind's drag on every body of `drag` and on the cables, `cable_area`
    (rho Cd D / 2) a metre, one plant step's forces from one reading of the plant),
    `tensions` (2N: at the UAVs, then at the payload), `stretch` (N: rope length in use
    minus L), `taut` (the mode of every segment), `transitions` ([taut->slack count,
    slack->taut count, time of the last switch], over segments), `broken` (when each cable
    broke, NaN while whole), `tension_extremes` (the largest tension of every plant step so
    far, 2N as `tensions`, then when each was reached, then the smallest: what a run reports
    of its tensions, whatever its log keeps) and `chain` (the world positions of every
    cable's nodes, from the UAV's attachment to the payload's, 3 per node)."""

    def __init__(self, cables: list[Cable], rope: Rope, faults: Faults, *, nq: int, nv: int,
                 drag: Drag, wind: GustField, cable_area: float, segments: int,
                 breaks: dict[int, float] | None, stop_on_break: bool):
        super().__init__()
        self._cables, self._rope, self._faults, self._drag = cables, rope, faults, drag
        self._wind, self._cable_area = wind.arrays(), cable_area
        # Per cable, the rows of `drag` of its two bodies, whose winds its drag takes (-1: a
        # body without drag, whose cable takes none).
        rows = drag.force.tolist()
        self._end_drag = np.array([[rows.index(b.v + 3) if b.v + 3 in rows else -1
                                    for b in (c.uav, c.payload)] for c in cables],
                                  dtype=np.int64).reshape(-1, 2)
        self._nq, self._nv, self._n = nq, nv, len(cables)
        # Each body once (the payload is at the end of every cable), and per cable the
        # indices of its two bodies in that list: a plant step computes each frame once.
        bodies = list(dict.fromkeys(body for c in cables for body in (c.uav, c.payload)))
        ends_of = [(bodies.index(c.uav), c.p_uav, bodies.index(c.payload), c.p_payload)
                   for c in cables]
        self._body_q = np.array([body.q for body in bodies], dtype=np.int64)
        self._body_v = np.array([body.v for body in bodies], dtype=np.int64)
        self._end_bodies = np.array([(i, j) for i, _, j, _ in ends_of], dtype=np.int64)
        self._end_points = np.array([tuple(p_i) + tuple(p_j) for _, p_i, _, p_j in ends_of],
                                    dtype=float)
        self._breaks = bool(breaks)
        self._heights = np.array(faults.heights, dtype=np.int64)
        self._state = self.DeclareVectorInputPort("state", nq + nv)
        self._lengths = self.DeclareVectorInputPort("rest_lengths", self._n)
        self._taut = self.DeclareDiscreteState(self._n * segments)
        # Injected faults: broken[i] = the time cable i broke (NaN while whole).
        self._broken = self.DeclareDiscreteState(np.full(self._n, np.nan))
        self._transitions = self.DeclareDiscreteState(np.array([0.0, 0.0, np.nan]))
        ends = 2 * self._n
        self._extremes = self.DeclareDiscreteState(np.concatenate(
            [np.zeros(ends), np.full(ends, np.nan), np.full(ends, np.inf)]))
        for name, index in (("taut", self._taut), ("broken", self._broken),
                            ("transitions", self._transitions),
                            ("tension_extremes", self._extremes)):
            self.DeclareStateOutputPort(name, index)
        for i, at in (breaks or {}).items():
            self.DeclarePeriodicUnrestrictedUpdateEvent(
                math.inf, at, lambda context, state, i=i: self._break(context, state, i,
                                                                        stop_on_break))

    def _whole(self, context) -> list[bool]:
        if not self._breaks:
            return [True] * self._n
        return [math.isnan(b) for b in context.get_discrete_state(self._broken).value()]

    def _break(self, context, state, i, stop):
        state.get_mutable_discrete_state(self._broken).SetAtIndex(i, context.get_time())
        if stop:
            return EventStatus.ReachedTermination(
                self, f"cable {i + 1} broke at t = {context.get_time():.3f} s "
                "(faults.on_cable_break: stop)")
        return EventStatus.Succeeded()

    def _record_modes(self, context, values, taut: list[float]):
        """Stores the segments' modes and counts their switches into the DiscreteValues
        `values`."""
        before = context.get_discrete_state(self._taut).value()
        up = down = 0
        for old, new in zip(before, taut):
            if old != new:
                up, down = up + (new > 0.5), down + (new < 0.5)
        if not (up or down):
            return
        values.get_mutable_vector(self._taut).SetFromVector(taut)
        if context.get_time() > 0.0:
            counts = values.get_mutable_vector(self._transitions)
            counts.SetAtIndex(0, counts.GetAtIndex(0) + down)
            counts.SetAtIndex(1, counts.GetAtIndex(1) + up)
            counts.SetAtIndex(2, context.get_time())

    def _record_extremes(self, context, values, tensions: list[float]) -> bool:
        """Raises the largest and lowers the smallest tensions in the DiscreteValues `values`
        with this step's `tensions` (2N), where they pass them; whether any did."""
        ends = len(tensions)
        old = context.get_discrete_state(self._extremes).value().tolist()
        higher = [k for k, (t, top) in enumerate(zip(tensions, old)) if t > top]
        lower = [k for k, (t, low) in enumerate(zip(tensions, old[2 * ends:])) if t < low]
        if not (higher or lower):
            return False
        new = values.get_mutable_vector(self._extremes)
        for k in higher:
            new.SetAtIndex(k, tensions[k])
            new.SetAtIndex(ends + k, context.get_time())
        for k in lower:
            new.SetAtIndex(2 * ends + k, tensions[k])
        return True

    def _fault_status(self, context, kind, index, x, strains):
        """The EventStatus of a fault `kind` (`fault_of`) of UAV or cable `index`: a
        ReachedTermination naming what, who and when, or DidNothing (it writes no state, so
        a plant step whose updates all did nothing writes none); `strains`: the largest
        strain of each cable."""
        if kind == NO_FAULT:
            return EventStatus.DidNothing()
        t = context.get_time()
        if kind == NOT_FINITE:
            what = f"the plant state is not finite at t = {t:.3f} s"
        elif kind == EXPLODING:
            what = (f"the plant state is exploding at t = {t:.3f} s: a speed above "
                    f"{EXPLODING_SPEED:g} (m/s or rad/s)")
        elif kind == TOO_LOW:
            what = (f"UAV {index + 1} is at z = {x[self._heights[index]]:.3f} m, below "
                    f"transport.min_altitude = {self._faults.min_altitude} m, at t = {t:.3f} s")
        else:
            e, strain = strains[index], self._rope.breaking_strain
            what = (f"cable {index + 1} is strained {e:.4f} (stretched {e * 100:.1f} %), "
                    f"past its breaking strain {strain:g}, at t = {t:.3f} s")
        return EventStatus.ReachedTermination(self, what)


class TensionOnlyCables(CableSystem):
    """One massless rope per UAV, carrying its weight but not its inertia: along its chord
    it pulls the two attachment points together with T = max(0, T_s(d) + (eta / EA)
    T_s'(d) d') and never pushes, T_s the static tension of `sagging_tension` (for a
    weightless rope k (d - L) while d > L, k = EA / L, and 0 while slack), and it hangs
    half its weight rho g L on each end. Its tensions at the two ends differ by that weight.

    The taut/slack mode (`taut_excess` > 0: it pulls more than it weighs; d > L for a
    weightless rope) is discrete state. With a continuous plant (`period` 0) a witness
    switches it, and a weightless rope pulls in its taut mode, so the integrator never
    steps across its kink (a rope with weight has none); with a discrete plant a rope pulls
    at every plant step, the first of a taut spell included (the mode, updated at the same
    step, counts the switches). The faults are checked at the same update (every Simulator
    step with a continuous plant)."""

    def __init__(self, cables: list[Cable], rope: Rope, faults: Faults, *, nq: int, nv: int,
                 drag: Drag, wind: GustField, cable_area: float, period: float = 0.0,
                 breaks: dict[int, float] | None = None, stop_on_break: bool = False):
        super().__init__(cables, rope, faults, nq=nq, nv=nv, drag=drag, wind=wind,
                         cable_area=cable_area, segments=1, breaks=breaks,
                         stop_on_break=stop_on_break)
        n = self._n
        self._cache = self.DeclareCacheEntry(
            "cables", ValueProducer(allocate=lambda: AbstractValue.Make(()), calc=self._evaluate),
            {self._state.ticket(), self._lengths.ticket(), self.time_ticket(),
             self.all_state_ticket()})
        self.DeclareVectorOutputPort("generalized_forces", nv, lambda context, output:
                                     output.SetFromVector(self._cache.Eval(context)[4]))
        self.DeclareVectorOutputPort("tensions", 2 * n, lambda context, output:
                                     output.SetFromVector(self._tensions(context)))
        self.DeclareVectorOutputPort("stretch", n, self._calc_stretch)
        self.DeclareVectorOutputPort("chain", 6 * n, self._calc_chain,
                                     prerequisites_of_calc={self._state.ticket()})
        self.DeclareInitializationUnrestrictedUpdateEvent(
            lambda context, state: self._update_modes(context, state.get_mutable_discrete_state()))
        # With a discrete plant a weightless cable pulls from the step it is taut at (d > L);
        # with a continuous one from the mode its witness switched, so no step crosses the kink.
        self._by_mode = period == 0.0
        self._step = compiled_cables().massless_cables
        apart = np.zeros(nq + nv)                 # bodies 1 m apart: loaded now, not in the run
        apart[self._body_q] = 1.0
        apart[self._body_q + 6] = np.arange(len(self._body_q), dtype=float)
        self._step(apart, nq, self._body_q, self._body_v, self._end_bodies, self._end_points,
                   np.ones(n), np.zeros(n), np.ones(n, dtype=bool), self._by_mode, 1.0, 0.0,
                   1.0, 0.0, self._wind, drag.position, drag.velocity, drag.force, drag.area,
                   np.empty((len(drag.area), 3)), self._end_drag, cable_area, self._heights,
                   0.0, 1.0, np.zeros(6 * n), np.empty((n, ROW)), np.empty(2 * n), np.zeros(nv),
                   np.zeros(4, dtype=np.int64))
        if period > 0.0:
            # A discrete update, as the plant's own step is: both are computed from the
            # same Context, so the plant steps with this step's lengths.
            self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        else:
            self.DeclarePerStepUnrestrictedUpdateEvent(self._check_step)

    def _evaluate(self, context, value):
        """Everything a plant step needs, once (`massless_cables`, compiled): the state, per
        cable its row (d, d', the unit vector UAV -> payload, both attachments with their
        lever arms), the rest lengths, the tensions, the generalized forces and the modes
        it used."""
        x = self._state.Eval(context)
        L = self._lengths.Eval(context)
        taut = context.get_discrete_state(self._taut).value()
        rows, tensions = np.empty((self._n, ROW)), np.empty(2 * self._n)
        tau = np.zeros(self._nv)
        drag, flags = self._drag, np.zeros(4, dtype=np.int64)
        self._step(x, self._nq, self._body_q, self._body_v, self._end_bodies,
                   self._end_points, L, taut, np.array(self._whole(context)), self._by_mode,
                   self._rope.axial_stiffness, self._rope.damping,
                   self._rope.density * GRAVITY, context.get_time(), self._wind,
                   drag.position, drag.velocity, drag.force, drag.area,
                   np.empty((len(drag.area), 3)), self._end_drag, self._cable_area,
                   self._heights, self._faults.min_altitude, self._rope.breaking_strain,
                   context.get_discrete_state(self._extremes).value(), rows, tensions, tau,
                   flags)
        value.set_value((x, rows, L, tensions, tau, taut, flags))

    def _tensions(self, context) -> list[float]:
        """Each cable's tension at the UAV, then at the payload (they differ by its weight)."""
        return self._cache.Eval(context)[3].tolist()

    def _calc_stretch(self, context, output):
        output.SetFromVector(self._cache.Eval(context)[1][:, 23])

    def _calc_chain(self, context, output):
        rows = self._cache.Eval(context)[1]
        output.SetFromVector(np.hstack([rows[:, 5:8], rows[:, 14:17]]).ravel())

    def _update_modes(self, context, values) -> EventStatus:
        """Switches the modes that changed (`taut_excess` > 0: taut) in the DiscreteValues
        `values`;
        they are left alone when none did, as at almost every plant step (DidNothing)."""
        rows, taut = self._cache.Eval(context)[1], self._cache.Eval(context)[5]
        modes = (rows[:, 24] > 0.0).astype(float).tolist()
        if modes == taut.tolist():
            return EventStatus.DidNothing()
        self._record_modes(context, values, modes)
        return EventStatus.Succeeded()

    def _check_step(self, context, state):
        """The faults and the tensions' extremes of a step of a continuous plant."""
        values = state.get_mutable_discrete_state()
        flags = self._cache.Eval(context)[6]
        recorded = bool(flags[1]) and self._record_extremes(context, values,
                                                            self._tensions(context))
        status = self._check_faults(context)
        if status.severity() == NOTHING and recorded:
            return EventStatus.Succeeded()
        return status

    def _check_faults(self, context):
        """The step's fault, found by `massless_cables` (`fault_of`), as an EventStatus."""
        x, rows, L, _, _, _, flags = self._cache.Eval(context)
        if flags[2] == NO_FAULT:
            return EventStatus.DidNothing()
        return self._fault_status(context, int(flags[2]), int(flags[3]), x.tolist(),
                                  (rows[:, 23] / L).tolist())

    def _update(self, context, values):
        """A plant step's modes, the extremes of the tensions the plant steps with (those
        of this Context, as `generalized_forces`) and the faults: written only where the
        step's `flags` say they changed."""
        flags = self._cache.Eval(context)[6]
        switched = self._update_modes(context, values) if flags[0] else \
            EventStatus.DidNothing()
        recorded = bool(flags[1]) and self._record_extremes(context, values,
                                                            self._tensions(context))
        status = self._check_faults(context)
        if status.severity() != NOTHING:
            return status
        return EventStatus.Succeeded() if recorded else switched


class WitnessedTensionOnlyCables(TensionOnlyCables):
    """TensionOnlyCables for a continuous plant: a witness on `taut_excess` switches each
    cable's mode, so the integrator never steps across a weightless rope's kink."""

    def __init__(self, cables: list[Cable], rope: Rope, faults: Faults, **kwargs):
        super().__init__(cables, rope, faults, period=0.0, **kwargs)
        self._witnesses = [
            self.MakeWitnessFunction(
                f"cable {i + 1} taut/slack", WitnessFunctionDirection.kCrossesZero,
                lambda context, i=i: self._cache.Eval(context)[1][i, 24],
                UnrestrictedUpdateEvent(lambda context, event, state: self._update_modes(
                    context, state.get_mutable_discrete_state())))
            for i in range(self._n)]

    def DoGetWitnessFunctions(self, context):
        return self._witnesses


class BeadChains:
    """n point-mass beads per cable between two prescribed ends, joined by n + 1 tension-only
    spring-dampers of rest length l = L / (n + 1): a piece pulls with
    T = max(0, (EA (d - l) + eta d') / l) while d > l. The rope's mass is lumped at the
    nodes, density * l at each bead and half that at each end (which the bodies there
    carry). Each chain is advanced by one linearly implicit (backward) Euler step,
    (M + h C + h^2 K) dv = h (f + h K v), the Jacobians of the taut pieces only (Baraff and
    Witkin 1998), so the stiff chain is stable at any step (`chain_step`, compiled); a bead
    stays above the ground (z >= 0). Each piece takes the cross-flow drag of the `wind`
    (a GustField; none if not given) across its own chord, `cable_area` (rho Cd D / 2) a
    metre of it."""

    def __init__(self, cables: int, beads: int, rope: Rope, gravity: float = GRAVITY,
                 wind: GustField | None = None, cable_area: float = 0.0):
        self.cables, self.beads, self.rope, self.gravity = cables, beads, rope, gravity
        self._wind = (wind or GustField.calm()).arrays()
        self._cable_area = cable_area
        self._step = compiled_cables().chain_step

    def step(self, ends, end_velocities, x, v, L, h, attached, t=0.0):
        """The beads' positions and velocities after a step h from time t, the ends at
        `ends` ((N, 2, 3): UAV, payload) moving at `end_velocities` through the step,
        x, v (N, n, 3), L (N,); and the rope's force on the body at each end, (N, 3) at the
        UAVs and at the payload. `attached` (N,) False cuts the piece at the UAV
        (`chain_step`)."""
        x1, v1 = np.empty(np.shape(x)), np.empty(np.shape(x))
        top, bottom = np.empty((self.cables, 3)), np.empty((self.cables, 3))
        rope = self.rope
        for c in range(self.cables):
            self._step(np.concatenate([ends[c, :1], x[c], ends[c, 1:]]).astype(float),
                       np.concatenate([end_velocities[c, :1], v[c],
                                       end_velocities[c, 1:]]).astype(float),
                       float(L[c]), h, bool(attached[c]), rope.axial_stiffness, rope.damping,
                       rope.density, self.gravity, float(t), self._wind, self._cable_area,
                       x1[c], v1[c], top[c], bottom[c])
        return x1, v1, top, bottom

    def relax(self, ends, x, L, h=0.05, steps=4000, tolerance=1e-10):
        """The chains at rest between fixed ends, from the guess x, in the wind at t = 0:
        implicit steps with the velocity dropped after each (a damped Newton method on the
        static balance)."""
        still, zero = np.zeros_like(ends), np.zeros_like(x)
        attached = np.ones(self.cables, dtype=bool)
        for _ in range(steps):
            x1 = self.step(ends, still, x, zero, L, h, attached)[0]
            done = np.max(np.abs(x1 - x)) < tolerance
            x = x1
            if done:
                break
        return x

    def straight(self, ends, L):
        """Beads evenly along the chords (a first guess for `relax`), sagged a little
        where the chord is shorter than the rope so no piece starts compressed to nothing."""
        s = np.arange(1, self.beads + 1) / (self.beads + 1)
        x = ends[:, :1] + s[None, :, None] * (ends[:, 1:] - ends[:, :1])
        chord = np.linalg.norm(ends[:, 1] - ends[:, 0], axis=-1)
        slack = np.sqrt(np.maximum(L * L - chord * chord, 0.0)) / 2.0
        x[..., 2] -= slack[:, None] * np.sin(np.pi * s)[None, :]
        return x


class BeadCables(CableSystem):
    """Each cable a chain of `beads` point masses (BeadChains), its positions and velocities
    in discrete state, advanced every plant step `period` (`bead_cables`, compiled).

    The chain is stepped implicitly with its ends moving as the plant has them at the start
    of the step, and the plant is given the end pieces' pull of that linear step, the very
    impulse the beads received (momentum is conserved). That is implicit in the pull on
    the bodies too: it adds a damping of about k h to a massless cable's explicit pull (k
    the stiffness a body feels through the chain, EA / L for a light rope). The wind's drag
    is on every piece, across its own chord, half on each of its nodes (`chain_step`).
    Slack and taut are tracked per piece; `tensions` gives each cable's tension at the UAV
    and at the payload: the magnitude of the rope's force on the body there (the end
    piece's pull, and half that piece's weight and drag)."""

    def __init__(self, cables: list[Cable], rope: Rope, faults: Faults, *, nq: int, nv: int,
                 drag: Drag, wind: GustField, cable_area: float, beads: int, period: float,
                 initial: np.ndarray, breaks: dict[int, float] | None = None,
                 stop_on_break: bool = False):
        super().__init__(cables, rope, faults, nq=nq, nv=nv, drag=drag, wind=wind,
                         cable_area=cable_area, segments=beads + 1, breaks=breaks,
                         stop_on_break=stop_on_break)
        n = self._n
        self._h, self._chain_beads = period, beads
        self._step = compiled_cables().bead_cables
        self._beads = self.DeclareDiscreteState(
            np.concatenate([np.ravel(initial), np.zeros(initial.size)]))
        self._advanced = self.DeclareCacheEntry(
            "advanced", ValueProducer(allocate=lambda: AbstractValue.Make(()),
                                      calc=self._advance),
            {self._state.ticket(), self._lengths.ticket(), self.time_ticket(),
             self.all_state_ticket()})
        for name, size, item in (("generalized_forces", nv, 7), ("tensions", 2 * n, 4),
                                 ("stretch", n, 5), ("chain", 3 * (beads + 2) * n, 1)):
            self.DeclareVectorOutputPort(
                name, size, lambda context, output, item=item:
                output.SetFromVector(self._advanced.Eval(context)[item]),
                prerequisites_of_calc={self._advanced.ticket()})
        # A discrete update, as the plant's own step is: both are computed from the same
        # Context, so the plant gets this step's pull.
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)

    def _advance(self, context, value):
        """Everything one plant step needs, once (`bead_cables`, compiled): the plant's
        state, the chains' nodes, the stepped beads, the pieces' modes after the step, the
        tensions, the stretches, the largest strains, the generalized forces and what the
        update writes (`flags`)."""
        x = self._state.Eval(context)
        n, drag = self._n, self._drag
        chain, stepped = np.empty(3 * n * (self._chain_beads + 2)), \
            np.empty(6 * n * self._chain_beads)
        modes, tensions = np.empty(n * (self._chain_beads + 1)), np.empty(2 * n)
        stretch, strains = np.empty(n), np.empty(n)
        tau, flags = np.zeros(self._nv), np.zeros(4, dtype=np.int64)
        rope = self._rope
        self._step(x, self._nq, self._body_q, self._body_v, self._end_bodies,
                   self._end_points, self._lengths.Eval(context),
                   context.get_discrete_state(self._beads).value(),
                   np.array(self._whole(context)), self._h, rope.axial_stiffness,
                   rope.damping, rope.density, GRAVITY, context.get_time(), self._wind,
                   drag.position, drag.velocity, drag.force, drag.area,
                   np.empty((len(drag.area), 3)), self._cable_area, self._heights,
                   self._faults.min_altitude, rope.breaking_strain,
                   context.get_discrete_state(self._taut).value(),
                   context.get_discrete_state(self._extremes).value(), chain, stepped,
                   modes, tensions, stretch, strains, tau, flags)
        value.set_value((x, chain, stepped, modes, tensions, stretch, strains, tau, flags))

    def _update(self, context, values):
        """A plant step: the stepped beads, and where the step's `flags` say they changed,
        the pieces' modes, the tensions' extremes and the fault."""
        x, _, stepped, modes, tensions, _, strains, _, flags = self._advanced.Eval(context)
        values.get_mutable_vector(self._beads).SetFromVector(stepped)
        if flags[0]:
            self._record_modes(context, values, modes.tolist())
        if flags[1]:
            self._record_extremes(context, values, tensions.tolist())
        if flags[2] != NO_FAULT:
            return self._fault_status(context, int(flags[2]), int(flags[3]), x.tolist(),
                                      strains.tolist())
        return EventStatus.Succeeded()                  # the beads stepped


def step_map(rope: Rope, length: float, beads: int, mass: float, h: float) -> np.ndarray:
    """The linear map of one plant step of a payload of `mass` hanging on a taut cable from
    a fixed point, linearised along the cable, on (bead displacements, bead velocities,
    payload displacement, payload velocity): the payload stepped as the plant steps it
    (semi-implicit Euler), the beads as BeadCables steps them and the pull at the step's
    end; a massless cable (no beads) pulls as TensionOnlyCables, from the step's start."""
    n = beads
    k = rope.axial_stiffness * (n + 1) / length
    c = rope.damping * (n + 1) / length
    size = 2 * n + 2
    T = np.zeros((size, size))
    if n:
        K = 2.0 * k * np.eye(n) - k * (np.eye(n, k=1) + np.eye(n, k=-1))
        inverse = np.linalg.inv(rope.density * length / (n + 1) * np.eye(n) + h * c / k * K
                                + h * h * K)
    for j in range(size):
        s = np.zeros(size)
        s[j] = 1.0
        x, v, xp, vp = s[:n], s[n:2 * n], s[2 * n], s[2 * n + 1]
        ahead = xp + h * vp               # the payload at the step's end
        if n:
            f = -K @ x - c / k * (K @ v)
            f[-1] += k * xp + c * vp
            drift = -(K @ v)
            drift[-1] += k * vp
            v1 = v + inverse @ (h * (f + h * drift))
            x1 = x + h * v1
            pull = k * (x1[-1] - ahead) + c * (v1[-1] - vp)
        else:
            x1 = v1 = x
            pull = -k * xp - c * vp
        vp1 = vp + h * pull / mass
        T[:, j] = np.concatenate([x1, v1, [xp + h * vp1, vp1]])
    return T


def coupling_radius(rope: Rope, length: float, beads: int, mass: float, h: float) -> float:
    """The spectral radius of `step_map`: above 1 the coupling is unstable."""
    return float(np.max(np.abs(np.linalg.eigvals(step_map(rope, length, beads, mass, h)))))


def bounce(rope: Rope, length: float, beads: int, mass: float, h: float | None = None
           ) -> tuple[float, float]:
    """The damping ratio and natural frequency (rad/s) of the payload's bounce on its cable
    (the system of `step_map`'s slowest oscillation): of the cable's own linear equations
    (h None: what the rope's parameters say), or as the plant steps it at h (from the
    eigenvalues mu of the step's map, s = log(mu) / h), which the schemes' own damping
    adds to."""
    n = beads
    k = rope.axial_stiffness * (n + 1) / length
    c = rope.damping * (n + 1) / length
    if h is None:
        D = np.eye(n + 1) - np.eye(n + 1, k=-1)        # the pieces, the top one fixed
        inverse_mass = 1.0 / np.array([rope.density * length / (n + 1)] * n + [mass])
        A = np.block([[np.zeros((n + 1, n + 1)), np.eye(n + 1)],
                      [-k * inverse_mass[:, None] * (D.T @ D),
                       -c * inverse_mass[:, None] * (D.T @ D)]])
        s = np.linalg.eigvals(A)
    else:
        s = np.log(np.linalg.eigvals(step_map(rope, length, beads, mass, h)).astype(complex)) / h
    slowest = min(s[s.imag > 0.0], key=abs)
    return float(-slowest.real / abs(slowest)), float(abs(slowest))


# An undamped cable's step has its eigenvalues on the unit circle, as the exact oscillation
# has: stable, though round-off puts the computed radius a few 1e-16 either side of 1.
RADIUS_ROUND_OFF = 1e-9


def coupling_stable(rope: Rope, length: float, beads: int, mass: float, h: float) -> bool:
    """Whether coupling_radius is at most 1, within the round-off of its eigenvalues."""
    return coupling_radius(rope, length, beads, mass, h) <= 1.0 + RADIUS_ROUND_OFF


def largest_holding(holds, hi: float) -> float:
    """The largest x in (0, hi) at which `holds(x)` (a step, a damping), by 40 bisections
    (`holds` true below it, false above)."""
    lo = 0.0
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if holds(mid) else (lo, mid)
    return lo


def largest_stable_step(rope: Rope, length: float, beads: int, mass: float) -> float:
    """The largest plant step at which the coupling stays stable."""
    return largest_holding(lambda h: coupling_stable(rope, length, beads, mass, h), 1.0)


ROPE_SHARE = 0.5    # of the bounce's damping, the least the sub-steps leave to the rope
MAX_SUBSTEPS = 1000


@functools.cache
def sub_stepped(rope: Rope, length: float, beads: int, mass: float, h: float,
                substeps: int | None = None) -> tuple[int, Rope]:
    """The plant steps a bead chain takes in h, and the rope it steps, for the payload's
    bounce (`bounce`) to damp at the rope's own ratio: `substeps` (None: the fewest at which
    the steps' own damping of the bounce, an undamped rope's, is at most 1 - ROPE_SHARE of
    the rope's), and the rope with its damping less what those steps add (none left where
    they add more; more than MAX_SUBSTEPS are returned with the rope as it is, not stepped).
    Backward Euler in the chain and the pull at the step's end on the body
    damp the bounce by about omega h / 2 each: sub-steps cut that, and the rope's damping
    makes up the rest. The chain's faster modes, which no plant step of the flight
    resolves, stay damped by the step."""
    zeta = bounce(rope, length, beads, mass)[0]
    undamped = dataclasses.replace(rope, damping=0.0)

    def faithful(step):
        return bounce(undamped, length, beads, mass, step)[0] <= (1.0 - ROPE_SHARE) * zeta
    if substeps is None:
        if zeta == 0.0:
            raise ValueError("an undamped rope: every step damps its bounce, however short")
        longest = h if faithful(h) else largest_holding(faithful, h)
        substeps = math.ceil(h / longest) if longest > 0.0 else math.inf
        if substeps > MAX_SUBSTEPS:
            return substeps, rope
    step = h / substeps
    damping = largest_holding(lambda c: bounce(dataclasses.replace(rope, damping=c), length,
                                               beads, mass, step)[0] <= zeta, rope.damping)
    return substeps, dataclasses.replace(rope, damping=damping)
