"""The communication network between the broadcasters and the consensus laws.

The network takes each group's `{group}_packets` and gives each group its
`{group}_inbox`: for every link j -> i into the group (the team's CSR order, see
`group.py`), the packet i holds from j and the time it arrived.
"""
from __future__ import annotations

import functools

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import (EventStatus, LeafSystem, UnrestrictedUpdateEvent,
                                       WitnessFunctionDirection)

from .group import Group, TeamLinks
from .packet import (AREA, ARRIVAL, COUNT, ENTRY_SIZE, GAMMA_K, PACKET_SIZE, T_K,
                     estimate_area)


class _Senders:
    """Where each UAV's packet comes in: the input port of its group and its row there;
    with `areas`, also the area of each UAV's own estimate (`{group}_estimate_area`)."""

    def __init__(self, system: LeafSystem, groups: list[Group], areas: bool = False):
        self.ports = [system.DeclareVectorInputPort(f"{g.name}_packets", PACKET_SIZE * g.n)
                      for g in groups]
        self.area_ports = [system.DeclareVectorInputPort(f"{g.name}_estimate_area", g.n)
                           for g in groups] if areas else []
        self.port_of = np.concatenate([np.full(g.n, k) for k, g in enumerate(groups)])
        self.row_of = np.concatenate([np.arange(g.n) for g in groups])
        self.index = {g.name: k for k, g in enumerate(groups)}

    def tickets(self, uavs) -> set:
        groups = set(self.port_of[np.asarray(uavs) - 1])
        return {ports[k].ticket() for k in groups
                for ports in (self.ports, self.area_ports) if ports}

    def packets(self, context, uavs=None) -> np.ndarray:
        """(len(uavs), 3) packets of the given 1-based ids (all UAVs if None), or where the
        team's packets come in one port all of them, a read-only view of it."""
        return self._rows(context, self.ports, PACKET_SIZE, uavs)

    def areas(self, context, uavs=None) -> np.ndarray:
        """The own estimates' areas of the given 1-based ids (all UAVs if None), or where
        they come in one port all of them."""
        return self._rows(context, self.area_ports, 1, uavs).reshape(-1)

    def gathered(self, context, uavs) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(packets, areas, index): tables of the packets (m, 3) and areas (NaN without
        area ports) holding those of the 1-based ids `uavs`, and each id's row in them;
        where the team's packets come in one port, read-only views of it."""
        # one port: the whole tables, indexed; else the rows of `uavs`, in order
        rows, index = (None, np.asarray(uavs, dtype=np.int64) - 1) if len(self.ports) == 1 \
            else (uavs, np.arange(len(uavs), dtype=np.int64))
        packets = self.packets(context, rows)
        areas = self.areas(context, rows) if self.area_ports else np.full(len(packets), np.nan)
        return packets, areas, index

    def _rows(self, context, ports, width, uavs) -> np.ndarray:
        if len(ports) == 1:           # a read-only view of the port: every UAV's row
            return ports[0].EvalBasicVector(context).get_value().reshape(-1, width)
        ids = np.arange(1, len(self.port_of) + 1) if uavs is None else np.asarray(uavs)
        return np.array([ports[self.port_of[j - 1]].Eval(context).reshape(
            -1, width)[self.row_of[j - 1]] for j in ids]).reshape(-1, width)


class _Network(LeafSystem):
    """The ports both networks give the wiring, per group (by its name): the packets (and,
    where the network takes them, the senders' own estimates' areas) in, the inbox out;
    and the next delivery foreseen, where packets travel."""

    def get_packets_input_port(self, group: str):
        return self._senders.ports[self._senders.index[group]]

    def get_estimate_area_input_port(self, group: str):
        """None where the receivers' areas are not the senders' (packets that travel)."""
        ports = self._senders.area_ports
        return ports[self._senders.index[group]] if ports else None

    def get_inbox_output_port(self, group: str):
        return self._inboxes[group]

    def get_next_delivery_output_port(self):
        """None where every packet is in the inbox at once."""
        return self._delivery_port


class IdealNetwork(_Network):
    """The ideal network of the paper: every packet arrives at once, none is lost.

    Each inbox depends on its senders' packets only, so Drake recomputes it when one of
    them changes; an entry's arrival time is the packet's own t_k, and what the receiver
    has heard of the sender is what the sender itself estimates: the entry's area is the
    sender's `estimate_area`. With `areas` False (continuous communication, eq. 3,
    where no sender holds one) the areas are NaN.
    """

    def __init__(self, groups: list[Group], areas: bool = True):
        super().__init__()
        self._senders = _Senders(self, groups, areas=areas)
        self._kernels = groups[0].kernels
        self._inboxes = {g.name: self.DeclareVectorOutputPort(
            f"{g.name}_inbox", ENTRY_SIZE * g.n_links,
            lambda context, output, g=g: self._kernels.ideal_inbox(
                output.get_mutable_value(), *self._senders.gathered(context, g.link_sender)),
            prerequisites_of_calc=self._senders.tickets(g.link_sender) or
            {self.nothing_ticket()}) for g in groups}
        self._delivery_port = None


class InFlight:
    """The packets on their way, as rows (arrival, link, gamma_k, t_k, k) by arrival.

    Immutable, so that the deep copies Drake makes of abstract state at every
    unrestricted update cost nothing however many packets are in flight: each change
    makes a new one."""

    def __init__(self, rows: np.ndarray | None = None):
        self.rows = np.zeros((0, 5)) if rows is None else rows

    def __deepcopy__(self, memo):
        return self

    def next_arrival(self) -> float:
        return float(self.rows[0, 0]) if len(self.rows) else np.inf

    def with_sent(self, rows: np.ndarray) -> "InFlight":
        merged = np.concatenate([self.rows, rows])
        return InFlight(merged[np.argsort(merged[:, 0], kind="stable")])

    def split(self, t: float) -> tuple[np.ndarray, "InFlight"]:
        """The rows arrived by t (in arrival order), and what is still in flight."""
        k = int(np.searchsorted(self.rows[:, 0], t, side="right"))
        return self.rows[:k], (self if k == 0 else InFlight(self.rows[k:]))


def delivered(held, packet, arrival):
    """The inbox entry (gamma_k, t_k, k, arrival, area) that replaces `held` when `packet`
    (gamma_k, t_k, k) arrives at `arrival`: the area of what the receiver heard grows
    under the entry it held until then (`packet.estimate_area`). Rows or one entry."""
    held, packet = np.asarray(held, dtype=float), np.asarray(packet, dtype=float)
    area = estimate_area(held[..., GAMMA_K], held[..., T_K], held[..., COUNT],
                         held[..., ARRIVAL], held[..., AREA], arrival)
    return np.concatenate([packet, np.stack([np.broadcast_to(arrival, np.shape(area)), area],
                                            axis=-1)], axis=-1)


def burst_key(burst) -> tuple | None:
    """A scenario's network.burst as packet_fate takes it."""
    return None if burst is None else (burst.p_good_to_bad, burst.p_bad_to_good,
                                       burst.loss_good, burst.loss_bad)


@functools.lru_cache(maxsize=65536)
def packet_fate(seed: int, loss: float, delay: float, jitter: float, burst, sender: int,
                receiver: int, count: int, chain: int, stream: int = 0):
    """(lost, delay, chain state after) of packet `count` from `sender` to `receiver` on a
    lossy network: a pure function of the seed, the link and the count, given the link's
    Gilbert-Elliott state before it (0 good, 1 bad); `burst`: None (independent loss) or
    (p_good_to_bad, p_bad_to_good, loss_good, loss_bad), see `burst_key`. `stream` 0 is
    the gamma packets', another the draws of other traffic on the same links."""
    key = [seed, sender, receiver, count] + ([stream] if stream else [])
    u = np.random.default_rng(key).random(3)
    if burst is None:
        after, p_loss = 0, loss
    else:
        good_to_bad, bad_to_good, loss_good, loss_bad = burst
        after = (1 if u[0] < good_to_bad else 0) if chain == 0 else \
            (0 if u[0] < bad_to_good else 1)
        p_loss = loss_bad if after else loss_good
    return bool(u[1] < p_loss), delay + jitter * u[2], after


class LossyNetwork(_Network):
    """A network with per-link delay and loss between the broadcasters and the consensus
    laws. Every packet of sender j to receiver i is, independently per link, lost with
    probability `loss` (or as a Gilbert-Elliott chain decides, `burst`), or delivered
    `delay` + U[0, jitter) seconds after its time stamp t_k. The draws are a pure function
    of (seed, j, i, packet count), so a run is reproducible and a packet's fate can be
    replayed from the broadcast log (`fate`).

    The receiver keeps the newest packet it has (by count): one that arrives after a newer
    one is discarded. It extrapolates with the packet's own time stamp,
    gamma-hat_j(t) = gamma_j(t_k) + (t - t_k), which needs no clock correction.

    State per link: the entry held, the last count sent on it and the Gilbert-Elliott
    state; and every packet in flight, however many (abstract state). A per-step update
    records what was sent since the last step and delivers what has arrived; a witness
    on the next arrival ends a step there (output `next_delivery`, for the run loop's step
    hints). With neither delay nor jitter a packet that is not lost is in the inbox at
    once, as on the ideal network.
    """

    def __init__(self, graph, groups: list[Group], *, offset: float, delay: float = 0.0,
                 jitter: float = 0.0, loss: float = 0.0, burst=None, seed: int = 0):
        super().__init__()
        self._offset = float(offset)
        self._delay, self._jitter, self._loss, self._burst, self._seed = \
            delay, jitter, loss, burst_key(burst), seed
        self._instant = delay == 0.0 and jitter == 0.0
        self._senders = _Senders(self, groups)
        links = TeamLinks.of(graph)
        self._link_sender, self._link_receiver = links.sender, links.receiver
        n_links = len(links)
        self._held = self.DeclareDiscreteState(np.zeros(ENTRY_SIZE * n_links))
        self._seen = self.DeclareDiscreteState(n_links)
        self._chain = self.DeclareDiscreteState(n_links)
        self._flight = self.DeclareAbstractState(AbstractValue.Make(InFlight()))
        state = {self.discrete_state_ticket(self._held), self.discrete_state_ticket(self._seen),
                 self.discrete_state_ticket(self._chain), self.abstract_state_ticket(self._flight)}
        everyone = {port.ticket() for port in self._senders.ports}
        self._inboxes = {g.name: self.DeclareVectorOutputPort(
            f"{g.name}_inbox", ENTRY_SIZE * g.n_links,
            lambda context, output, g=g: output.SetFromVector(
                self._entries(context)[g.links].reshape(-1)),
            prerequisites_of_calc=state | everyone) for g in groups}
        # Watched `offset` after the arrival itself, which may be the instant of a timed
        # event (see broadcaster.OFFSET).
        self._delivery_port = next_delivery = self.DeclareVectorOutputPort(
            "next_delivery", 1, lambda context, output: output.SetAtIndex(
                0, self._next_delivery(context) + self._offset),
            prerequisites_of_calc=state | everyone)
        self.DeclarePerStepUnrestrictedUpdateEvent(self._update)
        self._arrival = self.MakeWitnessFunction(
            "packet arrival", WitnessFunctionDirection.kPositiveThenNonPositive,
            lambda context: min(next_delivery.Eval(context)[0] - context.get_time(), 1e9),
            UnrestrictedUpdateEvent(lambda context, event, state: self._update(context, state)))

    def fate(self, sender: int, receiver: int, count: int, chain: int):
        """(lost, delay, chain state after) of packet `count` from `sender` to `receiver`,
        given the link's Gilbert-Elliott state before it (`packet_fate`)."""
        return packet_fate(self._seed, self._loss, self._delay, self._jitter, self._burst,
                           sender, receiver, count, chain)

    def _unrecorded(self, context):
        """The links whose sender has a packet the network has not recorded, their
        packets, and each one's (lost, delay, chain after)."""
        packets = self._senders.packets(context)[self._link_sender - 1]
        seen = context.get_discrete_state(self._seen).value()
        links = np.flatnonzero(packets[:, COUNT] > seen)
        if np.any(packets[links, COUNT] > seen[links] + 1):
            raise RuntimeError("the network missed a packet: a UAV broadcast twice between "
                               "two Simulator steps")
        chain = context.get_discrete_state(self._chain).value()
        fates = [self.fate(int(self._link_sender[k]), int(self._link_receiver[k]),
                           int(packets[k, COUNT]), int(chain[k])) for k in links]
        return links, packets[links], fates

    def _entries(self, context) -> np.ndarray:
        """The inbox entries (gamma_k, t_k, k, arrival) of every link."""
        entries = context.get_discrete_state(self._held).value().reshape(-1, ENTRY_SIZE)
        if not self._instant:
            return entries
        links, packets, fates = self._unrecorded(context)
        fresh = [m for m, fate in enumerate(fates) if not fate[0]]
        if not fresh:
            return entries
        entries = entries.copy()
        entries[links[fresh]] = delivered(entries[links[fresh]], packets[fresh],
                                          packets[fresh, T_K])
        return entries

    def _next_delivery(self, context) -> float:
        soonest = context.get_abstract_state(self._flight).get_value().next_arrival()
        if self._instant:
            return soonest
        _, packets, fates = self._unrecorded(context)
        arrivals = [p[T_K] + fate[1] for p, fate in zip(packets, fates) if not fate[0]]
        return min([soonest] + arrivals)

    def _update(self, context, state):
        """Records the packets sent since the last step and delivers what has arrived; does
        nothing (and so leaves the state, and every output computed from it, as it is)
        at the steps where there is neither."""
        t = context.get_time()
        links, packets, fates = self._unrecorded(context)
        flight = context.get_abstract_state(self._flight).get_value()
        if not len(links) and flight.next_arrival() > t:
            return EventStatus.DidNothing()
        if len(links):
            seen = state.get_mutable_discrete_state(self._seen).get_mutable_value()
            chain = state.get_mutable_discrete_state(self._chain).get_mutable_value()
            seen[links] = packets[:, COUNT]
            chain[links] = [fate[2] for fate in fates]
            sent = [(p[T_K] + fate[1], k, *p) for k, p, fate in zip(links, packets, fates)
                    if not fate[0]]
            if sent:
                flight = flight.with_sent(np.array(sent, dtype=float))
        arrived, flight = flight.split(t)
        if len(arrived):
            held = state.get_mutable_discrete_state(self._held).get_mutable_value().reshape(
                -1, ENTRY_SIZE)
            for arrival, link, gamma_k, t_k, count in arrived:
                k = int(link)
                if count > held[k, COUNT]:
                    held[k] = delivered(held[k], (gamma_k, t_k, count), arrival)
        state.get_mutable_abstract_state(self._flight).set_value(flight)
        return EventStatus.Succeeded()

    def DoGetWitnessFunctions(self, context):
        return [self._arrival]
