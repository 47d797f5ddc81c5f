"""The whole team's coordination in one system: what changes together at a broadcast.

In the team layout a broadcast changes the sender's packet, the consensus of the sender
and its neighbours (eq. 4), their errors (eq. 13) and their foreseen broadcasts: one
event of one system, as a MultibodyPlant holds every body. The row work is
`kernels`' (the formulas the per-UAV systems use, compiled for large teams); this
LeafSystem holds the state and the witness.
"""
from __future__ import annotations

import math
import typing

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import (BasicVector, EventStatus, LeafSystem,
                                       NumericParameterIndex, UnrestrictedUpdateEvent,
                                       ValueProducer, WitnessFunctionDirection)

from . import kernels
from .foresight import ACTIVE_MARGIN, LATE, MARCH_STEPS, OFFSET
from .record import BroadcastRecord, MissedBroadcast, chattering, chattering_message
from .flows import gamma_rate_at
from .group import Group, TeamLinks
from .kernels import team_fields   # plain: views in Python cost less than a compiled tuple
from .packet import COUNT, LANDING, PACKET_SIZE, T_K

class TeamCoordination(LeafSystem):
    """Eqs. (2), (4) and (5) of every UAV of the team on the ideal network, one system:
    the mission clocks gamma_i (closed form from each UAV's last packet), the broadcasts
    (a threshold law with a closed form, eq. 5 and its kin, or a period), the consensus
    law mu_i = -k sum_j l_ij gamma-hat_j and the packets each UAV holds of its neighbours
    (those they sent last: the ideal network delivers at once).

    No continuous state. Discrete state: the packets (gamma_i(t_k), t_k, k), their
    samples, mu_i's flow (a_i, b_i, its date and area, as `ConsensusLaw` gives them), the
    dwell and radio of each row, and the foresight of each row's next broadcast with the
    team's soonest. One witness, w = min of w_i over the UAVs due within ACTIVE_MARGIN of
    the soonest (`kernels.watch_min`), isolated by the Simulator; its event sends every
    UAV whose w_i <= 0 (dated where w_i crossed) and foresees again the rows whose mu_i,
    dwell or radio changed (`kernels.foresee_rows`, then `refine`), all in one update.

    Outputs: `gamma`, `gamma_rate`, `started`, `mu_affine`, `packets`, `error` (e_i),
    `next_broadcast` (the soonest foreseen broadcast, the run loop's step hint) and
    `dwell_imposed_at`. A law's type or form is read once, here: the law is a
    `triggers.GroupThreshold` with a closed form, or None with `period`.
    """

    def __init__(self, group: Group, links: TeamLinks, *, k: float, threshold=None,
                 period: float = 0.0, isolation: float, dwell: float = 0.0,
                 max_rate: float = math.inf, window: float = 0.5, action: str = "stop",
                 chatter_dwell: float = 0.01, horizon: float = math.inf,
                 silent_from: dict | None = None):
        super().__init__()
        n = self._n = group.n
        self._group = group
        self._kernels = group.kernels
        self._threshold, self._period = threshold, float(period)
        forms = threshold.row_forms() if threshold is not None else (np.zeros(n),) * 5
        # per row (c0, A, c, o, r) of the threshold c0 + A exp(-c (t - o - r t_k)); a law
        # of the user's with a closed form has its rows written before each use
        self._forms = forms if forms is not None else tuple(np.zeros(n) for _ in range(5))
        self._user_form = forms is None
        self._offsets = np.asarray(links.offsets, dtype=np.int64)
        self._senders = np.asarray(links.sender, dtype=np.int64) - 1
        self._degree = np.asarray(group.degrees, dtype=float)
        self._k = float(k)
        self._starts = np.asarray(group.start_times, dtype=float)
        self._isolation, self._offset = isolation, OFFSET * isolation
        self._horizon = float(horizon)
        self._burst = max(1, math.ceil(max_rate * window)) if math.isfinite(max_rate) \
            else math.inf
        self._max_rate, self._window = max_rate, window
        self._action, self._chatter_dwell = action, chatter_dwell
        self._all = np.arange(n, dtype=np.int64)
        self._last = kernels.TEAM_STATE_WIDTH * n      # the soonest broadcast, last in state
        # One vector, in `kernels.team_fields`' order: what a broadcast changes, changed in
        # one update.
        self._state = self.DeclareDiscreteState(self._initial_state(dwell))
        self._record = self.DeclareAbstractState(AbstractValue.Make(BroadcastRecord(n)))
        self._initial = self.DeclareNumericParameter(BasicVector(np.zeros(n)))
        state = {self.discrete_state_ticket(self._state)}
        now = state | {self.time_ticket()}
        self._gamma = self.DeclareVectorOutputPort(
            "gamma", n, lambda context, output: output.SetFromVector(self.gamma_now(context)),
            prerequisites_of_calc=now | {self.numeric_parameter_ticket(
                NumericParameterIndex(self._initial))})
        self._gamma_rate = self.DeclareVectorOutputPort(
            "gamma_rate", n, lambda context, output: output.SetFromVector(gamma_rate_at(
                context.get_time(), *self._view(context).mu.reshape(-1, 2).T, self._starts)),
            prerequisites_of_calc=now)
        self._started = self.DeclareVectorOutputPort(
            "started", n, lambda context, output: output.SetFromVector(
                (context.get_time() >= self._starts).astype(float)),
            prerequisites_of_calc={self.time_ticket()})
        self._mu_out, self._packets_out, self._dwell_imposed_at = (
            self.DeclareVectorOutputPort(
                name, size, lambda context, output, field=field: output.SetFromVector(
                    getattr(self._view(context), field).reshape(-1)),
                prerequisites_of_calc=state)
            for name, field, size in (("mu_affine", "mu", 2 * n),
                                      ("packets", "packets", PACKET_SIZE * n),
                                      ("dwell_imposed_at", "imposed", n)))
        self._error = self.DeclareVectorOutputPort(
            "error", n, lambda context, output: output.SetFromVector(self._errors(context)),
            prerequisites_of_calc=now)
        self._next = self.DeclareVectorOutputPort(
            "next_broadcast", 1, lambda context, output: output.SetAtIndex(
                0, self._soonest(context)), prerequisites_of_calc=state)
        # the rows that are due, as the witness reads them: they change at events only
        self._watch = self.DeclareCacheEntry(
            "watch", ValueProducer(allocate=lambda: AbstractValue.Make(()),
                                   calc=lambda context, value: value.set_value(
                                       self._calc_watch(context))), state)
        self._trigger = [self.MakeWitnessFunction(
            "eq. (5) trigger" if threshold is not None else "period",
            WitnessFunctionDirection.kPositiveThenNonPositive, self._witness,
            UnrestrictedUpdateEvent(self._on_trigger))]
        self.DeclareInitializationUnrestrictedUpdateEvent(self._initialize)
        for row, at in (silent_from or {}).items():
            self.DeclarePeriodicUnrestrictedUpdateEvent(
                math.inf, at, lambda context, state, row=row: self._silence(context, state, row))

    # -- ports and readers ----------------------------------------------------------------

    def get_gamma_output_port(self):
        return self._gamma

    def get_gamma_rate_output_port(self):
        return self._gamma_rate

    def get_started_output_port(self):
        return self._started

    def get_mu_affine_output_port(self):
        return self._mu_out

    def get_packets_output_port(self):
        return self._packets_out

    def get_error_output_port(self):
        return self._error

    def get_next_broadcast_output_port(self):
        return self._next

    def get_dwell_imposed_at_output_port(self):
        return self._dwell_imposed_at

    def telemetry_output_ports(self) -> dict:
        """What the team's log takes of the coordination, by field."""
        return {"gamma": self._gamma, "mu_affine": self._mu_out, "started": self._started,
                "packets": self._packets_out, "error": self._error}

    @property
    def group(self) -> Group:
        return self._group

    def set_initial_gamma(self, context, gamma):
        """Sets gamma_i before t_start (parameter `initial`; eq. (2) takes 0)."""
        context.get_mutable_numeric_parameter(self._initial).SetFromVector(gamma)

    def gamma_now(self, context) -> np.ndarray:
        """gamma_i of every UAV at this system's `context`'s time."""
        v = self._view(context)
        return self._kernels.gamma_rows(context.get_time(), v.packets, self._starts,
                                        context.get_numeric_parameter(self._initial).value(),
                                        v.sampled, v.mu, v.since, v.area)

    def broadcasts(self, context) -> list[np.ndarray]:
        """Per UAV, the (k, 2) rows (t_k, gamma_i(t_k)) of every broadcast so far, from the
        root `context`."""
        mine = self.GetMyContextFromRoot(context)
        record = mine.get_abstract_state(self._record).get_value()
        counts = self._view(mine).packets[:, COUNT]
        return [record.rows(i, c) for i, c in enumerate(counts)]

    def dwell_imposed(self, context) -> list[float | None]:
        """Per UAV, when a chattering dwell was imposed (None: never), from the root
        `context`."""
        imposed = self._view(self.GetMyContextFromRoot(context)).imposed
        return [None if math.isnan(at) else float(at) for at in imposed]

    def gamma(self, context) -> np.ndarray:
        """gamma_i of every UAV at the root `context`'s time."""
        return self.gamma_now(self.GetMyContextFromRoot(context))

    # -- the state as rows ----------------------------------------------------------------

    def _initial_state(self, dwell: float) -> np.ndarray:
        n = self._n
        x = np.zeros(kernels.TEAM_STATE_WIDTH * n + 1)
        v = _View(*team_fields(x, n))
        v.dwell[:], v.imposed[:], v.time[:], v.dated[:] = dwell, np.nan, np.inf, np.nan
        v.exact[:], v.key[:], v.soonest[:] = 1.0, np.nan, np.inf
        return x

    def _x(self, context, state=None) -> np.ndarray:
        """The state vector: read-only of `context`, or writable of `state`."""
        return context.get_discrete_state(self._state).value() if state is None else \
            state.get_mutable_discrete_state(self._state).get_mutable_value()

    def _view(self, context, state=None) -> "_View":
        """The rows of the state (`kernels.team_fields`)."""
        return _View(*team_fields(self._x(context, state), self._n))

    def _soonest(self, context) -> float:
        return context.get_discrete_state(self._state).GetAtIndex(self._last)

    def _errors(self, context) -> np.ndarray:
        v = self._view(context)
        flow = np.zeros((4, self._n))
        self._kernels.error_flow(v.packets, v.since, v.area, v.sampled, v.mu, flow)
        return self._kernels.errors_at(context.get_time(), flow, self._all)

    def _law_rows(self, x, rows):
        """The threshold's forms per row, those of `rows` written first for a law of the
        user's (`GroupThreshold.forms`, from their last packets in the state `x`)."""
        if self._user_form and len(rows):
            c0, big_a, c, o, _ = self._forms
            c0[rows], big_a[rows], c[rows], o[rows] = self._threshold.forms(
                x[PACKET_SIZE * rows + T_K], rows)
        return self._forms

    # -- the witness and the events -------------------------------------------------------

    def _calc_watch(self, context):
        return self._kernels.team_watch(self._x(context), self._n, ACTIVE_MARGIN)

    def _witness(self, context) -> float:
        """min of w_i over the UAVs that are due (`kernels.watch_min`); before any of them
        can broadcast (their foresights are exact, and lie LANDING past a crossing), the
        time left until then: read from the state alone, as most evaluations are."""
        t = context.get_time()
        soonest = self._soonest(context)
        ahead = soonest - 2.0 * LANDING * max(1.0, soonest) - t
        if ahead > 0.0:
            return ahead if ahead != math.inf else 1.0
        return self._kernels.watch_min(t, *self._watch.Eval(context)[1:])

    def DoGetWitnessFunctions(self, context):
        return self._trigger

    def _initialize(self, context, state):
        """The first packets of the UAVs that start at t = 0 (t_1 = t_start), and every
        row's foresight."""
        rows = np.flatnonzero((self._starts <= context.get_time())
                              & (self._view(context).packets[:, COUNT] == 0.0))
        return self._update(context, state, rows.astype(np.int64), self._starts[rows],
                            self._all)

    def _on_trigger(self, context, event, state):
        x = self._x(context)
        rows, when = self._kernels.team_due(
            x, self._n, context.get_time(), *self._watch.Eval(context),
            *self._law_rows(x, self._due(context)), self._period)
        if not len(rows):
            return EventStatus.DidNothing()
        return self._update(context, state, rows, when)

    def _due(self, context) -> np.ndarray:
        """The rows whose forms a law of the user's must give now: those watched."""
        return self._watch.Eval(context)[0] if self._user_form else self._all[:0]

    def _silence(self, context, state, row):
        self._view(context, state).silent[row] = 1.0
        return self._update(context, state, self._all[:0], np.zeros(0), self._all[row:row + 1])

    def _update(self, context, state, rows, when, also=None):
        """Sends the packets of `rows` (those whose radio works) dated `when`, moves the
        consensus of their neighbourhood and foresees again every row whose key changed
        among those and `also`, in the state (`_send`); records the broadcasts and guards
        against chattering, foreseeing again the rows it gives a dwell."""
        x = self._x(context, state)
        rows, when = self._send(context, state, x, rows, when,
                                self._all[:0] if also is None else also)
        if not len(rows):
            return EventStatus.Succeeded()
        counts = x[COUNT:PACKET_SIZE * self._n:PACKET_SIZE].copy()
        counts[rows] -= 1.0                                     # before these broadcasts
        record = before = state.get_abstract_state(self._record).get_value()
        for row, at in zip(rows.tolist(), when.tolist()):
            record = record.appended(row, counts, at, x[PACKET_SIZE * row])
            counts[row] += 1.0
        if record is not before:
            state.get_mutable_abstract_state(self._record).set_value(record)
        if self._burst == math.inf:
            return EventStatus.Succeeded()
        status, dwelling = self._guard_against_chattering(record, x, rows)
        if len(dwelling):
            self._send(context, state, x, self._all[:0], np.zeros(0), dwelling)
        return status

    def _send(self, context, state, x, rows, when, also):
        """`kernels.team_send` in the state vector `x` (a law of the user's asked first for
        the forms of the rows it touches, at the t_k they will have); returns the rows sent
        and their dates."""
        n = self._n
        if self._user_form:
            sending = self._view(context, state).silent[rows] == 0.0
            touched = np.union1d(self._kernels.neighbourhood(rows, self._offsets,
                                                             self._senders, n),
                                 also).astype(np.int64)
            t_k = x[PACKET_SIZE * touched + T_K]
            t_k[np.searchsorted(touched, rows[sending])] = when[sending]
            c0, big_a, c, o, _ = self._forms
            c0[touched], big_a[touched], c[touched], o[touched] = self._threshold.forms(
                t_k, touched)
        rows, when, missed = self._kernels.team_send(
            x, n, rows, when, context.get_time(), self._starts,
            context.get_numeric_parameter(self._initial).value(), also, self._offsets,
            self._senders, self._degree, self._k, *self._forms, self._period, self._offset,
            LATE * self._isolation, self._horizon, MARCH_STEPS, ACTIVE_MARGIN)
        if missed >= 0:
            raise MissedBroadcast(
                f"UAV {self._group.uavs[missed]}: its trigger crossed at t = "
                f"{self._view(context, state).dated[missed]:.9f} s and was found still "
                f"unsent at t = {context.get_time():.9f} s")
        return rows, when

    def _guard_against_chattering(self, record, x, rows):
        """More than max_rate * window broadcasts of one UAV within `window` s: a dwell
        from then on (action "dwell") or the end of the run (action "stop"); `x` the
        state vector. Returns the status and the rows given a dwell."""
        dwelling = []
        for row in rows.tolist():
            count = int(x[PACKET_SIZE * row + COUNT])
            burst = chattering(record, row, count, self._burst, self._window)
            if burst is None:
                continue
            t, span = burst
            v = _View(*team_fields(x, self._n))
            if self._action == "dwell":
                if math.isnan(v.imposed[row]):
                    v.dwell[row] = max(v.dwell[row], self._chatter_dwell)
                    v.imposed[row] = t
                    dwelling.append(row)
                continue
            threshold = self._threshold(t, record.time(row, count - 2), row)
            return EventStatus.ReachedTermination(self, chattering_message(
                self._group.uavs[row], self._burst, span, t, self._max_rate, threshold)), \
                self._all[:0]
        return EventStatus.Succeeded(), np.array(dwelling, dtype=np.int64)


class _View(typing.NamedTuple):
    """The state of `TeamCoordination` as rows, views into its one vector
    (`kernels.team_fields`)."""

    packets: np.ndarray
    areas: np.ndarray
    mu: np.ndarray
    since: np.ndarray
    area: np.ndarray
    dwell: np.ndarray
    imposed: np.ndarray
    silent: np.ndarray
    time: np.ndarray
    dated: np.ndarray
    exact: np.ndarray
    form: np.ndarray
    flow: np.ndarray
    key: np.ndarray
    soonest: np.ndarray

    @property
    def sampled(self) -> np.ndarray:
        """The integral of mu_i up to each row's t_k."""
        return self.areas[len(self.since):]
