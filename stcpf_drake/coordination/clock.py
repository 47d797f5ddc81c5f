"""The local mission time gamma_i of one UAV, eq. (2)."""
from __future__ import annotations

from pydrake.systems.framework import (LeafSystem, UnrestrictedUpdateEvent,
                                       WitnessFunctionDirection)

from .consensus import mu_at, mu_integral


def start_witness(system: LeafSystem, t_start: float, callback):
    """A witness w = t - t_start that calls `callback(context, event, state)`
    when the mission of UAV i begins (t_1^i = t_start^i)."""
    return system.MakeWitnessFunction(
        "mission start", WitnessFunctionDirection.kNegativeThenNonNegative,
        lambda context: context.get_time() - t_start,
        UnrestrictedUpdateEvent(callback))


class MissionClock(LeafSystem):
    """gamma_i, eq. (2): d gamma/dt = 0 before t_start, 1 + mu_i after.

    The start is a mode in discrete state (`started`), switched by a witness
    on t - t_start, so the integrator never steps over the kink. The
    Simulator fires the witness a little after t_start (within its isolation
    window); the start event then sets gamma_i to the integral of 1 + mu_i
    from t_start, so the clock runs from t_start exactly.

    Input `mu_affine` (mu_i(t) = a + b t, from the consensus law); outputs
    `gamma` and `started` (0 or 1).
    """

    def __init__(self, t_start: float):
        super().__init__()
        self._t_start = float(t_start)
        gamma = self.DeclareContinuousState(1)
        self._started = self.DeclareDiscreteState(1)
        self._mu = self.DeclareVectorInputPort("mu_affine", 2)
        self.DeclareStateOutputPort("gamma", gamma)
        self.DeclareStateOutputPort("started", self._started)
        self.DeclareInitializationUnrestrictedUpdateEvent(self._initialize)
        self._start = start_witness(self, self._t_start, self._on_start)

    def _initialize(self, context, state):
        state.get_mutable_discrete_state(self._started).SetAtIndex(
            0, float(context.get_time() >= self._t_start))

    def _on_start(self, context, event, state):
        t = context.get_time()
        state.get_mutable_discrete_state(self._started).SetAtIndex(0, 1.0)
        state.get_mutable_continuous_state().get_mutable_vector().SetAtIndex(
            0, (t - self._t_start) + mu_integral(self._mu.Eval(context), self._t_start, t))

    def DoGetWitnessFunctions(self, context):
        return [] if context.get_discrete_state(self._started).GetAtIndex(0) else [self._start]

    def DoCalcTimeDerivatives(self, context, derivatives):
        rate = 0.0
        if context.get_discrete_state(self._started).GetAtIndex(0):
            rate = 1.0 + mu_at(self._mu.Eval(context), context.get_time())
        derivatives.get_mutable_vector().SetAtIndex(0, rate)
