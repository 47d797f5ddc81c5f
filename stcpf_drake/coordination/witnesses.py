"""A UAV's trigger as its witness w_i, row by row: what a broadcaster asks of the law
that decides its broadcasts (`Trigger`), for eq. (5)'s threshold laws and the period."""
from __future__ import annotations

import math
import typing

import numpy as np


class Trigger(typing.Protocol):
    """The witness w_i of a row, from e_i = e at t (mu_i = a + b t) and the row's last
    broadcast t_k; `view` is what a law that reads the packets sees of the row (else
    None). `by_values`: the law is known by its values (`triggers.LawRow`), foreseen by a
    search and its march states held per row; `closed`: every row's first march step can
    be taken at once on the threshold's closed forms (`kernels.foresee_plain`)."""

    by_values: bool
    closed: bool

    def gap_row(self, row, t, t_k, e, view=None) -> float:
        """w_i at t."""

    def crossing_row(self, row, t, t_k, e, a, b, view=None) -> float:
        """Where w_i crossed zero, within [t_k, t]."""

    def foresee(self, row, t, t_k, e, a, b, begin, horizon, kernels, view=None) -> tuple:
        """(time, dated, exact, march state): one step of the march from `begin`."""


class ThresholdTrigger:
    """Eq. (5) and its kin: broadcast when |e_i| reaches `threshold`, a
    `triggers.GroupThreshold` (a law of triggers.ThresholdLaw bound to the group's rows).
    A law with a closed form is marched on it exactly (`kernels.march`); one known by its
    values (a `triggers.LawRow`) by `march_bounded` or `scan`, and its crossings dated by
    bisection. `view`: what a law that reads the packets sees of the row (else None)."""

    def __init__(self, threshold):
        self.threshold = threshold
        self.closed = bool(threshold.closed)
        self.by_values = not self.closed

    def _form(self, t_k, row, view):
        return self.threshold.form(t_k, row) if view is None else \
            self.threshold.form(t_k, row, view)

    def gap_row(self, row, t, t_k, e, view=None) -> float:
        """threshold - |e_i| of one row at t."""
        return self._form(t_k, row, view)(t) - abs(e)

    def crossing_row(self, row, t, t_k, e, a, b, view=None) -> float:
        """The root of w's tangent at t, within [t_k, t] (de_i/dt = -(a + b t)); for a law
        known by its values, w's own root by bisection."""
        return min(max(self._form(t_k, row, view).crossing(t, t_k, e, a, b), t_k), t)

    def foresee(self, row, t, t_k, e, a, b, begin, horizon, kernels, view=None):
        """(time, dated, exact, march state) of one row: one step of the march from
        `begin` (`kernels.march` of the table given)."""
        state = (self._form(t_k, row, view), float(t), float(e), float(a), float(b))
        if self.by_values:
            s, crossed = state[0].march(float(begin), *state[1:], horizon, 1)
        else:
            s, crossed = kernels.march(tuple(state[0]), float(begin), *state[1:], horizon, 1)
        return s, np.nan, crossed, state


class PeriodicTrigger:
    """Broadcast every `period` s from t_start on (the 10 Hz baseline): every broadcast is
    at an instant known in advance, so none crosses a law's witness."""

    by_values = closed = False

    def __init__(self, period: float):
        self.period = float(period)

    def threshold(self, t, t_k, rows=slice(None)):
        return np.full(np.shape(t), np.nan)

    def gap_row(self, row, t, t_k, e, view=None) -> float:
        return t_k + self.period - t

    def crossing_row(self, row, t, t_k, e, a, b, view=None) -> float:
        return t_k + self.period

    def foresee(self, row, t, t_k, e, a, b, begin, horizon, kernels, view=None):
        due = t_k + self.period
        return (due if due <= horizon else math.inf), due, True, None
