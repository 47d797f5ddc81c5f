"""Threshold laws written as a user would, against stcpf_drake.coordination.triggers'
protocol `ThresholdLaw` (see tests/test_user_laws.py)."""
import math

import numpy as np


class RestartingClock:
    """alpha / sqrt(l_ii) exp(-beta (t - t_k) / 2), the built-in restarting_clock, given by
    its values and a bound on its rate: its steepest descent is at t = t_k."""

    def __init__(self, alpha, beta):
        self.alpha, self.beta = alpha, beta

    def threshold(self, t, t_k, view):
        return self.alpha / math.sqrt(view.degree) * math.exp(-0.5 * self.beta * (t - t_k))

    def min_rate(self, t_k, view):
        return -0.5 * self.beta * self.alpha / math.sqrt(view.degree)


class RestartingClockScanned(RestartingClock):
    """The same by its values alone: the foresight scans it."""

    min_rate = None
    scan_step = 1e-3


class Mixed:
    """Dimarogonas, Frazzoli & Johansson 2012 style: c0 + sigma |z_i|, z_i = sum_{j in N_i}
    (gamma-hat_i - gamma-hat_j) the disagreement UAV i sees from the packets it holds
    (affine in t between two packets, so the threshold falls no faster than
    sigma |dz_i/dt|)."""

    uses_packets = True

    def __init__(self, c0, sigma):
        self.c0, self.sigma = c0, sigma

    def threshold(self, t, t_k, view):
        return self.c0 + self.sigma * np.abs(view.disagreement(t))

    def min_rate(self, t_k, view):
        return -self.sigma * abs(view.disagreement_rate())


class NoThreshold:
    """Not a law: it has no threshold method."""

    def __init__(self, c0):
        self.c0 = c0


class Raises:
    """A law that raises once t passes `after`."""

    def __init__(self, after):
        self.after = after

    def threshold(self, t, t_k, view):
        if t > self.after:
            raise ZeroDivisionError("the law divides by zero")
        return 0.1

    def min_rate(self, t_k, view):
        return 0.0


class NaNAfter(Raises):
    """A law that gives NaN once t passes `after`."""

    def threshold(self, t, t_k, view):
        return math.nan if t > self.after else 0.1


class NarrowDip:
    """1, but for a dip to `floor` `at` s after each broadcast, `width` s wide (a Gaussian):
    a crossing far narrower than the scan step, which only the bound on the rate finds."""

    def __init__(self, at, width, floor):
        self.at, self.width, self.floor = at, width, floor

    def threshold(self, t, t_k, view):
        x = (np.asarray(t) - t_k - self.at) / self.width
        return 1.0 - (1.0 - self.floor) * np.exp(-x * x)

    def min_rate(self, t_k, view):
        return -(1.0 - self.floor) * math.sqrt(2.0 / math.e) / self.width
