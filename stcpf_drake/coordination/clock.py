"""The local mission times gamma_i of a group of UAVs, eqs. (2) and (3)."""
from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import (BasicVector, LeafSystem, NumericParameterIndex,
                                       UnrestrictedUpdateEvent, ValueProducer,
                                       WitnessFunctionDirection)

from .flows import gamma_rate_at, mu_integral
from .group import Group
from .packet import PACKET_SIZE


class MissionClocks(LeafSystem):
    """gamma_i, eq. (2): d gamma_i/dt = 0 before t_start_i, 1 + mu_i after, for every UAV
    of a group. Inputs `mu_affine` (mu_i = a_i + b_i t), `mu_since` and `mu_area` (the
    integral of mu_i, from the consensus law), `packets` and `sampled_area` (UAV i's last
    broadcast (gamma_i(t_k), t_k, k) and the integral of mu_i up to t_k, held by its
    broadcaster); outputs `gamma`, `started` and `gamma_rate` (d gamma_i/dt now).

    No continuous state, and no state that moves when a packet comes: gamma_i(t) =
    gamma_i(t_k) + (t - t_k) + the integral of mu_i from t_k, in closed form from the
    sample the broadcaster holds (before the first packet, from gamma_i = `initial`
    (parameter, 0 by default) at t_start). The clocks integrate eq. (2) exactly,
    whichever way the Simulator is driven.
    """

    def __init__(self, group: Group):
        super().__init__()
        self._kernels = group.kernels
        self._starts = np.asarray(group.start_times, dtype=float)
        n = group.n
        self._mu = self.DeclareVectorInputPort("mu_affine", 2 * n)
        self._since = self.DeclareVectorInputPort("mu_since", n)
        self._area = self.DeclareVectorInputPort("mu_area", n)
        self._packets = self.DeclareVectorInputPort("packets", PACKET_SIZE * n)
        self._sampled = self.DeclareVectorInputPort("sampled_area", n)
        self._initial = self.DeclareNumericParameter(BasicVector(np.zeros(n)))
        flow = {self.time_ticket(),
                self.numeric_parameter_ticket(NumericParameterIndex(self._initial))} | {
            port.ticket() for port in (self._mu, self._since, self._area, self._packets,
                                       self._sampled)}
        self._gamma = self.DeclareVectorOutputPort(
            "gamma", n, lambda context, output: output.SetFromVector(self.gamma(context)),
            prerequisites_of_calc=flow)
        self._started = self.DeclareVectorOutputPort(
            "started", BasicVector(n), lambda context, output: output.SetFromVector(
                (context.get_time() >= self._starts).astype(float)),
            prerequisites_of_calc={self.time_ticket()})
        self._gamma_rate = self.DeclareVectorOutputPort(
            "gamma_rate", n, lambda context, output: output.SetFromVector(self._rate(context)),
            prerequisites_of_calc={self.time_ticket(), self._mu.ticket()})

    def get_mu_affine_input_port(self):
        return self._mu

    def get_mu_since_input_port(self):
        return self._since

    def get_mu_area_input_port(self):
        return self._area

    def get_packets_input_port(self):
        return self._packets

    def get_sampled_area_input_port(self):
        return self._sampled

    def get_gamma_output_port(self):
        return self._gamma

    def get_started_output_port(self):
        return self._started

    def get_gamma_rate_output_port(self):
        return self._gamma_rate

    def gamma(self, context) -> np.ndarray:
        """gamma_i of every row at the context's time (`kernels.gamma_rows`)."""
        return self._kernels.gamma_rows(
            context.get_time(), self._packets.Eval(context).reshape(-1, PACKET_SIZE),
            self._starts, context.get_numeric_parameter(self._initial).value(),
            *(port.Eval(context) for port in (self._sampled, self._mu, self._since,
                                                self._area)))

    def set_initial_gamma(self, context, gamma):
        """Sets gamma_i before t_start (parameter `initial`; eq. (2) takes 0)."""
        context.get_mutable_numeric_parameter(self._initial).SetFromVector(gamma)

    def _rate(self, context) -> np.ndarray:
        mu = self._mu.Eval(context)
        return gamma_rate_at(context.get_time(), mu[0::2], mu[1::2], self._starts)


class ContinuousMissionClocks(LeafSystem):
    """gamma_i under continuous communication, eq. (3): d gamma_i/dt = 0 before
    t_start_i, 1 + mu_i after, where mu_i = -k_c sum_j l_ij gamma_j is fresh at every
    instant (a true linear ODE, so gamma is continuous state here). Input `mu_affine`
    (from the consensus law on continuously fresh packets); outputs `gamma`, `started` and
    `gamma_rate` (d gamma_i/dt now).

    Continuous state gamma; discrete state `started`, switched by a witness on the
    group's next start, t_start - t, so the integrator never steps over the kink of
    eq. (2). The witness fires up to one isolation window after t_start; the start then
    fills in gamma_i = integral of (1 + mu_i) from t_start, so the clock is exact
    whichever way the Simulator is driven. A start at t = 0 is an initialization event.
    """

    def __init__(self, group: Group, offset: float):
        super().__init__()
        self._starts = np.asarray(group.start_times, dtype=float)
        self._offset = float(offset)
        n = group.n
        self._mu = self.DeclareVectorInputPort("mu_affine", 2 * n)
        gamma = self.DeclareContinuousState(n)
        self._started = self.DeclareDiscreteState(n)
        self._gamma_out = self.DeclareStateOutputPort("gamma", gamma)
        self._started_out = self.DeclareStateOutputPort("started", self._started)
        # d gamma_i/dt = r0_i + r1_i t: changes with mu and the starts only
        self._coefficients = self.DeclareCacheEntry(
            "rate coefficients", ValueProducer(
                allocate=lambda: AbstractValue.Make(np.zeros((2, n))),
                calc=lambda context, value: value.set_value(self._calc_coefficients(context))),
            {self._mu.ticket(), self.discrete_state_ticket(self._started)})
        self._gamma_rate = self.DeclareVectorOutputPort(
            "gamma_rate", n, lambda context, output: output.SetFromVector(self._rate(context)),
            prerequisites_of_calc={self.time_ticket(), self._coefficients.ticket()})
        # the next start of a UAV still waiting (inf: all have started)
        self._next_start = self.DeclareCacheEntry(
            "next start", ValueProducer(
                allocate=lambda: AbstractValue.Make(0.0),
                calc=lambda context, value: value.set_value(float(np.min(
                    self._starts, where=self._waiting(context), initial=np.inf)))),
            {self.discrete_state_ticket(self._started)})
        self.DeclareInitializationUnrestrictedUpdateEvent(self._start)
        self._start_witness = self.MakeWitnessFunction(
            "eq. (2) start", WitnessFunctionDirection.kPositiveThenNonPositive,
            self._time_to_start, UnrestrictedUpdateEvent(
                lambda context, event, state: self._start(context, state)))
        self._watched = [self._start_witness]

    def get_mu_affine_input_port(self):
        return self._mu

    def get_gamma_output_port(self):
        return self._gamma_out

    def get_started_output_port(self):
        return self._started_out

    def get_gamma_rate_output_port(self):
        return self._gamma_rate

    def _waiting(self, context) -> np.ndarray:
        return context.get_discrete_state(self._started).value() == 0.0

    def _calc_coefficients(self, context) -> np.ndarray:
        mu = self._mu.Eval(context).reshape(-1, 2)
        started = context.get_discrete_state(self._started).value()
        return np.array([started * (1.0 + mu[:, 0]), started * mu[:, 1]])

    def _rate(self, context) -> np.ndarray:
        r = self._coefficients.Eval(context)
        return r[0] + r[1] * context.get_time()

    def _time_to_start(self, context) -> float:
        return self._next_start.Eval(context) + self._offset - context.get_time()

    def _start(self, context, state):
        t = context.get_time()
        due = np.flatnonzero(self._waiting(context) & (self._starts <= t))
        if not len(due):
            return
        mu = self._mu.Eval(context).reshape(-1, 2)[due]
        started = state.get_mutable_discrete_state(self._started).get_mutable_value()
        started[due] = 1.0
        gamma = state.get_mutable_continuous_state().get_mutable_vector()
        starts = self._starts[due]
        for row, value in zip(due, (t - starts) + mu_integral(mu[:, 0], mu[:, 1], starts, t)):
            gamma.SetAtIndex(int(row), value)

    def DoCalcTimeDerivatives(self, context, derivatives):
        derivatives.SetFromVector(self._rate(context))

    def DoGetWitnessFunctions(self, context):
        # Asked after every event: the start witness while a UAV waits.
        return self._watched if self._next_start.Eval(context) < np.inf else []
