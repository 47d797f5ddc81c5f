"""The mission path of Section V, p_mission(gamma), and the desired paths of eq. (1).

The paper gives the derivative of the path: a horizontal speed v(gamma) and a
vertical speed zdot(gamma), each a plateau of 2 m/s between two cosine ramps
of 5 s, and the heading psi(gamma) = -(1/30) int_0^gamma v. The path itself
follows in closed form: with S = int v, x = 30 sin(S/30), y = 30 (cos(S/30) - 1)
(a circle of radius 30 m about (0, -30)) and z the integral of zdot.

The ramps are printed as 1 -+ cos(2 (gamma - a) / pi), which ends at 1.9991
rather than 2 after 5 s; `ramp="raised_cosine"` uses cos(pi (gamma - a) / 5),
the exact half period.
"""
from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np
from pydrake import symbolic

RAMPS = ("printed", "raised_cosine")


def _symbolic(g) -> bool:
    return isinstance(g, (symbolic.Variable, symbolic.Expression))


def _trig(g):
    """sin and cos for gamma: numpy's, or pydrake.symbolic's for an Expression."""
    return (symbolic.sin, symbolic.cos) if _symbolic(g) else (np.sin, np.cos)


@dataclasses.dataclass(frozen=True)
class SpeedProfile:
    """0 before `up`, a cosine ramp over [up, up + 5), `top` m/s until `down`,
    a ramp down over [down, down + 5), 0 after (v(gamma) and zdot(gamma))."""

    up: float
    down: float
    ramp: str = "printed"
    top: float = 2.0
    width: float = 5.0

    @property
    def _c(self) -> float:
        return 2.0 / math.pi if self.ramp == "printed" else math.pi / self.width

    def speed(self, g):
        """v(gamma) of an array of gamma, or of a symbolic Expression."""
        c, half = self._c, 0.5 * self.top
        if _symbolic(g):
            branch, cos = symbolic.if_then_else, symbolic.cos
            return branch(g < self.up, 0.0, branch(
                g < self.up + self.width, half * (1 - cos(c * (g - self.up))), branch(
                    g < self.down, self.top, branch(
                        g < self.down + self.width, half * (1 + cos(c * (g - self.down))), 0.0))))
        g = np.asarray(g, dtype=float)
        rising = (g >= self.up) & (g < self.up + self.width)
        plateau = (g >= self.up + self.width) & (g < self.down)
        falling = (g >= self.down) & (g < self.down + self.width)
        return np.select([rising, plateau, falling],
                         [half * (1 - np.cos(c * (g - self.up))), self.top,
                          half * (1 + np.cos(c * (g - self.down)))], 0.0)

    def distance(self, g):
        """int_0^g speed, of an array of gamma or of a symbolic Expression."""
        c, half, w = self._c, 0.5 * self.top, self.width
        sin = _trig(g)[0]

        def rise(u):
            return half * (u - sin(c * u) / c)

        def fall(u):
            return half * (u + sin(c * u) / c)
        at_top = rise(w)
        at_down = at_top + self.top * (self.down - self.up - w)
        if _symbolic(g):
            branch = symbolic.if_then_else
            return branch(
                g < self.up, 0.0, branch(
                    g < self.up + w, rise(g - self.up), branch(
                        g < self.down, at_top + self.top * (g - self.up - w), branch(
                            g < self.down + w, at_down + fall(g - self.down), at_down + fall(w)))))
        g = np.asarray(g, dtype=float)
        u_up = np.clip(g - self.up, 0.0, w)
        u_mid = np.clip(g - self.up - w, 0.0, self.down - self.up - w)
        u_down = np.clip(g - self.down, 0.0, w)
        return np.where(g < self.up + w, rise(u_up),
                        np.where(g < self.down, at_top + self.top * u_mid,
                                 at_down + fall(u_down)))


@dataclasses.dataclass(frozen=True)
class MissionPath:
    """p_mission(gamma) and its derivative with respect to gamma (Section V)."""

    start: tuple[float, float, float] = (0.0, 0.0, 3.0)
    ramp: str = "printed"
    radius: float = 30.0

    @property
    def horizontal(self) -> SpeedProfile:
        return SpeedProfile(up=15.0, down=100.0, ramp=self.ramp)

    @property
    def vertical(self) -> SpeedProfile:
        return SpeedProfile(up=5.0, down=17.0, ramp=self.ramp)

    def heading(self, g):
        """psi(gamma) = -int_0^gamma v / radius."""
        return -self.horizontal.distance(g) / self.radius

    def position(self, g):
        """p_mission(gamma), shape (3,) or (3, len(g)); of an Expression, 3 Expressions."""
        psi = self.heading(g)
        sin, cos = _trig(g)
        return np.array([self.start[0] - self.radius * sin(psi),
                         self.start[1] + self.radius * (cos(psi) - 1.0),
                         self.start[2] + self.vertical.distance(g)])

    def derivative(self, g):
        """d p_mission / d gamma = [v cos psi, v sin psi, zdot]."""
        v, psi = self.horizontal.speed(g), self.heading(g)
        sin, cos = _trig(g)
        return np.array([v * cos(psi), v * sin(psi), self.vertical.speed(g)])

    def end(self) -> float:
        """The local mission time at which the path ends (both speeds are 0 after it)."""
        return self.horizontal.down + self.horizontal.width

    def formation(self, offsets, g) -> np.ndarray:
        """The formation's offsets r_i at mission times g, (N, 3, len(g)): the paper's
        path keeps them as they are."""
        r = np.asarray(offsets, dtype=float)
        return np.repeat(r[:, :, None], len(np.atleast_1d(g)), axis=2)

    def centre(self) -> np.ndarray:
        """The circle's centre on the ground."""
        start = self.position(0.0)
        return np.array([start[0], start[1] - self.radius, 0.0])


def _natural_spline(u, points) -> np.ndarray:
    """The second derivatives, (m, 3), at the knots u (m,) of the natural cubic spline
    through `points` (m, 3): second derivatives continuous, zero at both ends."""
    m = len(u)
    h = np.diff(u)
    second = np.zeros((m, 3))
    if m < 3:
        return second
    lower, diagonal, upper = h[:-1].copy(), 2.0 * (h[:-1] + h[1:]), h[1:].copy()
    rhs = 6.0 * (np.diff(points[1:], axis=0) / h[1:, None]
                 - np.diff(points[:-1], axis=0) / h[:-1, None])
    for k in range(1, m - 2):                 # the tridiagonal system, forward sweep
        w = lower[k] / diagonal[k - 1]
        diagonal[k] -= w * upper[k - 1]
        rhs[k] -= w * rhs[k - 1]
    inner = np.zeros((m - 2, 3))
    inner[-1] = rhs[-1] / diagonal[-1]
    for k in range(m - 4, -1, -1):
        inner[k] = (rhs[k] - upper[k] * inner[k + 1]) / diagonal[k]
    second[1:-1] = inner
    return second


_GAUSS = np.polynomial.legendre.leggauss(8)


@dataclasses.dataclass(frozen=True)
class WaypointPath:
    """p_mission(gamma) through waypoints (`transport.path: !Waypoints`): the natural cubic
    spline through `points` in their chord length (its heading and curvature continuous),
    flown along its arc length s at the paper's profile, `SpeedProfile`: a cosine ramp up
    from gamma = `up` to `speed` m/s, the plateau, and the ramp down that ends at the last
    point, where the path then stays. The horizontal direction of travel turns the
    formation's offsets (`turned`)."""

    points: tuple
    speed: float = 2.0
    up: float = 5.0
    ramp: str = "printed"

    @functools.cached_property
    def _spline(self):
        """(u knots, points, second derivatives, s at fine nodes, the fine nodes)."""
        p = np.asarray(self.points, dtype=float)
        u = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
        second = _natural_spline(u, p)
        nodes = np.concatenate([np.linspace(u[k], u[k + 1], 65)[:-1]
                                for k in range(len(u) - 1)] + [[u[-1]]])
        x, w = _GAUSS
        a, b = nodes[:-1], nodes[1:]
        inner = 0.5 * (b - a)[:, None] * x[None, :] + 0.5 * (b + a)[:, None]
        speeds = np.linalg.norm(self._at(inner.ravel(), u, p, second, 1), axis=0)
        pieces = 0.5 * (b - a) * (speeds.reshape(inner.shape) @ w)
        return u, p, second, np.concatenate([[0.0], np.cumsum(pieces)]), nodes

    @staticmethod
    def _at(v, u, p, second, order):
        """The spline's `order`-th derivative (0, 1, 2) with respect to u at v, (3, len(v))."""
        k = np.clip(np.searchsorted(u, v, side="right") - 1, 0, len(u) - 2)
        h = (u[k + 1] - u[k])[:, None]
        a, b = (u[k + 1][:, None] - v[:, None]) / h, (v[:, None] - u[k][:, None]) / h
        m0, m1, p0, p1 = second[k], second[k + 1], p[k], p[k + 1]
        if order == 0:
            out = a * p0 + b * p1 + ((a ** 3 - a) * m0 + (b ** 3 - b) * m1) * h * h / 6.0
        elif order == 1:
            out = (p1 - p0) / h + ((1 - 3 * a * a) * m0 + (3 * b * b - 1) * m1) * h / 6.0
        else:
            out = a * m0 + b * m1
        return out.T

    @property
    def length(self) -> float:
        """The arc length of the path, m."""
        return float(self._spline[3][-1])

    @functools.cached_property
    def profile(self) -> SpeedProfile:
        """The speed along the path, its ramp down placed so it ends at the last point."""
        # its whole distance is speed * (down - up): the ramps' rise and fall add to
        # speed * width whichever `ramp` they are
        return SpeedProfile(up=self.up, down=self.up + self.length / self.speed,
                            ramp=self.ramp, top=self.speed)

    def _u_of(self, s):
        """u at arc length s (an array), to round-off: the fine table, then Newton."""
        u, p, second, table, nodes = self._spline
        s = np.clip(np.asarray(s, dtype=float), 0.0, table[-1])
        k = np.clip(np.searchsorted(table, s, side="right") - 1, 0, len(nodes) - 2)
        v = nodes[k] + (s - table[k]) / np.maximum(
            np.linalg.norm(self._at(nodes[k], u, p, second, 1), axis=0), 1e-300)
        x, w = _GAUSS
        for _ in range(2):
            inner = 0.5 * (v - nodes[k])[:, None] * x[None, :] + 0.5 * (v + nodes[k])[:, None]
            rate = np.linalg.norm(self._at(inner.ravel(), u, p, second, 1), axis=0)
            here = table[k] + 0.5 * (v - nodes[k]) * (rate.reshape(inner.shape) @ w)
            v = v - (here - s) / np.linalg.norm(self._at(v, u, p, second, 1), axis=0)
        return np.clip(v, u[0], u[-1])

    @functools.cached_property
    def _inverse(self):
        """u of arc length s every 2 cm (`_u_of`, to round-off; at most 200 000 points, a
        path of 4 km and more has them further apart) with du/ds = 1 / |dP/du| there: the
        cubic Hermite through them gives u(s) to about 1e-10 m."""
        u, p, second, _, _ = self._spline
        s = np.linspace(0.0, self.length,
                        min(200_000, max(2, int(math.ceil(self.length / 0.02)) + 1)))
        v = self._u_of(s)
        return s, v, 1.0 / np.linalg.norm(self._at(v, u, p, second, 1), axis=0)

    def _u_at(self, s):
        """u at arc length s (an array), by the cubic Hermite of `_inverse`."""
        grid, v, rate = self._inverse
        s = np.clip(np.asarray(s, dtype=float), 0.0, grid[-1])
        k = np.clip(np.searchsorted(grid, s, side="right") - 1, 0, len(grid) - 2)
        h = grid[k + 1] - grid[k]
        x = (s - grid[k]) / h
        x2, x3 = x * x, x * x * x
        return ((2 * x3 - 3 * x2 + 1) * v[k] + (x3 - 2 * x2 + x) * h * rate[k]
                + (-2 * x3 + 3 * x2) * v[k + 1] + (x3 - x2) * h * rate[k + 1])

    def frame(self, g):
        """(position, unit tangent, d tangent / ds, speed) at gamma (an array), each a
        column of a (3, len(g)) array but the speed (len(g),)."""
        u, p, second, _, _ = self._spline
        v = self._u_at(self.profile.distance(g))
        first, curve = self._at(v, u, p, second, 1), self._at(v, u, p, second, 2)
        norm = np.linalg.norm(first, axis=0)
        tangent = first / norm
        bend = (curve - (curve * tangent).sum(axis=0) * tangent) / (norm * norm)
        return self._at(v, u, p, second, 0), tangent, bend, self.profile.speed(g)

    @functools.cached_property
    def _heading0(self) -> float:
        tangent = self.frame(np.zeros(1))[1]
        return float(np.arctan2(tangent[1, 0], tangent[0, 0]))

    def position(self, g):
        """p_mission(gamma), shape (3,) for a float, (3, len(g)) for an array."""
        out = self.frame(np.atleast_1d(g))[0]
        return out[:, 0] if np.ndim(g) == 0 else out

    def derivative(self, g):
        """d p_mission / d gamma = the unit tangent times the speed."""
        _, tangent, _, speed = self.frame(np.atleast_1d(g))
        out = tangent * speed
        return out[:, 0] if np.ndim(g) == 0 else out

    def turned(self, frame, offsets):
        """Formation offsets r (one a column of `offsets`, (3, k)) turned with the heading
        since the start, R_z(psi(gamma) - psi(0)) r, and their derivative with respect to
        gamma, at the gammas of `frame` (`frame`, one a column): (2, 3, k)."""
        _, tangent, bend, speed = frame
        horizontal = tangent[0] ** 2 + tangent[1] ** 2
        turn = (tangent[0] * bend[1] - tangent[1] * bend[0]) / horizontal   # d psi / ds
        angle = np.arctan2(tangent[1], tangent[0]) - self._heading0
        c, s = np.cos(angle), np.sin(angle)
        r = np.asarray(offsets, dtype=float)
        turned = np.array([c * r[0] - s * r[1], s * r[0] + c * r[1], r[2] + 0.0 * c])
        rate = np.array([-turned[1], turned[0], 0.0 * c]) * turn * speed
        return np.array([turned, rate])

    def steepest(self) -> tuple[float, int]:
        """The steepest climb or descent of the path (degrees from the horizontal) and the
        waypoint nearest it."""
        u, p, second, _, nodes = self._spline
        first = self._at(nodes, u, p, second, 1)
        angle = np.degrees(np.arctan2(np.abs(first[2]), np.hypot(first[0], first[1])))
        at = int(np.argmax(angle))
        return float(angle[at]), int(np.argmin(np.abs(u - nodes[at])))

    def curvature(self) -> tuple[float, int]:
        """The largest curvature of the path (1/m) and the waypoint nearest it."""
        u, p, second, _, nodes = self._spline
        first, curve = self._at(nodes, u, p, second, 1), self._at(nodes, u, p, second, 2)
        kappa = np.linalg.norm(np.cross(first.T, curve.T), axis=1) / np.linalg.norm(
            first, axis=0) ** 3
        at = int(np.argmax(kappa))
        return float(kappa[at]), int(np.argmin(np.abs(u - nodes[at])))

    def end(self) -> float:
        """The local mission time at which the path ends (the speed is 0 after it)."""
        return self.profile.down + self.profile.width

    def formation(self, offsets, g) -> np.ndarray:
        """The formation's offsets r_i at mission times g, (N, 3, len(g)), turned with the
        heading (`turned`)."""
        g = np.atleast_1d(np.asarray(g, dtype=float))
        frame = self.frame(g)
        return np.array([self.turned(frame, np.repeat(np.asarray(r, dtype=float)[:, None],
                                                      len(g), axis=1))[0] for r in offsets])

    def centre(self) -> np.ndarray:
        """The waypoints' mean on the ground."""
        return np.append(np.mean(np.asarray(self.points, dtype=float)[:, :2], axis=0), 0.0)
