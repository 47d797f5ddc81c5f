"""Wind: a steady wind plus seeded gusts, and the drag it puts on each body (which the
cables' system adds to the forces of a plant step: the plant is read once a step)."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
from pydrake.trajectories import PiecewisePolynomial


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


@dataclasses.dataclass(frozen=True)
class Drag:
    """Where the wind pulls: per body, where its world velocity sits in the plant's state
    (`velocity`), where its force goes in the generalized forces (`force`), and its drag
    area (m^2: rho Cd A / 2)."""

    velocity: np.ndarray
    force: np.ndarray
    area: np.ndarray

    @classmethod
    def of(cls, bodies, areas, nq: int) -> "Drag":
        return cls(np.array([nq + body.v + 3 for body in bodies], dtype=np.int64),
                   np.array([body.v + 3 for body in bodies], dtype=np.int64),
                   np.array(areas, dtype=float))


def add_drag(x, wind, velocity, force, area, tau):
    """Adds to the generalized forces `tau` the drag F = area |w - v| (w - v) at each body's
    origin (`Drag`'s rows), from the plant's state `x` and the wind `wind`."""
    for k in range(len(area)):
        i, f = velocity[k], force[k]
        rx, ry, rz = wind[0] - x[i], wind[1] - x[i + 1], wind[2] - x[i + 2]
        c = area[k] * math.sqrt(rx * rx + ry * ry + rz * rz)
        tau[f] += c * rx
        tau[f + 1] += c * ry
        tau[f + 2] += c * rz
