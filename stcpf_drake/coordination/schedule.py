"""The team's next foreseen event."""
from __future__ import annotations

from pydrake.systems.framework import LeafSystem


class TriggerSchedule(LeafSystem):
    """The earliest foreseen broadcast of the team, min over the groups of their
    `{group}_next_broadcast` (output `next_broadcast`), and, with `deliveries`, the
    earliest of that and the network's `next_delivery` (output `next_event`).

    Each foresight changes at events only, so Drake recomputes the minimum after an
    event, not at every step. The triggered broadcasters take `next_broadcast` to keep
    their witness active only around their own turn, and a run loop ends its steps
    around `next_event` (step hints).
    """

    def __init__(self, groups: list[str], deliveries: bool = False):
        super().__init__()
        ports = [self.DeclareVectorInputPort(f"{name}_next_broadcast", 1) for name in groups]
        self._foresights = dict(zip(groups, ports))
        self._next_broadcast = self.DeclareVectorOutputPort(
            "next_broadcast", 1, lambda context, output: output.SetAtIndex(
                0, min(port.Eval(context)[0] for port in ports)),
            prerequisites_of_calc={port.ticket() for port in ports})
        self._next_delivery = self.DeclareVectorInputPort("next_delivery", 1) \
            if deliveries else None
        events = ports + ([self._next_delivery] if deliveries else [])
        self._next_event = self.DeclareVectorOutputPort(
            "next_event", 1, lambda context, output: output.SetAtIndex(
                0, min(port.Eval(context)[0] for port in events)),
            prerequisites_of_calc={port.ticket() for port in events})

    def get_next_broadcast_input_port(self, group: str):
        return self._foresights[group]

    def get_next_delivery_input_port(self):
        """None without deliveries."""
        return self._next_delivery

    def get_next_broadcast_output_port(self):
        return self._next_broadcast

    def get_next_event_output_port(self):
        return self._next_event
