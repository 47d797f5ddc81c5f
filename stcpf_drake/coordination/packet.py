"""The packet a UAV broadcasts, (gamma_i(t_k), t_k, k), and an inbox entry.

gamma_i(t_k) is the local mission time at the k-th broadcast, t_k its time and k the
broadcast count (0: nothing sent yet). A receiver's inbox holds, per link, the packet it
has from that neighbour, the time it arrived (t_k on the ideal network) and the area of
what the receiver has heard of that neighbour until then (`estimate_area`): the history
that eq. (4)'s integral needs, so that no system has to move an anchor when a packet
comes.
"""
from __future__ import annotations

import numpy as np

PACKET_SIZE = 3
GAMMA_K, T_K, COUNT = range(PACKET_SIZE)
ENTRY_SIZE = 5
ARRIVAL, AREA = 3, 4
LANDING = 1e-13   # how far past a crossing a foresight lands, relative to max(1, t)


def estimate(gamma_k, t_k, count, t):
    """gamma-hat_j(t) = gamma_j(t_k) + (t - t_k), or 0 before the first packet (eq. 4).

    Works on numpy arrays (a logged packet series, a group's packets) as well as floats.
    """
    if np.ndim(count) == 0 and np.ndim(gamma_k) == 0:
        return gamma_k + (t - t_k) if count > 0 else 0.0
    return np.where(np.asarray(count) > 0, gamma_k + (t - t_k), 0.0)


def estimate_area(gamma_k, t_k, count, since, area, t):
    """The area of an estimate's lead over time, the integral of gamma-hat_j(s) - s from
    0 to t, from its value `area` at `since` (the packet's arrival, at or after t_k), the
    packet (gamma_k, t_k, count) held since then: gamma-hat_j - s is the constant
    gamma_k - t_k after the first packet and -s before.

    With eq. (4) on an unweighted graph, sum_j l_ij (gamma-hat_j - s) = sum_j l_ij
    gamma-hat_j, so the integral of mu_i is -k sum_j l_ij of these areas, each of the size
    of a lag times the time (not of gamma squared). Floats or numpy arrays (and Numba's
    compiled loops, `kernels`)."""
    sent = count > 0.0
    return area + (t - since) * (sent * (gamma_k - t_k) - (1.0 - sent) * 0.5 * (t + since))
