"""The coordination's row work as loops: eq. (4) over a group's links and the foresight's
march over many rows, each one call.

A broadcast changes a few rows, but numpy spends about a microsecond on every operation
whatever its size, and the consensus law and a dense graph's foresight take dozens of
them. These functions are plain Python that Numba can compile: a team with at least
`COMPILE_FROM_LINKS` links has them compiled (`numba.njit`, cached on disk beside this
module, in `__pycache__`) when its systems are made, before its run starts; a small team
runs them as they are, without loading Numba. Each system calls the table of functions
its team's size gives it (`for_links`: the compiled namespace or this module). The
formulas they share with the systems (`flows.py`, `packet.estimate_area`) are compiled
from the same code. Numba's cache sees
a change of the file a function is in, not of its callees': after changing one of those,
delete the cache (`__pycache__/kernels.*.nb*` and `flows.*`, `packet.*` beside it).
"""
from __future__ import annotations

import functools
import math
import sys
import types

import numpy as np

from .flows import gamma_since, mu_area_at, mu_integral, threshold_and_rate
from ..compiled import compile_together
from .packet import LANDING, estimate_area

COMPILE_FROM_LINKS = 32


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
        out[i] = gamma_of(i, t, packets, starts, initial, sampled, mu, since, area)
    return out


def gamma_of(i, t, packets, starts, initial, sampled, mu, since, area):
    """gamma_i of row i at t (`gamma_rows`)."""
    a, b = mu[2 * i], mu[2 * i + 1]
    if packets[i, 2] > 0.0:
        t0, g0, w0 = packets[i, 1], packets[i, 0], sampled[i]
    else:
        t0, g0 = starts[i], initial[i]
        w0 = mu_area_at(t0, since[i], area[i], a, b)
    return gamma_since(t, g0, t0, mu_area_at(t, since[i], area[i], a, b), w0) \
        if t > t0 else g0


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


def key_moved(key, i, table, dwells, silent, mu):
    """Whether row i's foresight key (t_k, k, the dwell in force, the radio's silence,
    mu_i's a and b) changed, written anew into the first six rows of `key`."""
    now = (table[i, 1], table[i, 2], dwells[i], silent[i], mu[2 * i], mu[2 * i + 1])
    moved = False
    for r in range(6):
        if key[r, i] != now[r]:
            key[r, i] = now[r]
            moved = True
    return moved


def changed_rows(key, table, dwells, silent, mu, since):
    """The rows whose foresight key changed, written anew into `key` (k, n): per row
    t_k, k, the dwell in force, the radio's silence, mu_i's a and b (`mu` interleaved)
    and, where k = 7, mu_i's date `since`."""
    n = table.shape[0]
    out = np.empty(n, dtype=np.int64)
    found = 0
    for i in range(n):
        moved = key_moved(key, i, table, dwells, silent, mu)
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


# -- the team's coordination at an event (`team.TeamCoordination`) ---------------------
# A broadcast of the team changes the rows of its senders and their neighbours only: these
# functions do that work over those rows, with the formulas the group systems use.

def ideal_consensus(rows, packets, own_areas, offsets, senders, degree, k, mu, since, area):
    """Eq. (4) of `rows` on the ideal network, written into mu ([a_1, b_1, ...]), since
    and area: what `consensus_affine` and `consensus_area` give from the inbox
    `ideal_inbox` makes (each neighbour j's packet, arrived at its t_k, and the area of
    its own estimate, `own_areas[j]`). `offsets`, `senders`: the team's links in CSR
    order (`group.TeamLinks`, 0-based senders)."""
    for m in range(len(rows)):
        i = rows[m]
        a, b, s = 0.0, 0.0, 0.0
        if packets[i, 2] > 0.0:
            a = degree[i] * (packets[i, 0] - packets[i, 1])
            b = degree[i]
            s = packets[i, 1]
        for link in range(offsets[i], offsets[i + 1]):
            j = senders[link]
            if packets[j, 2] > 0.0:
                a -= packets[j, 0] - packets[j, 1]
                b -= 1.0
            s = max(s, packets[j, 1])
        mine = packets[i, 1] if packets[i, 2] > 0.0 else 0.0
        w = degree[i] * estimate_area(packets[i, 0], packets[i, 1], packets[i, 2], mine,
                                      own_areas[i], s)
        for link in range(offsets[i], offsets[i + 1]):
            j = senders[link]
            w -= estimate_area(packets[j, 0], packets[j, 1], packets[j, 2], packets[j, 1],
                               own_areas[j], s)
        mu[2 * i], mu[2 * i + 1], since[i], area[i] = -k * a, -k * b, s, -k * w


def send_rows(rows, when, t, packets, areas, mu, since, area, starts, initial):
    """The packets (gamma_i(t_k), t_k, k + 1) of `rows`, dated `when` (at most t), written
    into `packets`, with their samples: `areas` = [the area of each row's own estimate at
    t_k | the integral of mu_i up to t_k] (`SampleAndHold._send`). mu is the flow before
    the broadcast; a first packet's gamma_i(t_k) is found back from gamma_i now."""
    n = len(starts)
    for m in range(len(rows)):
        i, at = rows[m], when[m]
        gamma_k, t_old, count = packets[i, 0], packets[i, 1], packets[i, 2]
        a, b = mu[2 * i], mu[2 * i + 1]
        sampled = mu_area_at(at, since[i], area[i], a, b)
        if count > 0.0:
            value = gamma_since(at, gamma_k, t_old, sampled, areas[n + i])
        else:
            now = gamma_of(i, t, packets, starts, initial, areas[n:], mu, since, area)
            value = now - ((t - at) + (mu_area_at(t, since[i], area[i], a, b) - sampled))
        areas[i] = estimate_area(gamma_k, t_old, count, t_old if count > 0.0 else 0.0,
                                 areas[i], at)
        areas[n + i] = sampled
        packets[i, 0], packets[i, 1], packets[i, 2] = value, at, count + 1.0


def neighbourhood(rows, offsets, senders, n):
    """`rows` and their neighbours, increasing: the rows whose mu_i a broadcast of `rows`
    changes on an undirected graph."""
    marked = np.zeros(n, dtype=np.bool_)
    for m in range(len(rows)):
        i = rows[m]
        marked[i] = True
        for link in range(offsets[i], offsets[i + 1]):
            marked[senders[link]] = True
    return np.flatnonzero(marked)


def changed_among(rows, key, packets, dwells, silent, mu):
    """Those of `rows` whose foresight key changed, the key written anew (`changed_rows`
    over the rows an event can change)."""
    out = np.empty(len(rows), dtype=np.int64)
    found = 0
    for m in range(len(rows)):
        i = rows[m]
        if key_moved(key, i, packets, dwells, silent, mu):
            out[found] = i
            found += 1
    return out[:found]


def _gap(period, form, t_k, s, e):
    """The trigger's witness at s with e_i(s) = e: threshold - |e_i| (eq. 5), or the time
    left to t_k + period (a periodic protocol, period > 0)."""
    if period > 0.0:
        return t_k + period - s
    return threshold_and_rate(form, s)[0] - abs(e)


def _crossing(period, form, t, t_k, e, a, b):
    """Where the witness crossed zero, in [t_k, t]: the root of its tangent at t (de_i/dt
    = -(a + b t)), or t_k + period."""
    if period > 0.0:
        return t_k + period
    thr, rate = threshold_and_rate(form, t)
    w = thr - abs(e)
    slope = rate + math.copysign(1.0, e) * (a + b * t)
    return min(max(t - w / slope, t_k), t) if slope < 0.0 else t


def foresee_rows(rows, t, packets, areas, mu, since, area, silent, dwells, starts, c0,
                 big_a, c, o, restarts, period, offset, late, horizon, time, dated, exact,
                 form, flow):
    """Foresees each of `rows` afresh from t (`TriggeredBroadcaster._foresee` for a law
    with a closed form c0 + A exp(-c (t - o)), given per entry of `rows`, or a periodic
    protocol, period > 0) given per row, o + restarts t_k (`GroupThreshold.row_forms`):
    into `time`, `dated` (NaN: a crossing of the law's witness), `exact` and the march's
    `form` and `flow` (4, n). Returns the position in `rows` of
    one whose crossing was missed (dated more than `late` before t; its `dated` holds
    when), or -1."""
    n = len(starts)
    for m in range(len(rows)):
        i = rows[m]
        dated[i], exact[i] = math.nan, True
        if silent[i] != 0.0:
            time[i] = math.inf
            continue
        if packets[i, 2] == 0.0:
            time[i], dated[i] = max(starts[i], t) + offset, starts[i]
            continue
        t_k, a, b = packets[i, 1], mu[2 * i], mu[2 * i + 1]
        e = -((area[i] - areas[n + i]) + mu_integral(a, b, since[i], t))
        f = (c0[i], big_a[i], c[i], o[i] + restarts[i] * t_k)
        expiry = t_k + dwells[i]
        begin = t
        if expiry > t:
            if _gap(period, f, t_k, expiry, e - mu_integral(a, b, t, expiry)) <= 0.0:
                time[i], dated[i] = expiry + offset, expiry      # at the dwell's end
                continue
            begin = expiry
        elif _gap(period, f, t_k, t, e) <= 0.0:                  # holds now
            when = max(_crossing(period, f, t, t_k, e, a, b), expiry)
            time[i], dated[i] = t + offset, when
            if when < t - late:
                return m
            continue
        if period > 0.0:
            due = t_k + period
            time[i], dated[i] = (due if due <= horizon else math.inf) + offset, due
            continue
        time[i], exact[i] = march(f, begin, t, e, a, b, horizon, 1)
        form[0, i], form[1, i], form[2, i], form[3, i] = f
        flow[0, i], flow[1, i], flow[2, i], flow[3, i] = t, e, a, b
    return -1


def _law_gap(form, flow, m, end, s):
    """The law's witness at s of watched row m from its march state (its form and e_i's
    flow), not below the time left to the end of its dwell (`Watch._law_gap`)."""
    e = flow[1, m] - mu_integral(flow[2, m], flow[3, m], flow[0, m], s)
    f = (form[0, m], form[1, m], form[2, m], form[3, m])
    return max(threshold_and_rate(f, s)[0] - abs(e), end - s)


def watch_rows(soonest, margin, time, dated, exact, form, flow, packets, dwells):
    """The rows that are due (exact, nonzero, and within `margin` of the team's soonest
    foreseen broadcast), those watched at an instant known in advance first, as the witness needs
    them (`Watch`): (rows, timed, time, end of the dwell, form (4, m), flow (4, m),
    timers), where a row's timer is the time past which its witness is taken as <= 0 (its
    crossing foreseen; inf for the timed ones)."""
    timed = np.empty(len(time), dtype=np.int64)
    crossing = np.empty(len(time), dtype=np.int64)
    nt, nc = 0, 0
    for i in range(len(time)):
        if exact[i] and time[i] <= soonest + margin and time[i] < math.inf:
            if dated[i] == dated[i]:
                timed[nt] = i
                nt += 1
            else:
                crossing[nc] = i
                nc += 1
    rows = np.concatenate((timed[:nt], crossing[:nc]))
    m = nt + nc
    is_timed, times, ends = np.zeros(m, dtype=np.bool_), np.empty(m), np.empty(m)
    forms, flows, timers = np.zeros((4, m)), np.zeros((4, m)), np.full(m, math.inf)
    for w in range(m):
        i = rows[w]
        is_timed[w], times[w], ends[w] = w < nt, time[i], packets[i, 1] + dwells[i]
        for r in range(4):
            forms[r, w], flows[r, w] = form[r, i], flow[r, i]
        if w >= nt and _law_gap(forms, flows, w, ends[w], times[w]) <= 0.0:
            timers[w] = times[w]
    return rows, is_timed, times, ends, forms, flows, timers


def _watch_gap(t, w, is_timed, times, ends, forms, flows, timers):
    """The witness at t of watched row w (`watch_rows`; `Watch.gaps`)."""
    return times[w] - t if is_timed[w] else \
        min(_law_gap(forms, flows, w, ends[w], t), timers[w] - t)


def watch_gaps(t, is_timed, times, ends, forms, flows, timers):
    """The witness at t of each watched row."""
    out = np.empty(len(times))
    for w in range(len(times)):
        out[w] = _watch_gap(t, w, is_timed, times, ends, forms, flows, timers)
    return out


def watch_min(t, is_timed, times, ends, forms, flows, timers):
    """The least witness at t of the watched rows, inf if none."""
    least = math.inf
    for w in range(len(times)):
        least = min(least, _watch_gap(t, w, is_timed, times, ends, forms, flows, timers))
    return least


def crossings_of(rows, t, dated, packets, areas, mu, since, area, dwells, c0, big_a, c, o,
                 restarts, period):
    """Where each of `rows` (due now) crossed zero, at most t: the instant known in
    advance, or the root of the witness's tangent, not before the end of a dwell
    (`TriggeredBroadcaster._crossings`)."""
    n = len(dwells)
    out = np.empty(len(rows))
    for m in range(len(rows)):
        i = rows[m]
        when = dated[i]
        if when != when:
            t_k, a, b = packets[i, 1], mu[2 * i], mu[2 * i + 1]
            e = -((area[i] - areas[n + i]) + mu_integral(a, b, since[i], t))
            f = (c0[i], big_a[i], c[i], o[i] + restarts[i] * t_k)
            when = max(_crossing(period, f, t, t_k, e, a, b), t_k + dwells[i])
        out[m] = min(when, t)
    return out


def due_now(t, rows, is_timed, times, ends, forms, flows, timers, dated, packets, areas,
            mu, since, area, dwells, c0, big_a, c, o, restarts, period):
    """The watched rows (`watch_rows`) whose witness is <= 0 at t, and where each crossed
    zero (`crossings_of`)."""
    gaps = watch_gaps(t, is_timed, times, ends, forms, flows, timers)
    due = rows[gaps <= 0.0]
    return due, crossings_of(due, t, dated, packets, areas, mu, since, area, dwells, c0,
                             big_a, c, o, restarts, period)


def after_broadcast(rows, also, t, offsets, senders, degree, k, packets, areas, mu, since,
                    area, silent, dwells, starts, c0, big_a, c, o, restarts, period, offset,
                    late, horizon, steps, margin, time, dated, exact, form, flow, key):
    """What a broadcast of `rows` (sent already, `send_rows`) changes: the consensus of
    their neighbourhood (`ideal_consensus`) and the foresight of every row among those
    and `also` whose key changed (`foresee_rows`, `refine`). Returns (-1, the team's
    soonest foreseen broadcast), or (the row whose crossing was missed, inf)."""
    n = len(starts)
    touched = neighbourhood(rows, offsets, senders, n)
    ideal_consensus(touched, packets, areas, offsets, senders, degree, k, mu, since, area)
    if len(also):
        marked = np.zeros(n, dtype=np.bool_)
        marked[touched] = True
        marked[also] = True
        touched = np.flatnonzero(marked)
    changed = changed_among(touched, key, packets, dwells, silent, mu)
    missed = foresee_rows(changed, t, packets, areas, mu, since, area, silent, dwells,
                          starts, c0, big_a, c, o, restarts, period, offset, late, horizon,
                          time, dated, exact, form, flow)
    if missed >= 0:
        return changed[missed], math.inf
    return -1, refine(time, exact, form, flow, horizon, steps, margin)


def team_fields(x, n):
    """The fields of `team.TeamCoordination`'s state vector `x` of n rows, as views, in
    its order: packets (n, 3) (gamma_i(t_k), t_k, k), areas (2n: the own estimate's area
    at t_k | the integral of mu_i up to t_k), mu ([a_1, b_1, ...]), since (mu_i's date),
    area (the integral of mu_i up to it), dwell (in force), imposed (when a chattering
    dwell was, NaN: never), silent (1: the radio has failed), the foresight of each row
    (time, dated (NaN: a crossing of the law's witness), exact (1 or 0), the march's form
    and flow (4, n) and the key it was made from (6, n)), and soonest (1,): the team's
    soonest foreseen broadcast."""
    a = 0
    packets = x[a:a + 3 * n].reshape((n, 3))
    a += 3 * n
    areas = x[a:a + 2 * n]
    a += 2 * n
    mu = x[a:a + 2 * n]
    a += 2 * n
    rows = []
    for _ in range(8):
        rows.append(x[a:a + n])
        a += n
    form = x[a:a + 4 * n].reshape((4, n))
    a += 4 * n
    flow = x[a:a + 4 * n].reshape((4, n))
    a += 4 * n
    key = x[a:a + 6 * n].reshape((6, n))
    a += 6 * n
    return (packets, areas, mu, rows[0], rows[1], rows[2], rows[3], rows[4], rows[5],
            rows[6], rows[7], form, flow, key, x[a:a + 1])


TEAM_STATE_WIDTH = 29      # entries of `team_fields` per row (and one more: soonest)


def team_watch(x, n, margin):
    """`watch_rows` of the team's state `x`."""
    (packets, _, _, _, _, dwell, _, _, time, dated, exact, form, flow, _,
     soonest) = team_fields(x, n)
    return watch_rows(soonest[0], margin, time, dated, exact, form, flow, packets, dwell)


def team_due(x, n, t, rows, is_timed, times, ends, forms, flows, timers, c0, big_a, c, o,
             restarts, period):
    """`due_now` of the team's state `x`."""
    (packets, areas, mu, since, area, dwell, _, _, _, dated, _, _, _, _,
     _) = team_fields(x, n)
    return due_now(t, rows, is_timed, times, ends, forms, flows, timers, dated, packets,
                   areas, mu, since, area, dwell, c0, big_a, c, o, restarts, period)


def team_send(x, n, rows, when, t, starts, initial, also, offsets, senders, degree, k, c0,
              big_a, c, o, restarts, period, offset, late, horizon, steps, margin):
    """`send_rows` into the team's state `x` of those of `rows` whose radio works (dated
    `when`), then `after_broadcast` of them and `also`. Returns the rows sent, their dates
    and the row whose crossing was missed, or -1 (the soonest written)."""
    (packets, areas, mu, since, area, dwell, _, silent, time, dated, exact, form, flow, key,
     soonest) = team_fields(x, n)
    keep = np.empty(len(rows), dtype=np.bool_)
    for m in range(len(rows)):
        keep[m] = silent[rows[m]] == 0.0
    rows, when = rows[keep], when[keep]
    send_rows(rows, when, t, packets, areas, mu, since, area, starts, initial)
    missed, soonest[0] = after_broadcast(
        rows, also, t, offsets, senders, degree, k, packets, areas, mu, since, area, silent,
        dwell, starts, c0, big_a, c, o, restarts, period, offset, late, horizon, steps,
        margin, time, dated, exact, form, flow, key)
    return rows, when, missed


def for_links(n_links: int):
    """The row functions for a team of `n_links` links: from COMPILE_FROM_LINKS on those
    of `compiled_kernels()`, below it this module's own, plain."""
    return compiled_kernels() if n_links >= COMPILE_FROM_LINKS else sys.modules[__name__]


def compiled() -> bool:
    """Whether this process has compiled the functions of this module."""
    return compiled_kernels.cache_info().currsize > 0


@functools.cache
def compiled_kernels() -> types.SimpleNamespace:
    """This module's functions compiled by Numba (once a process, cached on disk), in a
    namespace of their own where each one's callees are the compiled ones: the module's
    functions stay plain, and a caller chooses by the table it holds (`for_links`)."""
    import numba
    f, flag, index = numba.float64, numba.boolean, numba.types.Array(numba.int64, 1, "C",
                                                                      readonly=True)
    vector, out = numba.types.Array(f, 1, "C", readonly=True), f[:]  # inputs, outputs
    table, out2 = numba.types.Array(f, 2, "C", readonly=True), f[:, :]
    index_out = numba.int64[:]
    rows_ro = numba.types.Array(numba.int64, 1, "A", readonly=True)
    flags_ro = numba.types.Array(flag, 1, "C", readonly=True)
    any_vector, state_table = numba.types.Array(f, 1, "A", readonly=True), f[:, ::1]
    form_t = numba.types.UniTuple(f, 4)
    wvec, wtab = f[::1], f[:, ::1]                          # the team's state, writable
    signatures = [
        ("estimate_area", f(f, f, f, f, f, f)),
        ("mu_integral", f(f, f, f, f)),
        ("mu_area_at", f(f, f, f, f, f)),
        ("gamma_since", f(f, f, f, f, f)),
        ("threshold_and_rate", numba.types.UniTuple(f, 2)(form_t, f)),
        ("gamma_of", f(numba.int64, f, table, any_vector, any_vector, any_vector, any_vector,
                       any_vector, any_vector)),
        ("gamma_rows", out(f, table, vector, vector, vector, vector, vector, vector)),
        ("error_flow", numba.void(table, vector, vector, vector, vector, out2)),
        ("error_of", f(table, numba.int64, f)),
        ("errors_at", out(f, table, index)),
        ("march", numba.types.Tuple((f, flag))(numba.types.UniTuple(f, 4), f, f, f, f, f, f,
                                               numba.int64)),
        ("key_moved", flag(out2, numba.int64, table, vector, vector, vector)),
        ("changed_rows", index_out(out2, table, vector, vector, vector, vector)),
        ("foresee_plain", index_out(index, f, table, vector, vector, table, vector, vector,
                                    vector, vector, f, out, out, flag[:], out2,
                                    out2)),
        ("refine", [f(out, flag[:], table, table, f, numba.int64, f),
                    f(wvec, wvec, table, table, f, numba.int64, f)]),
        ("ideal_inbox", numba.void(out, table, vector, index)),
        ("consensus_affine", numba.types.UniTuple(out, 3)(table, table, index, vector, f)),
        ("consensus_area", out(table, vector, table, index, vector, f, vector)),
        ("ideal_consensus", numba.void(rows_ro, table, vector, index, index, vector, f, wvec,
                                       wvec, wvec)),
        ("send_rows", numba.void(rows_ro, vector, f, state_table, wvec, vector, vector, vector,
                                 vector, vector)),
        ("neighbourhood", index_out(rows_ro, index, index, numba.int64)),
        ("changed_among", index_out(rows_ro, wtab, table, vector, vector, vector)),
        ("_gap", f(f, form_t, f, f, f)),
        ("_crossing", f(f, form_t, f, f, f, f, f)),
        ("foresee_rows", numba.int64(rows_ro, f, table, vector, vector, vector, vector, vector,
                                     vector, vector, vector, vector, vector, vector, vector, f,
                                     f, f, f, wvec, wvec, wvec, wtab, wtab)),
        ("_law_gap", f(table, table, numba.int64, f, f)),
        ("watch_rows", numba.types.Tuple((index_out, flag[:], wvec, wvec, wtab, wtab, wvec))(
            f, f, vector, vector, vector, table, table, table, vector)),
        ("_watch_gap", f(f, numba.int64, flags_ro, vector, vector, table, table, vector)),
        ("watch_gaps", out(f, flags_ro, vector, vector, table, table, vector)),
        ("watch_min", f(f, flags_ro, vector, vector, table, table, vector)),
        ("crossings_of", wvec(rows_ro, f, vector, table, vector, vector, vector, vector, vector,
                             vector, vector, vector, vector, vector, f)),
        ("due_now", numba.types.Tuple((index_out, wvec))(
            f, rows_ro, flags_ro, vector, vector, table, table, vector, vector, table, vector,
            vector, vector, vector, vector, vector, vector, vector, vector, vector, f)),
        ("after_broadcast", numba.types.Tuple((numba.int64, f))(
            rows_ro, rows_ro, f, index, index, vector, f, table, vector, wvec, wvec, wvec, vector,
            vector, vector, vector, vector, vector, vector, vector, f, f, f, f, numba.int64, f,
            wvec, wvec, wvec, wtab, wtab, wtab)),
        ("team_fields", None),
        ("team_watch", numba.types.Tuple((index_out, flag[:], wvec, wvec, wtab, wtab, wvec))(
            vector, numba.int64, f)),
        ("team_due", numba.types.Tuple((index_out, wvec))(
            vector, numba.int64, f, rows_ro, flags_ro, vector, vector, table, table, vector,
            vector, vector, vector, vector, vector, f)),
        ("team_send", numba.types.Tuple((index_out, wvec, numba.int64))(
            wvec, numba.int64, rows_ro, vector, f, vector, vector, rows_ro, index, index,
            vector, f, vector, vector, vector, vector, vector, f, f, f, f, numba.int64, f)),
    ]
    # callees first; flows' and packet's functions too, compiled under our names
    return compile_together(globals(), [name for name, _ in signatures], dict(signatures))
