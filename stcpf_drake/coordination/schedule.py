"""The team's next self-triggered broadcast."""
from __future__ import annotations

from pydrake.systems.framework import LeafSystem


class TriggerSchedule(LeafSystem):
    """The earliest foreseen broadcast of the team: min over j of next_trigger_j.

    Inputs `uav{j}_next_trigger`; output `next_broadcast`. Each foresight changes with a
    packet only, so Drake recomputes the minimum after an event, not at every step. The
    self-triggered broadcasters take it (`team_next_broadcast`) to keep their witness active
    only around their own turn, and the run loop ends its steps around it (step hints).
    """

    def __init__(self, n: int):
        super().__init__()
        ports = [self.DeclareVectorInputPort(f"uav{j}_next_trigger", 1) for j in range(1, n + 1)]
        self.DeclareVectorOutputPort(
            "next_broadcast", 1, lambda context, output: output.SetAtIndex(
                0, min(port.Eval(context)[0] for port in ports)),
            prerequisites_of_calc={port.ticket() for port in ports})
