"""Broadcasters: what UAV i tells its neighbours, and when (eq. 5).

Each holds the packet (gamma_i(t_k), t_k, k) of `packet.py` in discrete state.
"""
from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import (EventStatus, LeafSystem, UnrestrictedUpdateEvent,
                                       WitnessFunctionDirection)

from .clock import declare_start_event
from .consensus import mu_integral
from .packet import COUNT, GAMMA_K, PACKET_SIZE, T_K, estimate


def _foresight_grid(horizon: float, max_step: float) -> np.ndarray:
    """Offsets ahead of now: every 10 ms up to 2 s, then growing by 1 % but by at most
    `max_step`, up to `horizon` (at least 2 s)."""
    far, s = [], 2.0
    while s < horizon:
        s = min(horizon, s + min(0.01 * s, max_step))
        far.append(s)
    return np.concatenate([np.linspace(0.0, 2.0, 201), far])


def _just_past_root(f, lo: float, hi: float, slope=None) -> float:
    """A time just past f's crossing in [lo, hi] (f(lo) > 0 >= f(hi)), 1e-13 relative past
    it, so that the integrated witness is surely <= 0 there (it differs from this model of
    it by round-off). Newton's method kept inside the bracket where f is smooth (`slope`
    given), else regula falsi with the Illinois rule (f need not be smooth: a dwell makes
    it a maximum); bisection where either stalls."""
    scale = max(1.0, abs(hi))
    tol = 1e-14 * scale
    if slope is not None:
        x = hi
        for _ in range(30):
            f_x = f(x)
            if f_x > 0.0:
                lo = x
            else:
                hi = x
            d = slope(x)
            step = x - f_x / d if d != 0.0 else 0.5 * (lo + hi)
            if not lo <= step <= hi:
                step = 0.5 * (lo + hi)
            if abs(step - x) <= tol or hi - lo <= tol:
                if step + tol < hi and f(step + tol) <= 0.0:
                    hi = step + tol
                return hi + 1e-13 * scale
            x = step
    f_lo, f_hi = f(lo), f(hi)
    side = 0
    for _ in range(100):
        if hi - lo <= tol:
            break
        mid = hi - f_hi * (hi - lo) / (f_hi - f_lo) if f_lo != f_hi else 0.5 * (lo + hi)
        if not lo < mid < hi:
            mid = 0.5 * (lo + hi)
        f_mid = f(mid)
        if f_mid > 0.0:
            lo, f_lo = mid, f_mid
            if side == -1:
                f_hi *= 0.5
            side = -1
        else:
            hi, f_hi = mid, f_mid
            if side == 1:
                f_lo *= 0.5
            side = 1
    return hi + 1e-13 * scale


class SampleAndHold(LeafSystem):
    """Holds the last packet of UAV i and the error e_i = gamma-hat_i - gamma_i.

    e_i is formed from the clock's drift D_i = integral of mu_i (see `mission_clock`):
    between broadcasts gamma-hat_i and gamma_i - D_i both grow at rate 1, so
    e_i(t) = D_i(t_k) - D_i(t) (eq. 13: e_i(t_k) = 0, de_i/dt = -mu_i). D_i stays
    small, so e_i keeps full relative precision however large gamma grows, and the
    broadcaster needs no continuous state of its own. Subclasses decide when to
    broadcast.

    Inputs `gamma`, `drift`, `mu_affine`; outputs `packet` and `error`. Every broadcast
    is also recorded, as a row (t_k, gamma_i(t_k)), in abstract state (`broadcasts`).
    """

    def __init__(self, uav: int, silent_from: float = math.inf):
        super().__init__()
        self._uav = uav
        self._gamma = self.DeclareVectorInputPort("gamma", 1)
        self._drift = self.DeclareVectorInputPort("drift", 1)
        self._mu = self.DeclareVectorInputPort("mu_affine", 2)
        self._packet = self.DeclareDiscreteState(PACKET_SIZE)
        self._drift_k = self.DeclareDiscreteState(1)       # D_i(t_k), not broadcast
        self._record = self.DeclareAbstractState(AbstractValue.Make(np.zeros((0, 2))))
        self.DeclareStateOutputPort("packet", self._packet)
        self.DeclareVectorOutputPort(
            "error", 1, lambda context, output: output.SetAtIndex(0, self._error(context)),
            prerequisites_of_calc={self._drift.ticket(), self.xd_ticket()})
        # 1 once the radio has failed (an injected fault): nothing is sent from then on.
        self._silent = self.DeclareDiscreteState(1)
        self.DeclareStateOutputPort("silent", self._silent)
        if math.isfinite(silent_from):
            self.DeclarePeriodicUnrestrictedUpdateEvent(
                math.inf, silent_from, lambda context, state: state.get_mutable_discrete_state(
                    self._silent).SetAtIndex(0, 1.0))

    def broadcasts(self, context) -> np.ndarray:
        """The (k, 2) rows (t_k, gamma_i(t_k)) of every broadcast so far, from this system's
        `context`."""
        return context.get_abstract_state(self._record).get_value()

    def _is_silent(self, context) -> bool:
        return context.get_discrete_state(self._silent).GetAtIndex(0) > 0.0

    def _count(self, context) -> float:
        return context.get_discrete_state(self._packet).GetAtIndex(COUNT)

    def _error(self, context) -> float:
        """e_i = D_i(t_k) - D_i(t); 0 before the first packet."""
        if not self._count(context):
            return 0.0
        return context.get_discrete_state(self._drift_k).GetAtIndex(0) \
            - self._drift.Eval(context)[0]

    def _broadcast(self, context, state, t_k=None):
        """Sends the packet (gamma_i(t_k), t_k, k + 1), unless the radio has failed.

        t_k defaults to now. An earlier t_k (the instant the trigger condition
        was met, inside the Simulator's isolation window) dates the packet
        there, with gamma_i(t_k) and D_i(t_k) found back from now (mu_i is
        affine over the window), so e_i now is -integral of mu_i from t_k.
        """
        if self._is_silent(context):
            return
        t = context.get_time()
        t_k = t if t_k is None else t_k
        back = mu_integral(self._mu.Eval(context), t_k, t)
        gamma_k = self._gamma.Eval(context)[0] - (t - t_k) - back
        state.get_mutable_discrete_state(self._packet).SetFromVector(
            [gamma_k, t_k, self._count(context) + 1.0])
        state.get_mutable_discrete_state(self._drift_k).SetAtIndex(
            0, self._drift.Eval(context)[0] - back)
        state.get_mutable_abstract_state(self._record).set_value(
            np.vstack([self.broadcasts(context), [t_k, gamma_k]]))


class SelfTriggeredBroadcaster(SampleAndHold):
    """Broadcasts at t_start (a timed event), then whenever |e_i| reaches the
    threshold, eq. (5).

    The trigger is a witness w = threshold(t, t_k) - |e_i|, taken as
    max(w, t_k + dwell - t) when a dwell is in force, so that no two
    broadcasts are closer than the dwell. The Simulator isolates the crossing
    to within its window (0.01 * accuracy seconds) and fires late; the packet
    is dated at the root of w's tangent there, which is second-order accurate.

    Self-triggered means UAV i can foresee its next broadcast from its own
    state: between packets mu_i is affine in t, so e_i is quadratic. The
    output `next_trigger` is the first time at which w crosses zero if mu_i
    stays as it is (inf if none before `horizon`), or t_start before the first
    broadcast; a run loop can use it to end a Simulator step right at the
    crossing. The witness still decides. The foresight lies 1e-13 relative past
    the crossing: the Simulator fires the event there, and since until then
    eq. (4) runs on the previous packet, firing late by d costs an error of
    about k l_ii threshold d in gamma_i (the packet itself is back-dated).

    The foresight samples w every 10 ms over the next 2 s and then at least
    every `max_step` s (never more coarsely than the Simulator's own steps) up
    to the horizon, and refines the first bracket.

    Active witness: with `scheduled`, given the team's earliest foreseen
    broadcast (input `team_next_broadcast`, from `TriggerSchedule`), the witness
    is active only while UAV i's own foresight is within ACTIVE_MARGIN of it.
    Between two events every mu_j is fixed, so every foresight is exact until
    the next event, and the next event is the earliest foreseen one; after it
    Drake asks every system for its active witnesses again. So each witness is
    watched around its own turn, not at both ends of every step of the team.

    Chattering guard: if UAV i sends more than max_rate * window packets
    within `window` seconds, the run stops with a message naming the UAV, the
    time and the rate (action "stop"), or from then on a dwell of
    `chatter_dwell` is imposed and its start recorded (action "dwell").
    """

    ACTIVE_MARGIN = 1e-3     # s, far above any isolation window

    def __init__(self, uav: int, t_start: float, threshold, *, dwell: float = 0.0,
                 max_rate: float = 100.0, window: float = 0.5, action: str = "stop",
                 chatter_dwell: float = 0.01, horizon: float = math.inf,
                 max_step: float = 0.1, scheduled: bool = False,
                 silent_from: float = math.inf):
        super().__init__(uav, silent_from)
        self._t_start = float(t_start)
        ahead = _foresight_grid(min(horizon, 1e4), max_step)
        self._ahead_parts = (ahead[:201], ahead[200:])
        self._team_next = self.DeclareVectorInputPort("team_next_broadcast", 1) \
            if scheduled else None
        self._threshold = threshold
        self._burst = max(1, math.ceil(max_rate * window))
        self._max_rate, self._window = max_rate, window
        self._action, self._chatter_dwell = action, chatter_dwell
        self._may_dwell = dwell > 0.0 or action == "dwell"
        # [dwell in force (s), time a chattering dwell was imposed (NaN: never)]
        self._guard = self.DeclareDiscreteState(np.array([dwell, np.nan]))
        # The times of the last burst + 1 broadcasts, broadcast k at (k - 1) mod size.
        self._recent = self.DeclareDiscreteState(np.full(self._burst + 1, -np.inf))
        self.DeclareStateOutputPort("guard", self._guard)
        # The crossing time is constant along the flow while the packet, the dwell, the radio
        # and mu_i stay as they are, so Drake may cache it on those alone.
        self._next = self.DeclareVectorOutputPort(
            "next_trigger", 1, self._calc_next_trigger,
            prerequisites_of_calc={self.discrete_state_ticket(self._packet),
                                   self.discrete_state_ticket(self._guard),
                                   self.discrete_state_ticket(self._silent),
                                   self._mu.ticket()})
        declare_start_event(self, self._t_start, self._broadcast)
        self._trigger = self.MakeWitnessFunction(
            "eq. (5) trigger", WitnessFunctionDirection.kPositiveThenNonPositive,
            self._witness, UnrestrictedUpdateEvent(self._on_trigger))

    def _dwell(self, context) -> float:
        return context.get_discrete_state(self._guard).GetAtIndex(0)

    def _gap(self, s, t_k, e, dwell):
        """The witness at time(s) s for error(s) e: threshold - |e|, or t_k + dwell - s where
        a dwell is in force and that is larger. Floats or numpy arrays."""
        w = self._threshold(s, t_k) - abs(e)
        return np.maximum(w, t_k + dwell - s) if dwell > 0.0 else w

    def _slope(self, s, t_k, e, a, b):
        """dw/ds of threshold - |e| at time s, for e_i = e there and mu_i = a + b t."""
        return self._threshold.rate(s, t_k) + math.copysign(1.0, e) * (a + b * s)

    def _witness(self, context):
        return self._gap(context.get_time(),
                         context.get_discrete_state(self._packet).GetAtIndex(T_K),
                         self._error(context), self._dwell(context))

    def _crossing_time(self, context) -> float:
        """Where w crossed zero: the root of its tangent at the current time."""
        t = context.get_time()
        t_k = context.get_discrete_state(self._packet).GetAtIndex(T_K)
        e = self._error(context)
        w = self._gap(t, t_k, e, 0.0)
        dwell = self._dwell(context)
        if dwell > 0.0 and t_k + dwell - t >= w:
            return t_k + dwell
        slope = self._slope(t, t_k, e, *self._mu.Eval(context))
        return min(t, max(t_k, t - w / slope)) if slope < 0.0 else t

    def _calc_next_trigger(self, context, output):
        t = context.get_time()
        if self._is_silent(context):          # never
            output.SetAtIndex(0, np.inf)
            return
        if not self._count(context):          # the timed first broadcast
            output.SetAtIndex(0, self._t_start)
            return
        t_k = context.get_discrete_state(self._packet).GetAtIndex(T_K)
        e_now = self._error(context)
        a, b = self._mu.Eval(context)
        dwell = self._dwell(context)

        def error(s):  # the quadratic e_i(s) = e_i(t) - integral of mu_i from t
            return e_now - (s - t) * (a + 0.5 * b * (s + t))

        def witness(s):
            return self._gap(s, t_k, error(s), dwell)

        def slope(s):  # away from a dwell
            return self._slope(s, t_k, error(s), a, b)

        if witness(t) <= 0.0:
            # w is continuous and every crossing fires a broadcast, so this means one was
            # missed: say so rather than crawl on towards it.
            raise RuntimeError(
                f"UAV {self._uav}: the eq. (5) trigger is past at t = {t:.9f} s without a "
                f"broadcast (|e_i| = {abs(e_now):.3g}, threshold "
                f"{self._threshold(t, t_k):.3g}); lower simulator.max_step_size")

        for part in self._ahead_parts:   # the next 2 s first: most crossings are there
            s = t + part
            crossed = np.flatnonzero(witness(s[1:]) <= 0.0)
            if len(crossed):
                output.SetAtIndex(0, _just_past_root(
                    witness, float(s[crossed[0]]), float(s[crossed[0] + 1]),
                    None if self._may_dwell else slope))
                return
        output.SetAtIndex(0, np.inf)

    def _on_trigger(self, context, event, state):
        if self._is_silent(context):
            return EventStatus.DidNothing()
        t = self._crossing_time(context)
        previous = context.get_discrete_state(self._packet).GetAtIndex(T_K)
        self._broadcast(context, state, t_k=t)
        count = int(self._count(context)) + 1
        recent = state.get_mutable_discrete_state(self._recent)
        size = self._burst + 1
        recent.SetAtIndex((count - 1) % size, t)
        span = t - recent.GetAtIndex(count % size)   # back to the broadcast `burst` before
        if span >= self._window:
            return EventStatus.Succeeded()
        guard = state.get_mutable_discrete_state(self._guard)
        if self._action == "dwell":
            if math.isnan(guard.GetAtIndex(1)):
                guard.SetAtIndex(0, max(guard.GetAtIndex(0), self._chatter_dwell))
                guard.SetAtIndex(1, t)
            return EventStatus.Succeeded()
        rate = self._burst / span if span > 0 else math.inf
        return EventStatus.ReachedTermination(
            self,
            f"UAV {self._uav} is chattering: {self._burst + 1} broadcasts within {span:.3g} s "
            f"up to t = {t:.6f} s ({rate:.0f} per second, above "
            f"coordination.chattering.max_rate = {self._max_rate:g}); the threshold there "
            f"is {self._threshold(t, previous):.3g}. Set coordination.chattering.action: "
            "dwell to go on under a minimum inter-event time, or choose a Zeno-free law "
            "(restarting_clock).")

    def DoGetWitnessFunctions(self, context):
        # Asked of every UAV after every event: the cheap test first.
        if self._team_next is not None and self._next.Eval(context)[0] > \
                self._team_next.Eval(context)[0] + self.ACTIVE_MARGIN:
            return []
        if not self._count(context) or self._is_silent(context):
            return []
        return [self._trigger]


class DynamicTriggeredBroadcaster(SampleAndHold):
    """A dynamic event-triggered law after Yi, Liu, Dimarogonas and Johansson (2019):
    an internal variable eta_i >= 0, in continuous state, follows
        d eta_i / dt = -beta eta_i + delta (sigma q_i - e_i^2),
    q_i = 1/4 sum_{j in N_i} (gamma-hat_i - gamma-hat_j)^2 from the packets UAV i holds,
    and UAV i broadcasts when theta (e_i^2 - sigma q_i) reaches eta_i (witness
    w = eta_i + theta (sigma q_i - e_i^2)). Zeno-free for beta > 0, delta in [0, 1],
    theta > (1 - delta) / beta and eta_i(0) > 0. Extra input `inbox`; output `eta`.

    A neighbour's packet can make the condition true at once (q_i jumps down), which no
    witness sees (w is already <= 0 when the step starts); a per-step check sends then, and
    `next_trigger` (now, in that case; inf otherwise) lets the run loop start that step
    at once.
    """

    def __init__(self, uav: int, t_start: float, degree: int, *, sigma: float, theta: float,
                 delta: float, beta: float, eta0: float, dwell: float = 0.0,
                 silent_from: float = math.inf):
        super().__init__(uav, silent_from)
        self.DeclareContinuousState(1)
        self._sigma, self._theta, self._delta, self._beta = sigma, theta, delta, beta
        self._degree, self._dwell = degree, dwell
        self._inbox = self.DeclareVectorInputPort("inbox", PACKET_SIZE * degree)
        self.DeclareVectorOutputPort(
            "eta", 1, lambda context, output: output.SetAtIndex(
                0, context.get_continuous_state_vector().GetAtIndex(0)),
            prerequisites_of_calc={self.xc_ticket()})
        self.DeclareInitializationUnrestrictedUpdateEvent(
            lambda context, state: state.get_mutable_continuous_state()
            .get_mutable_vector().SetAtIndex(0, eta0))
        declare_start_event(self, float(t_start), self._broadcast)
        self._trigger = self.MakeWitnessFunction(
            "dynamic trigger", WitnessFunctionDirection.kPositiveThenNonPositive,
            self._witness, UnrestrictedUpdateEvent(
                lambda context, event, state: self._broadcast(context, state)))
        self.DeclarePerStepUnrestrictedUpdateEvent(self._catch_jump)
        self.DeclareVectorOutputPort(
            "next_trigger", 1, lambda context, output: output.SetAtIndex(
                0, context.get_time() if self._violated(context) else np.inf))

    def _violated(self, context) -> bool:
        return bool(self._count(context)) and not self._is_silent(context) \
            and self._witness(context) <= 0.0

    def _catch_jump(self, context, state):
        if self._violated(context):
            self._broadcast(context, state)

    def _q(self, context) -> float:
        """1/4 sum_j (gamma-hat_i - gamma-hat_j)^2 over the neighbours' packets held."""
        t = context.get_time()
        own = context.get_discrete_state(self._packet).value()
        inbox = self._inbox.Eval(context)
        mine = estimate(own[GAMMA_K], own[T_K], own[COUNT], t)
        total = 0.0
        for j in range(0, PACKET_SIZE * self._degree, PACKET_SIZE):
            total += (mine - estimate(inbox[j + GAMMA_K], inbox[j + T_K], inbox[j + COUNT], t)) ** 2
        return 0.25 * total

    def _witness(self, context):
        e, eta = self._error(context), context.get_continuous_state_vector().GetAtIndex(0)
        w = eta + self._theta * (self._sigma * self._q(context) - e * e)
        if self._dwell > 0.0:
            t_k = context.get_discrete_state(self._packet).GetAtIndex(T_K)
            return max(w, t_k + self._dwell - context.get_time())
        return w

    def DoCalcTimeDerivatives(self, context, derivatives):
        rate = 0.0
        if self._count(context):
            e, eta = self._error(context), context.get_continuous_state_vector().GetAtIndex(0)
            rate = -self._beta * eta + self._delta * (self._sigma * self._q(context) - e * e)
        derivatives.get_mutable_vector().SetAtIndex(0, rate)

    def DoGetWitnessFunctions(self, context):
        return [self._trigger] if self._count(context) and not self._is_silent(context) else []


class PeriodicBroadcaster(SampleAndHold):
    """Broadcasts every `period` seconds from t_start on (the 10 Hz baseline)."""

    def __init__(self, uav: int, t_start: float, period: float, silent_from: float = math.inf):
        super().__init__(uav, silent_from)
        self.DeclarePeriodicUnrestrictedUpdateEvent(
            period, float(t_start), lambda context, state: self._broadcast(context, state))


class ContinuousBroadcaster(LeafSystem):
    """Continuous communication, eq. (3): the packet (gamma_i(t), t, 1) is
    fresh at every instant, so gamma-hat_i = gamma_i and eq. (4) becomes eq. (3)."""

    def __init__(self, uav: int):
        super().__init__()
        self._gamma = self.DeclareVectorInputPort("gamma", 1)
        self.DeclareVectorOutputPort(
            "packet", PACKET_SIZE, self._calc_packet,
            prerequisites_of_calc={self.time_ticket(), self._gamma.ticket()})

    def _calc_packet(self, context, output):
        output.SetFromVector([self._gamma.Eval(context)[0], context.get_time(), 1.0])


class ControlTickBroadcaster(SampleAndHold):
    """Eq. (5) checked on the control program's tick, as the experiment ran it: every
    `tick` seconds UAV i broadcasts if it has started and sent nothing yet, or if |e_i|
    has reached threshold(t, t_k)."""

    def __init__(self, uav: int, t_start: float, threshold, tick: float,
                 silent_from: float = math.inf):
        super().__init__(uav, silent_from)
        self._t_start, self._threshold = float(t_start), threshold
        self.DeclarePeriodicUnrestrictedUpdateEvent(tick, 0.0, self._check)

    def _check(self, context, state):
        t = context.get_time()
        if not self._count(context):
            if t >= self._t_start - 1e-9:
                self._broadcast(context, state)
            return
        t_k = context.get_discrete_state(self._packet).GetAtIndex(T_K)
        if abs(self._error(context)) >= self._threshold(t, t_k):
            self._broadcast(context, state)
