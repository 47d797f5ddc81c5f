"""A UAV's trigger as its witness w_i, row by row: what a broadcaster asks of the law
that decides its broadcasts (`Trigger`), for eq. (5)'s threshold laws and the period
(the dynamic law, whose state is rows of its own, is `dynamic.DynamicTrigger`)."""
from __future__ import annotations

import math
import typing

import numpy as np


class Trigger(typing.Protocol):
    """The witness w_i of a row, from e_i = e at t (mu_i = a + b t) and the row's last
    broadcast t_k; `view` is what the law reads of the row beyond its packet (else None).
    `by_values`: the law is known by its values (`triggers.LawRow`), foreseen by a search
    and its march states held per row; `closed`: every row's first march step can be
    taken at once on the threshold's closed forms (`kernels.foresee_plain`).

    What it reads: `reads_inbox`, the packets UAV i holds (the broadcaster's input
    `inbox`; a crossing is then not dated before the newest of them took effect, mu_i's
    date). A law of eq. (5)'s kind reads them through a `triggers.RowView`.

    A law with a state of its own keeps it as rows: `rows0`, their values before any
    event ((width, n); None for a law that keeps none). The broadcaster holds them, with
    e_i's flow (mu_i = a + b t), at each row's anchor (`flows.FlowAnchors`), anchored anew
    where mu_i or its date change (`moved`) and at the row's broadcasts (`sent`); `view`
    is then the anchors (t0, a, b, values) of the row. `outputs`: {name: f(t, anchors)}
    of the values its rows give (an n-vector each), a port of the broadcaster each.

    `foreseen`: the law knows from the state now whether its condition holds at a later
    time and where it crosses next. One that does not (the dynamic law; it keeps rows)
    has every row that has sent watched at every step by `gaps`, the Simulator's steps
    bounded. `gaps` is asked only of a law not foreseen, `moved` and `sent` only of one
    that keeps rows."""

    by_values: bool
    closed: bool
    reads_inbox: bool
    foreseen: bool
    rows0: np.ndarray | None
    outputs: dict

    def gap_row(self, row, t, t_k, e, view=None) -> float:
        """w_i at t."""

    def crossing_row(self, row, t, t_k, e, a, b, view=None) -> float:
        """Where w_i crossed zero, within [t_k, t]."""

    def foresee(self, row, t, t_k, e, a, b, begin, horizon, kernels, view=None) -> tuple:
        """(time, dated, exact, march state): one step of the march from `begin`."""

    def gaps(self, t, anchors) -> np.ndarray:
        """w_i at t of the anchored rows (a law not foreseen)."""

    def moved(self, rows, since, old, held) -> np.ndarray:
        """The values (width, len(rows)) of `rows` anchored anew at `since`, from their old
        anchors `old` (t0, a, b, values) and the packets held `held` (own (n, 3), inbox)."""

    def sent(self, rows, when, old, held) -> np.ndarray:
        """The same at their broadcasts at `when`, from the packets held up to them (the
        new packet changes mu_i, which anchors the rows anew there)."""


class ThresholdTrigger:
    """Eq. (5) and its kin: broadcast when |e_i| reaches `threshold`, a
    `triggers.GroupThreshold` (a law of triggers.ThresholdLaw bound to the group's rows).
    A law with a closed form is marched on it exactly (`kernels.march`); one known by its
    values (a `triggers.LawRow`) by `march_bounded` or `scan`, and its crossings dated by
    bisection. `view`: what a law that reads the packets sees of the row (else None)."""

    foreseen, rows0, outputs = True, None, {}

    def __init__(self, threshold):
        self.threshold = threshold
        self.closed = bool(threshold.closed)
        self.by_values = not self.closed
        self.reads_inbox = bool(threshold.uses_packets)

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

    by_values = closed = reads_inbox = False
    foreseen, rows0, outputs = True, None, {}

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
