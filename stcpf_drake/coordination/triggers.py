"""Triggering laws of the broadcaster, eq. (5) and beside it, and the Zeno bound (14).

A threshold law gives, for rows of a group, the threshold that |e_i| must reach before
UAV i broadcasts again (`__call__`, from the absolute time t and the time t_k of its last
broadcast) and its first two time derivatives. Laws work on floats and numpy arrays
alike, so the broadcaster's witness, its foresight and the analysis of a logged run share
one definition. Every threshold here is convex and non-increasing in t, which is what the
foresight's bound (`first_crossing`) relies on.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np


@dataclasses.dataclass(frozen=True)
class ExponentialThreshold:
    """Eq. (5): alpha / sqrt(l_ii) * exp(-beta s / 2), where the clock s is the
    absolute time t as printed (`restarting=False`, law "as_printed"), or
    t - t_k, restarted at every broadcast as in eq. (14) (law "restarting_clock").
    `l_ii`: the degree of each row of the group."""

    alpha: float
    beta: float
    l_ii: np.ndarray
    restarting: bool

    @property
    def name(self) -> str:
        return "restarting_clock" if self.restarting else "as_printed"

    def __post_init__(self):
        object.__setattr__(self, "_scale", self.alpha / np.sqrt(np.asarray(self.l_ii, dtype=float)))

    def __call__(self, t, t_k, rows=slice(None)):
        """The threshold at t for packets sent at t_k; `rows` pick the degrees of an
        array of them (one UAV's own l_ii needs none)."""
        s = t - t_k if self.restarting else t
        scale = self._scale if np.ndim(self._scale) == 0 else self._scale[rows]
        return scale * np.exp(-0.5 * self.beta * s)

    def rate(self, t, t_k, rows=slice(None)):
        return -0.5 * self.beta * self(t, t_k, rows)

    def form(self, t_k: float, row: int) -> tuple[float, float, float, float]:
        """(c0, A, c, o) of the threshold c0 + A exp(-c (t - o)) of one row."""
        scale = self._scale if np.ndim(self._scale) == 0 else self._scale[row]
        return 0.0, float(scale), 0.5 * self.beta, float(t_k) if self.restarting else 0.0



@dataclasses.dataclass(frozen=True)
class SeybothThreshold:
    """Seyboth et al. 2013 (ref. [18]): c0 + c1 * exp(-decay t), t absolute
    (the scenario calls the decay `rate`)."""

    c0: float
    c1: float
    decay: float
    name = "seyboth"

    def __call__(self, t, t_k, rows=slice(None)):
        return self.c0 + self.c1 * np.exp(-self.decay * np.asarray(t, dtype=float))

    def rate(self, t, t_k, rows=slice(None)):
        return -self.decay * self.c1 * np.exp(-self.decay * np.asarray(t, dtype=float))

    def form(self, t_k: float, row: int) -> tuple[float, float, float, float]:
        """(c0, A, c, o) of the threshold c0 + A exp(-c (t - o))."""
        return float(self.c0), float(self.c1), float(self.decay), 0.0



LANDING = 1e-13   # how far past a crossing a foresight lands, relative to max(1, t)


def threshold_and_rate(form, s) -> tuple[float, float]:
    """The threshold c0 + A exp(-c (s - o)) of form = (c0, A, c, o) at s, and its rate."""
    c0, big_a, c, o = form
    ex = big_a * math.exp(-c * (s - o))
    return c0 + ex, -c * ex


def error_at(s, t, e, a, b):
    """e_i(s) from e_i(t) = e while mu_i = a + b t: de_i/dt = -mu_i (eq. 13)."""
    return e - (s - t) * (a + 0.5 * b * (s + t))


def march(form, s, t, e, a, b, horizon, steps):
    """Up to `steps` steps towards the first crossing, at or after s, of
    threshold - |e_i| (one row, floats): e_i(t) = e, mu_i = a + b t, the threshold
    c0 + A exp(-c (s - o)) with form = (c0, A, c, o). Returns (s, crossed): crossed is
    True when s lands LANDING (relative) past the crossing, or is inf (none before
    `horizon`); else no crossing lies before s, a lower bound to go on from.

    The steps cannot pass a crossing. With sigma the sign of e_i at s, e_i quadratic and
    the threshold convex, w(s + h) >= w(s) - P h - Q h^2, P = sigma de_i/ds - dthr/ds,
    Q = |b| / 2, while |e_i| + sigma (de_i/ds) h >= 0 (up to where e_i would reach zero);
    each step goes to the first root of that bound, or to that zero. Near a crossing the
    steps converge as Newton's would; where one falls below round-off the march moves
    LANDING on and stops there if w <= 0 (past a mere touch of zero it goes on)."""
    c0, big_a, c, o = form
    q = 0.5 * abs(b)
    for _ in range(steps):
        if s > horizon:
            return math.inf, True
        ex = big_a * math.exp(-c * (s - o))
        err = e - (s - t) * (a + 0.5 * b * (s + t))
        slope = -(a + b * s)                                # de_i/ds
        w = c0 + ex - abs(err)
        landing = LANDING * max(1.0, abs(s))
        if w <= 0.0:
            return s + landing, True
        directed = slope if err > 0.0 or (err == 0.0 and slope >= 0.0) else -slope
        p = directed + c * ex
        disc = math.sqrt(p * p + 4.0 * q * w)
        h = 2.0 * w / (p + disc) if p + disc > 0.0 else math.inf
        if directed < 0.0:
            h = min(h, abs(err) / -directed)
        s += max(h, landing)
    return s, False


def zeno_bound(*, k: float, alpha: float, beta: float, l_ii: float, n: int,
               sup_v: float) -> float:
    """tau_inf of eq. (14): the positive root of
    tau = alpha / (mu_sup sqrt(l_ii)) exp(-beta tau / 2),
    with mu_sup = sqrt(2 k M / n) + k alpha sqrt(l_ii) and M = sup V (eq. 12).
    """
    mu_sup = math.sqrt(2.0 * k * sup_v / n) + k * alpha * math.sqrt(l_ii)
    a = alpha / (mu_sup * math.sqrt(l_ii))
    lo, hi = 0.0, a          # f(tau) = tau - a exp(-beta tau / 2) is increasing
    for _ in range(200):     # f(0) = -a < 0 <= f(a)
        mid = 0.5 * (lo + hi)
        if mid - a * math.exp(-0.5 * beta * mid) < 0.0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def zeno_condition(coordination, rho2: float) -> dict:
    """The condition under which the scenario's trigger is free of Zeno behaviour, and
    whether this scenario meets it (None where no such guarantee is known)."""
    tr = coordination.trigger
    if coordination.protocol != "self_triggered":
        return {"condition": f"{coordination.protocol}: broadcasts are not triggered by the "
                "error", "holds": True}
    if tr.dwell > 0:
        return {"condition": f"dwell {tr.dwell:g} s > 0: intervals are at least the dwell",
                "holds": True}
    if tr.law == "restarting_clock":
        return {"condition": "restarting clock: intervals are at least tau_inf > 0, eq. (14)",
                "holds": True}
    if tr.law == "as_printed":
        return {"condition": "as printed: none; the threshold decays with absolute time and "
                "the intervals with it (set trigger.dwell > 0)", "holds": False}
    if tr.law == "seyboth":
        holds = tr.c0 > 0 or (0 < tr.rate < rho2)
        return {"condition": f"Seyboth et al. 2013: c0 > 0, or c0 = 0 and 0 < rate < rho2(L) "
                f"= {rho2:.3g}", "holds": bool(holds)}
    holds = tr.beta > 0 and 0 <= tr.delta <= 1 and tr.theta > (1 - tr.delta) / tr.beta \
        and tr.eta0 > 0
    return {"condition": "dynamic (Yi et al. 2019): beta > 0, delta in [0, 1], "
            f"theta > (1 - delta) / beta = {(1 - tr.delta) / tr.beta:.3g}, eta0 > 0",
            "holds": bool(holds)}
