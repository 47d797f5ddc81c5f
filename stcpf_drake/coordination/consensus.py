"""The discrete consensus law of one UAV, eq. (4), driving its mission clock (eq. 2)."""
from __future__ import annotations

from pydrake.systems.framework import LeafSystem

from .clock import declare_start_event
from .packet import COUNT, GAMMA_K, PACKET_SIZE, T_K


def mu_at(mu_affine, t):
    """mu_i(t) from the `mu_affine` output [intercept, slope]."""
    return mu_affine[0] + mu_affine[1] * t


def mu_integral(mu_affine, t_a, t_b):
    """The integral of mu_i over [t_a, t_b] (exact: mu_i is affine there)."""
    return (t_b - t_a) * (mu_affine[0] + 0.5 * mu_affine[1] * (t_a + t_b))


class ConsensusLaw(LeafSystem):
    """mu_i = -k sum_j l_ij gamma-hat_j(t), eq. (4), on an unweighted graph:
    mu_i = -k (l_ii gamma-hat_i - sum_{j in N_i} gamma-hat_j).

    The sum includes j = i: UAV i uses the estimate of its own last broadcast
    (`own_packet`), not its true gamma_i. `inbox` holds the packets received
    from the neighbours, in increasing id order.

    gamma-hat_j(t) = gamma_j(t_k) + (t - t_k) grows at rate 1 once UAV j has
    sent a packet and is 0 before, so between two packets mu_i is affine in t.
    The output `mu_affine` = [a, b] gives mu_i(t) = a + b t; it depends on the
    packets only, so Drake recomputes it when a packet changes, not at every
    integrator stage. With continuously fresh packets this is eq. (3).

    The law drives the mission clock from t_start on, eq. (2): discrete state
    `started` (0 or 1), switched by a timed event at t_start exactly (so the
    integrator never steps over the kink), and outputs `rate_affine` =
    started * [1, a, b], the coefficients of d gamma_i/dt = r0 + r1 + r2 t, and
    `gamma_rate`, d gamma_i/dt now.
    """

    def __init__(self, k: float, degree: int, t_start: float = 0.0):
        super().__init__()
        self._k = float(k)
        self._degree = degree
        self._own = self.DeclareVectorInputPort("own_packet", PACKET_SIZE)
        self._inbox = self.DeclareVectorInputPort("inbox", PACKET_SIZE * degree)
        packets = {self._own.ticket(), self._inbox.ticket()}
        mu = self.DeclareVectorOutputPort(
            "mu_affine", 2, self._calc_mu_affine, prerequisites_of_calc=packets)
        self._started = self.DeclareDiscreteState(1)
        self.DeclareStateOutputPort("started", self._started)
        modes = packets | {self.discrete_state_ticket(self._started)}
        rates = self.DeclareVectorOutputPort(
            "rate_affine", 3, lambda context, output: self._calc_rate_affine(
                context, mu.Eval(context), output), prerequisites_of_calc=modes)
        self.DeclareVectorOutputPort(
            "gamma_rate", 1, lambda context, output: output.SetAtIndex(0, self._rate(
                rates.Eval(context), context.get_time())),
            prerequisites_of_calc=modes | {self.time_ticket()})
        declare_start_event(self, float(t_start), lambda context, state: state
                            .get_mutable_discrete_state(self._started).SetAtIndex(0, 1.0))

    @staticmethod
    def _rate(r, t):
        """d gamma_i/dt from the `rate_affine` coefficients: started (1 + mu_i(t))."""
        return r[0] + mu_at(r[1:], t)

    def _calc_rate_affine(self, context, mu, output):
        if context.get_discrete_state(self._started).GetAtIndex(0):
            output.SetFromVector([1.0, mu[0], mu[1]])
        else:
            output.SetZero()

    def _calc_mu_affine(self, context, output):
        own = self._own.Eval(context)
        inbox = self._inbox.Eval(context)
        # gamma-hat_j(t) = sent_j * ((gamma_k - t_k) + t): collect intercept and slope.
        intercept = slope = 0.0
        if own[COUNT] > 0:
            intercept = self._degree * (own[GAMMA_K] - own[T_K])
            slope = float(self._degree)
        for j in range(0, PACKET_SIZE * self._degree, PACKET_SIZE):
            if inbox[j + COUNT] > 0:
                intercept -= inbox[j + GAMMA_K] - inbox[j + T_K]
                slope -= 1.0
        output.SetFromVector([-self._k * intercept, -self._k * slope])

