"""The packet a UAV broadcasts, (gamma_i(t_k), t_k, k), and an inbox entry.

gamma_i(t_k) is the local mission time at the k-th broadcast, t_k its time and k the
broadcast count (0: nothing sent yet). A receiver's inbox holds, per link, the packet it
has from that neighbour and the time it arrived (t_k on the ideal network).
"""
from __future__ import annotations

import numpy as np

PACKET_SIZE = 3
GAMMA_K, T_K, COUNT = range(PACKET_SIZE)
ENTRY_SIZE = 4
ARRIVAL = 3


def estimate(gamma_k, t_k, count, t):
    """gamma-hat_j(t) = gamma_j(t_k) + (t - t_k), or 0 before the first packet (eq. 4).

    Works on numpy arrays (a logged packet series, a group's packets) as well as floats.
    """
    if np.ndim(count) == 0 and np.ndim(gamma_k) == 0:
        return gamma_k + (t - t_k) if count > 0 else 0.0
    return np.where(np.asarray(count) > 0, gamma_k + (t - t_k), 0.0)
