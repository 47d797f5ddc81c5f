"""The local mission time gamma_i of one UAV, eq. (2)."""
from __future__ import annotations

import math

from pydrake.symbolic import MakeVectorVariable, Variable
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import Demultiplexer, SymbolicVectorSystem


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


class ClockMode(LeafSystem):
    """The mode of eq. (2): gamma_i holds before t_start and runs at 1 + mu_i after.

    Discrete state `started` (0 or 1), switched by a timed event at t_start, so
    the integrator never steps over the kink. Input `mu_affine` (mu_i(t) = a + b t,
    from the consensus law); outputs `started`, `rate_affine` = started * [1, a, b],
    the coefficients of d gamma_i/dt = r0 + r1 + r2 t, which change with a packet or
    the mode only (so Drake computes them then, not at every integrator stage), and
    `gamma_rate`, d gamma_i/dt now.
    """

    def __init__(self, t_start: float):
        super().__init__()
        self._started = self.DeclareDiscreteState(1)
        self._mu = self.DeclareVectorInputPort("mu_affine", 2)
        self.DeclareStateOutputPort("started", self._started)
        modes = {self._mu.ticket(), self.discrete_state_ticket(self._started)}
        rates = self.DeclareVectorOutputPort(
            "rate_affine", 3, self._calc_rate_affine, prerequisites_of_calc=modes)
        self.DeclareVectorOutputPort(
            "gamma_rate", 1, lambda context, output: output.SetAtIndex(0, self._rate(
                rates.Eval(context), context.get_time())),
            prerequisites_of_calc=modes | {self.time_ticket()})
        declare_start_event(self, float(t_start), self._on_start)

    @staticmethod
    def _rate(r, t):
        return r[0] + r[1] + r[2] * t

    def _on_start(self, context, state):
        state.get_mutable_discrete_state(self._started).SetAtIndex(0, 1.0)

    def _calc_rate_affine(self, context, output):
        if context.get_discrete_state(self._started).GetAtIndex(0):
            a, b = self._mu.Eval(context)
            output.SetFromVector([1.0, a, b])
        else:
            output.SetZero()


class MissionClock(Diagram):
    """gamma_i, eq. (2): d gamma_i/dt = 0 before t_start, 1 + mu_i after.

    A Diagram of the `mode` (`ClockMode`) and the `integrator`, Drake's C++
    SymbolicVectorSystem with state x = [gamma_i, D_i] and input r = `rate_affine`:
        d gamma_i/dt = r0 + r1 + r2 t,   d D_i/dt = r1 + r2 t  (= mu_i once started),
    output x. D_i = integral of mu_i since t_start is the drift of gamma_i from
    t - t_start: it stays small however large gamma_i grows, so the broadcaster forms
    e_i from it at full precision. The integrand is affine in t between packets, so
    the integrator's steps are exact (RK2 and RK3 alike), and no Python runs at
    integrator stages. The output is x alone, so gamma_i does not feed through from
    mu_i (the continuous protocol closes the loop through it).

    Input `mu_affine`; outputs `gamma`, `drift` (D_i), `gamma_rate`, `started`.
    """

    def __init__(self, t_start: float):
        super().__init__()
        builder = DiagramBuilder()
        mode = builder.AddNamedSystem("mode", ClockMode(t_start))
        t, x, r = Variable("t"), MakeVectorVariable(2, "x"), MakeVectorVariable(3, "r")
        integrator = builder.AddNamedSystem("integrator", SymbolicVectorSystem(
            time=t, state=x, input=r, dynamics=[r[0] + r[1] + r[2] * t, r[1] + r[2] * t],
            output=x))
        outputs = builder.AddNamedSystem("outputs", Demultiplexer(2))
        builder.Connect(mode.GetOutputPort("rate_affine"), integrator.get_input_port())
        builder.Connect(integrator.get_output_port(), outputs.get_input_port())
        builder.ExportInput(mode.GetInputPort("mu_affine"), "mu_affine")
        builder.ExportOutput(outputs.get_output_port(0), "gamma")
        builder.ExportOutput(outputs.get_output_port(1), "drift")
        builder.ExportOutput(mode.GetOutputPort("gamma_rate"), "gamma_rate")
        builder.ExportOutput(mode.GetOutputPort("started"), "started")
        builder.BuildInto(self)
