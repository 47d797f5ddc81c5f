"""The local mission time gamma_i of one UAV, eq. (2)."""
from __future__ import annotations

import math

from pydrake.systems.framework import LeafSystem

from .consensus import mu_at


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


class MissionClock(LeafSystem):
    """gamma_i, eq. (2): d gamma/dt = 0 before t_start, 1 + mu_i after.

    The start is a mode in discrete state (`started`), switched by a timed
    event at t_start, so the integrator never steps over the kink.

    Input `mu_affine` (mu_i(t) = a + b t, from the consensus law); outputs
    `gamma`, `started` (0 or 1) and `gamma_rate` (d gamma_i / dt).
    """

    def __init__(self, t_start: float):
        super().__init__()
        self._t_start = float(t_start)
        gamma = self.DeclareContinuousState(1)
        self._started = self.DeclareDiscreteState(1)
        self._mu = self.DeclareVectorInputPort("mu_affine", 2)
        self.DeclareStateOutputPort("gamma", gamma)
        self.DeclareStateOutputPort("started", self._started)
        self.DeclareVectorOutputPort(
            "gamma_rate", 1, lambda context, output: output.SetAtIndex(0, self._rate(context)),
            prerequisites_of_calc={self.time_ticket(), self._mu.ticket(),
                                   self.discrete_state_ticket(self._started)})
        declare_start_event(self, self._t_start, self._on_start)

    def _on_start(self, context, state):
        state.get_mutable_discrete_state(self._started).SetAtIndex(0, 1.0)

    def _rate(self, context) -> float:
        if context.get_discrete_state(self._started).GetAtIndex(0):
            return 1.0 + mu_at(self._mu.Eval(context), context.get_time())
        return 0.0

    def DoCalcTimeDerivatives(self, context, derivatives):
        derivatives.get_mutable_vector().SetAtIndex(0, self._rate(context))
