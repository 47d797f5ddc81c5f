"""Builds the Drake Diagram of a scenario and hands over what reading it needs.

The coordination systems of `coordination/` each hold a group of UAVs. Two layouts of the
same Diagram (`team.layout`):

- `per_uav`: one sub-diagram per UAV, `uav1`, `uav2`, ... (the paper's block diagram):
  inside each, `mission_clock` (eq. 2), `broadcaster` (eq. 5, or periodic, or
  continuous; it records its broadcasts in its state), `consensus` (eq. 4); with
  `transport`, also the `desired_path` (eq. 1), the `path_follower` (outer loop), the
  `velocity_tracker` (inner loop) and the `rotors` (Drake's Propeller);
- `team`: one sub-diagram `team` holding the same three systems for the whole team;
  with `transport`, each UAV's flight systems in a sub-diagram `uav1`, `uav2`, ... of
  their own, driven by its row of the team's gamma (`gamma_split`).

Top level: the `network` between the groups, the `schedule` of the next self-triggered
broadcast, the team's `telemetry` bus feeding the `log`; with `transport`, also the
MultibodyPlant `plant` and its `scene_graph`, the `cables`, the `drag` of the `wind`, and
their sums.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
from pydrake.multibody.plant import ExternallyAppliedSpatialForceMultiplexer
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import Demultiplexer, PassThrough, VectorLogSink

from .control.flight import FLIGHT_TELEMETRY, add_flight
from .coordination import (ConsensusLaw, ContinuousMissionClocks, Group, MissionClocks,
                           TriggerSchedule, make_groups)
from .coordination.config import Continuous
from .coordination.broadcaster import OFFSET
from .coordination.packet import COUNT, GAMMA_K, PACKET_SIZE, T_K, estimate
from .coordination.flows import mu_at
from .physics import TransportPlant
from .physics.assembly import add_physics, collect_physics
from .checks import at_fixed_step
from .scenario import Scenario, validate
from .telemetry import LogLayout, TelemetryBus

# Teams larger than this run in the `team` layout under `team.layout: auto`. The team
# layout costs less at every size measured (1.5-1.9x less a broadcast at N = 3, 4-6x at
# N = 10, benchmarks/bench_scaling.py; the transport's flight alike, bench_transport.py),
# so `auto` keeps one sub-diagram per UAV only for teams of the paper's size, whose block
# diagram (Fig. 1) it draws.
AUTO_TEAM_SIZE = 3
# What the team's log holds of each UAV's coordination, and the widths.
TELEMETRY = {"gamma": 1, "mu_affine": 2, "started": 1, "packets": PACKET_SIZE, "error": 1,
             "threshold": 1}


def isolation_window(scenario: Scenario) -> float:
    """The witness isolation window of Drake's Simulator for this scenario, s: 0.01 *
    accuracy, times max_step_size for an integrator run at a fixed step (as the Euler
    schemes and RK2 always are)."""
    sim = scenario.simulator
    return 0.01 * sim.accuracy * (sim.max_step_size if at_fixed_step(sim) else 1.0)


def layout_of(scenario: Scenario) -> str:
    """The layout `team.layout` asks for, `auto` resolved by the team's size."""
    layout = scenario.team.layout
    if layout == "auto":
        return "per_uav" if scenario.n <= AUTO_TEAM_SIZE else "team"
    return layout


def team_threshold(scenario: Scenario):
    """The threshold law of every UAV (rows = UAV ids - 1), or None where the protocol
    has none."""
    return scenario.coordination.threshold(scenario.graph().degrees)


def make_broadcaster(scenario: Scenario, group: Group):
    """The group's broadcaster, as the scenario's protocol makes it, silent from each
    radio failure of its UAVs on."""
    silent = {}
    for failure in scenario.faults.radio_failures:
        if failure.uav in group.uavs:
            row = group.rows(failure.uav)
            silent[row] = min(silent.get(row, math.inf), failure.at)
    return scenario.coordination.broadcaster(
        group, isolation=isolation_window(scenario), horizon=scenario.duration,
        scan=scenario.simulator.max_step_size, silent_from=silent)


def make_network(scenario: Scenario, groups: list[Group]):
    """The network of scenario.network: ideal, or with delay and loss."""
    return scenario.network.make(scenario.graph(), groups,
                                 offset=OFFSET * isolation_window(scenario),
                                 protocol=scenario.coordination)


def make_group(scenario: Scenario, group: Group, physics: TransportPlant | None = None
               ) -> Diagram:
    """The sub-diagram of a group: its clocks, broadcaster and consensus law and, with
    physics (a group of one), the path following and rotors of its UAV.

    Input `inbox` (the network's entries for the group), `team_next_broadcast` (triggered
    broadcasters) and, with physics, `uav_state` and `body_poses`; outputs `packets`,
    `next_broadcast`, `gamma_rate`, the telemetry fields and, with physics, `rotor_forces`.
    """
    builder = DiagramBuilder()
    continuous = isinstance(scenario.coordination, Continuous)
    clock = builder.AddNamedSystem("mission_clock", ContinuousMissionClocks(
        group, OFFSET * isolation_window(scenario)) if continuous else MissionClocks(group))
    broadcaster = builder.AddNamedSystem("broadcaster", make_broadcaster(scenario, group))
    consensus = builder.AddNamedSystem("consensus", ConsensusLaw(group, scenario.coordination.k))
    mu = consensus.GetOutputPort("mu_affine")
    for name in ("mu_affine", "mu_since", "mu_area"):
        for system in (clock, broadcaster):
            if system.HasInputPort(name):
                builder.Connect(consensus.GetOutputPort(name), system.GetInputPort(name))
    builder.Connect(clock.GetOutputPort("gamma"), broadcaster.GetInputPort("gamma"))
    builder.Connect(broadcaster.GetOutputPort("packets"), consensus.GetInputPort("own_packets"))
    if broadcaster.HasOutputPort("estimate_area"):      # a sample-and-hold broadcaster
        builder.Connect(broadcaster.GetOutputPort("estimate_area"),
                        consensus.GetInputPort("own_areas"))
        builder.ExportOutput(broadcaster.GetOutputPort("estimate_area"), "estimate_area")
        for name in ("packets", "sampled_area"):
            builder.Connect(broadcaster.GetOutputPort(name), clock.GetInputPort(name))
    inbox = builder.ExportInput(consensus.GetInputPort("inbox"), "inbox")
    if broadcaster.HasInputPort("inbox"):
        builder.ConnectInput(inbox, broadcaster.GetInputPort("inbox"))
    if broadcaster.HasInputPort("team_next_broadcast"):
        builder.ExportInput(broadcaster.GetInputPort("team_next_broadcast"),
                            "team_next_broadcast")
        builder.ExportOutput(broadcaster.GetOutputPort("next_broadcast"), "next_broadcast")
    sources = {"gamma": clock.GetOutputPort("gamma"), "started": clock.GetOutputPort("started"),
               "mu_affine": mu, "packets": broadcaster.GetOutputPort("packets")}
    for name in ("error", "threshold"):      # a law that reads the packets logs its own
        if broadcaster.HasOutputPort(name):
            sources[name] = broadcaster.GetOutputPort(name)
    if physics is not None:
        sources.update(add_flight(builder, scenario, physics, int(group.uavs[0]),
                                  clock.GetOutputPort("gamma"),
                                  clock.GetOutputPort("gamma_rate")))
    for name, port in sources.items():
        builder.ExportOutput(port, name)
    builder.ExportOutput(clock.GetOutputPort("gamma_rate"), "gamma_rate")
    diagram = builder.Build()
    diagram.set_name(group.name)
    return diagram


def make_flight(scenario: Scenario, physics: TransportPlant, uav: int) -> Diagram:
    """The sub-diagram `uav{uav}` of the team layout's transport: UAV `uav`'s flight
    systems (control.flight.add_flight) alone. Inputs `gamma`, `gamma_rate` (its row of
    the team's clocks), `uav_state` and `body_poses`; outputs `rotor_forces` and the
    flight telemetry."""
    builder = DiagramBuilder()
    gamma, rate = (builder.AddNamedSystem(name, PassThrough(1)) for name in ("gamma", "gamma_rate"))
    builder.ExportInput(gamma.get_input_port(), "gamma")
    builder.ExportInput(rate.get_input_port(), "gamma_rate")
    sources = add_flight(builder, scenario, physics, uav, gamma.get_output_port(),
                         rate.get_output_port())
    for name, port in sources.items():
        builder.ExportOutput(port, name)
    diagram = builder.Build()
    diagram.set_name(f"uav{uav}")
    return diagram


@dataclasses.dataclass
class Coordination:
    """What `add_coordination` added to a DiagramBuilder, and what reading it needs.

    gamma, gamma_rate: per UAV (UAV i at index i - 1), the output ports of gamma_i
    (eq. 2) and d gamma_i/dt, each of size 1: what a UAV's path following takes (its
    desired path p_i^d(gamma_i), eq. 1, and the set point's speed along it). In the team
    layout they come from a Demultiplexer of the team's vector (`gamma_split`,
    `gamma_rate_split`) that is added to the builder the first time they are asked for
    (before `Build`): a split of N outputs that nothing reads would still be notified
    at every change of time, and cost a large team more than its events.
    groups, members: the groups of UAVs and the sub-diagram of each (clocks,
    broadcaster, consensus); network; schedule (None where no broadcast is foreseen);
    threshold: each UAV's threshold law (None where the protocol has none).

    The readers take the context of the Diagram the builder became (the root's):
    `broadcasts`, `final_gamma`, `dwell_imposed`; `hint_port` gives `simulation.advance`
    the team's next foreseen event.
    """

    scenario: Scenario
    layout: str
    groups: list[Group]
    members: list[Diagram]
    network: object
    schedule: object
    builder: DiagramBuilder = dataclasses.field(repr=False)
    prefix: str = ""
    threshold: object = None
    _ports: dict = dataclasses.field(default_factory=dict, repr=False)

    @property
    def gamma(self) -> list:
        return self._rows("gamma")

    @property
    def gamma_rate(self) -> list:
        return self._rows("gamma_rate")

    def _rows(self, name: str) -> list:
        if self.layout == "per_uav":
            return [member.GetOutputPort(name) for member in self.members]
        if name not in self._ports:
            if self.builder.already_built():
                raise RuntimeError(
                    f"coordination.{name}: in the team layout the per-UAV ports are made "
                    "the first time they are asked for, which must be before "
                    "builder.Build(); ask for them while wiring the vehicles")
            n = self.scenario.n
            split = self.builder.AddNamedSystem(f"{self.prefix}{name}_split",
                                                Demultiplexer(n, 1))
            self.builder.Connect(self.members[0].GetOutputPort(name), split.get_input_port())
            self._ports[name] = [split.get_output_port(i) for i in range(n)]
        return self._ports[name]

    def member(self, group: Group) -> Diagram:
        return self.members[self.groups.index(group)]

    def system(self, group: Group, name: str):
        return self.member(group).GetSubsystemByName(name)

    def hint_port(self):
        """The output port a run loop can take its step hints from (the team's next
        foreseen event), or None."""
        if self.schedule is not None:
            return self.schedule.GetOutputPort("next_event")
        return self.network.GetOutputPort("next_delivery") if self.network is not None \
            and self.network.HasOutputPort("next_delivery") else None

    def broadcasts(self, context) -> list[np.ndarray | None]:
        """Per UAV, the (k, 2) rows (t_k, gamma_i(t_k)) of every broadcast so far; None
        under continuous communication."""
        out = []
        for g in self.groups:
            broadcaster = self.system(g, "broadcaster")
            if not hasattr(broadcaster, "broadcasts"):
                out += [None] * g.n
                continue
            out += broadcaster.broadcasts(broadcaster.GetMyContextFromRoot(context))
        return out

    def final_gamma(self, context) -> np.ndarray:
        """gamma_i of every UAV at the context's time."""
        return np.concatenate([self.member(g).GetOutputPort("gamma").Eval(
            self.member(g).GetMyContextFromRoot(context)) for g in self.groups])

    def dwell_imposed(self, context) -> list[float | None]:
        """Per UAV, when a chattering dwell was imposed (None: never)."""
        out = []
        for g in self.groups:
            broadcaster = self.system(g, "broadcaster")
            if not broadcaster.HasOutputPort("dwell_imposed_at"):
                out += [None] * g.n
                continue
            since = broadcaster.GetOutputPort("dwell_imposed_at").Eval(
                broadcaster.GetMyContextFromRoot(context))
            out += [None if math.isnan(v) else float(v) for v in since]
        return out


def add_coordination(builder: DiagramBuilder, scenario: Scenario, *, prefix: str = "",
                     physics: TransportPlant | None = None) -> Coordination:
    """Adds the coordination of a scenario to `builder` (as Drake's
    `AddMultibodyPlant(config, builder)` adds a plant): each group's clocks (eq. 2),
    broadcaster (eq. 5) and consensus law (eq. 4) in a sub-diagram of its own, the
    `network` between them and the `schedule` of the next self-triggered broadcast; in
    the team layout also `gamma_split` and `gamma_rate_split`, which give each UAV's row,
    once `Coordination.gamma` or `gamma_rate` are asked for.
    Returns the `Coordination`: per UAV the output ports `gamma` and `gamma_rate`, to wire
    to vehicles of any kind, and the readers of the broadcasts.

    The coordination takes no input: it needs nothing from the vehicles. Its events are
    those of `simulate(scenario)` whatever the rest of the Diagram holds (a Diagram with
    continuous state included: a SymbolicVectorSystem of the package is then built with
    `continuous_diagram=True`, see `symbolic.symbolic_function`). Drive the Simulator
    as `simulation.make_simulator` configures it (the scenario's SimulatorConfig and
    accuracy) and `simulation.advance(simulator, coordination, t)` steps it as `simulate`.

    prefix: put before every system name it adds (`uav1`, `network`, ...), where the
    Diagram has systems of those names already. physics: the transport's physics, whose
    per-UAV flight systems go into each UAV's sub-diagram (`build` uses it)."""
    validate(scenario)
    layout = layout_of(scenario)
    groups = make_groups(scenario.graph(), scenario.team.start_times, layout)
    network = builder.AddNamedSystem(prefix + "network", make_network(scenario, groups))
    members = []
    for g in groups:
        member = make_group(scenario, g, physics if layout == "per_uav" else None)
        member.set_name(prefix + g.name)
        members.append(builder.AddSystem(member))
    for g, member in zip(groups, members):
        builder.Connect(network.GetOutputPort(f"{g.name}_inbox"), member.GetInputPort("inbox"))
        builder.Connect(member.GetOutputPort("packets"),
                        network.GetInputPort(f"{g.name}_packets"))
        if network.HasInputPort(f"{g.name}_estimate_area"):
            builder.Connect(member.GetOutputPort("estimate_area"),
                            network.GetInputPort(f"{g.name}_estimate_area"))
    schedule = None
    if members[0].HasInputPort("team_next_broadcast"):
        deliveries = network.HasOutputPort("next_delivery")
        schedule = builder.AddNamedSystem(
            prefix + "schedule", TriggerSchedule([g.name for g in groups],
                                                 deliveries=deliveries))
        for g, member in zip(groups, members):
            builder.Connect(member.GetOutputPort("next_broadcast"),
                            schedule.GetInputPort(f"{g.name}_next_broadcast"))
            builder.Connect(schedule.GetOutputPort("next_broadcast"),
                            member.GetInputPort("team_next_broadcast"))
        if deliveries:
            builder.Connect(network.GetOutputPort("next_delivery"),
                            schedule.GetInputPort("next_delivery"))
    return Coordination(scenario, layout, groups, members, network, schedule, builder, prefix,
                        team_threshold(scenario))


@dataclasses.dataclass
class Built:
    """A scenario's Diagram and what reading it needs: the layout and its groups (in UAV
    order), the log's layout, each UAV's threshold law (None where the protocol has
    none) and the `Coordination` that `add_coordination` added (None: the groups are
    found by name)."""

    diagram: Diagram
    scenario: Scenario
    layout: str
    groups: list[Group]
    log_layout: LogLayout
    threshold: object
    coordination: Coordination | None = None

    def __post_init__(self):
        if self.coordination is None:              # a Diagram of the groups by name
            found = lambda name: self.diagram.GetSubsystemByName(name) \
                if self.diagram.HasSubsystemNamed(name) else None   # noqa: E731
            self.coordination = Coordination(
                self.scenario, self.layout, self.groups,
                [self.diagram.GetSubsystemByName(g.name) for g in self.groups],
                found("network"), found("schedule"), [], [], self.threshold)

    def member(self, group: Group) -> Diagram:
        return self.coordination.member(group)

    def system(self, group: Group, name: str):
        return self.coordination.system(group, name)

    def hint_port(self):
        """The output port a run loop can take its step hints from (the team's next
        foreseen event), or None."""
        return self.coordination.hint_port()

    def broadcasts(self, context) -> list[np.ndarray | None]:
        """Per UAV, the (k, 2) rows (t_k, gamma_i(t_k)) of every broadcast so far; None
        under continuous communication."""
        return self.coordination.broadcasts(context)

    def final_gamma(self, context) -> np.ndarray:
        return self.coordination.final_gamma(context)

    def dwell_imposed(self, context) -> list[float | None]:
        """Per UAV, when a chattering dwell was imposed (None: never)."""
        return self.coordination.dwell_imposed(context)

    def _log(self, context):
        return self.diagram.GetSubsystemByName("log").FindLog(context)

    def series(self, context) -> dict[str, np.ndarray]:
        """The logged signals of every UAV on the log's sample times "t": (N, T) arrays
        gamma, mu, gamma_hat (the UAV's own broadcast estimate), error (e_i), threshold
        (of eq. 5; NaN where the protocol has none or before the first packet), started."""
        log = self._log(context)
        t, data = np.asarray(log.sample_times()), log.data()
        field = lambda name: self.log_layout.field(data, name)   # noqa: E731
        packets = field("packets")
        gamma_k, t_k, count = packets[:, GAMMA_K], packets[:, T_K], packets[:, COUNT]
        mu = field("mu_affine")
        out = {"t": t, "gamma": field("gamma")[:, 0], "started": field("started")[:, 0],
               "mu": mu_at(np.moveaxis(mu, 1, -1), t),
               "gamma_hat": estimate(gamma_k, t_k, count, t)}
        out["error"] = field("error")[:, 0] if self.log_layout.has("error") \
            else np.zeros_like(out["gamma"])
        if self.log_layout.has("threshold"):
            out["threshold"] = field("threshold")[:, 0]
        elif self.threshold is not None:
            rows = np.arange(self.scenario.n)[:, None]
            try:
                values = self.threshold(t, t_k, rows)
            except Exception:     # noqa: BLE001 - a law that fails: the run says why
                values = np.nan
            out["threshold"] = np.where(count > 0, values, np.nan)
        else:
            out["threshold"] = np.full_like(out["gamma"], np.nan)
        return out

    def physics(self, context) -> dict[str, np.ndarray] | None:
        """The logged physics (`physics.assembly.collect_physics`) with, on the team log's
        times "t_uav", each UAV's "desired_position", "velocity_command" (N, 3, T) and
        "rotor_thrusts" (N, 4, T); None without transport."""
        if self.scenario.transport is None:
            return None
        out = collect_physics(self.scenario, self.diagram, context)
        log = self._log(context)
        out["t_uav"] = np.asarray(log.sample_times())
        for name in FLIGHT_TELEMETRY:
            key = "desired_position" if name == "position" else name
            out[key] = self.log_layout.field(log.data(), name)
        return out


def build(scenario: Scenario, meshcat=None, winch=None) -> Built:
    """The Diagram of a scenario (and, with `transport` and a Meshcat, its replay; `winch`
    drives the cables' rest lengths, see physics.assembly.add_physics) with what reading
    it needs."""
    validate(scenario)
    builder = DiagramBuilder()
    physics = add_physics(builder, scenario, meshcat, winch) \
        if scenario.transport is not None else None
    coordination = add_coordination(builder, scenario, physics=physics)
    layout, groups, members = coordination.layout, coordination.groups, coordination.members
    # the sub-diagrams holding each UAV's flight systems, in UAV order
    if physics is None:
        fliers = []
    elif layout == "per_uav":
        fliers = members
    else:
        fliers = add_flights(builder, scenario, physics, coordination)
    layout_log = LogLayout()
    fields = dict(TELEMETRY)
    if physics is not None:
        fields.update(FLIGHT_TELEMETRY)
    sources = []
    logged = [(m, g.n) for g, m in zip(groups, members)]
    if layout == "team":
        logged += [(flight, 1) for flight in fliers]
    for system, n in logged:
        for name, width in fields.items():
            if system.HasOutputPort(name):
                layout_log.add(system.get_name(), name, n, width)
                sources.append(system.GetOutputPort(name))
    telemetry = builder.AddNamedSystem("telemetry", TelemetryBus(layout_log.signals))
    for k, port in enumerate(sources):
        builder.Connect(port, telemetry.get_input_port(k))
    log = builder.AddNamedSystem("log", VectorLogSink(layout_log.size,
                                                      scenario.output.log_period))
    builder.Connect(telemetry.get_output_port(), log.get_input_port())
    if physics is not None:
        plant = physics.plant
        mux = builder.AddNamedSystem("rotor_forces",
                                     ExternallyAppliedSpatialForceMultiplexer(len(fliers)))
        for k, flier in enumerate(fliers):
            instance = plant.GetModelInstanceByName(flier.get_name())
            builder.Connect(plant.get_state_output_port(instance),
                            flier.GetInputPort("uav_state"))
            builder.Connect(plant.get_body_poses_output_port(), flier.GetInputPort("body_poses"))
            builder.Connect(flier.GetOutputPort("rotor_forces"), mux.get_input_port(k))
        builder.Connect(mux.get_output_port(), plant.get_applied_spatial_force_input_port())
    diagram = builder.Build()
    diagram.set_name("stcpf_transport" if physics is not None else "stcpf_coordination")
    return Built(diagram, scenario, layout, groups, layout_log, coordination.threshold,
                 coordination)


def add_flights(builder: DiagramBuilder, scenario: Scenario, physics: TransportPlant,
                coordination: Coordination) -> list[Diagram]:
    """The team layout's flight sub-diagrams `uav1` ... `uavN`, each driven by its row of
    the team's gamma and gamma_rate (`Coordination.gamma`, `gamma_rate`)."""
    flights = []
    for i in range(1, scenario.n + 1):
        flight = builder.AddSystem(make_flight(scenario, physics, i))
        builder.Connect(coordination.gamma[i - 1], flight.GetInputPort("gamma"))
        builder.Connect(coordination.gamma_rate[i - 1], flight.GetInputPort("gamma_rate"))
        flights.append(flight)
    return flights


def build_diagram(scenario: Scenario, meshcat=None, winch=None) -> Diagram:
    """The Diagram of a scenario: its groups of UAVs, the `network` and, with
    `transport`, the physics (and its Meshcat replay if a Meshcat is given; `winch`: see
    physics.assembly.add_physics)."""
    return build(scenario, meshcat, winch).diagram
