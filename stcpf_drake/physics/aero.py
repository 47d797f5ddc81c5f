"""Wind: a steady wind plus seeded gusts, and the drag it puts on each body."""
from __future__ import annotations

import math

import numpy as np
from pydrake.symbolic import Expression, MakeVectorVariable, sqrt
from pydrake.systems.primitives import Multiplexer, SymbolicVectorSystem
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


def aerodynamic_drag(bodies: list[FloatingBodyIndex], drag_areas: list[float], *,
                     nq: int, nv: int) -> SymbolicVectorSystem:
    """F = drag_area * |w - v| (w - v) at each body's origin, as generalized forces (nv), from
    the input [plant state; wind]: a C++ SymbolicVectorSystem (no Python at run time)."""
    u = MakeVectorVariable(nq + nv + 3, "u")
    wind = u[nq + nv:]
    tau = [Expression(0.0)] * nv
    for body, area in zip(bodies, drag_areas):
        start = nq + body.v + 3
        relative = [wind[k] - u[start + k] for k in range(3)]
        speed = sqrt(relative[0] * relative[0] + relative[1] * relative[1]
                     + relative[2] * relative[2])
        for k in range(3):
            tau[body.v + 3 + k] = area * speed * relative[k]
    # One constant state: a stateless SymbolicVectorSystem fails when the Simulator asks
    # every system for its time derivatives (Drake 1.51).
    constant = MakeVectorVariable(1, "unused")
    return SymbolicVectorSystem(state=constant, dynamics=[Expression(0.0)], input=u,
                                output=tau)


def add_drag(builder, bodies, drag_areas, *, nq: int, nv: int, state, wind):
    """Adds `drag_inputs` (the plant's `state` and the `wind` stacked) and `drag`
    (aerodynamic_drag); returns the drag's generalized-force output port."""
    inputs = builder.AddNamedSystem("drag_inputs", Multiplexer([nq + nv, 3]))
    drag = builder.AddNamedSystem("drag", aerodynamic_drag(bodies, drag_areas, nq=nq, nv=nv))
    builder.Connect(state, inputs.get_input_port(0))
    builder.Connect(wind, inputs.get_input_port(1))
    builder.Connect(inputs.get_output_port(), drag.get_input_port())
    return drag.get_output_port()
