"""The coordination's flows between two events, in closed form (eqs. 2, 4, 5, 13).

Between two events every packet a UAV holds is fixed, so mu_i (eq. 4) is affine in t
(each gamma-hat_j grows at rate 1), gamma_i (eq. 2) and e_i (eq. 13) are quadratic, every
threshold of `triggers.py` is c0 + A exp(-c (t - o)), and the dynamic law's internal
variable eta_i is a linear ODE forced by a polynomial. The integral of mu_i comes from
the areas the inbox entries carry (the consensus law's `mu_area`, `mu_area_at`), so the
clocks and the errors are closed forms of the packets held and their samples; the dynamic
law holds eta_i at its rows' last events (`FlowAnchors`). Each system evaluates these
functions at the time asked: its outputs, its witness, its foresight and the analysis of
a logged run use the same formulas.

Everything works on floats and numpy arrays of rows alike.
"""
from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import EventStatus, ValueProducer


def mu_at(mu_affine, t):
    """mu_i(t) from the coefficients [a, b] (mu_i = a + b t) of one row, or from (..., 2)
    arrays of them."""
    mu_affine = np.asarray(mu_affine)
    return mu_affine[..., 0] + mu_affine[..., 1] * t


def mu_integral(a, b, t_a, t_b):
    """The integral of mu_i = a + b t over [t_a, t_b] (exact: mu_i is affine there)."""
    return (t_b - t_a) * (a + 0.5 * b * (t_a + t_b))


def mu_area_at(t, since, area, a, b):
    """The integral of mu_i from 0 to t, from its value `area` at `since` (the consensus
    law's `mu_area` and `mu_since`) and mu_i = a + b t since then."""
    return area + mu_integral(a, b, since, t)


def gamma_since(t, g0, t0, w, w0):
    """gamma_i(t), eq. (2) after t_start, from gamma_i(t0) = g0, where w and w0 are the
    integrals of mu_i from 0 to t and to t0 (`mu_area_at`)."""
    return g0 + (t - t0) + (w - w0)


def gamma_rate_at(t, a, b, start):
    """d gamma_i/dt at t, eq. (2): 0 before t_start, 1 + mu_i after."""
    return np.where(t >= start, 1.0 + a + b * t, 0.0)


def error_at(s, t, e, a, b):
    """e_i(s) from e_i(t) = e while mu_i = a + b t: de_i/dt = -mu_i (eq. 13)."""
    return e - mu_integral(a, b, t, s)


def threshold_and_rate(form, s) -> tuple[float, float]:
    """The threshold c0 + A exp(-c (s - o)) of form = (c0, A, c, o) at s, and its rate."""
    c0, big_a, c, o = form
    ex = big_a * math.exp(-c * (s - o))
    return c0 + ex, -c * ex


# -- the dynamic law's internal variable -------------------------------------------------

_INVERSE_FACTORIALS = [1.0 / math.factorial(k) for k in range(32)]


def _phi(k_max: int, z):
    """phi_1(z) ... phi_k_max(z) of exponential integrators, phi_k(z) = sum_j z^j/(j+k)!,
    for z <= 0 (arrays). Where |z| < 1: phi_k_max by its series (25 terms reach
    round-off), then phi_k = z phi_{k+1} + 1/k! downwards; elsewhere the recurrence
    phi_{k+1} = (phi_k - 1/k!) / z upwards from phi_0 = e^z. Each direction is the
    stable one there."""
    z = np.asarray(z, dtype=float)
    small = np.abs(z) < 1.0
    zs = np.where(small, z, 0.0)
    zl = np.where(small, -1.0, z)
    up = [np.exp(zl)]
    for k in range(1, k_max + 1):
        up.append((up[-1] - _INVERSE_FACTORIALS[k - 1]) / zl)
    down = np.zeros_like(zs)
    for j in range(24, -1, -1):                 # Horner
        down = down * zs + _INVERSE_FACTORIALS[j + k_max]
    series = [down]
    for k in range(k_max - 1, 0, -1):
        series.append(zs * series[-1] + _INVERSE_FACTORIALS[k])
    series.reverse()
    return [np.where(small, low, high) for low, high in zip(series, up[1:])]


def q_coefficients(gap0, slope, row, n):
    """q_i(t0 + u) = c0 + c1 u + c2 u^2 with q_i = 1/4 sum_{j in N_i} (gamma-hat_i -
    gamma-hat_j)^2, from each link's gap gamma-hat_i - gamma-hat_j at t0 (`gap0`), its
    rate (`slope`: 0, or +-1 while only one of the two has sent) and receiving `row`."""
    return np.array([0.25 * np.bincount(row, gap0 * gap0, n),
                     0.5 * np.bincount(row, gap0 * slope, n),
                     0.25 * np.bincount(row, slope * slope, n)])


def eta_at(t, t0, eta0, e0, a, b, q, *, beta, delta, sigma):
    """eta_i(t) of the dynamic law, d eta_i/dt = -beta eta_i + delta (sigma q_i - e_i^2),
    from eta_i(t0) = eta0, e_i(t0) = e0, mu_i = a + b t and q_i(t0 + u) = q[0] + q[1] u
    + q[2] u^2 (`q_coefficients`): the forcing is a polynomial of degree 4 in u, so
    eta_i(t0 + u) = eta0 e^{-beta u} + delta sum_m p_m m! u^{m+1} phi_{m+1}(-beta u)."""
    u = np.asarray(t - t0, dtype=float)
    m = a + b * t0                             # mu_i at the anchor
    p = [sigma * q[0] - e0 * e0,               # sigma q - e^2, e = e0 - m u - b u^2 / 2
         sigma * q[1] + 2.0 * e0 * m,
         sigma * q[2] - (m * m - e0 * b),
         -m * b,
         -0.25 * b * b]
    phis = _phi(5, -beta * u)
    forced = sum(p[k] * math.factorial(k) * u ** (k + 1) * phis[k] for k in range(5))
    return eta0 * np.exp(-beta * u) + delta * forced


# -- anchors: where a system's rows were at their last event ------------------------------

def anchor_rows(anchors, rows):
    """(t0, a, b, values) of `rows` of the anchors (t0, a, b, values (width, n))."""
    t0, a, b, values = anchors
    return t0[rows], a[rows], b[rows], values[:, rows]


_DID_NOTHING = EventStatus.DidNothing()   # what most steps' commits return, made once


class FlowAnchors:
    """A system's rows at their last event, in one discrete state: per row the anchor
    time t0, the key the flow was computed from (mu_i's coefficients [a, b], and mu_i's
    date where the flow depends on more than mu_i), then the values at t0 (`values0`'s
    rows).

    A broadcast or a delivery changes mu_i in an unrestricted update of another system,
    and the change is dated (the consensus law's `mu_since`). Until this system's anchor
    moves, `get` gives the flow anchored anew at that date: the values there under the
    old flow, and mu_i's new coefficients (`moved`). A per-step unrestricted update
    commits that to state at the next step (at the same time, before time moves on), so
    there is never more than one change pending; at the other steps it does nothing, and
    Drake then writes no state: the plant's discrete update at every step of a transport
    recomputes nothing of the coordination.

    `moved(context, rows, since, old)` gives the new values of `rows` at their new
    anchors `since` from the old layout `old` (a (3 + width, n) view, see `split`)."""

    def __init__(self, system, n: int, values0, mu_port, since_port, moved, *,
                 dated_key: bool = False):
        self._n, self._mu, self._since, self._moved = n, mu_port, since_port, moved
        self._key = 3 if dated_key else 2
        x0 = np.concatenate([np.zeros(n), np.zeros(self._key * n),
                             np.asarray(values0, dtype=float).reshape(-1)])
        self.index = system.DeclareDiscreteState(x0)
        state = system.discrete_state_ticket(self.index)
        self._current = system.DeclareCacheEntry(
            "flow anchors", ValueProducer(
                allocate=lambda: AbstractValue.Make(np.zeros(len(x0))),
                calc=lambda context, value: value.set_value(self._calc(context))),
            {state, mu_port.ticket(), since_port.ticket()})
        self.ticket = self._current.ticket()
        system.DeclarePerStepUnrestrictedUpdateEvent(self._commit)
        system.DeclareInitializationUnrestrictedUpdateEvent(self._commit)

    def split(self, x) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(t0, a, b, values (width, n)) of an anchor vector."""
        n, k = self._n, self._key
        return x[:n], x[n:3 * n:2], x[n + 1:3 * n:2], x[(1 + k) * n:].reshape(-1, n)

    def get(self, context):
        """(t0, a, b, values) of the flow now, the change of mu_i pending included."""
        return self.split(self._current.Eval(context))

    def current(self, context) -> np.ndarray:
        """The anchor vector of the flow now (a copy to write into state)."""
        return self._current.Eval(context).copy()

    def _key_now(self, context) -> np.ndarray:
        mu = self._mu.Eval(context)
        return mu if self._key == 2 else np.concatenate([mu, self._since.Eval(context)])

    def _calc(self, context) -> np.ndarray:
        x = context.get_discrete_state(self.index).value()
        n = self._n
        key = self._key_now(context)
        changed = key != x[n:(1 + self._key) * n]
        if not changed.any():
            return x
        rows = np.flatnonzero(changed[0:2 * n:2] | changed[1:2 * n:2]
                              | (changed[2 * n:] if self._key == 3 else False))
        old = self.split(x)
        since = np.maximum(self._since.Eval(context)[rows], old[0][rows])
        values = self._moved(context, rows, since, old)
        new = x.copy()
        new[rows] = since
        new[n:(1 + self._key) * n] = key
        self.split(new)[3][:, rows] = values
        return new

    def _commit(self, context, state):
        """Writes the pending change into `state`, unless the state already holds mu_i's
        present key (nothing changed, or a broadcast of this system wrote it anew)."""
        n, k = self._n, self._key
        held = state.get_discrete_state().get_vector(self.index).value()[n:(1 + k) * n]
        current = self._current.Eval(context)
        if np.array_equal(current[n:(1 + k) * n], held):
            return _DID_NOTHING
        state.get_mutable_discrete_state(self.index).SetFromVector(current)
        return EventStatus.Succeeded()



def continuous_protocol(edges, starts, k, times) -> np.ndarray:
    """gamma_i(t) of the continuous protocol, eq. (3), at `times` (T,), as (n, T): from
    gamma(0) = 0, d gamma/dt = S (1 - k L gamma), S the diagonal of the UAVs started
    (t >= t_start^i), L the Laplacian of the unweighted `edges` (m, 2) of 0-based rows.

    Between two starts S is fixed and the ODE of the started rows P linear with a constant
    input (a waiting UAV's gamma is 0): gamma_P' = 1 - k L_PP gamma_P. Each such phase is
    solved exactly, the cheaper of two ways: the series sum_m h^m/m! A^(m-1) (A gamma + b),
    A = -k S L, b = S 1, summed to round-off on steps of h |A| <= 1 with the powers of A
    taken edge by edge (a sparse team, a short phase), or the modes of the symmetric L_PP
    (a dense team, the long phase after the last start). Exact where an integrator is only
    accurate: the comparison of Fig. 4, and the integrator's test."""
    starts = np.asarray(starts, dtype=float)
    edges = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    times = np.asarray(times, dtype=float)
    n = len(starts)
    head, tail = edges[:, 0], edges[:, 1]
    degree = (np.bincount(head, minlength=n) + np.bincount(tail, minlength=n)).astype(float)
    step = 1.0 / max(2.0 * abs(k) * float(degree.max(initial=0.0)), 1.0)

    def laplacian(x):
        return degree * x - np.bincount(head, x[tail], n) - np.bincount(tail, x[head], n)

    def series(gamma, started, h):
        term = h * started * (1.0 - k * laplacian(gamma))
        increment, m = term.copy(), 1
        while np.max(np.abs(term)) > 1e-17 * max(1.0, np.max(np.abs(gamma))):
            m += 1
            term = (-k * h / m) * started * laplacian(term)
            increment += term
        return gamma + increment

    dense = []      # L, made once if a phase is solved by its modes

    def modal(gamma, rows, offsets):
        """gamma at each of `offsets` (s after the phase begins) from the modes of L_PP."""
        if not dense:
            dense.append(np.diag(degree))
            np.add.at(dense[0], (head, tail), -1.0)
            np.add.at(dense[0], (tail, head), -1.0)
        rate, modes = np.linalg.eigh(dense[0][np.ix_(rows, rows)])
        z0, forcing = modes.T @ gamma[rows], modes.T @ np.ones(len(rows))
        out = np.repeat(gamma[:, None], len(offsets), axis=1)
        for column, tau in enumerate(offsets):
            x = k * rate * tau
            grown = np.where(x != 0.0, -np.expm1(-x) / np.where(x != 0.0, x, 1.0), 1.0) * tau
            out[rows, column] = modes @ (np.exp(-x) * z0 + grown * forcing)
        return out

    out = np.zeros((n, len(times)))
    horizon = times.max(initial=0.0)
    cuts = np.unique(np.concatenate([[0.0], starts[(starts > 0.0) & (starts < horizon)],
                                     [horizon]]))
    gamma = np.zeros(n)
    for begin, end in zip(cuts[:-1], cuts[1:]):
        inside = np.flatnonzero((times > begin) & (times <= end))
        started = starts <= begin
        rows = np.flatnonzero(started)
        marched = np.ceil((end - begin) / step) * 20 * (2 * len(edges) + n)
        if len(rows) and float(len(rows)) ** 3 + 2.0 * len(inside) * len(rows) ** 2 < marched:
            values = modal(gamma, rows, np.append(times[inside], end) - begin)
            out[:, inside], gamma = values[:, :-1], values[:, -1]
            continue
        t, weights = begin, started.astype(float)
        for target in np.append(times[inside], end):
            while t < target:
                h = min(step, target - t)
                gamma = series(gamma, weights, h)
                t = t + h if target - t > step else target
            out[:, times == target] = gamma[:, None]
    return out
