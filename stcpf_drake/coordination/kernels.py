"""The coordination's row work as loops: eq. (4) over a group's links and the foresight's
march over many rows, each one call.

A broadcast changes a few rows, but numpy spends about a microsecond on every operation
whatever its size, and the consensus law and a dense graph's foresight take dozens of
them. These functions are plain Python that Numba can compile: a team with at least
`COMPILE_FROM_LINKS` links has them compiled (`numba.njit`, cached on disk beside this
module, in `__pycache__`) when its systems are made, before its run starts; a small team
runs them as they are, without loading Numba.
"""
from __future__ import annotations

import math

import numpy as np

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


def march_rows(c0, big_a, c, o, s, t, e, a, b, horizon):
    """One step of `march` from s for each of many rows (their forms as four arrays):
    (s, crossed) arrays."""
    n = len(e)
    out, crossed = np.empty(n), np.zeros(n, dtype=np.bool_)
    for m in range(n):
        out[m], crossed[m] = march((c0[m], big_a[m], c[m], o[m]), s, t, e[m], a[m], b[m],
                                   horizon, 1)
    return out, crossed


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
    table = numba.types.Array(f, 2, "C", readonly=True)
    signatures = [
        ("estimate_area", f(f, f, f, f, f, f)),
        ("march", numba.types.Tuple((f, flag))(numba.types.UniTuple(f, 4), f, f, f, f, f, f,
                                               numba.int64)),
        ("march_rows", numba.types.Tuple((out, flag[:]))(vector, vector, vector, vector, f, f,
                                                         vector, vector, vector, f)),
        ("ideal_inbox", numba.void(out, table, vector, index)),
        ("consensus_affine", numba.types.UniTuple(out, 3)(table, table, index, vector, f)),
        ("consensus_area", out(table, vector, table, index, vector, f, vector)),
    ]
    for name, signature in signatures:       # callees first: each is then found compiled
        globals()[name] = numba.njit(signature, cache=True)(globals()[name])
    _compiled = True
