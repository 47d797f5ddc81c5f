"""The communication network between the broadcasters and the consensus laws."""
from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem

from ..graph import CommunicationGraph
from .packet import PACKET_SIZE


class IdealNetwork(LeafSystem):
    """The ideal network of the paper: every packet arrives at once, none is lost.

    Inputs `uav{j}_packet`; outputs `uav{i}_inbox`, the packets of UAV i's
    neighbours in increasing id order. Each inbox depends on its senders'
    packets only, so Drake recomputes it when a packet changes.
    """

    def __init__(self, graph: CommunicationGraph):
        super().__init__()
        senders = [self.DeclareVectorInputPort(f"uav{j}_packet", PACKET_SIZE)
                   for j in range(1, graph.n + 1)]
        for i in range(1, graph.n + 1):
            ports = [senders[j - 1] for j in graph.neighbours(i)]
            self.DeclareVectorOutputPort(
                f"uav{i}_inbox", PACKET_SIZE * len(ports),
                lambda context, output, ports=ports: output.SetFromVector(
                    np.concatenate([port.Eval(context) for port in ports])),
                prerequisites_of_calc={port.ticket() for port in ports})
