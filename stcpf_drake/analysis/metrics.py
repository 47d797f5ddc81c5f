"""Figures of merit of a run: consensus, broadcasts, the bounds of eqs. (11)-(14)."""
from __future__ import annotations

import math

import numpy as np

from ..coordination.config import Continuous, RestartingClock, SelfTriggered
from ..coordination.triggers import zeno_bound
from ..simulation import Run


def lyapunov(gamma: np.ndarray) -> np.ndarray:
    """V = 1/2 sum_i (gamma_i - gamma-bar)^2, eq. (9), for gamma of shape (N, T)."""
    return 0.5 * np.sum((gamma - gamma.mean(axis=0)) ** 2, axis=0)


def lyapunov_bound(t: np.ndarray, *, v0: float, k: float, alpha: float, beta: float,
                   n: int, rho2: float) -> np.ndarray:
    """The bound (12) on V from dV/dt <= -kappa V + C exp(-beta t), eq. (11),
    kappa = (k/2) rho2(L), C = n k alpha^2, integrated from V(t0) = v0 at t[0]."""
    kappa, c = 0.5 * k * rho2, n * k * alpha ** 2
    s = t - t[0]
    forcing = c * math.exp(-beta * t[0])
    if math.isclose(kappa, beta):
        return (v0 + forcing * s) * np.exp(-kappa * s)
    return (v0 - forcing / (kappa - beta)) * np.exp(-kappa * s) \
        + forcing / (kappa - beta) * np.exp(-beta * s)


def gamma_between_samples(run: Run, t: np.ndarray) -> np.ndarray | None:
    """gamma_i at the times t (within the log's span), (N, len(t)), exact between the log's
    samples; None where the log cannot give that.

    A log of every Simulator step (output.log_period 0) has a sample at every event, the
    last one at an instant after the event, and no event between two samples: there
    mu_i is affine (eq. 4, its packets fixed), so gamma_i is the quadratic (eq. 2) through
    gamma_i at both samples with the slope 1 + mu_i (0 before t_start) of the first. The
    continuous protocol (its gamma_i integrated) and a periodic log (events between the
    samples) give None."""
    series = run.series
    if run.scenario.output.log_period > 0 or isinstance(run.scenario.coordination, Continuous):
        return None
    ts, gamma, mu, started = series["t"], series["gamma"], series["mu"], series["started"]
    t = np.asarray(t, dtype=float)
    if len(ts) < 2:
        return np.repeat(gamma[:, -1:], len(t), axis=1)
    j = np.clip(np.searchsorted(ts, t, side="right") - 1, 0, len(ts) - 2)
    h, s = ts[j + 1] - ts[j], t - ts[j]
    slope = np.where(started[:, j] > 0.5, 1.0 + mu[:, j], 0.0)
    g0, g1 = gamma[:, j], gamma[:, j + 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        curvature = np.where(h > 0, (g1 - g0 - slope * h) / h ** 2, 0.0)
    return g0 + slope * s + curvature * s ** 2


def all_started_index(run: Run) -> int:
    """First log sample at which every UAV has started."""
    started = np.all(run.series["started"] > 0.5, axis=0)
    return int(np.argmax(started)) if started.any() else len(started)


def max_disagreement(run: Run, fraction: float = 0.1) -> float:
    """max_ij |gamma_i - gamma_j| over the last `fraction` of the run (logged samples);
    None if nothing was logged."""
    t, gamma = run.series["t"], run.series["gamma"]
    if not len(t):
        return None
    tail = t >= t[-1] - fraction * (t[-1] - t[0])
    return float(np.max(gamma[:, tail].max(axis=0) - gamma[:, tail].min(axis=0)))


def inter_event_times(run: Run) -> list[np.ndarray | None]:
    return [None if b is None else np.diff(b[:, 0]) for b in run.broadcasts]


def tau_inf(run: Run) -> list[float | None]:
    """The Zeno bound of eq. (14) per UAV, with M = sup V over the run once all
    UAVs have started (the regime of Section III); None where the law has none."""
    c = run.scenario.coordination
    # eq. (14) is the bound of eq. (5)'s laws, on either clock (AsPrinted is one).
    if not isinstance(c, SelfTriggered) or not isinstance(c.trigger, RestartingClock):
        return [None] * run.n
    start = all_started_index(run)
    if start >= len(run.series["t"]):
        return [None] * run.n
    sup_v = float(lyapunov(run.series["gamma"][:, start:]).max())
    degrees = run.scenario.graph().degrees
    return [zeno_bound(k=c.k, alpha=c.trigger.alpha, beta=c.trigger.beta, l_ii=float(d),
                       n=run.n, sup_v=sup_v) for d in degrees]


def summary(run: Run) -> dict:
    """The summary.json of a run (plain JSON types)."""
    gaps = inter_event_times(run)
    counts = [None if b is None else int(len(b)) for b in run.broadcasts]
    return {
        "status": run.status,
        "reason": run.message or None,
        "broadcasts": counts,
        "final_gamma": [float(g) for g in run.final_gamma],
        "max_disagreement": max_disagreement(run),
        "min_inter_event": [None if g is None or len(g) == 0 else float(g.min()) for g in gaps],
        "tau_inf": tau_inf(run),
        "dwell_imposed_at": run.dwell_imposed,
        "zeno": run.scenario.coordination.zeno(run.scenario.graph().rho2),
        "broadcasts_per_second": None if None in counts or run.t_end <= 0 else
        sum(counts) / run.t_end,
        "sim_time_s": float(run.t_end),
        "wall_time_s": float(run.wall_time),
        "simulator": dict(run.statistics),
    }
