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
