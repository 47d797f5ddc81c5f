"""The record of a group's broadcasts, and what it tells: a chattering UAV, a missed
crossing."""
from __future__ import annotations

import math

import numpy as np


class MissedBroadcast(RuntimeError):
    """A trigger found already past without its broadcast: a crossing nobody watched."""


class BroadcastRecord:
    """Every broadcast (t_k, gamma_i(t_k)) of the UAVs of a group, row by row.

    Drake deep-copies abstract state at every unrestricted update, which would make each
    event's cost grow with the length of the run. So this record is an append-only store
    that the copies of a Context's state share (its deep copy is itself), and the length
    of row i that a Context sees is its own packet count k_i (discrete state). Appending
    where another Context has already appended beyond its count forks a private copy, so
    a fresh Context is a fresh run.
    """

    def __init__(self, n: int, capacity: int = 16):
        self._data = [np.empty((capacity, 2)) for _ in range(n)]
        self._length = [0] * n

    def __deepcopy__(self, memo):
        return self

    def rows(self, i: int, count: int) -> np.ndarray:
        """The (count, 2) broadcasts (t_k, gamma_k) of row i, as a copy."""
        return self._data[i][:int(count)].copy()

    def time(self, i: int, k: int) -> float:
        """t_k of row i's broadcast number k (0-based)."""
        return float(self._data[i][k, 0])

    def appended(self, i: int, counts, t_k: float, gamma_k: float) -> "BroadcastRecord":
        """This record (or a fork of it, for a Context that branched off) with one more
        broadcast of row i; `counts` are the packet counts the Context has."""
        count = int(counts[i])
        record = self
        if self._length[i] != count:
            record = BroadcastRecord(0)
            record._data = [d[:max(2 * int(c), 16)].copy() for d, c in zip(self._data, counts)]
            record._length = [int(c) for c in counts]
        data = record._data[i]
        if count == len(data):
            data = record._data[i] = np.concatenate([data, np.empty_like(data)])
        data[count] = (t_k, gamma_k)
        record._length[i] = count + 1
        return record


def chattering(record: BroadcastRecord, row: int, count: int, burst: int, window: float):
    """(t, span) where the last `burst` + 1 of the `count` broadcasts of row `row` span
    less than `window` s up to t (more than max_rate * window within it), else None."""
    if not count > burst:
        return None
    t = record.time(row, count - 1)
    span = t - record.time(row, count - 1 - burst)
    return (t, span) if span < window else None


def chattering_message(uav: int, burst: int, span: float, t: float, max_rate: float,
                       threshold: float | None) -> str:
    """Why a run stopped on a chattering UAV, and what to do (`threshold` None: a law
    without one, the dynamic law)."""
    rate = burst / span if span > 0 else math.inf
    there = "" if threshold is None else f"; the threshold there is {float(threshold):.3g}"
    return (f"UAV {uav} is chattering: {burst + 1} broadcasts within {span:.3g} s up to "
            f"t = {t:.6f} s ({rate:.0f} per second, above coordination.chattering.max_rate "
            f"= {max_rate:g}){there}. Set "
            "coordination.chattering.action: dwell to go on under a minimum inter-event "
            "time, or choose a Zeno-free law (coordination.trigger: !RestartingClock).")
