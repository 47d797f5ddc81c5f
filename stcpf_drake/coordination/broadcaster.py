"""Broadcasters: what each UAV of a group tells its neighbours, and when (eq. 5).

Each holds the packets (gamma_i(t_k), t_k, k) of `packet.py` of its group in discrete
state, and the errors e_i = gamma-hat_i - gamma_i as closed-form flows from their values
at their last event (`flows.py`): no continuous state.
"""
from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import (EventStatus, LeafSystem,
                                       UnrestrictedUpdateEvent, ValueProducer,
                                       WitnessFunctionDirection)

from . import kernels
from .flows import (FlowAnchors, error_at, eta_at, gamma_since, mu_area_at,
                    q_coefficients, threshold_and_rate)
from .group import Group
from .packet import COUNT, ENTRY_SIZE, GAMMA_K, PACKET_SIZE, T_K, estimate_area
from .triggers import LawError, LawRow, RowView

ACTIVE_MARGIN = 1e-3     # s: a witness is watched this close to the team's next broadcast
# A broadcast at an instant known in advance is watched as the witness
# (instant + OFFSET * isolation window) - t: never zero at the instant itself, which may be
# that of a timed event (a plant step, a log sample), where Drake's isolation of a witness
# that reaches zero exactly at the end of an integration step fails.
OFFSET = 0.125
MARCH_STEPS = 200        # steps of a foresight's march before a touch counts as a crossing
LATE = 4.0               # isolation windows after which an unsent crossing was missed
_NONE = np.zeros(0)       # an empty row of floats, where a kernel's input does not apply


class MissedBroadcast(RuntimeError):
    """A trigger found already past without its broadcast: a crossing nobody watched."""


class BroadcastRecord:
    """Every broadcast (t_k, gamma_i(t_k)) of the UAVs of a group, row by row.

    Drake deep-copies abstract state at every unrestricted update, which would make each
    event's cost grow with the length of the run. So this record is an append-only store
    that the copies of a Context's state share (its deep copy is itself), and the length
    of row i that a Context sees is its own packet count k_i (discrete state). Appending
    where another Context has already appended beyond its count forks a private copy, so
    a fresh Context is a fresh run.
    """

    def __init__(self, n: int, capacity: int = 16):
        self._data = [np.empty((capacity, 2)) for _ in range(n)]
        self._length = [0] * n

    def __deepcopy__(self, memo):
        return self

    def rows(self, i: int, count: int) -> np.ndarray:
        """The (count, 2) broadcasts (t_k, gamma_k) of row i, as a copy."""
        return self._data[i][:int(count)].copy()

    def time(self, i: int, k: int) -> float:
        """t_k of row i's broadcast number k (0-based)."""
        return float(self._data[i][k, 0])

    def appended(self, i: int, counts, t_k: float, gamma_k: float) -> "BroadcastRecord":
        """This record (or a fork of it, for a Context that branched off) with one more
        broadcast of row i; `counts` are the packet counts the Context has."""
        count = int(counts[i])
        record = self
        if self._length[i] != count:
            record = BroadcastRecord(0)
            record._data = [d[:max(2 * int(c), 16)].copy() for d, c in zip(self._data, counts)]
            record._length = [int(c) for c in counts]
        data = record._data[i]
        if count == len(data):
            data = record._data[i] = np.concatenate([data, np.empty_like(data)])
        data[count] = (t_k, gamma_k)
        record._length[i] = count + 1
        return record


class SampleAndHold(LeafSystem):
    """Holds the last packet of each UAV i of a group and its error e_i (eq. 13):
    e_i(t_k) = 0 and de_i/dt = -mu_i, e_i = gamma-hat_i - gamma_i. Subclasses decide
    when to broadcast.

    No continuous state: e_i(t) = -(the integral of mu_i from t_k to t), from the
    consensus law's closed form of that integral (`mu_area`, `flows.mu_area_at`) less its
    value at t_k, sampled at the broadcast. Nothing moves when a neighbour's packet comes,
    and e_i keeps full relative precision however large gamma grows.

    Inputs `gamma`, `mu_affine`, `mu_since`, `mu_area`; outputs `packets`, `error`,
    `sampled_area` (the integral of mu_i up to each row's t_k, for the clocks) and
    `estimate_area` (the area of each row's own estimate up to t_k,
    `packet.estimate_area`, for the consensus law and the ideal network). Every
    broadcast is also recorded in abstract state (`broadcasts`). `silent_from`: {row:
    time} of injected radio failures, after which that UAV sends nothing.
    """

    def __init__(self, group: Group, *, silent_from: dict | None = None):
        super().__init__()
        self._kernels = group.kernels
        n = self._n = group.n
        self._group = group
        self._gamma = self.DeclareVectorInputPort("gamma", n)
        self._mu = self.DeclareVectorInputPort("mu_affine", 2 * n)
        self._since = self.DeclareVectorInputPort("mu_since", n)
        self._area = self.DeclareVectorInputPort("mu_area", n)
        self._packets = self.DeclareDiscreteState(PACKET_SIZE * n)
        # [the own estimate's area at t_k | the integral of mu_i up to t_k], per row
        self._areas = self.DeclareDiscreteState(2 * n)
        self._silent = self.DeclareDiscreteState(n)
        self._record = self.DeclareAbstractState(AbstractValue.Make(BroadcastRecord(n)))
        self._declare_flow_state()
        self._packets_out = self.DeclareStateOutputPort("packets", self._packets)
        areas = {self.discrete_state_ticket(self._areas)}
        self._estimate_area, self._sampled_area = (self.DeclareVectorOutputPort(
            name, n, lambda context, output, rows=rows: output.SetFromVector(
                context.get_discrete_state(self._areas).value()[rows]),
            prerequisites_of_calc=areas)
            for name, rows in (("estimate_area", slice(0, n)), ("sampled_area", slice(n, 2 * n))))
        self._all = np.arange(n)
        # e_i(t) = -(c_i + the integral of mu_i from mu_since_i to t): rows since, c, a, b
        # (all 0 before a UAV's first packet, where e_i = 0)
        self._error_flow = self.DeclareCacheEntry(
            "error flow", ValueProducer(allocate=lambda: AbstractValue.Make(np.zeros((4, n))),
                                        calc=self._calc_error_flow),
            self._flow_tickets())
        self._error = self.DeclareVectorOutputPort(
            "error", n, lambda context, output: output.SetFromVector(self._errors(context)),
            prerequisites_of_calc={self.time_ticket(), self._error_flow.ticket()})
        for row, at in (silent_from or {}).items():
            self.DeclarePeriodicUnrestrictedUpdateEvent(
                math.inf, at, lambda context, state, row=row: state.get_mutable_discrete_state(
                    self._silent).SetAtIndex(row, 1.0))

    def get_gamma_input_port(self):
        return self._gamma

    def get_mu_affine_input_port(self):
        return self._mu

    def get_mu_since_input_port(self):
        return self._since

    def get_mu_area_input_port(self):
        return self._area

    def get_packets_output_port(self):
        return self._packets_out

    def get_error_output_port(self):
        return self._error

    def get_estimate_area_output_port(self):
        return self._estimate_area

    def get_sampled_area_output_port(self):
        return self._sampled_area

    def _declare_flow_state(self):
        """Declares what a subclass holds per row besides the packet (the dynamic law's
        eta_i)."""

    def _flow_tickets(self) -> set:
        """What e_i's flow depends on besides time: the packets, their samples, mu_i."""
        return {self.discrete_state_ticket(self._packets),
                self.discrete_state_ticket(self._areas), self._mu.ticket(),
                self._since.ticket(), self._area.ticket()}

    def broadcasts(self, context) -> list[np.ndarray]:
        """Per UAV of the group, the (k, 2) rows (t_k, gamma_i(t_k)) of every broadcast so
        far, from this system's `context`."""
        record = context.get_abstract_state(self._record).get_value()
        counts = self._packet_table(context)[:, COUNT]
        return [record.rows(i, c) for i, c in enumerate(counts)]

    def dwell_imposed(self, context) -> list[float | None]:
        """Per UAV of the group, when a chattering dwell was imposed (None: never)."""
        return [None] * self._n

    def _packet_table(self, context) -> np.ndarray:
        return context.get_discrete_state(self._packets).value().reshape(-1, PACKET_SIZE)

    def _calc_error_flow(self, context, value):
        self._kernels.error_flow(self._packet_table(context), self._since.Eval(context),
                                 self._area.Eval(context),
                                 context.get_discrete_state(self._areas).value()[self._n:],
                                 self._mu.Eval(context), value.get_mutable_value())

    def _errors(self, context, rows=None) -> np.ndarray:
        """e_i now of `rows` (all by default): 0 before the first packet."""
        return self._kernels.errors_at(context.get_time(), self._error_flow.Eval(context),
                                       self._all if rows is None else rows)

    def _silenced(self, context) -> np.ndarray:
        return context.get_discrete_state(self._silent).value() > 0.0

    def _send(self, context, state, rows, t_k):
        """Sends the packets (gamma_i(t_k), t_k, k + 1) of `rows` (not those whose radio has
        failed), with e_i = 0 from t_k on; returns the rows that sent.

        t_k may lie before now (the instant the trigger condition was met, inside the
        Simulator's isolation window): the packet is dated there, with gamma_i(t_k) found
        back from now (mu_i is affine over the window). A UAV's first packet is dated
        t_start (t_1 = t_start, eq. 2)."""
        silent = context.get_discrete_state(self._silent).value()
        rows = np.asarray(rows).tolist()
        when = [float(t_k)] * len(rows) if np.ndim(t_k) == 0 else np.asarray(t_k).tolist()
        sending = [(row, at) for row, at in zip(rows, when) if not silent[row]]
        if not sending:
            return []
        t, n = context.get_time(), self._n
        table = self._packet_table(context)
        counts = table[:, COUNT].copy()
        mu, since, area = (port.Eval(context) for port in (self._mu, self._since, self._area))
        packets = state.get_mutable_discrete_state(self._packets).get_mutable_value()
        areas = state.get_mutable_discrete_state(self._areas).get_mutable_value()
        record = context.get_abstract_state(self._record).get_value()
        gamma = None
        for row, at in sending:
            gamma_k, t_old, count = table[row].tolist()
            a, b = mu[2 * row:2 * row + 2].tolist()
            sampled = mu_area_at(at, since[row], area[row], a, b)
            if count > 0.0:     # gamma_i(t_k) from the last sample (the clock's closed form)
                value = gamma_since(at, gamma_k, t_old, sampled, areas[n + row])
            else:               # a first packet: gamma_i(t_start) back from now, as the clock
                gamma = self._gamma.Eval(context) if gamma is None else gamma    # went on
                value = gamma[row] - ((t - at) + (mu_area_at(t, since[row], area[row], a, b)
                                                  - sampled))
            areas[row] = estimate_area(gamma_k, t_old, count, t_old if count > 0.0 else 0.0,
                                       areas[row], at)
            areas[n + row] = sampled
            packets[PACKET_SIZE * row:PACKET_SIZE * (row + 1)] = (value, at, count + 1.0)
            record = record.appended(row, counts, at, value)
            counts[row] += 1
        state.get_mutable_abstract_state(self._record).set_value(record)
        rows, when = (np.array(column) for column in zip(*sending))
        self._sent(context, state, rows, when)
        return rows.tolist()

    def _sent(self, context, state, rows, when):
        """What a subclass holds per row besides the packet, moved to a broadcast at `when`."""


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
            form, *flow = march_state
            if isinstance(form, LawRow):
                self.march[row] = march_state
            else:
                self.form[:, row], self.flow[:, row] = form, flow

    def states(self, rows) -> list:
        """The march state (form, t, e, a, b) of each of `rows`: e_i = error_at(s, t, e, a,
        b) and the threshold's form (c0, A, c, o), or the `LawRow` of a law known by its
        values."""
        if self.by_values:
            return [self.march[row] for row in rows.tolist()]
        return list(zip(zip(*self.form[:, rows].tolist()), *self.flow[:, rows].tolist()))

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


class TriggeredBroadcaster(SampleAndHold):
    """Broadcasts at t_start, then whenever its trigger fires: eq. (5) for a threshold
    law (|e_i| reaches the threshold), or every `period` s (the periodic baseline).

    The trigger of UAV i is a witness w_i = threshold(t, t_k) - |e_i|, taken as
    max(w_i, t_k + dwell - t) when a dwell is in force, so that no two broadcasts of one
    UAV are closer than the dwell. A broadcast whose instant is known in advance (t_start,
    the period, the end of a dwell the condition already meets) is watched as the witness
    (that instant - t). The group has one witness, the least w_i over the UAVs that are
    due; the Simulator isolates its crossing to within its window (0.01 * accuracy
    seconds) and fires late, and every UAV whose w_i <= 0 then broadcasts, its packet
    dated at the root of w_i's tangent (second-order accurate) or at the instant known.

    Self-triggered means UAV i can foresee its next broadcast from its own state: between
    packets mu_i is affine in t, so e_i is quadratic, and `kernels.march` finds the first
    crossing without stepping over one. The output `next_broadcast` is the group's
    earliest foreseen broadcast; a run loop can end a Simulator step right there. It lies
    LANDING (relative) past a crossing: the Simulator fires the event there, and since
    until then eq. (4) runs on the previous packet, firing late by d costs an error of
    about k l_ii threshold d in gamma_i (the packet itself is back-dated).

    Active witness: given the team's earliest foreseen broadcast (input
    `team_next_broadcast`), the group's witness is active only while its own earliest is
    within ACTIVE_MARGIN of it, and covers only its UAVs that are. Between two events the
    foresights are exact, so the next event is the earliest foreseen one; after it Drake
    asks every system for its active witnesses again.

    A law of the user's (triggers.ThresholdLaw) known by its values is foreseen by a
    search that cannot pass a crossing its rate bound allows (`triggers.march_bounded`,
    else `triggers.scan`), and its crossings are dated by bisection. One that reads the
    packets (`uses_packets`) takes the extra input `inbox`, is foreseen again whenever a
    packet comes (its threshold may jump then, and a jump that makes the condition hold
    at once dates the broadcast at the packet, sent one isolation window later), and
    gives the output `threshold` (NaN before a UAV's first packet) for the log.

    Chattering guard: if UAV i sends more than max_rate * window packets within
    `window` seconds, the run stops with a message naming the UAV, the time and the rate
    (action "stop"), or from then on a dwell of `chatter_dwell` is imposed on that UAV and
    its start recorded (action "dwell"; output `dwell_imposed_at`, NaN while none).
    """

    def __init__(self, group: Group, law, *, isolation: float, dwell: float = 0.0,
                 max_rate: float = 100.0, window: float = 0.5, action: str = "stop",
                 chatter_dwell: float = 0.01, horizon: float = math.inf,
                 silent_from: dict | None = None):
        super().__init__(group, silent_from=silent_from)
        n = group.n
        self._law = law
        # a threshold law that reads the packets UAV i holds (its own and its inbox)
        self._reads_packets = bool(getattr(getattr(law, "threshold", None), "uses_packets",
                                           False))
        self._link_row = np.asarray(group.link_row)
        self._isolation = isolation
        self._offset = OFFSET * isolation
        self._starts = np.asarray(group.start_times, dtype=float)
        self._horizon = float(horizon)
        self._burst = max(1, math.ceil(max_rate * window)) if math.isfinite(max_rate) \
            else math.inf
        self._max_rate, self._window = max_rate, window
        self._action, self._chatter_dwell = action, chatter_dwell
        self._team_next = self.DeclareVectorInputPort("team_next_broadcast", 1)
        # [dwell in force (s) per row, time a chattering dwell was imposed (NaN: never)]
        self._guard = self.DeclareDiscreteState(np.concatenate([np.full(n, dwell),
                                                                np.full(n, np.nan)]))
        self._dwell_imposed_at = self.DeclareVectorOutputPort(
            "dwell_imposed_at", n, lambda context, output: output.SetFromVector(
                context.get_discrete_state(self._guard).value()[n:]),
            prerequisites_of_calc={self.discrete_state_ticket(self._guard)})
        # A foresight is constant along the flow while the packet, the dwell, the radio
        # and the flow's anchor stay as they are, so Drake may cache it on those alone.
        self._foresight = self.DeclareCacheEntry(
            "foresight", ValueProducer(allocate=lambda: AbstractValue.Make(ForesightTable(
                n, 7 if self._reads_packets else 6, self._by_values())),
                                       calc=self._calc_foresight),
            {self.discrete_state_ticket(self._packets), self.discrete_state_ticket(self._guard),
             self.discrete_state_ticket(self._silent)} | self._flow_tickets()
            | self._declare_law_inputs())
        self._next_broadcast = self.DeclareVectorOutputPort(
            "next_broadcast", 1, lambda context, output: output.SetAtIndex(
                0, self._foresight.Eval(context).earliest()),
            prerequisites_of_calc={self._foresight.ticket()})
        # The UAVs that are due, and the time before which none of them can broadcast.
        self._watch = self.DeclareCacheEntry(
            "watch", ValueProducer(allocate=lambda: AbstractValue.Make((np.zeros(0, int), 0.0)),
                                   calc=lambda context, value: value.set_value(
                                       self._calc_watch(context))),
            {self._foresight.ticket(), self._team_next.ticket()} | self._flow_tickets()
            | self._watch_prerequisites())
        self._trigger = self.MakeWitnessFunction(
            "eq. (5) trigger", WitnessFunctionDirection.kPositiveThenNonPositive,
            self._witness, UnrestrictedUpdateEvent(self._on_trigger))
        # Whether DoGetWitnessFunctions gives the trigger, asked after every event (every
        # plant step of a transport): it changes with the foresight and the team's next
        # broadcast only.
        self._watched = [self._trigger]
        self._watching = self.DeclareCacheEntry(
            "watching", ValueProducer(
                allocate=lambda: AbstractValue.Make(False),
                calc=lambda context, value: value.set_value(bool(self._active(context)))),
            {self._foresight.ticket(), self._team_next.ticket()})
        self.DeclareInitializationUnrestrictedUpdateEvent(self._start_at_zero)
        self._threshold_out = self.DeclareVectorOutputPort(
            "threshold", n, lambda context, output: output.SetFromVector(
                self._thresholds(context)),
            prerequisites_of_calc={self.time_ticket(), self.discrete_state_ticket(
                self._packets), self._inbox.ticket()}) if self._reads_packets else None

    def get_team_next_broadcast_input_port(self):
        return self._team_next

    def get_inbox_input_port(self):
        """The packets UAV i holds, for a law that reads them; None for one that does not."""
        return self._inbox

    def get_next_broadcast_output_port(self):
        return self._next_broadcast

    def get_dwell_imposed_at_output_port(self):
        return self._dwell_imposed_at

    def dwell_imposed(self, context) -> list[float | None]:
        return [None if math.isnan(v) else float(v)
                for v in context.get_discrete_state(self._guard).value()[self._n:]]

    def get_threshold_output_port(self):
        """Each row's threshold, for a law that reads the packets (the analysis cannot
        recompute it from the log); None for one that does not."""
        return self._threshold_out

    def _start_at_zero(self, context, state):
        """At initialization, the first packets of the UAVs that have started and sent
        nothing (t_1 = t_start): those that start at t = 0."""
        rows = np.flatnonzero((self._starts <= context.get_time())
                              & (self._packet_table(context)[:, COUNT] == 0.0))
        if len(rows):
            self._send(context, state, rows, self._starts[rows])

    def _takes_inbox(self) -> bool:
        """Whether the law reads the packets UAV i holds (input `inbox`)."""
        return self._reads_packets

    def _declare_law_inputs(self) -> set:
        """Declares the inputs the law needs besides the UAV's own state, and returns what
        its foresight depends on beyond the packet, the dwell, the radio and mu_i: the
        inbox, for a law that reads the packets."""
        self._inbox = None
        if not self._takes_inbox():
            return set()
        self._inbox = self.DeclareVectorInputPort("inbox", ENTRY_SIZE * len(self._link_row))
        return {self._inbox.ticket()}

    def _view(self, context, row) -> RowView | None:
        """What a law that reads the packets sees of row `row` (None for the others): its
        own packet and its inbox."""
        if not self._reads_packets:
            return None
        inbox = self._inbox.Eval(context).reshape(-1, ENTRY_SIZE)
        return RowView(int(self._group.uavs[row]), float(self._group.degrees[row]),
                       self._packet_table(context)[row].copy(),
                       inbox[self._link_row == row].copy())

    def _thresholds(self, context) -> np.ndarray:
        """The threshold of every row now, as the law reads it (NaN before a packet)."""
        t = context.get_time()
        table = self._packet_table(context)
        out = np.full(self._n, np.nan)
        for row in np.flatnonzero(table[:, COUNT] > 0.0).tolist():
            out[row] = self._law.threshold.form(table[row, T_K], row,
                                                self._view(context, row))(t)
        return out

    def _threshold_at(self, context, t, t_k, row) -> float:
        form = self._law.threshold.form(t_k, row, self._view(context, row))
        return float(threshold_and_rate(form, t)[0] if isinstance(form, tuple) else form(t))

    def _dwells(self, context) -> np.ndarray:
        return context.get_discrete_state(self._guard).value()[:self._n]

    # -- the witness w_i and the instant it crossed zero --------------------------------

    def _gaps(self, context) -> list[float]:
        """w_i now for the UAVs that are due (so foreseen exactly), in `Watch.gaps`'s
        order."""
        return self._watch.Eval(context).gaps(context.get_time())

    def _crossings(self, context, rows) -> np.ndarray:
        """Where each of `rows`' witness crossed zero, at most now: the instant known in
        advance, or the law's own dating (the root of w_i's tangent), not before the end
        of a dwell."""
        t = context.get_time()
        dated = self._foresight.Eval(context).dated
        table = context.get_discrete_state(self._packets).value()
        dwells = self._dwells(context)
        mu = self._mu.Eval(context)
        out = []
        for row, e in zip(rows.tolist(), self._errors(context, rows).tolist()):
            when = dated[row]
            if when != when:                      # NaN: a crossing of the law's witness
                t_k = table[PACKET_SIZE * row + T_K]
                when = max(self._crossing_row(context, row, t, t_k, e, mu[2 * row],
                                              mu[2 * row + 1]), t_k + dwells[row])
            out.append(min(when, t))
        return np.array(out)

    # The law's witness of one row, from e_i = e now (and mu_i = a + b t): its value, where
    # it crossed zero (the root of its tangent), whether it holds at a later time, and the
    # foresight of its next crossing. The dynamic law has its own.

    def _gap_row(self, context, row, t, t_k, e) -> float:
        return self._law.gap_row(row, t, t_k, e, view=self._view(context, row))

    def _crossing_row(self, context, row, t, t_k, e, a, b) -> float:
        """For a law that reads the packets, not before the newest of them took effect
        (mu_i's date): one that made the condition hold at once dates the broadcast."""
        when = self._law.crossing_row(row, t, t_k, e, a, b, view=self._view(context, row))
        if self._reads_packets:
            when = min(max(when, float(self._since.Eval(context)[row])), t)
        return when

    def _met_at_row(self, context, row, when, t, t_k, e, a, b) -> bool:
        return self._law.gap_row(row, when, t_k, error_at(when, t, e, a, b),
                                 view=self._view(context, row)) <= 0.0

    def _law_foresee(self, context, row, t, t_k, e, a, b, begin):
        return self._law.foresee(row, t, t_k, e, a, b, begin, self._horizon, self._kernels,
                                 view=self._view(context, row))

    # -- foresight ------------------------------------------------------------------------

    def _by_values(self) -> bool:
        """Whether the law is known by its values (`triggers.LawRow`), not a closed form."""
        return isinstance(self._law, ThresholdTrigger) and not self._law.threshold.closed

    def _calc_foresight(self, context, value):
        foresight = value.get_mutable_value()
        changed = self._kernels.changed_rows(
            foresight.key, self._packet_table(context), self._dwells(context),
            context.get_discrete_state(self._silent).value(), self._mu.Eval(context),
            self._since.Eval(context) if self._reads_packets else _NONE)
        if len(changed):
            self._foresee(context, foresight, changed)
        foresight.refine(self._horizon, self._kernels)

    def _foresee(self, context, foresight, rows):
        """Starts the foresight of `rows` afresh from now.

        A row whose condition holds already (a crossing within the last isolation window
        whose event went to another UAV first, or an arrival that made the dynamic law's
        condition true) is due now: sent `offset` later, dated where its witness crossed.
        One whose crossing is older than LATE windows was missed: an error."""
        rows = self._foresee_at_once(context, foresight, rows)
        if not len(rows):
            return
        t = context.get_time()
        table = context.get_discrete_state(self._packets).value()
        silent = context.get_discrete_state(self._silent).value()
        dwells, mu = self._dwells(context), self._mu.Eval(context)
        for row, e in zip(rows.tolist(), self._errors(context, rows).tolist()):
            if silent[row]:
                foresight.set(row, np.inf)
                continue
            if table[PACKET_SIZE * row + COUNT] == 0.0:
                start = self._starts[row]
                foresight.set(row, max(start, t) + self._offset, dated=start)
                continue
            t_k = table[PACKET_SIZE * row + T_K]
            a, b = mu[2 * row], mu[2 * row + 1]
            expiry = t_k + dwells[row]
            if expiry > t:
                if self._met_at_row(context, row, expiry, t, t_k, e, a, b):
                    foresight.set(row, expiry + self._offset, dated=expiry)   # at its end
                    continue
            elif self._gap_row(context, row, t, t_k, e) <= 0.0:               # holds now
                dated = max(self._crossing_row(context, row, t, t_k, e, a, b), expiry)
                if dated < t - LATE * self._isolation:
                    raise MissedBroadcast(
                        f"UAV {self._group.uavs[row]}: its trigger crossed at t = "
                        f"{dated:.9f} s and was found still unsent at t = {t:.9f} s")
                foresight.set(row, t + self._offset, dated=dated)
                continue
            time, instant, exact, state = self._law_foresee(context, row, t, t_k, e, a, b,
                                                            max(t, expiry))
            foresight.set(row, time if instant != instant else time + self._offset,
                          instant, exact, state)

    def _foresee_at_once(self, context, foresight, rows) -> np.ndarray:
        """The first step of the march of the rows of a closed-form law that have sent, can
        send, have no dwell in force and whose condition does not hold yet, all in one
        (`kernels.foresee_plain`, as `kernels.march` row by row); returns the other rows."""
        law = self._law
        if not (isinstance(law, ThresholdTrigger) and law.threshold.closed) \
                or self._reads_packets:
            return rows
        table = self._packet_table(context)
        return self._kernels.foresee_plain(
            rows, context.get_time(), table, context.get_discrete_state(self._silent).value(),
            self._dwells(context), self._error_flow.Eval(context),
            *law.threshold.forms(table[rows, T_K], rows), self._horizon, foresight.time,
            foresight.dated, foresight.exact, foresight.form, foresight.flow)

    # -- events ---------------------------------------------------------------------------

    def _watch_prerequisites(self) -> set:
        return {self.discrete_state_ticket(self._packets), self.discrete_state_ticket(self._guard)}

    def _calc_watch(self, context) -> "Watch":
        foresight = self._foresight.Eval(context)
        limit = self._team_next.Eval(context)[0] + ACTIVE_MARGIN
        rows = np.flatnonzero(foresight.exact & (foresight.time <= limit)
                              & (foresight.time < np.inf))
        table = self._packet_table(context)
        return Watch(rows, foresight.time[rows], foresight.dated[rows], table[rows, T_K],
                     self._dwells(context)[rows], self._isolation, foresight.states)

    def _due(self, context) -> np.ndarray:
        return self._watch.Eval(context).rows

    def _witness(self, context) -> float:
        """min of w_i over the UAVs that are due; before any of them can cross (their
        foresights are exact), the time left until then, which spares evaluating them
        all along the steps that lead up to a broadcast."""
        watch = self._watch.Eval(context)
        if not len(watch.rows):
            return 1.0
        t = context.get_time()
        ahead = watch.start - t
        return ahead if ahead > 0.0 else min(watch.gaps(t))

    def _on_trigger(self, context, event, state):
        rows = self._watch.Eval(context).order[np.array(self._gaps(context)) <= 0.0]
        if not len(rows):
            return EventStatus.DidNothing()
        sent = self._send(context, state, rows, self._crossings(context, rows))
        return self._guard_against_chattering(context, state, sent)

    def _guard_against_chattering(self, context, state, rows):
        record = state.get_mutable_abstract_state(self._record).get_value()
        table = state.get_mutable_discrete_state(self._packets).value().reshape(-1, PACKET_SIZE)
        guard = state.get_mutable_discrete_state(self._guard).get_mutable_value()
        for row in rows:
            burst = chattering(record, row, int(table[row, COUNT]), self._burst, self._window)
            if burst is None:
                continue
            t, span = burst
            if self._action == "dwell":
                if math.isnan(guard[self._n + row]):
                    guard[row] = max(guard[row], self._chatter_dwell)
                    guard[self._n + row] = t
                continue
            threshold = self._threshold_at(context, t, record.time(row, int(table[row, COUNT])
                                                                   - 2), row)
            return EventStatus.ReachedTermination(self, chattering_message(
                self._group.uavs[row], self._burst, span, t, self._max_rate, threshold))
        return EventStatus.Succeeded()


    def _active(self, context) -> bool:
        return self._foresight.Eval(context).soonest <= \
            self._team_next.Eval(context)[0] + ACTIVE_MARGIN

    def DoGetWitnessFunctions(self, context):
        return self._watched if self._watching.Eval(context) else []


def chattering(record: BroadcastRecord, row: int, count: int, burst: int, window: float):
    """(t, span) where the last `burst` + 1 of the `count` broadcasts of row `row` span
    less than `window` s up to t (more than max_rate * window within it), else None."""
    if not count > burst:
        return None
    t = record.time(row, count - 1)
    span = t - record.time(row, count - 1 - burst)
    return (t, span) if span < window else None


def chattering_message(uav: int, burst: int, span: float, t: float, max_rate: float,
                       threshold: float) -> str:
    """Why a run stopped on a chattering UAV, and what to do."""
    rate = burst / span if span > 0 else math.inf
    return (f"UAV {uav} is chattering: {burst + 1} broadcasts within {span:.3g} s up to "
            f"t = {t:.6f} s ({rate:.0f} per second, above coordination.chattering.max_rate "
            f"= {max_rate:g}); the threshold there is {float(threshold):.3g}. Set "
            "coordination.chattering.action: dwell to go on under a minimum inter-event "
            "time, or choose a Zeno-free law (coordination.trigger: !RestartingClock).")


class Watch:
    """The UAVs of a group that are due (`rows`), as the witness needs them: the time
    before which none of them can broadcast (`start`), the foreseen times of those watched
    at an instant known in advance (`timed`, as `time - t`), and of the others, which
    cross the law's witness (`crossing`), each (the threshold's form, the end of its
    dwell, and e_i's flow (t0, e0, a, b): e_i = error_at(t, t0, e0, a, b)), the form and
    the flow from `states(rows)`, the foresight's march states. Plain floats: a witness
    is evaluated many times an event, for a few UAVs."""

    def __init__(self, rows, time, dated, t_k, dwell, isolation, states):
        self.rows = rows
        times, ends = time.tolist(), (t_k + dwell).tolist()
        self.start = min(times) - isolation if times else np.inf
        dated = dated.tolist()
        known = [k for k, when in enumerate(dated) if when == when]          # not NaN
        crossing = [k for k, when in enumerate(dated) if when != when]
        self.timed = [times[k] for k in known]
        self.crossing_rows = rows[crossing]
        self.order = np.concatenate([rows[known], self.crossing_rows])   # as `gaps` gives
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
        threshold = threshold_and_rate(form, t)[0] if type(form) is tuple else form(t)
        return max(threshold - abs(error_at(t, t0, e0, a, b)), end - t)

    def gaps(self, t) -> list[float]:
        """w_i at t of every row that is due, timed ones first, then those that cross."""
        out = [time - t for time in self.timed]
        for entry, timer in zip(self.crossing, self.timers):
            out.append(min(self._law_gap(entry, t), timer - t))
        return out


class ThresholdTrigger:
    """Eq. (5) and its kin: broadcast when |e_i| reaches `threshold`, a
    `triggers.GroupThreshold` (a law of triggers.ThresholdLaw bound to the group's rows).
    A law with a closed form is marched on it exactly (`kernels.march`); one known by its
    values (a `triggers.LawRow`) by `march_bounded` or `scan`, and its crossings dated by
    bisection. `view`: what a law that reads the packets sees of the row (else None)."""

    def __init__(self, threshold):
        self.threshold = threshold

    def _form(self, t_k, row, view):
        return self.threshold.form(t_k, row) if view is None else \
            self.threshold.form(t_k, row, view)

    def gap_row(self, row, t, t_k, e, view=None) -> float:
        """threshold - |e_i| of one row at t."""
        form = self._form(t_k, row, view)
        if isinstance(form, LawRow):
            return form(t) - abs(e)
        return threshold_and_rate(form, t)[0] - abs(e)

    def crossing_row(self, row, t, t_k, e, a, b, view=None) -> float:
        """The root of w's tangent at t, within [t_k, t] (de_i/dt = -(a + b t)); for a law
        known by its values, w's own root by bisection."""
        form = self._form(t_k, row, view)
        if isinstance(form, LawRow):
            return min(max(form.crossing(t, t_k, e, a, b), t_k), t)
        thr, rate = threshold_and_rate(form, t)
        w = thr - abs(e)
        slope = rate + math.copysign(1.0, e) * (a + b * t)
        return min(max(t - w / slope, t_k), t) if slope < 0.0 else t

    def foresee(self, row, t, t_k, e, a, b, begin, horizon, kernels, view=None):
        """(time, dated, exact, march state) of one row: one step of the march from
        `begin` (`kernels.march` of the table given)."""
        state = (self._form(t_k, row, view), float(t), float(e), float(a), float(b))
        if isinstance(state[0], LawRow):
            s, crossed = state[0].march(float(begin), *state[1:], horizon, 1)
        else:
            s, crossed = kernels.march(state[0], float(begin), *state[1:], horizon, 1)
        return s, np.nan, crossed, state


class PeriodicTrigger:
    """Broadcast every `period` s from t_start on (the 10 Hz baseline): every broadcast is
    at an instant known in advance, so none crosses a law's witness."""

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


class DynamicTriggeredBroadcaster(TriggeredBroadcaster):
    """A dynamic event-triggered law after Yi, Liu, Dimarogonas and Johansson (2019):
    an internal variable eta_i >= 0 follows
        d eta_i / dt = -beta eta_i + delta (sigma q_i - e_i^2),
    q_i = 1/4 sum_{j in N_i} (gamma-hat_i - gamma-hat_j)^2 from the packets UAV i holds,
    and UAV i broadcasts when theta (e_i^2 - sigma q_i) reaches eta_i (witness
    w_i = eta_i + theta (sigma q_i - e_i^2)). Zeno-free for beta > 0, delta in [0, 1],
    theta > (1 - delta) / beta and eta_i(0) > 0. Extra input `inbox`; output `eta`.

    eta_i is a linear ODE forced by a polynomial between two packets (q_i is quadratic,
    e_i^2 quartic), so it is held at its row's anchor with e_i and q_i's coefficients and
    evaluated in closed form (`flows.eta_at`); it stays at eta0 until UAV i's first packet.

    The law's own crossings are not foreseen, so its witness is watched at every step,
    and a step is no longer than `scan` seconds (a periodic event that does nothing):
    with no continuous state, nothing else would bound it.
    A neighbour's packet can make the condition true at once (q_i jumps down), which no
    witness sees (w_i is already <= 0 when the next step starts); the foresight made
    after that arrival sees it, and UAV i broadcasts one isolation `window` later, its
    packet dated at the arrival, the instant its condition became true.
    """

    def __init__(self, group: Group, *, sigma: float, theta: float, delta: float,
                 beta: float, eta0: float, window: float, scan: float, dwell: float = 0.0,
                 horizon: float = math.inf, silent_from: dict | None = None):
        self._sigma, self._theta, self._delta, self._beta = sigma, theta, delta, beta
        self._eta0 = eta0
        super().__init__(group, None, isolation=window, dwell=dwell, max_rate=math.inf,
                         window=1.0, horizon=horizon, silent_from=silent_from)
        self.DeclareVectorOutputPort(
            "eta", group.n, lambda context, output: output.SetFromVector(self._eta(context)),
            prerequisites_of_calc={self.time_ticket(), self._anchors.ticket})
        self.DeclarePeriodicPublishEvent(scan, 0.0, lambda context: None)

    def _declare_flow_state(self):
        """Per row, anchors (`flows.FlowAnchors`) of e_i, eta_i, whether UAV i has sent
        (eta_i moves from then on) and q_i's coefficients; a row is anchored anew when mu_i
        or its date change (q_i changes with the packets that date mu_i)."""
        n = self._n
        values0 = np.concatenate([np.zeros(n), np.full(n, float(self._eta0)), np.zeros(4 * n)])
        self._anchors = FlowAnchors(self, n, values0, self._mu, self._since, self._moved,
                                    dated_key=True)

    def _flow_tickets(self) -> set:
        return super()._flow_tickets() | {self._anchors.ticket}

    def _sent(self, context, state, rows, when):
        """The anchors of `rows` moved to their broadcasts, with e_i = 0 there."""
        anchors = self._anchors.current(context)          # any change pending, committed
        split = self._anchors.split(anchors)              # views into `anchors`
        moved = self._moved(context, rows, when, split)
        moved[0] = 0.0                                   # e_i(t_k) = 0
        t0, _, _, values = split
        t0[rows] = when
        values[:, rows] = moved
        state.get_mutable_discrete_state(self._anchors.index).SetFromVector(anchors)

    def _takes_inbox(self) -> bool:
        return True                               # q_i is made of the neighbours' packets

    def _eta_of(self, t, t0, a, b, values):
        e0, eta0, sent = values[0], values[1], values[2]
        eta = eta_at(t, t0, eta0, e0, a, b, values[3:6], beta=self._beta, delta=self._delta,
                     sigma=self._sigma)
        return np.where(sent > 0.0, eta, eta0)

    def _gaps_at(self, context, when):
        """gamma-hat_i - gamma-hat_j of every link at `when` (an n-vector: a time per
        receiving row) and its rate, from the packets held now."""
        own = self._packet_table(context)
        inbox = self._inbox.Eval(context).reshape(-1, ENTRY_SIZE)
        mine_sent = (own[:, COUNT] > 0.0)[self._link_row]
        theirs_sent = inbox[:, COUNT] > 0.0
        offset = np.where(mine_sent, (own[:, GAMMA_K] - own[:, T_K])[self._link_row], 0.0) \
            - np.where(theirs_sent, inbox[:, GAMMA_K] - inbox[:, T_K], 0.0)
        slope = mine_sent.astype(float) - theirs_sent.astype(float)
        return offset + slope * when[self._link_row], slope

    def _moved(self, context, rows, since, old):
        """e_i and eta_i at `since` under the old flow; whether UAV i has sent and q_i's
        coefficients there from the packets it holds now."""
        t0, a, b, values = old
        values, t0, a, b = values[:, rows], t0[rows], a[rows], b[rows]
        when = np.zeros(self._n)
        when[rows] = since
        q = q_coefficients(*self._gaps_at(context, when), self._link_row, self._n)[:, rows]
        sent = self._packet_table(context)[rows, COUNT] > 0.0
        return np.vstack([error_at(since, t0, values[0], a, b),
                          self._eta_of(since, t0, a, b, values), sent.astype(float), q])

    def _flow_now(self, context, rows):
        """e_i, eta_i and q_i now of `rows`, and d(sigma q_i)/dt."""
        t = context.get_time()
        t0, a, b, values = self._anchors.get(context)
        t0, a, b, values = t0[rows], a[rows], b[rows], values[:, rows]
        u = t - t0
        q = values[3] + values[4] * u + values[5] * u * u
        q_rate = values[4] + 2.0 * values[5] * u
        return (error_at(t, t0, values[0], a, b), self._eta_of(t, t0, a, b, values), q,
                self._sigma * q_rate)

    def _eta(self, context) -> np.ndarray:
        return self._flow_now(context, slice(None))[1]

    def _law_gap(self, context, rows) -> np.ndarray:
        e, eta, q, _ = self._flow_now(context, rows)
        return eta + self._theta * (self._sigma * q - e * e)

    def _gap_row(self, context, row, t, t_k, e) -> float:
        return float(self._law_gap(context, np.array([row]))[0])

    def _crossing_row(self, context, row, t, t_k, e, a, b) -> float:
        """The root of the witness's tangent, not before the newest packet took effect
        (mu_i's date: UAV i's own t_k or an arrival): one that made the condition hold at
        once dates the broadcast."""
        e, eta, q, sigma_q_rate = (float(v[0]) for v in self._flow_now(context, np.array([row])))
        w = eta + self._theta * (self._sigma * q - e * e)
        slope = -self._beta * eta + self._delta * (self._sigma * q - e * e) \
            + self._theta * (sigma_q_rate + 2.0 * e * (a + b * t))
        root = t - w / slope if slope < 0.0 else t
        return min(max(root, t_k, float(self._since.Eval(context)[row])), t)

    def _law_foresee(self, context, row, t, t_k, e, a, b, begin):
        return np.inf, np.nan, True, None         # its own crossings are watched, not foreseen

    def _met_at_row(self, context, row, when, t, t_k, e, a, b) -> bool:
        return False                              # eta_i's future is not foreseen

    def _active(self, context) -> bool:
        return bool(np.any(self._live(context))) or super()._active(context)

    def _live(self, context) -> np.ndarray:
        return (self._packet_table(context)[:, COUNT] > 0.0) & ~self._silenced(context)

    def _watch_prerequisites(self) -> set:
        return super()._watch_prerequisites() | {self.discrete_state_ticket(self._silent)}

    def _calc_watch(self, context) -> "Watch":
        """Every UAV that has sent and can send is watched, from now."""
        foresight = self._foresight.Eval(context)
        due = np.flatnonzero(foresight.exact & (foresight.time <= self._team_next.Eval(
            context)[0] + ACTIVE_MARGIN))
        rows = np.union1d(np.flatnonzero(self._live(context)), due).astype(int)
        watch = Watch(rows, foresight.time[rows], foresight.dated[rows],
                      self._packet_table(context)[rows, T_K], self._dwells(context)[rows],
                      self._isolation, lambda rows: [(None, 0.0, 0.0, 0.0, 0.0)] * len(rows))
        watch.start = -np.inf
        return watch

    def _gaps(self, context) -> list[float]:
        """Timed rows as `Watch.gaps`; the others by the law's witness (a dwell included)."""
        watch = self._watch.Eval(context)
        t = context.get_time()
        rows = watch.crossing_rows
        t_k = self._packet_table(context)[rows, T_K]
        crossing = np.maximum(self._law_gap(context, rows), t_k + self._dwells(context)[rows] - t)
        return [time - t for time in watch.timed] + crossing.tolist()

    def _witness(self, context) -> float:
        gaps = self._gaps(context)
        return min(gaps) if gaps else 1.0


class ControlTickBroadcaster(SampleAndHold):
    """Eq. (5) checked on the control program's tick, as the experiment ran it: every
    `tick` seconds UAV i broadcasts if it has started and sent nothing yet, or if |e_i|
    has reached threshold(t, t_k)."""

    def __init__(self, group: Group, threshold, tick: float, silent_from: dict | None = None):
        super().__init__(group, silent_from=silent_from)
        self._starts, self._threshold = np.asarray(group.start_times, dtype=float), threshold
        self.DeclarePeriodicUnrestrictedUpdateEvent(tick, 0.0, self._check)

    def _check(self, context, state):
        t = context.get_time()
        table = self._packet_table(context)
        rows = np.arange(self._n)
        waiting = table[:, COUNT] == 0.0
        try:
            threshold = self._threshold(t, table[:, T_K], rows)
        except Exception as error:     # noqa: BLE001 - any failure of the law is named
            raise LawError(f"the trigger law {getattr(self._threshold, 'name', '')} raised "
                           f"{type(error).__name__} at t = {t:.9f} s: {error}") from error
        bad = np.flatnonzero(np.isnan(threshold) & ~waiting)
        if len(bad):
            raise LawError(f"the trigger law {getattr(self._threshold, 'name', '')} gave NaN "
                           f"for UAV {self._group.uavs[bad[0]]} at t = {t:.9f} s")
        due = np.where(waiting, t >= self._starts - 1e-9, np.abs(self._errors(context))
                       >= threshold)
        self._send(context, state, rows[due], t)


class ContinuousBroadcaster(LeafSystem):
    """Continuous communication, eq. (3): the packet (gamma_i(t), t, 1) is fresh at every
    instant, so gamma-hat_i = gamma_i and eq. (4) becomes eq. (3)."""

    def __init__(self, group: Group):
        super().__init__()
        self._n = group.n
        self._gamma = self.DeclareVectorInputPort("gamma", group.n)
        self._packets = self.DeclareVectorOutputPort(
            "packets", PACKET_SIZE * group.n, self._calc_packets,
            prerequisites_of_calc={self.time_ticket(), self._gamma.ticket()})

    def get_gamma_input_port(self):
        return self._gamma

    def get_packets_output_port(self):
        return self._packets

    def broadcasts(self, context) -> list[None]:
        """None per UAV: continuous communication has no broadcast instants."""
        return [None] * self._n

    def dwell_imposed(self, context) -> list[None]:
        return [None] * self._n

    def _calc_packets(self, context, output):
        gamma = self._gamma.Eval(context)
        t = context.get_time()
        output.SetFromVector(np.column_stack([gamma, np.full_like(gamma, t),
                                              np.ones_like(gamma)]).reshape(-1))
