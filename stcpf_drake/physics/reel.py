"""The rest length of the cables over time: fixed, a list of [t, L] points, or a reel."""
from __future__ import annotations

import math

import numpy as np
from pydrake.systems.primitives import ConstantVectorSource, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from ..scenario import Reel


def length_points(cable, duration: float) -> list[tuple[float, float]]:
    """The schedule L(t) over [0, duration] as [t, L] points joined linearly (L held
    before the first and after the last)."""
    length = cable.length
    if isinstance(length, Reel):
        end = min(length.end, duration)
        points = [(0.0, length.start)]
        if length.begin < end:
            points += [(length.begin, length.start),
                       (end, length.start + length.rate * (end - length.begin))]
        return points
    if isinstance(length, list):
        return [(float(t), float(L)) for t, L in length]
    return [(0.0, float(length))]


def add_rest_lengths(builder, cable, n: int, duration: float):
    """Adds `rest_lengths`, the scenario's L(t) for each of the n cables (C++: a constant or
    a first-order-hold trajectory); returns its output port."""
    points = length_points(cable, duration)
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
