"""The discrete consensus law of a group of UAVs, eq. (4)."""
from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem, ValueProducer

from .group import Group
from .packet import ENTRY_SIZE, PACKET_SIZE


class ConsensusLaw(LeafSystem):
    """mu_i = -k sum_j l_ij gamma-hat_j(t), eq. (4), for every UAV i of a group, on an
    unweighted graph: mu_i = -k (l_ii gamma-hat_i - sum_{j in N_i} gamma-hat_j).

    The sum includes j = i: UAV i uses the estimate of its own last broadcast
    (`own_packets`, with `own_areas`, the area of that estimate, `packet.estimate_area`),
    not its true gamma_i. `inbox` holds, link by link in the team's CSR order, the entry
    each UAV of the group has from each neighbour.

    gamma-hat_j(t) = gamma_j(t_k) + (t - t_k) grows at rate 1 once UAV j has sent a
    packet and is 0 before, so between two packets mu_i is affine in t. Outputs, each
    changing with the packets only (Drake recomputes them when a packet changes, not at
    every step):
    - `mu_affine` = [a_1, b_1, a_2, b_2, ...]: mu_i(t) = a_i + b_i t;
    - `mu_since`: the latest time stamp among the packets mu_i is made of (the UAV's own
      t_k, each neighbour's arrival; 0 before any);
    - `mu_area`: the integral of mu_i from 0 to mu_since, from the entries' areas, so
      that the integral to any later t is `flows.mu_area_at`, exact.
    With continuously fresh packets this is eq. (3).
    """

    def __init__(self, group: Group, k: float):
        super().__init__()
        self._k, self._n = float(k), group.n
        self._degree = np.asarray(group.degrees, dtype=float)
        self._row = np.asarray(group.link_row, dtype=np.int64)
        self._kernels = group.kernels
        self._own = self.DeclareVectorInputPort("own_packets", PACKET_SIZE * group.n)
        self._own_areas = self.DeclareVectorInputPort("own_areas", group.n)
        self._inbox = self.DeclareVectorInputPort("inbox", ENTRY_SIZE * group.n_links)
        packets = {self._own.ticket(), self._inbox.ticket()}
        flow = self.DeclareCacheEntry(
            "mu flow", ValueProducer(
                allocate=lambda: AbstractValue.Make(np.zeros((3, group.n))),
                calc=lambda context, value: value.set_value(self._calc_flow(context))),
            packets)
        self._mu_affine, self._mu_since = (self.DeclareVectorOutputPort(
            name, (2 if name == "mu_affine" else 1) * group.n,
            lambda context, output, rows=rows: output.SetFromVector(
                flow.Eval(context)[rows].T.reshape(-1)),
            prerequisites_of_calc={flow.ticket()})
            for name, rows in (("mu_affine", slice(0, 2)), ("mu_since", 2)))
        self._flow = flow
        self._mu_area = self.DeclareVectorOutputPort(
            "mu_area", group.n, lambda context, output: output.SetFromVector(
                self._calc_area(context)),
            prerequisites_of_calc={flow.ticket(), self._own_areas.ticket()})

    def get_own_packets_input_port(self):
        return self._own

    def get_own_areas_input_port(self):
        return self._own_areas

    def get_inbox_input_port(self):
        return self._inbox

    def get_mu_affine_output_port(self):
        return self._mu_affine

    def get_mu_since_output_port(self):
        return self._mu_since

    def get_mu_area_output_port(self):
        return self._mu_area

    def _tables(self, context) -> tuple[np.ndarray, np.ndarray]:
        """The own packets (n, 3) and the inbox (L, 5), read-only views of the inputs."""
        return (self._own.EvalBasicVector(context).get_value().reshape(-1, PACKET_SIZE),
                self._inbox.EvalBasicVector(context).get_value().reshape(-1, ENTRY_SIZE))

    def _calc_flow(self, context) -> np.ndarray:
        """Rows a_i, b_i and mu_since_i (`kernels.consensus_affine`)."""
        return np.array(self._kernels.consensus_affine(*self._tables(context), self._row,
                                                       self._degree, self._k))

    def _calc_area(self, context) -> np.ndarray:
        """-k sum_j l_ij (the area of gamma-hat_j - s up to mu_since_i), sum_j l_ij = 0
        (`kernels.consensus_area`)."""
        own, inbox = self._tables(context)
        return self._kernels.consensus_area(
            own, self._own_areas.EvalBasicVector(context).get_value(), inbox, self._row,
            self._degree, self._k, self._flow.Eval(context)[2])
