"""Broadcasters: what each UAV of a group tells its neighbours, and when (eq. 5).

Each holds the packets (gamma_i(t_k), t_k, k) of `packet.py` of its group in discrete
state, and the errors e_i = gamma-hat_i - gamma_i as closed-form flows from their values
at their last event (`flows.py`): no continuous state. What decides a broadcast is a
`witnesses.Trigger`; the foresight of the next ones is `foresight.py`'s, their record
`record.py`'s.
"""
from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import (EventStatus, LeafSystem,
                                       UnrestrictedUpdateEvent, ValueProducer,
                                       WitnessFunctionDirection)

from .flows import FlowAnchors, anchor_rows, error_at, gamma_since, mu_area_at
from .foresight import ACTIVE_MARGIN, LATE, OFFSET, ForesightTable, Watch
from .group import Group
from .packet import COUNT, ENTRY_SIZE, PACKET_SIZE, T_K, estimate_area
from .record import BroadcastRecord, MissedBroadcast, chattering, chattering_message
from .triggers import LawError, RowView

_NONE = np.zeros(0)       # an empty row of floats, where a kernel's input does not apply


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
        """What a subclass holds per row besides the packet (a law's rows), moved to the
        broadcasts of `rows` at `when`."""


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

    A law with a state of its own (the dynamic law's eta_i, `dynamic.DynamicTrigger`)
    keeps it as rows (`Trigger.rows0`), held here in discrete state at each row's anchor
    (`flows.FlowAnchors`), moved by the law where mu_i changes and at a broadcast, and
    given as the law's outputs (`eta`). A law that is not foreseen (`Trigger.foreseen`)
    has every row that has sent watched at every step, and a step is no longer than
    `scan` seconds (a periodic event that does nothing): with no continuous state,
    nothing else would bound it.

    Chattering guard: if UAV i sends more than max_rate * window packets within
    `window` seconds, the run stops with a message naming the UAV, the time and the rate
    (action "stop"), or from then on a dwell of `chatter_dwell` is imposed on that UAV and
    its start recorded (action "dwell"; output `dwell_imposed_at`, NaN while none).
    """

    def __init__(self, group: Group, law, *, isolation: float, dwell: float = 0.0,
                 max_rate: float = 100.0, window: float = 0.5, action: str = "stop",
                 chatter_dwell: float = 0.01, horizon: float = math.inf,
                 scan: float = math.inf, silent_from: dict | None = None):
        super().__init__(group, silent_from=silent_from)
        n = group.n
        self._law = law
        if not (law.foreseen or math.isfinite(scan)):
            raise ValueError("a law that is not foreseen is watched at every step: it needs "
                             "a finite scan")
        # a law that reads the packets UAV i holds itself (`triggers.RowView`), not as rows
        self._reads_packets = law.reads_inbox and law.rows0 is None
        # the law's own rows, anchored at each row's last event
        self._anchors = None if law.rows0 is None else FlowAnchors(
            self, n, law.rows0, self._mu, self._since,
            lambda context, rows, since, old: law.moved(rows, since, old, self._held(context)),
            dated_key=law.reads_inbox)
        law_flow = set() if self._anchors is None else {self._anchors.ticket}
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
                n, 7 if self._reads_packets else 6, law.by_values)),
                                       calc=self._calc_foresight),
            {self.discrete_state_ticket(self._packets), self.discrete_state_ticket(self._guard),
             self.discrete_state_ticket(self._silent)} | self._flow_tickets() | law_flow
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
            | law_flow | {self.discrete_state_ticket(group) for group in (
                self._packets, self._guard, self._silent)})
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
        for name, value in law.outputs.items():
            self.DeclareVectorOutputPort(
                name, n, lambda context, output, value=value: output.SetFromVector(
                    value(context.get_time(), self._anchors.get(context))),
                prerequisites_of_calc={self.time_ticket(), self._anchors.ticket})
        if not law.foreseen:
            self.DeclarePeriodicPublishEvent(scan, 0.0, lambda context: None)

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

    def _declare_law_inputs(self) -> set:
        """Declares the inputs the law needs besides the UAV's own state, and returns what
        its foresight depends on beyond the packet, the dwell, the radio and mu_i: the
        inbox, for a law that reads the packets."""
        self._inbox = None
        if not self._law.reads_inbox:
            return set()
        self._inbox = self.DeclareVectorInputPort("inbox", ENTRY_SIZE * len(self._link_row))
        return {self._inbox.ticket()}

    def _view(self, context, row):
        """What the law reads of row `row` beyond its packet: the anchors of its own rows,
        for a law that keeps some; else, for a law that reads the packets, its own packet
        and its inbox (a `RowView`); None for the others."""
        if self._anchors is not None:
            return anchor_rows(self._anchors.get(context), np.array([row]))
        if not self._reads_packets:
            return None
        inbox = self._inbox.Eval(context).reshape(-1, ENTRY_SIZE)
        return RowView(int(self._group.uavs[row]), float(self._group.degrees[row]),
                       self._packet_table(context)[row].copy(),
                       inbox[self._link_row == row].copy())

    def _held(self, context) -> tuple[np.ndarray, np.ndarray]:
        """The packets UAV i holds: the group's own (n, PACKET_SIZE) and its inbox."""
        return (self._packet_table(context),
                self._inbox.Eval(context).reshape(-1, ENTRY_SIZE))

    def _sent(self, context, state, rows, when):
        """The law's rows of `rows` anchored at their broadcasts (`Trigger.sent`)."""
        if self._anchors is None:
            return
        anchors = self._anchors.current(context)          # any change pending, committed
        split = self._anchors.split(anchors)              # views into `anchors`
        values = self._law.sent(rows, when, split, self._held(context))
        split[0][rows] = when
        split[3][:, rows] = values
        state.get_mutable_discrete_state(self._anchors.index).SetFromVector(anchors)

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
        return float(form(t))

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
    # foresight of its next crossing.

    def _gap_row(self, context, row, t, t_k, e) -> float:
        return self._law.gap_row(row, t, t_k, e, view=self._view(context, row))

    def _crossing_row(self, context, row, t, t_k, e, a, b) -> float:
        """For a law that reads the packets, not before the newest of them took effect
        (mu_i's date): one that made the condition hold at once dates the broadcast."""
        when = self._law.crossing_row(row, t, t_k, e, a, b, view=self._view(context, row))
        if self._law.reads_inbox:
            when = min(max(when, float(self._since.Eval(context)[row])), t)
        return when

    def _met_at_row(self, context, row, when, t, t_k, e, a, b) -> bool:
        """Whether the condition holds at `when`, which a law not foreseen does not tell."""
        return self._law.foreseen and self._law.gap_row(
            row, when, t_k, error_at(when, t, e, a, b), view=self._view(context, row)) <= 0.0

    def _law_foresee(self, context, row, t, t_k, e, a, b, begin):
        return self._law.foresee(row, t, t_k, e, a, b, begin, self._horizon, self._kernels,
                                 view=self._view(context, row))

    # -- foresight ------------------------------------------------------------------------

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
        if not law.closed or self._reads_packets:
            return rows
        table = self._packet_table(context)
        return self._kernels.foresee_plain(
            rows, context.get_time(), table, context.get_discrete_state(self._silent).value(),
            self._dwells(context), self._error_flow.Eval(context),
            *law.threshold.forms(table[rows, T_K], rows), self._horizon, foresight.time,
            foresight.dated, foresight.exact, foresight.form, foresight.flow)

    # -- events ---------------------------------------------------------------------------

    def _calc_watch(self, context) -> "Watch":
        """The rows foreseen exactly within ACTIVE_MARGIN of the team's next broadcast; for
        a law not foreseen, with every row that has sent and can send, watched from now by
        the law's own witness (`Trigger.gaps`)."""
        foresight = self._foresight.Eval(context)
        due = foresight.exact & (foresight.time <= self._team_next.Eval(context)[0]
                                 + ACTIVE_MARGIN)
        if self._law.foreseen:
            rows, own = np.flatnonzero(due & (foresight.time < np.inf)), None
        else:
            rows = np.union1d(np.flatnonzero(self._live(context)),
                              np.flatnonzero(due)).astype(int)
            own = (self._law.gaps, self._anchors.get(context))
        table = self._packet_table(context)
        return Watch(rows, foresight.time[rows], foresight.dated[rows], table[rows, T_K],
                     self._dwells(context)[rows], self._isolation, foresight.states, own)

    def _live(self, context) -> np.ndarray:
        """The rows that have sent and can send."""
        return (self._packet_table(context)[:, COUNT] > 0.0) & ~self._silenced(context)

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
            threshold = None if self._law.threshold is None else self._threshold_at(
                context, t, record.time(row, int(table[row, COUNT]) - 2), row)
            return EventStatus.ReachedTermination(self, chattering_message(
                self._group.uavs[row], self._burst, span, t, self._max_rate, threshold))
        return EventStatus.Succeeded()


    def _active(self, context) -> bool:
        """Near the team's next broadcast; for a law not foreseen, also while a row is live."""
        return (not self._law.foreseen and bool(np.any(self._live(context)))) or \
            self._foresight.Eval(context).soonest <= self._team_next.Eval(context)[0] \
            + ACTIVE_MARGIN

    def DoGetWitnessFunctions(self, context):
        return self._watched if self._watching.Eval(context) else []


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
