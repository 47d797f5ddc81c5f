"""The dynamic event-triggered law of Yi, Liu, Dimarogonas and Johansson (2019) as a
broadcaster: its internal variable eta_i is a flow of its own rows."""
from __future__ import annotations

import math

import numpy as np

from .broadcaster import TriggeredBroadcaster
from .flows import FlowAnchors, error_at, eta_at, q_coefficients
from .foresight import ACTIVE_MARGIN, Watch
from .group import Group
from .packet import COUNT, ENTRY_SIZE, GAMMA_K, T_K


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
