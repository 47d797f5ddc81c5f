"""Triggering thresholds for the sample-and-hold broadcaster, eq. (5) and eq. (14).

A law maps the absolute time t and the time t_k of the last broadcast to the
threshold that |e_i| must reach before UAV i broadcasts again (`__call__`)
and to its time derivative (`rate`). Every law works on floats and on numpy
arrays alike, so the broadcaster's witness and the analysis of a logged run
share one definition.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np


def _exp(x):
    return math.exp(x) if isinstance(x, float) else np.exp(x)


@dataclasses.dataclass(frozen=True)
class ExponentialThreshold:
    """Eq. (5): alpha / sqrt(l_ii) * exp(-beta s / 2), where the clock s is the
    absolute time t as printed (`restarting=False`, law "as_printed"), or
    t - t_k, restarted at every broadcast as in eq. (14) (law "restarting_clock")."""

    alpha: float
    beta: float
    l_ii: float
    restarting: bool

    @property
    def name(self) -> str:
        return "restarting_clock" if self.restarting else "as_printed"

    def __call__(self, t, t_k):
        s = t - t_k if self.restarting else t
        return self.alpha / math.sqrt(self.l_ii) * _exp(-0.5 * self.beta * s)

    def rate(self, t, t_k):
        return -0.5 * self.beta * self(t, t_k)


@dataclasses.dataclass(frozen=True)
class SeybothThreshold:
    """Seyboth et al. 2013 (ref. [18]): c0 + c1 * exp(-decay t), t absolute
    (the scenario calls the decay `rate`)."""

    c0: float
    c1: float
    decay: float
    name = "seyboth"

    def __call__(self, t, t_k):
        return self.c0 + self.c1 * _exp(-self.decay * t)

    def rate(self, t, t_k):
        return -self.decay * self.c1 * _exp(-self.decay * t)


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
