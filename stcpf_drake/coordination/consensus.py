"""The discrete consensus law of a group of UAVs, eq. (4)."""
from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem

from .group import Group
from .packet import ARRIVAL, COUNT, ENTRY_SIZE, GAMMA_K, PACKET_SIZE, T_K


class ConsensusLaw(LeafSystem):
    """mu_i = -k sum_j l_ij gamma-hat_j(t), eq. (4), for every UAV i of a group, on an
    unweighted graph: mu_i = -k (l_ii gamma-hat_i - sum_{j in N_i} gamma-hat_j).

    The sum includes j = i: UAV i uses the estimate of its own last broadcast
    (`own_packets`), not its true gamma_i. `inbox` holds, link by link in the team's CSR
    order, the packet each UAV of the group has from each neighbour.

    gamma-hat_j(t) = gamma_j(t_k) + (t - t_k) grows at rate 1 once UAV j has sent a
    packet and is 0 before, so between two packets mu_i is affine in t. The output
    `mu_affine` = [a_1, b_1, a_2, b_2, ...] gives mu_i(t) = a_i + b_i t; it depends on the
    packets only, so Drake recomputes it when a packet changes, not at every integrator
    stage. With continuously fresh packets this is eq. (3).

    The output `mu_since` dates each row's mu_i: the latest time stamp among the packets
    it is made of (the UAV's own t_k, each neighbour's arrival). A packet is applied at
    the event that sends or delivers it, up to an isolation window after its time stamp;
    the clocks and errors take mu_i's change from this date, as the exact solution does.
    """

    def __init__(self, group: Group, k: float):
        super().__init__()
        self._k, self._n = float(k), group.n
        self._degree = np.asarray(group.degrees, dtype=float)
        self._row = np.asarray(group.link_row)
        self._own = self.DeclareVectorInputPort("own_packets", PACKET_SIZE * group.n)
        self._inbox = self.DeclareVectorInputPort("inbox", ENTRY_SIZE * group.n_links)
        self.DeclareVectorOutputPort(
            "mu_affine", 2 * group.n, self._calc_mu_affine,
            prerequisites_of_calc={self._own.ticket(), self._inbox.ticket()})
        self.DeclareVectorOutputPort(
            "mu_since", group.n, self._calc_mu_since,
            prerequisites_of_calc={self._own.ticket(), self._inbox.ticket()})

    def _calc_mu_since(self, context, output):
        own = self._own.Eval(context)
        inbox = self._inbox.Eval(context)
        since = np.where(own[COUNT::PACKET_SIZE] > 0.0, own[T_K::PACKET_SIZE], -np.inf)
        heard = inbox[COUNT::ENTRY_SIZE] > 0.0
        np.maximum.at(since, self._row[heard], inbox[ARRIVAL::ENTRY_SIZE][heard])
        output.SetFromVector(since)

    def _calc_mu_affine(self, context, output):
        own = self._own.Eval(context)
        inbox = self._inbox.Eval(context)
        # gamma-hat_j(t) = sent_j ((gamma_k - t_k) + t): collect intercepts and slopes.
        sent = own[COUNT::PACKET_SIZE] > 0.0
        heard = inbox[COUNT::ENTRY_SIZE] > 0.0
        offsets = (inbox[GAMMA_K::ENTRY_SIZE] - inbox[T_K::ENTRY_SIZE]) * heard
        mu = np.empty(2 * self._n)
        mu[0::2] = self._degree * (own[GAMMA_K::PACKET_SIZE] - own[T_K::PACKET_SIZE]) * sent \
            - np.bincount(self._row, offsets, self._n)
        mu[1::2] = self._degree * sent - np.bincount(self._row, heard, self._n)
        output.SetFromVector(-self._k * mu)
