"""Groups of UAVs: which UAVs one set of coordination systems holds, and the team's links.

Every coordination system works on a group of UAVs, the way a MultibodyPlant holds every
body: a group of one is the paper's per-UAV diagram, a group of the whole team is one
system per role. The team's links run from each sender j to each receiver i of the
undirected graph, in CSR order: receiver by receiver (increasing ids), senders increasing.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from ..graph import CommunicationGraph
from . import kernels


@dataclasses.dataclass(frozen=True)
class TeamLinks:
    """The directed links j -> i of the graph in CSR order. `receiver`, `sender`: 1-based
    ids per link; `offsets[i - 1]:offsets[i]` are the links into UAV i."""

    receiver: np.ndarray
    sender: np.ndarray
    offsets: np.ndarray

    @classmethod
    def of(cls, graph: CommunicationGraph) -> "TeamLinks":
        receiver, sender, offsets = [], [], [0]
        for i in range(1, graph.n + 1):
            for j in graph.neighbours(i):
                receiver.append(i)
                sender.append(j)
            offsets.append(len(receiver))
        return cls(np.array(receiver, dtype=int), np.array(sender, dtype=int),
                   np.array(offsets, dtype=int))

    def __len__(self) -> int:
        return len(self.receiver)


@dataclasses.dataclass(frozen=True)
class Group:
    """The UAVs `uavs` (1-based ids, increasing and contiguous) held by one set of
    coordination systems named `name`, with what those systems need of the team:
    their start times, degrees l_ii, and the links into them (a contiguous slice of the
    team's CSR links) with each link's receiver as a row of the group."""

    name: str
    uavs: np.ndarray
    start_times: np.ndarray
    degrees: np.ndarray
    links: slice              # into TeamLinks
    link_row: np.ndarray      # the group row of each link's receiver
    link_sender: np.ndarray   # 1-based sender id of each link
    team_links: int           # the team's links: its size decides `kernels`

    @property
    def n(self) -> int:
        return len(self.uavs)

    @property
    def n_links(self) -> int:
        return len(self.link_row)

    @property
    def kernels(self):
        """The row functions the group's systems call (`kernels.for_links` of the team's
        links: compiled for a large team, whatever the group)."""
        return kernels.for_links(self.team_links)

    def rows(self, uav: int) -> int:
        """The row of UAV `uav` (1-based id) in this group."""
        return int(uav - self.uavs[0])


def make_groups(graph: CommunicationGraph, start_times, layout: str) -> list[Group]:
    """One group per UAV (`per_uav`, named uav1 ... uavN) or one for the team (`team`)."""
    links = TeamLinks.of(graph)
    starts = np.asarray(start_times, dtype=float)
    degrees = graph.degrees
    spans = [(i, i + 1, f"uav{i + 1}") for i in range(graph.n)] if layout == "per_uav" \
        else [(0, graph.n, "team")]
    groups = []
    for first, last, name in spans:
        a, b = links.offsets[first], links.offsets[last]
        groups.append(Group(name=name, uavs=np.arange(first + 1, last + 1),
                            start_times=starts[first:last], degrees=degrees[first:last],
                            links=slice(int(a), int(b)),
                            link_row=links.receiver[a:b] - (first + 1),
                            link_sender=links.sender[a:b], team_links=len(links)))
    return groups
