"""The dynamic event-triggered law of Yi, Liu, Dimarogonas and Johansson (2019) as a
`witnesses.Trigger` whose internal variable eta_i is rows of its own."""
from __future__ import annotations

import math

import numpy as np

from .flows import anchor_rows, error_at, eta_at, q_coefficients
from .group import Group
from .packet import COUNT, GAMMA_K, T_K


class DynamicTrigger:
    """A dynamic event-triggered law after Yi, Liu, Dimarogonas and Johansson (2019):
    an internal variable eta_i >= 0 follows
        d eta_i / dt = -beta eta_i + delta (sigma q_i - e_i^2),
    q_i = 1/4 sum_{j in N_i} (gamma-hat_i - gamma-hat_j)^2 from the packets UAV i holds,
    and UAV i broadcasts when theta (e_i^2 - sigma q_i) reaches eta_i (witness
    w_i = eta_i + theta (sigma q_i - e_i^2)). Zeno-free for beta > 0, delta in [0, 1],
    theta > (1 - delta) / beta and eta_i(0) > 0. Its output: `eta`.

    eta_i is a linear ODE forced by a polynomial between two packets (q_i is quadratic,
    e_i^2 quartic), so its rows (`rows0`: e_i, eta_i, whether UAV i has sent, q_i's
    coefficients) hold it at the row's anchor (`flows.FlowAnchors`), evaluated in closed
    form (`flows.eta_at`); it stays at eta0 until UAV i's first packet. A view is the
    anchors (t0, a, b, values) of the rows asked, e_i taken from them.

    Not foreseen (`foreseen` False): every row that has sent is watched at every step.
    A neighbour's packet can make the condition true at once (q_i jumps down), which no
    witness sees (w_i is already <= 0 when the next step starts); the foresight made
    after that arrival sees it, and UAV i broadcasts one isolation window later, its
    packet dated at the arrival, the instant its condition became true.
    """

    by_values = closed = foreseen = False
    threshold = None                     # its witness is eta_i's: no threshold of eq. (5)
    reads_inbox = True                   # q_i is made of the neighbours' packets

    def __init__(self, group: Group, *, sigma: float, theta: float, delta: float,
                 beta: float, eta0: float):
        self._sigma, self._theta, self._delta, self._beta = sigma, theta, delta, beta
        n = self._n = group.n
        self._link_row = np.asarray(group.link_row)
        self.rows0 = np.concatenate([np.zeros(n), np.full(n, float(eta0)),
                                     np.zeros(4 * n)]).reshape(-1, n)
        self.outputs = {"eta": lambda t, anchors: self._now(t, anchors)[1]}

    def moved(self, rows, since, old, held) -> np.ndarray:
        """e_i and eta_i at `since` under the old anchors; whether UAV i has sent and q_i's
        coefficients there from the packets it holds."""
        t0, a, b, values = anchor_rows(old, rows)
        when = np.zeros(self._n)
        when[rows] = since
        q = q_coefficients(*self._gaps_at(held, when), self._link_row, self._n)[:, rows]
        sent = held[0][rows, COUNT] > 0.0
        return np.vstack([error_at(since, t0, values[0], a, b),
                          self._eta_of(since, t0, a, b, values), sent.astype(float), q])

    def sent(self, rows, when, old, held) -> np.ndarray:
        """`moved` to the broadcasts, with e_i = 0 there."""
        values = self.moved(rows, when, old, held)
        values[0] = 0.0
        return values

    def _gaps_at(self, held, when):
        """gamma-hat_i - gamma-hat_j of every link at `when` (an n-vector: a time per
        receiving row) and its rate, from the packets held: own (n, 3) and inbox."""
        own, inbox = held
        mine_sent = (own[:, COUNT] > 0.0)[self._link_row]
        theirs_sent = inbox[:, COUNT] > 0.0
        offset = np.where(mine_sent, (own[:, GAMMA_K] - own[:, T_K])[self._link_row], 0.0) \
            - np.where(theirs_sent, inbox[:, GAMMA_K] - inbox[:, T_K], 0.0)
        slope = mine_sent.astype(float) - theirs_sent.astype(float)
        return offset + slope * when[self._link_row], slope

    def _eta_of(self, t, t0, a, b, values):
        e0, eta0, sent = values[0], values[1], values[2]
        eta = eta_at(t, t0, eta0, e0, a, b, values[3:6], beta=self._beta, delta=self._delta,
                     sigma=self._sigma)
        return np.where(sent > 0.0, eta, eta0)

    def _now(self, t, anchors):
        """e_i, eta_i and q_i at t of the anchored rows, and d(sigma q_i)/dt."""
        t0, a, b, values = anchors
        u = t - t0
        q = values[3] + values[4] * u + values[5] * u * u
        q_rate = values[4] + 2.0 * values[5] * u
        return (error_at(t, t0, values[0], a, b), self._eta_of(t, t0, a, b, values), q,
                self._sigma * q_rate)

    def gaps(self, t, anchors) -> np.ndarray:
        """w_i at t of the anchored rows."""
        e, eta, q, _ = self._now(t, anchors)
        return eta + self._theta * (self._sigma * q - e * e)

    def gap_row(self, row, t, t_k, e, view=None) -> float:
        return float(self.gaps(t, view)[0])

    def crossing_row(self, row, t, t_k, e, a, b, view=None) -> float:
        """The root of the witness's tangent, within [t_k, t]."""
        e, eta, q, sigma_q_rate = (float(v[0]) for v in self._now(t, view))
        w = eta + self._theta * (self._sigma * q - e * e)
        slope = -self._beta * eta + self._delta * (self._sigma * q - e * e) \
            + self._theta * (sigma_q_rate + 2.0 * e * (a + b * t))
        root = t - w / slope if slope < 0.0 else t
        return min(max(root, t_k), t)

    def foresee(self, row, t, t_k, e, a, b, begin, horizon, kernels, view=None):
        """Never: its crossings are watched, not foreseen."""
        return math.inf, np.nan, True, None
