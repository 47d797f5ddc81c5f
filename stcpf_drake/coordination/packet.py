"""The packet a UAV broadcasts: (gamma_i(t_k), t_k, k).

gamma_i(t_k) is the local mission time at the k-th broadcast, t_k its time
and k the broadcast count (0: nothing sent yet).
"""
from __future__ import annotations

import numpy as np

PACKET_SIZE = 3
GAMMA_K, T_K, COUNT = range(PACKET_SIZE)


def estimate(gamma_k, t_k, count, t):
    """gamma-hat_j(t) = gamma_j(t_k) + (t - t_k), or 0 before the first packet (eq. 4).

    Works on numpy arrays (a logged packet series) as well as floats.
    """
    if np.ndim(count) == 0:
        return gamma_k + (t - t_k) if count > 0 else 0.0
    return np.where(np.asarray(count) > 0, gamma_k + (t - t_k), 0.0)
