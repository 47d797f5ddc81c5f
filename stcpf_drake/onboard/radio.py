"""The radio of one UAV running onboard: what replaces the network block of a simulation.

`PacketReceiver` holds the UAV's inbox (the entries the consensus law and the dynamic law
read, `packet.py`) in its state and fills it from the datagrams heard on the team's LCM
channel; `PacketPublisher` puts the UAV's packet on the channel the moment its count
changes. Both work under any driver of the Simulator: the datagrams are an append-only
tape (`Tape`) that an LCM subscription fills whenever someone handles the LCM (the onboard
loop waits in `LCM.handle_timeout`).

The LCM is PyPI's `lcm` (the library Drake's DrakeLcm wraps, with the same URLs): its
subscriptions can queue every message. DrakeLcm's Python binding cannot set a
subscription's queue capacity, which it leaves at 1 (RobotLocomotion/drake#15234), and on
a channel the whole team shares, a second packet that arrives before the first is
handled is then silently dropped.
"""
from __future__ import annotations

import dataclasses
import time

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import EventStatus, LeafSystem

from ..coordination.group import Group
from ..coordination.network import delivered
from ..coordination.packet import COUNT, ENTRY_SIZE, GAMMA_K, PACKET_SIZE, T_K
from .wire import DROP_REASONS, IGNORED, Heard, Wire

VERDICTS = ("accepted",) + DROP_REASONS + IGNORED
# The columns of a receiver's log (`PacketReceiver.log`), one row per datagram heard:
# arrival and sent_wall are wall-clock times (s since the Unix epoch, each host's own
# clock), entered the mission time at which the receiver took it, verdict an index into
# VERDICTS. A datagram that is no packet has NaN for what it could not tell.
LOG_COLUMNS = ("arrival", "entered", "sender", "seq", "k", "t_k", "gamma_k", "sent_wall",
               "verdict")


@dataclasses.dataclass
class MissionClock:
    """The mission's time on this host: t = (wall - epoch) * rate, the wall clock being
    the host's (synchronised across hosts, e.g. by NTP or PTP). The epoch is set once,
    when known."""

    epoch: float          # wall-clock time of the mission's t = 0, s since the Unix epoch
    rate: float           # mission seconds per wall second

    def mission(self, wall: float) -> float:
        return (wall - self.epoch) * self.rate

    def wall(self, t: float) -> float:
        return self.epoch + t / self.rate

    def now(self) -> float:
        return self.mission(time.time())


def handle(lcm, timeout_ms: int):
    """Handles the LCM's subscriptions for at most `timeout_ms`; a signal that interrupts
    the wait (lcm raises OSError) ends it early, so that its Python handler runs next."""
    try:
        lcm.handle_timeout(timeout_ms)
    except OSError:
        pass


def drain(lcm):
    """Handles every datagram the LCM holds now, without waiting."""
    try:
        while lcm.handle_timeout(0) > 0:
            pass
    except OSError:
        pass


class Tape:
    """The datagrams heard on one LCM channel with their wall-clock arrival, in arrival
    order, appended by the subscription and never changed: a receiver's state says how
    far it has read (as Drake's LcmSubscriberSystem keeps a message count)."""

    QUEUE = 1 << 16     # messages an LCM subscription may hold between two handles

    def __init__(self, lcm, channel: str):
        self.arrivals: list[float] = []
        self.datagrams: list[bytes] = []
        self._lcm = lcm
        self._subscription = lcm.subscribe(channel, self._heard)
        self._subscription.set_queue_capacity(self.QUEUE)

    def close(self):
        """Stops listening."""
        self._lcm.unsubscribe(self._subscription)

    def _heard(self, channel: str, data: bytes):
        self.arrivals.append(time.time())
        self.datagrams.append(bytes(data))

    def __len__(self) -> int:
        return len(self.datagrams)


class ReceptionLog:
    """The rows (LOG_COLUMNS) of a receiver's log; immutable, so that Drake's copies of
    abstract state at every update cost nothing."""

    def __init__(self, rows: tuple = ()):
        self.rows = rows

    def __deepcopy__(self, memo):
        return self

    def with_rows(self, rows: list) -> "ReceptionLog":
        return ReceptionLog(self.rows + tuple(rows))

    def array(self, start: int = 0) -> np.ndarray:
        return np.array(self.rows[start:], dtype=float).reshape(-1, len(LOG_COLUMNS))


class PacketReceiver(LeafSystem):
    """The inbox of one UAV (a group of one) from the datagrams of its team's channel.

    At the start of every Simulator step it takes, in order, the datagrams of `tape` that
    arrived by then (their arrival on `clock`), and for each decides (`Wire.read`, then
    against what it holds): a packet of a neighbour whose sequence number is above the
    last one taken from it, not dated more than `tolerance` mission seconds past its
    arrival and with a count k above the one held replaces that neighbour's entry
    (gamma_k, t_k, k, arrival, area, `network.delivered`); the entry's arrival is the
    mission time it is taken, so the consensus law extrapolates it with its own t_k
    (eq. 4), as after a delay. The same k again is a repeat, ignored; anything else is
    dropped and counted by reason.

    Outputs `inbox` (ENTRY_SIZE per link, in the team's CSR order: neighbours by id),
    `verdicts` (how many datagrams had each verdict, VERDICTS order) and `welcomes` (how
    many neighbours' first packets, k = 1, and join requests, k = 0, it has taken: the
    publisher answers each with the UAV's own packet, so that a neighbour that joins late
    hears it at once). State:
    the inbox, the last sequence number per link, the tape's read position, the counts
    and the log of every datagram (`log`).
    """

    def __init__(self, group: Group, *, wire: Wire, tape: Tape, clock: MissionClock,
                 tolerance: float):
        super().__init__()
        if group.n != 1:
            raise ValueError(f"an onboard receiver holds one UAV, not {group.n}")
        self._uav = int(group.uavs[0])
        self._link_of = {int(j): k for k, j in enumerate(group.link_sender)}
        self._wire, self._tape, self._clock = wire, tape, clock
        self._tolerance = float(tolerance)
        n_links = group.n_links
        self._inbox = self.DeclareDiscreteState(np.zeros(ENTRY_SIZE * n_links))
        self._last_seq = self.DeclareDiscreteState(np.full(n_links, -1.0))
        self._read = self.DeclareDiscreteState(1)
        self._counts = self.DeclareDiscreteState(len(VERDICTS))
        self._welcomes = self.DeclareDiscreteState(1)
        self._log = self.DeclareAbstractState(AbstractValue.Make(ReceptionLog()))
        self.DeclareStateOutputPort("inbox", self._inbox)
        self.DeclareStateOutputPort("verdicts", self._counts)
        self.DeclareStateOutputPort("welcomes", self._welcomes)
        self.DeclarePerStepUnrestrictedUpdateEvent(self._take)

    def log(self, context) -> ReceptionLog:
        """Every datagram taken so far (LOG_COLUMNS), from this system's context."""
        return context.get_abstract_state(self._log).get_value()

    def _verdict(self, heard, arrival: float, last_seq, held) -> str:
        if not isinstance(heard, Heard):
            return heard
        if heard.sender == self._uav:
            return "own"
        link = self._link_of.get(heard.sender)
        if link is None:
            return "not_neighbour"
        if heard.t_k > self._clock.mission(arrival) + self._tolerance:
            return "future"
        if heard.seq <= last_seq[link]:
            return "replay"
        last_seq[link] = heard.seq
        if heard.k == 0:
            return "hello"
        if heard.k == held[link, COUNT]:
            return "repeat"
        return "stale" if heard.k < held[link, COUNT] else "accepted"

    def _take(self, context, state):
        start = int(context.get_discrete_state(self._read).value()[0])
        if start == len(self._tape):
            return EventStatus.DidNothing()
        t = context.get_time()
        end = start
        while end < len(self._tape) and self._clock.mission(self._tape.arrivals[end]) <= t:
            end += 1
        if end == start:
            return EventStatus.DidNothing()
        held = state.get_mutable_discrete_state(self._inbox).get_mutable_value().reshape(
            -1, ENTRY_SIZE)
        last_seq = state.get_mutable_discrete_state(self._last_seq).get_mutable_value()
        counts = state.get_mutable_discrete_state(self._counts).get_mutable_value()
        rows = []
        for arrival, data in zip(self._tape.arrivals[start:end], self._tape.datagrams[start:end]):
            heard = self._wire.read(data)
            verdict = self._verdict(heard, arrival, last_seq, held)
            if verdict == "accepted":
                link = self._link_of[heard.sender]
                held[link] = delivered(held[link], (heard.gamma_k, heard.t_k, heard.k), t)
            if verdict == "hello" or verdict == "accepted" and heard.k == 1:
                welcomes = state.get_mutable_discrete_state(self._welcomes)
                welcomes.SetAtIndex(0, welcomes.value()[0] + 1)
            counts[VERDICTS.index(verdict)] += 1
            fields = (heard.sender, heard.seq, heard.k, heard.t_k, heard.gamma_k,
                      heard.sent_wall) if isinstance(heard, Heard) else (np.nan,) * 6
            rows.append((arrival, t) + fields + (VERDICTS.index(verdict),))
        state.get_mutable_discrete_state(self._read).SetAtIndex(0, end)
        state.get_mutable_abstract_state(self._log).set_value(self.log(context).with_rows(rows))
        return EventStatus.Succeeded()


class PacketPublisher(LeafSystem):
    """Publishes the packet of one UAV (input `packets`: gamma_k, t_k, k) on the team's
    LCM channel the moment its count k changes, and again each time a neighbour starts
    (input `welcomes`, the receiver's count of first packets heard).

    A per-step publish event sends the packet when k or the welcomes differ from what
    they were at the start of the step (discrete state, updated at every step start), so
    it leaves at the end of the step in which the broadcaster's event took place (the
    zero-length step of `Simulator.AdvancePendingEvents` as `simulation.advance` takes
    an event), and not before its instant t_k on `clock`: a packet computed ahead is held
    until then. Its sequence number is the mission time of sending in microseconds."""

    def __init__(self, uav: int, *, wire: Wire, lcm, channel: str, clock: MissionClock):
        super().__init__()
        self._uav, self._wire, self._lcm, self._channel = int(uav), wire, lcm, channel
        self._clock = clock
        self._packets = self.DeclareVectorInputPort("packets", PACKET_SIZE)
        self._welcomes = self.DeclareVectorInputPort("welcomes", 1)
        self._seen = self.DeclareDiscreteState(2)        # [k, welcomes] at the step's start
        self.DeclarePerStepUnrestrictedUpdateEvent(self._remember)
        self.DeclarePerStepPublishEvent(self._publish)

    def _now(self, context) -> tuple[float, float]:
        return float(self._packets.Eval(context)[COUNT]), float(self._welcomes.Eval(context)[0])

    def _seen_at_start(self, context) -> tuple[float, float]:
        return tuple(context.get_discrete_state(self._seen).value())

    def _remember(self, context, state):
        now = self._now(context)
        if now == self._seen_at_start(context):
            return EventStatus.DidNothing()
        state.get_mutable_discrete_state(self._seen).SetFromVector(now)
        return EventStatus.Succeeded()

    def _publish(self, context):
        packet = self._packets.Eval(context)
        if packet[COUNT] == 0.0 or self._now(context) == self._seen_at_start(context):
            return EventStatus.DidNothing()
        hold = self._clock.wall(packet[T_K]) - time.time()
        if hold > 0.0:
            time.sleep(hold)
        self._lcm.publish(self._channel, self._wire.encode(
            sender=self._uav, seq=round(1e6 * context.get_time()), k=int(packet[COUNT]),
            t_k=packet[T_K], gamma_k=packet[GAMMA_K], sent_wall=time.time()))
        return EventStatus.Succeeded()
