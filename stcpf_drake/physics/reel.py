"""The rest length of the cables over time: fixed, a list of [t, L] points, or a reel."""
from __future__ import annotations

import math

import numpy as np
from pydrake.systems.primitives import ConstantVectorSource, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial


def add_rest_lengths(builder, cable, n: int, duration: float):
    """Adds `rest_lengths`, the scenario's L(t) for each of the n cables (C++: a constant or
    a first-order-hold trajectory) from the CableConfig's `length_points`; returns its
    output port."""
    points = cable.length_points(duration)
    if len(points) == 1:
        source = ConstantVectorSource(np.full(n, points[0][1]))
    else:
        times = [points[0][0]] if points[0][0] <= 0.0 else [0.0, points[0][0]]
        values = [points[0][1]] * len(times)
        for t, L in points[1:]:
            if t > times[-1]:
                times.append(t)
                values.append(L)
            else:                       # a step: two points at one time
                times.append(math.nextafter(times[-1], math.inf))
                values.append(L)
        if times[-1] < duration:
            times.append(duration)
            values.append(values[-1])
        source = TrajectorySource(PiecewisePolynomial.FirstOrderHold(
            times, np.tile(np.array(values), (n, 1))))
    return builder.AddNamedSystem("rest_lengths", source).get_output_port()
