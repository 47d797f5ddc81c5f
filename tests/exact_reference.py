"""An exact event-driven solution of the self-triggered consensus, eqs. (2), (4), (5).

Written from the paper's equations alone, sharing no code with the package:
between two events every mu_i is affine in t (gamma-hat_j grows at rate 1),
so gamma_i and e_i are quadratic in t, and each trigger instant is the first
root of threshold(t) - |e_i(t)|, bracketed on a fine grid and then bisected
to round-off.
"""
from __future__ import annotations

import dataclasses

import numpy as np


def laplacian(n, edges):
    lap = np.zeros((n, n))
    for i, j in edges:
        lap[i - 1, j - 1] -= 1.0
        lap[j - 1, i - 1] -= 1.0
        lap[i - 1, i - 1] += 1.0
        lap[j - 1, j - 1] += 1.0
    return lap


LAW_TAGS = {"restarting_clock": "!RestartingClock", "as_printed": "!AsPrinted",
            "seyboth": "!Seyboth"}


def random_law(rng, law: str) -> str:
    """A random threshold law of eq. (5)'s kind as a scenario writes it, its parameters
    drawn from `rng` (alpha, beta, c0, c1, rate, in that order, whichever the law reads)."""
    alpha, beta = rng.uniform(0.2, 1.0), rng.uniform(0.5, 3.0)
    c0, c1, rate = rng.uniform(0.005, 0.05), rng.uniform(0.1, 0.8), rng.uniform(0.1, 1.0)
    keys = f"c0: {c0:.3f}, c1: {c1:.3f}, rate: {rate:.3f}" if law == "seyboth" else \
        f"alpha: {alpha:.3f}, beta: {beta:.3f}"
    return f"{LAW_TAGS[law]} {{{keys}}}"


def threshold_of(trigger):
    """thr(t, t_k, l_ii) of a scenario's law (its config: RestartingClock, AsPrinted,
    Seyboth), by its name and keys."""
    return threshold_function(trigger.name, **dataclasses.asdict(trigger))


def threshold_function(law, alpha=0.5, beta=2.0, c0=0.0, c1=0.5, rate=0.5):
    """thr(t, t_k, l_ii) for the laws named in SPEC.md."""
    if law == "restarting_clock":
        return lambda t, tk, lii: alpha / np.sqrt(lii) * np.exp(-beta * (t - tk) / 2)
    if law == "as_printed":
        return lambda t, tk, lii: alpha / np.sqrt(lii) * np.exp(-beta * t / 2)
    if law == "seyboth":
        return lambda t, tk, lii: c0 + c1 * np.exp(-rate * t)
    raise ValueError(law)


def solve(start_times, edges, k, duration, thr, grid=1e-3, dwell=0.0, delay=0.0,
          period=None, sees=False, fates=None):
    """Returns (events, gamma_final): events[i] is the list of (t, gamma) of UAV i+1.

    With `sees`, the threshold also depends on what UAV i sees: thr(t, t_k, l_ii, z) with
    z = sum_{j in N_i} (gamma-hat_i(t) - gamma-hat_j(t)) from the packets it holds
    (gamma-hat = 0 before a first packet).

    With `delay` > 0 a packet sent at t_k reaches each neighbour at t_k + delay; the
    sender uses its own packet at once. With `period`, every UAV broadcasts every
    `period` s from its start instead (thr is then ignored). With `fates`, a function
    (sender, receiver, count) -> (lost, delay) of UAV ids from 1 and the packet's number
    from 1, each packet has its own fate instead; a packet that arrives after a newer one
    from the same sender is discarded.
    """
    n = len(start_times)
    lap = laplacian(n, edges)
    deg = np.diag(lap).copy()
    neighbours = [[j for j in range(n) if lap[i, j] < 0] for i in range(n)]
    gamma = np.zeros(n)
    err = np.zeros(n)              # e_i = gamma-hat_i - gamma_i
    g_k = np.zeros(n)              # own packet: gamma at last broadcast
    t_k = np.zeros(n)              # own packet: time of last broadcast
    sent = np.zeros(n, dtype=bool)
    view = {}                      # (receiver, sender) -> (gamma_k, t_k) of the packet held
    in_flight = []                 # (arrival, receiver, sender, gamma_k, t_k)
    started = np.zeros(n, dtype=bool)
    events = [[] for _ in range(n)]
    t = 0.0

    def broadcast(i, now):
        g_k[i], t_k[i], sent[i], err[i] = gamma[i], now, True, 0.0
        events[i].append((now, gamma[i]))
        for r in neighbours[i]:
            lost, late = (False, delay) if fates is None else \
                fates(i + 1, r + 1, len(events[i]))
            if not lost:
                in_flight.append((now + late, r, i, gamma[i], now))

    def deliver(now):
        for item in sorted(in_flight):
            if item[0] <= now + 1e-15:
                in_flight.remove(item)
                held = view.get((item[1], item[2]))
                if held is None or held[1] < item[4]:
                    view[(item[1], item[2])] = (item[3], item[4])

    for i in range(n):
        if start_times[i] <= 0.0:
            started[i] = True
            broadcast(i, 0.0)
    deliver(0.0)
    while t < duration:
        # mu_i(t + tau) = m_i + b_i tau on this interval
        m, b = np.zeros(n), np.zeros(n)
        for i in range(n):
            if sent[i]:
                m[i] -= k * deg[i] * (g_k[i] + t - t_k[i])
                b[i] -= k * deg[i]
            for j in neighbours[i]:
                if (i, j) in view:
                    g, tk = view[(i, j)]
                    m[i] += k * (g + t - tk)
                    b[i] += k
        pending = [start_times[i] for i in range(n) if not started[i]]
        arrivals = [item[0] for item in in_flight]
        horizon = min([duration] + pending + arrivals) - t
        best_tau, best = horizon, None
        for i in range(n):
            if not started[i]:
                continue
            if period is not None:
                due = t_k[i] + period - t
                if due < best_tau:
                    best_tau, best = due, i
                continue
            # z_i(t + tau) = z0 + z1 tau from the packets UAV i holds
            z0 = deg[i] * (g_k[i] + t - t_k[i]) if sent[i] else 0.0
            z1 = deg[i] if sent[i] else 0.0
            for j in neighbours[i]:
                if (i, j) in view:
                    g, tk = view[(i, j)]
                    z0 -= g + t - tk
                    z1 -= 1.0

            def threshold(tau):
                if sees:
                    return thr(t + tau, t_k[i], deg[i], z0 + z1 * tau)
                return thr(t + tau, t_k[i], deg[i])
            taus = np.arange(0.0, horizon + grid, grid)
            taus[-1] = min(taus[-1], horizon)
            e = err[i] - m[i] * taus - 0.5 * b[i] * taus ** 2
            g = threshold(taus) - np.abs(e)
            g = np.maximum(g, t_k[i] + dwell - (t + taus))
            # the condition holds already: a packet that came made it hold at once, or the
            # UAV crossed at the very instant another broadcast (two alike UAVs do)
            if g[0] <= 0:
                best_tau, best = 0.0, i
                break
            hits = np.nonzero((g[1:] <= 0) & (g[:-1] > 0))[0]
            if len(hits) == 0:
                continue
            lo, hi = taus[hits[0]], taus[hits[0] + 1]

            def gap(tau):
                e_tau = err[i] - m[i] * tau - 0.5 * b[i] * tau ** 2
                return max(threshold(tau) - abs(e_tau), t_k[i] + dwell - (t + tau))
            for _ in range(200):
                mid = 0.5 * (lo + hi)
                if gap(mid) > 0:
                    lo = mid
                else:
                    hi = mid
                if hi - lo < 1e-15 * max(1.0, t):
                    break
            if hi < best_tau:
                best_tau, best = hi, i
        tau = best_tau
        gamma += started * (tau + m * tau + 0.5 * b * tau ** 2)
        err -= started * (m * tau + 0.5 * b * tau ** 2)
        t += tau
        if best is not None:
            broadcast(best, t)
        for i in range(n):
            if not started[i] and start_times[i] <= t + 1e-15:
                started[i] = True
                broadcast(i, t)
        deliver(t)
    return events, gamma


if __name__ == "__main__":
    ev, g = solve([2.0, 4.0, 7.0], [(1, 2), (2, 3)], 0.5, 30.0,
                  threshold_function("restarting_clock"))
    print([len(e) for e in ev], np.round(g, 4))


def solve_dynamic(start_times, edges, k, duration, *, sigma, theta, delta, beta, eta0,
                  dwell=0.0):
    """Events of the dynamic triggering law of Yi, Liu, Dimarogonas and Johansson (2019):
    eta_i' = -beta eta_i + delta (sigma q_i - e_i^2) and UAV i broadcasts when
    eta_i + theta (sigma q_i - e_i^2) reaches 0 (not sooner than `dwell` after its last
    broadcast), q_i = 1/4 sum_j (gamma-hat_i - gamma-hat_j)^2. Integrated with scipy's
    solve_ivp (DOP853, tight tolerances) from event to event; after every broadcast, every
    UAV whose condition then holds broadcasts at the same instant. Returns (events,
    gamma_final) as `solve`."""
    from scipy.integrate import solve_ivp

    n = len(start_times)
    lap = laplacian(n, edges)
    neighbours = [[j for j in range(n) if lap[i, j] < 0] for i in range(n)]
    g_k, t_k = np.zeros(n), np.zeros(n)
    sent = np.zeros(n, dtype=bool)
    started = np.zeros(n, dtype=bool)
    x = np.concatenate([np.zeros(2 * n), np.full(n, float(eta0))])     # gamma, e, eta
    events = [[] for _ in range(n)]

    def hats(t):
        return np.where(sent, g_k + (t - t_k), 0.0)

    def mu_q(t):
        h = hats(t)
        mu = -k * (lap @ h)
        q = np.array([0.25 * sum((h[i] - h[j]) ** 2 for j in neighbours[i]) for i in range(n)])
        return mu, q

    def rhs(t, y):
        mu, q = mu_q(t)
        e, eta = y[n:2 * n], y[2 * n:]
        return np.concatenate([started * (1 + mu), -(sent * mu),
                               sent * (-beta * eta + delta * (sigma * q - e * e))])

    def condition(i, t, y):
        _, q = mu_q(t)
        w = y[2 * n + i] + theta * (sigma * q[i] - y[n + i] ** 2)
        return max(w, t_k[i] + dwell - t) if dwell > 0 else w

    def broadcast(i, t):
        g_k[i], t_k[i], sent[i] = x[i], t, True
        x[n + i] = 0.0
        events[i].append((t, x[i]))

    def cascade(t):
        while True:
            due = [i for i in range(n) if started[i] and sent[i] and condition(i, t, x) <= 0]
            if not due:
                return
            for i in due:
                broadcast(i, t)

    t = 0.0
    for i in range(n):
        if start_times[i] <= 0.0:
            started[i] = True
            broadcast(i, 0.0)
    cascade(0.0)
    while t < duration:
        pending = [s for s in start_times if s > t]
        stop = min([duration] + pending)
        watched = [i for i in range(n) if started[i] and sent[i]]
        triggers = []
        for i in watched:
            def w(s, y, i=i):
                return condition(i, s, y)
            w.terminal, w.direction = True, -1
            triggers.append(w)
        sol = solve_ivp(rhs, (t, stop), x, method="DOP853", rtol=1e-13, atol=1e-15,
                        events=triggers or None)
        fired = [i for i, times in zip(watched, sol.t_events or []) if len(times)]
        x = sol.y[:, -1].copy()
        t = sol.t[-1]
        if fired:
            for i in fired:
                broadcast(i, t)
        for i in range(n):
            if not started[i] and start_times[i] <= t + 1e-15:
                started[i] = True
                broadcast(i, t)
        cascade(t)
    return events, x[:n]


def random_connected_edges(rng, n):
    """The edges of a random connected graph of n UAVs: a random tree and up to n extra
    edges."""
    order = rng.permutation(n) + 1
    edges = {tuple(sorted((int(order[i]), int(order[rng.integers(0, i)])))) for i in range(1, n)}
    for _ in range(rng.integers(0, n)):
        i, j = rng.choice(n, 2, replace=False) + 1
        edges.add((int(min(i, j)), int(max(i, j))))
    return [list(e) for e in sorted(edges)]
