"""The communication network between the broadcasters and the consensus laws."""
from __future__ import annotations

import functools

import numpy as np
from pydrake.systems.framework import (LeafSystem, UnrestrictedUpdateEvent,
                                       WitnessFunctionDirection)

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


PENDING = 8                     # packets in flight per link, at most
SLOT = 4                        # deliver time, gamma_k, t_k, count


class LossyNetwork(LeafSystem):
    """A network with per-link delay and loss between the broadcasters and the consensus
    laws. Every packet of sender j to receiver i is, independently per link, lost with
    probability `loss` (or as a Gilbert-Elliott chain decides, `burst`), or delivered
    `delay` + U[0, jitter) seconds after its time stamp t_k. The draws are a pure function
    of (seed, j, i, packet count), so a run is reproducible and a packet's fate can be
    replayed from the broadcast log (`fate`).

    The receiver keeps the newest packet it has (by count): one that arrives after a newer
    one is discarded. It extrapolates with the packet's own time stamp,
    gamma-hat_j(t) = gamma_j(t_k) + (t - t_k), which needs no clock correction.

    State per link: the packet held, the last count seen, the Gilbert-Elliott state and up
    to PENDING packets in flight. A per-step update records what was sent and commits what
    arrived; a witness on the next arrival ends a step there (output `next_delivery`,
    for the run loop's step hints). With no delay and no loss the inboxes are exactly the
    ideal network's.
    """

    def __init__(self, graph: CommunicationGraph, *, delay: float = 0.0, jitter: float = 0.0,
                 loss: float = 0.0, burst=None, seed: int = 0):
        super().__init__()
        self._delay, self._jitter, self._loss, self._burst, self._seed = \
            delay, jitter, loss, burst, seed
        self._senders = [self.DeclareVectorInputPort(f"uav{j}_packet", PACKET_SIZE)
                         for j in range(1, graph.n + 1)]
        self._links = [(j, i) for i in range(1, graph.n + 1) for j in graph.neighbours(i)]
        n_links = len(self._links)
        self._held = self.DeclareDiscreteState(PACKET_SIZE * n_links)
        self._seen = self.DeclareDiscreteState(n_links)
        self._chain = self.DeclareDiscreteState(n_links)
        self._pending = self.DeclareDiscreteState(np.tile(
            np.array([np.inf, 0.0, 0.0, 0.0]), PENDING * n_links))
        for i in range(1, graph.n + 1):
            links = [k for k, (_, r) in enumerate(self._links) if r == i]
            self.DeclareVectorOutputPort(
                f"uav{i}_inbox", PACKET_SIZE * len(links),
                lambda context, output, links=links: output.SetFromVector(np.concatenate(
                    [self._received(context, k) for k in links]) if links else []))
        self.DeclareVectorOutputPort(
            "next_delivery", 1, lambda context, output: output.SetAtIndex(
                0, self._next_delivery(context)))
        self.DeclarePerStepUnrestrictedUpdateEvent(self._update)
        self._arrival = self.MakeWitnessFunction(
            "packet arrival", WitnessFunctionDirection.kPositiveThenNonPositive,
            lambda context: min(self._next_delivery(context) - context.get_time(), 1e9),
            UnrestrictedUpdateEvent(lambda context, event, state: self._update(context, state)))

    @functools.lru_cache(maxsize=65536)
    def fate(self, sender: int, receiver: int, count: int, chain: int):
        """(lost, delay, chain state after) of packet `count` from `sender` to `receiver`,
        given the link's Gilbert-Elliott state before it."""
        u = np.random.default_rng([self._seed, sender, receiver, count]).random(3)
        if self._burst is None:
            after, p_loss = 0, self._loss
        else:
            b = self._burst
            after = (1 if u[0] < b.p_good_to_bad else 0) if chain == 0 else \
                (0 if u[0] < b.p_bad_to_good else 1)
            p_loss = b.loss_bad if after else b.loss_good
        return bool(u[1] < p_loss), self._delay + self._jitter * u[2], after

    def _current(self, context, k):
        """The sender's packet on link k if it is newer than anything recorded, with its
        arrival time (inf if lost)."""
        j, i = self._links[k]
        packet = self._senders[j - 1].Eval(context)
        if packet[2] <= context.get_discrete_state(self._seen).GetAtIndex(k):
            return None
        chain = int(context.get_discrete_state(self._chain).GetAtIndex(k))
        lost, delay, _ = self.fate(j, i, int(packet[2]), chain)
        return packet, (np.inf if lost else packet[1] + delay)

    def _slots(self, context, k):
        pending = context.get_discrete_state(self._pending).value()
        return pending[SLOT * PENDING * k:SLOT * PENDING * (k + 1)].reshape(PENDING, SLOT)

    def _received(self, context, k) -> np.ndarray:
        t = context.get_time()
        best = context.get_discrete_state(self._held).value()[PACKET_SIZE * k:PACKET_SIZE * (k + 1)]
        for slot in self._slots(context, k):
            if slot[0] <= t and slot[3] > best[2]:
                best = slot[1:]
        current = self._current(context, k)
        if current is not None and current[1] <= t and current[0][2] > best[2]:
            best = current[0]
        return np.array(best)

    def _next_delivery(self, context) -> float:
        t, soonest = context.get_time(), np.inf
        for k in range(len(self._links)):
            times = self._slots(context, k)[:, 0]
            later = times[times > t]
            if len(later):
                soonest = min(soonest, later.min())
            current = self._current(context, k)
            if current is not None and current[1] > t:
                soonest = min(soonest, current[1])
        return soonest

    def _update(self, context, state):
        t = context.get_time()
        held = state.get_mutable_discrete_state(self._held)
        seen = state.get_mutable_discrete_state(self._seen)
        chain = state.get_mutable_discrete_state(self._chain)
        pending = state.get_mutable_discrete_state(self._pending)
        slots_all = pending.value().copy().reshape(-1, PENDING, SLOT)
        for k, (j, i) in enumerate(self._links):
            slots = slots_all[k]
            packet = self._senders[j - 1].Eval(context)
            if packet[2] > seen.GetAtIndex(k):
                lost, delay, after = self.fate(j, i, int(packet[2]), int(chain.GetAtIndex(k)))
                seen.SetAtIndex(k, packet[2])
                chain.SetAtIndex(k, after)
                if not lost:
                    free = int(np.argmax(slots[:, 0])) if np.isinf(slots[:, 0]).any() \
                        else int(np.argmin(slots[:, 3]))
                    slots[free] = [packet[1] + delay, *packet]
            box = held.value()[PACKET_SIZE * k:PACKET_SIZE * (k + 1)].copy()
            for slot in slots:
                if slot[0] <= t:
                    if slot[3] > box[2]:
                        box = slot[1:].copy()
                    slot[:] = [np.inf, 0.0, 0.0, 0.0]
            for m in range(PACKET_SIZE):
                held.SetAtIndex(PACKET_SIZE * k + m, box[m])
        pending.SetFromVector(slots_all.reshape(-1))

    def DoGetWitnessFunctions(self, context):
        return [self._arrival]
