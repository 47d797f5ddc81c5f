"""The coordination's row work as loops: eq. (4) over a group's links and the foresight's
march over many rows, each one call.

A broadcast changes a few rows, but numpy spends about a microsecond on every operation
whatever its size, and the consensus law and a dense graph's foresight take dozens of
them. These functions are plain Python that Numba can compile: a team with at least
`COMPILE_FROM_LINKS` links has them compiled (`numba.njit`, cached on disk beside this
module, in `__pycache__`) when its systems are made, before its run starts; a small team
runs them as they are, without loading Numba. The formulas they share with the systems
(`flows.py`, `packet.estimate_area`) are compiled from the same code. Numba's cache sees
a change of the file a function is in, not of its callees': after changing one of those,
delete the cache (`__pycache__/kernels.*.nb*` and `flows.*`, `packet.*` beside it).
"""
from __future__ import annotations

import math
import types

import numpy as np

from .flows import gamma_since, mu_area_at, mu_integral
from .packet import LANDING, estimate_area

COMPILE_FROM_LINKS = 32
_compiled = False


def consensus_affine(own, inbox, row, degree, k):
    """(a, b, since) per row of eq. (4), mu_i = a_i + b_i t, and the latest time stamp
    among the packets mu_i is made of (`ConsensusLaw`): own (n, 3) packets, inbox (L, 5)
    entries, row (L,) the receiving row of each link."""
    n = own.shape[0]
    a, b, since = np.zeros(n), np.zeros(n), np.zeros(n)
    for i in range(n):
        if own[i, 2] > 0.0:
            a[i] = degree[i] * (own[i, 0] - own[i, 1])
            b[i] = degree[i]
            since[i] = own[i, 1]
    for m in range(inbox.shape[0]):
        i = row[m]
        if inbox[m, 2] > 0.0:
            a[i] -= inbox[m, 0] - inbox[m, 1]
            b[i] -= 1.0
        since[i] = max(since[i], inbox[m, 3])
    return -k * a, -k * b, since


def ideal_inbox(out, packets, areas, index):
    """Writes into `out` the ideal network's entry (gamma_k, t_k, k, t_k, area) of each
    link, from row index[m] of the senders' packets (m, 3) and areas (`IdealNetwork`)."""
    for m in range(len(index)):
        p = index[m]
        out[5 * m] = packets[p, 0]
        out[5 * m + 1] = packets[p, 1]
        out[5 * m + 2] = packets[p, 2]
        out[5 * m + 3] = packets[p, 1]
        out[5 * m + 4] = areas[p]


def consensus_area(own, own_areas, inbox, row, degree, k, since):
    """-k sum_j l_ij (the area of gamma-hat_j - s up to since_i) per row (`ConsensusLaw`)."""
    n = own.shape[0]
    out = np.empty(n)
    for i in range(n):
        mine = own[i, 1] if own[i, 2] > 0.0 else 0.0
        out[i] = degree[i] * estimate_area(own[i, 0], own[i, 1], own[i, 2], mine,
                                           own_areas[i], since[i])
    for m in range(inbox.shape[0]):
        i = row[m]
        out[i] -= estimate_area(inbox[m, 0], inbox[m, 1], inbox[m, 2], inbox[m, 3],
                                inbox[m, 4], since[i])
    return -k * out


def gamma_rows(t, packets, starts, initial, sampled, mu, since, area):
    """gamma_i of every row at t, eq. (2) in closed form (`MissionClocks`): from the last
    packet (gamma_i(t_k), t_k, k) and the integral of mu_i up to t_k (`sampled`), or before
    the first from gamma_i = `initial` at t_start; mu = [a_1, b_1, ...], mu_i's date and
    the integral of mu_i up to it (`since`, `area`: the consensus law's)."""
    n = len(starts)
    out = np.empty(n)
    for i in range(n):
        a, b = mu[2 * i], mu[2 * i + 1]
        if packets[i, 2] > 0.0:
            t0, g0, w0 = packets[i, 1], packets[i, 0], sampled[i]
        else:
            t0, g0 = starts[i], initial[i]
            w0 = mu_area_at(t0, since[i], area[i], a, b)
        out[i] = gamma_since(t, g0, t0, mu_area_at(t, since[i], area[i], a, b), w0) \
            if t > t0 else g0
    return out


def error_flow(packets, since, area, sampled, mu, out):
    """Writes into `out` (4, n) e_i's flow of every row, e_i(t) = -(c_i + the integral of
    mu_i from since_i to t), as rows since, c, a, b; all 0 before a UAV's first packet,
    where e_i = 0 (`SampleAndHold`)."""
    for i in range(packets.shape[0]):
        sent = packets[i, 2] > 0.0
        out[0, i] = since[i] if sent else 0.0
        out[1, i] = area[i] - sampled[i] if sent else 0.0
        out[2, i] = mu[2 * i] if sent else 0.0
        out[3, i] = mu[2 * i + 1] if sent else 0.0


def error_of(flow, i, t):
    """e_i at t of row i from its flow (`error_flow`)."""
    return -(flow[1, i] + mu_integral(flow[2, i], flow[3, i], flow[0, i], t))


def errors_at(t, flow, rows):
    """e_i at t of `rows` from their flows (`error_flow`)."""
    out = np.empty(len(rows))
    for m in range(len(rows)):
        out[m] = error_of(flow, rows[m], t)
    return out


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


def changed_rows(key, table, dwells, silent, mu, since):
    """The rows whose foresight key changed, written anew into `key` (k, n): per row
    t_k, k, the dwell in force, the radio's silence, mu_i's a and b (`mu` interleaved)
    and, where k = 7, mu_i's date `since`."""
    n = table.shape[0]
    out = np.empty(n, dtype=np.int64)
    found = 0
    for i in range(n):
        now = (table[i, 1], table[i, 2], dwells[i], silent[i], mu[2 * i], mu[2 * i + 1])
        moved = False
        for r in range(6):
            if key[r, i] != now[r]:
                key[r, i] = now[r]
                moved = True
        if key.shape[0] > 6 and key[6, i] != since[i]:
            key[6, i] = since[i]
            moved = True
        if moved:
            out[found] = i
            found += 1
    return out[:found]


def foresee_plain(rows, t, table, silent, dwells, error_flow, c0, big_a, c, o, horizon,
                  time, dated, exact, form, flow):
    """The first step of the march (`march`, from now) of each of `rows` that has sent,
    can send, has no dwell in force and whose condition does not hold yet, written into
    a foresight's arrays (`time`, `dated` (NaN: a crossing of the law's witness), `exact`,
    and the march's `form` and `flow` (t, e, a, b), (4, n) each); returns the other rows.
    The forms c0 + A exp(-c (t - o)) are given per entry of `rows`, e_i's flow (since, c,
    a, b) per row (`error_flow`)."""
    left = np.empty(len(rows), dtype=np.int64)
    found = 0
    for m in range(len(rows)):
        i = rows[m]
        if table[i, 2] > 0.0 and silent[i] == 0.0 and table[i, 1] + dwells[i] <= t:
            a, b, e = error_flow[2, i], error_flow[3, i], error_of(error_flow, i, t)
            s, crossed = march((c0[m], big_a[m], c[m], o[m]), t, t, e, a, b, horizon, 1)
            if not (crossed and s < math.inf):
                time[i], dated[i], exact[i] = s, math.nan, crossed
                form[0, i], form[1, i], form[2, i], form[3, i] = c0[m], big_a[m], c[m], o[m]
                flow[0, i], flow[1, i], flow[2, i], flow[3, i] = t, e, a, b
                continue
        left[found] = i
        found += 1
    return left[:found]


def refine(time, exact, form, flow, horizon, steps, margin):
    """Marches every row of a foresight that is not exact and lies within `margin` of its
    earliest exact one, until it is exact (`steps` steps of `march`) or too late to
    matter; returns that earliest exact time."""
    n = len(time)
    while True:
        soonest = math.inf
        for i in range(n):
            if exact[i] and time[i] < soonest:
                soonest = time[i]
        moved = False
        for i in range(n):
            if not exact[i] and time[i] <= soonest + margin:
                time[i] = march((form[0, i], form[1, i], form[2, i], form[3, i]), time[i],
                                flow[0, i], flow[1, i], flow[2, i], flow[3, i], horizon,
                                steps)[0]
                exact[i] = True     # a touch still creeping after `steps` counts
                moved = True
        if not moved:
            return soonest


def compiled() -> bool:
    """Whether this process has compiled the functions of this module."""
    return _compiled


def compile_for(n_links: int):
    """Compiles the functions of this module (once a process) for a team of `n_links`
    links if that is at least COMPILE_FROM_LINKS; a compiled function replaces the
    plain one in this module, so its callers, which look it up here, get it."""
    global _compiled
    if _compiled or n_links < COMPILE_FROM_LINKS:
        return
    import numba
    f, flag, index = numba.float64, numba.boolean, numba.types.Array(numba.int64, 1, "C",
                                                                      readonly=True)
    vector, out = numba.types.Array(f, 1, "C", readonly=True), f[:]  # inputs, outputs
    table, out2 = numba.types.Array(f, 2, "C", readonly=True), f[:, :]
    index_out = numba.int64[:]
    signatures = [
        ("estimate_area", f(f, f, f, f, f, f)),
        ("mu_integral", f(f, f, f, f)),
        ("mu_area_at", f(f, f, f, f, f)),
        ("gamma_since", f(f, f, f, f, f)),
        ("gamma_rows", out(f, table, vector, vector, vector, vector, vector, vector)),
        ("error_flow", numba.void(table, vector, vector, vector, vector, out2)),
        ("error_of", f(table, numba.int64, f)),
        ("errors_at", out(f, table, index)),
        ("march", numba.types.Tuple((f, flag))(numba.types.UniTuple(f, 4), f, f, f, f, f, f,
                                               numba.int64)),
        ("changed_rows", index_out(out2, table, vector, vector, vector, vector)),
        ("foresee_plain", index_out(index, f, table, vector, vector, table, vector, vector,
                                    vector, vector, f, out, out, flag[:], out2,
                                    out2)),
        ("refine", f(out, flag[:], table, table, f, numba.int64, f)),
        ("ideal_inbox", numba.void(out, table, vector, index)),
        ("consensus_affine", numba.types.UniTuple(out, 3)(table, table, index, vector, f)),
        ("consensus_area", out(table, vector, table, index, vector, f, vector)),
    ]
    for name, signature in signatures:       # callees first: each is then found compiled
        plain = globals()[name]
        if plain.__globals__ is not globals():   # flows' and packet's: their code, our names
            plain = types.FunctionType(plain.__code__, globals(), name)
        globals()[name] = numba.njit(signature, cache=True)(plain)
    _compiled = True
