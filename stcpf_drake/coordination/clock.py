"""The local mission time gamma_i of one UAV, eq. (2)."""
from __future__ import annotations

import math

from pydrake.symbolic import MakeVectorVariable, Variable
from pydrake.systems.framework import LeafSystem
from pydrake.systems.primitives import SymbolicVectorSystem


def declare_start_event(system: LeafSystem, t_start: float, callback):
    """Calls `callback(context, state)` once, at t = t_start exactly, or at
    initialization if t_start is 0 (when the mission of UAV i begins, t_1^i = t_start^i).

    Drake's Python LeafSystem has no one-shot timed event; a periodic event with an
    infinite period fires once, at its offset, and the Simulator steps there exactly.
    """
    if t_start > 0.0:
        system.DeclarePeriodicUnrestrictedUpdateEvent(math.inf, t_start, callback)
    else:
        system.DeclareInitializationUnrestrictedUpdateEvent(callback)


def mission_clock() -> SymbolicVectorSystem:
    """gamma_i, eq. (2): d gamma_i/dt = 0 before t_start, 1 + mu_i after.

    Drake's C++ SymbolicVectorSystem with state x = [gamma_i, D_i] and input
    r = `rate_affine` = started * [1, a, b] (from the consensus law, which holds the
    start mode; mu_i = a + b t):
        d gamma_i/dt = r0 + r1 + r2 t,   d D_i/dt = r1 + r2 t  (= mu_i once started),
    output x. D_i = integral of mu_i since t_start is the drift of gamma_i from
    t - t_start: it stays small however large gamma_i grows, so the broadcaster forms
    e_i from it at full precision. The integrand is affine in t between packets, so the
    integrator's steps are exact (RK2 and RK3 alike) and no Python runs at its stages.
    The output is x alone, so gamma_i does not feed through from mu_i (the continuous
    protocol closes the loop through it).
    """
    t, x, r = Variable("t"), MakeVectorVariable(2, "x"), MakeVectorVariable(3, "r")
    return SymbolicVectorSystem(time=t, state=x, input=r,
                                dynamics=[r[0] + r[1] + r[2] * t, r[1] + r[2] * t], output=x)
