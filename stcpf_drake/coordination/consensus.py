"""The discrete consensus law of one UAV, eq. (4)."""
from __future__ import annotations

from pydrake.systems.framework import LeafSystem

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
    """

    def __init__(self, k: float, degree: int):
        super().__init__()
        self._k = float(k)
        self._degree = degree
        self._own = self.DeclareVectorInputPort("own_packet", PACKET_SIZE)
        self._inbox = self.DeclareVectorInputPort("inbox", PACKET_SIZE * degree)
        self.DeclareVectorOutputPort(
            "mu_affine", 2, self._calc_mu_affine,
            prerequisites_of_calc={self._own.ticket(), self._inbox.ticket()})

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
