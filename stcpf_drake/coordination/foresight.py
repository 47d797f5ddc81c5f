"""The foresight of a group's next broadcasts: each row's foreseen time (exact, or a point
of its march so far), kept between events, and the rows that are due, as the witness reads
them."""
from __future__ import annotations

import math

import numpy as np

from .flows import anchor_rows, error_at
from .triggers import ClosedForm

ACTIVE_MARGIN = 1e-3     # s: a witness is watched this close to the team's next broadcast
# A broadcast at an instant known in advance is watched as the witness
# (instant + OFFSET * isolation window) - t: never zero at the instant itself, which may be
# that of a timed event (a plant step, a log sample), where Drake's isolation of a witness
# that reaches zero exactly at the end of an integration step fails.
OFFSET = 0.125
MARCH_STEPS = 200        # steps of a foresight's march before a touch counts as a crossing
LATE = 4.0               # isolation windows after which an unsent crossing was missed


class ForesightTable:
    """The foreseen broadcast of every UAV of a group: a cache value that Drake keeps
    between recomputations, updated row by row.

    Between two events every mu_i is fixed, so a foresight made from the state now holds
    until the packet, the dwell, the radio or mu_i of that row change (its `key`); only
    then is the row foreseen again. A row's `time` is either exact (`exact`) or a lower
    bound (a point of its march so far); rows are marched on only while they could be
    among the group's earliest, within ACTIVE_MARGIN, so an event that changes mu_i of
    many rows costs one step of the march for each, not a whole foresight. The march of
    a closed-form law goes on from its threshold's `form` (c0, A, c, o) and e_i's `flow`
    (t, e, a, b), a column of each per row; that of a law known by its values from the
    row's `march` state (a `LawRow`, t, e, a, b).

    Two kinds of exact foresight: a crossing of the law's witness (`dated` NaN; the
    broadcast is dated at its tangent's root when it fires, and `time` lands just past
    it), and a broadcast whose instant is known in advance (`dated`: t_start, the period,
    the end of a dwell the condition already meets, the arrival that made the dynamic
    law's condition hold). The latter is watched as the witness `time - t`, which cannot
    be missed by a step that ends past it.
    """

    def __init__(self, n: int, key_rows: int = 6, by_values: bool = False):
        self.by_values = by_values     # the law is known by its values (`LawRow`s)
        self.key = np.full((key_rows, n), np.nan)
        self.time = np.full(n, np.inf)
        self.dated = np.full(n, np.nan)
        self.exact = np.ones(n, dtype=bool)
        self.form = np.zeros((4, n))
        self.flow = np.zeros((4, n))
        self.march = [None] * n        # (LawRow, t, e, a, b) of a row being marched
        self.soonest = np.inf          # the earliest exact time, once refined

    def earliest(self) -> float:
        return self.soonest

    def set(self, row: int, time: float, dated: float = np.nan, exact: bool = True,
            march_state=None):
        self.time[row], self.dated[row], self.exact[row] = time, dated, exact
        self.march[row] = None
        if march_state is not None:
            if self.by_values:
                self.march[row] = march_state
            else:
                self.form[:, row], self.flow[:, row] = march_state[0], march_state[1:]

    def states(self, rows) -> list:
        """The march state (form, t, e, a, b) of each of `rows`: e_i = error_at(s, t, e, a,
        b) and the threshold's form: a `ClosedForm`, or the `LawRow` of a law known by its
        values."""
        if self.by_values:
            return [self.march[row] for row in rows.tolist()]
        return list(zip(map(ClosedForm._make, zip(*self.form[:, rows].tolist())),
                        *self.flow[:, rows].tolist()))

    def refine(self, horizon: float, kernels):
        """Marches every row that is not exact and could be within ACTIVE_MARGIN of the
        earliest exact one until it is exact or too late to matter (with `kernels`' march)."""
        if not self.by_values:
            self.soonest = kernels.refine(self.time, self.exact, self.form, self.flow,
                                          horizon, MARCH_STEPS, ACTIVE_MARGIN)
            return
        while True:
            self.soonest = float(np.min(self.time, where=self.exact, initial=np.inf))
            behind = np.flatnonzero(~self.exact & (self.time <= self.soonest + ACTIVE_MARGIN))
            if not len(behind):
                return
            for row in behind.tolist():
                form, t, e, a, b = self.march[row]
                self.time[row], _ = form.march(self.time[row], t, e, a, b, horizon)
                self.exact[row] = True   # a touch still creeping after its steps counts


class Watch:
    """The UAVs of a group that are due (`rows`), as the witness needs them: the time
    before which none of them can broadcast (`start`), the foreseen times of those watched
    at an instant known in advance (`timed`, as `time - t`), and of the others, which
    cross the law's witness (`crossing`), each (the threshold's form, the end of its
    dwell, and e_i's flow (t0, e0, a, b): e_i = error_at(t, t0, e0, a, b)), the form and
    the flow from `states(rows)`, the foresight's march states. Plain floats: a witness
    is evaluated many times an event, for a few UAVs.

    `own`: for a law not foreseen, its witness (`Trigger.gaps`) and the anchors of its
    rows: the rows that cross are watched from now on by the law's own w_i, all at once,
    a dwell's end as an instant known in advance (end + OFFSET * isolation - t)."""

    def __init__(self, rows, time, dated, t_k, dwell, isolation, states, own=None):
        self.rows = rows
        ends = t_k + dwell
        times = time.tolist()
        self.start = min(times) - isolation if times else np.inf
        dated = dated.tolist()
        known = [k for k, when in enumerate(dated) if when == when]          # not NaN
        crossing = [k for k, when in enumerate(dated) if when != when]
        self.timed = [times[k] for k in known]
        self.crossing_rows = rows[crossing]
        self.order = np.concatenate([rows[known], self.crossing_rows])   # as `gaps` gives
        self._own = None
        if own is not None:
            law_gaps, anchors = own
            self.start = -np.inf
            self._own = (law_gaps, anchor_rows(anchors, self.crossing_rows),
                         ends[crossing] + OFFSET * isolation)
            return
        ends = ends.tolist()
        self.crossing = [(form, ends[k], t0, e0, a, b) for (form, t0, e0, a, b), k in zip(
            states(self.crossing_rows), crossing)]
        # Past a crossing foreseen (where the law's w_i is <= 0), w_i is taken as
        # min(w_i, foreseen - t): the law's own crossing, found first, decides, and a
        # Simulator step that ends well past it still sees w_i <= 0, whatever e_i does
        # later (a step of a system with no continuous state can be long).
        self.timers = [moment if entry[0] is not None and moment < math.inf
                       and self._law_gap(entry, moment) <= 0.0 else math.inf
                       for entry, moment in zip(self.crossing, (times[k] for k in crossing))]

    @staticmethod
    def _law_gap(entry, t) -> float:
        form, end, t0, e0, a, b = entry
        return max(form(t) - abs(error_at(t, t0, e0, a, b)), end - t)

    def gaps(self, t) -> list[float]:
        """w_i at t of every row that is due, timed ones first, then those that cross."""
        out = [time - t for time in self.timed]
        if self._own is not None:
            law_gaps, anchors, ends = self._own
            return out + np.maximum(law_gaps(t, anchors), ends - t).tolist()
        for entry, timer in zip(self.crossing, self.timers):
            out.append(min(self._law_gap(entry, t), timer - t))
        return out
