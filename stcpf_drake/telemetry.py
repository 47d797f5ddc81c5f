"""The team's log: one vector of named signals, and the reading of it."""
from __future__ import annotations

import numpy as np
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import VectorLogSink


class TelemetryBus(LeafSystem):
    """Gathers named signals into one vector for the team's log: a Multiplexer whose
    inputs carry the names of what they hold (`uav2_gamma`, `team_packets`, ...), so
    that the diagram and the log read alike. `signals`: (name, size) in order."""

    def __init__(self, signals: list[tuple[str, int]]):
        super().__init__()
        ports = [self.DeclareVectorInputPort(name, size) for name, size in signals]
        self.DeclareVectorOutputPort(
            "telemetry", sum(size for _, size in signals),
            lambda context, output: output.SetFromVector(
                np.concatenate([port.Eval(context) for port in ports])),
            prerequisites_of_calc={port.ticket() for port in ports})


class LogLayout:
    """Where each group's signals sit in the telemetry vector: `add(group, field, n,
    width)` in the order the bus takes them, then `field(data, name)` gives (N, width, T)
    for the whole team, UAV by UAV."""

    def __init__(self):
        self._slots: dict[str, list[tuple[int, int, int]]] = {}
        self.signals: list[tuple[str, int]] = []
        self.size = 0

    def add(self, group: str, field: str, n: int, width: int):
        self._slots.setdefault(field, []).append((self.size, n, width))
        self.signals.append((f"{group}_{field}", n * width))
        self.size += n * width

    def has(self, field: str) -> bool:
        return field in self._slots

    def field(self, data: np.ndarray, name: str) -> np.ndarray:
        parts = [data[start:start + n * width].reshape(n, width, -1)
                 for start, n, width in self._slots[name]]
        return np.concatenate(parts, axis=0)


def add_log(builder: DiagramBuilder, sources: list[tuple[str, int, dict]],
            period: float) -> LogLayout:
    """Adds the team's `telemetry` bus and its `log` (sampled every `period` s; 0: at every
    Simulator step) to `builder`, fed by `sources`: per group (or UAV), its name, its
    number of UAVs and its ports by field. Returns where each field sits in the log."""
    layout, ports = LogLayout(), []
    for name, n, fields in sources:
        for field, port in fields.items():
            layout.add(name, field, n, port.size() // n)
            ports.append(port)
    telemetry = builder.AddNamedSystem("telemetry", TelemetryBus(layout.signals))
    for k, port in enumerate(ports):
        builder.Connect(port, telemetry.get_input_port(k))
    log = builder.AddNamedSystem("log", VectorLogSink(layout.size, period))
    builder.Connect(telemetry.get_output_port(), log.get_input_port())
    return layout
