"""Wind: a steady wind plus seeded gusts, and the drag it puts on each body."""
from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import LeafSystem
from pydrake.trajectories import PiecewisePolynomial

from .cables import FloatingBodyIndex


def wind_trajectory(config, duration: float, dt: float = 0.05) -> PiecewisePolynomial:
    """w(t) = mean + g(t), each gust component a first-order Gauss-Markov process
    (the Dryden model's low-order form) with standard deviation `gust_intensity` and
    time constant `gust_time_constant`, sampled exactly every dt from `seed` and joined
    linearly. The draws are taken sample after sample, so a seed gives the same gusts
    over any common stretch of time, whatever `duration` is."""
    rng = np.random.default_rng(config.seed)
    steps = int(math.ceil(duration / dt)) + 1
    times = dt * np.arange(steps)
    gust = np.zeros((3, steps))
    if config.gust_intensity > 0.0:
        a = math.exp(-dt / config.gust_time_constant)
        draws = rng.standard_normal((steps, 3))     # row k: the kick of sample k
        gust[:, 0] = config.gust_intensity * draws[0]
        kicks = config.gust_intensity * math.sqrt(1 - a * a) * draws.T
        for k in range(1, steps):
            gust[:, k] = a * gust[:, k - 1] + kicks[:, k]
    return PiecewisePolynomial.FirstOrderHold(times, np.asarray(config.mean)[:, None] + gust)


class AerodynamicDrag(LeafSystem):
    """F = drag_area * |w - v| (w - v) at each body's origin, from the wind `wind` and the
    plant's `state`; output `generalized_forces`. On Python floats: a C++
    SymbolicVectorSystem of the same law measured no faster inside the transport's Diagram
    (see `symbolic_function`)."""

    def __init__(self, bodies: list[FloatingBodyIndex], drag_areas: list[float], *,
                 nq: int, nv: int):
        super().__init__()
        self._bodies = [(nq + body.v + 3, body.v + 3, area)
                        for body, area in zip(bodies, drag_areas)]
        self._nv = nv
        self._state = self.DeclareVectorInputPort("state", nq + nv)
        self._wind = self.DeclareVectorInputPort("wind", 3)
        self.DeclareVectorOutputPort("generalized_forces", nv, self._calc)

    def _calc(self, context, output):
        x = self._state.Eval(context).tolist()
        wx, wy, wz = self._wind.Eval(context).tolist()
        tau = [0.0] * self._nv
        for velocity, force, area in self._bodies:
            rx, ry, rz = wx - x[velocity], wy - x[velocity + 1], wz - x[velocity + 2]
            k = area * math.sqrt(rx * rx + ry * ry + rz * rz)
            tau[force], tau[force + 1], tau[force + 2] = k * rx, k * ry, k * rz
        output.SetFromVector(tau)
