"""Onboard coordination: each UAV's clock, broadcaster and consensus law (the systems of
`coordination/`) as a process of its own, advanced in real time, its packets on LCM."""
from .radio import MissionClock, PacketPublisher, PacketReceiver, Tape
from .wire import DROP_REASONS, IGNORED, Wire, read_key

__all__ = ["DROP_REASONS", "IGNORED", "MissionClock", "PacketPublisher", "PacketReceiver",
           "Tape", "Wire", "read_key"]
