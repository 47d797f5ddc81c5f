"""Scenario files: dataclasses loaded with Drake's `yaml_load_typed`.

A scenario holds everything a run needs; `load_scenario` reads one (a bundled name or a
path), `validate` checks it before any Drake system is built, with messages that name the
key, the value and what is allowed. Misspelt keys are rejected by `yaml_load_typed`
itself. A variant (the protocol, the threshold law, the trigger's check, the network, the
cable model) is a YAML tag, `coordination: !SelfTriggered {...}`, each its own dataclass
holding only its own keys (`coordination/config.py`, `physics/config.py`): a key of
another variant is refused, naming whose key it is.
"""

import dataclasses
import difflib
import json
import math
import re
import typing
from importlib import resources
from pathlib import Path

import numpy as np
import yaml
from pydrake.common.yaml import yaml_dump, yaml_dump_typed, yaml_load, yaml_load_typed
from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.analysis import GetIntegrationSchemes, SimulatorConfig

from .checks import ScenarioError, check, non_negative, one_of, positive
from .coordination.config import (CHATTERING_ACTIONS, ChatteringConfig, Ideal, Network,
                                  OwnLaw, Protocol, SelfTriggered)
from .graph import GRAPH_KINDS, CommunicationGraph
from .physics.config import (CONTACT_MODELS, PAYLOAD_STARTS, RAMPS, REPLAY_CAMERAS,
                             Circle, PayloadConfig, TransportConfig, Waypoints)
from .schema import current_tags, schema_error, tagged_yaml

LAYOUTS = ("auto", "per_uav", "team")
# Logging every Simulator step stores the whole team at every step: refused above this.
MAX_TEAM_LOGGED_EVERY_STEP = 30
CABLE_BREAK_ACTIONS = ("continue", "stop")
MAX_TEAM_SIZE = 10000

@dataclasses.dataclass
class GenerateConfig:
    """A generated team (`team.generate`).

    size: the number of UAVs, 2 to 10 000.
    graph: path, ring, complete or random_geometric (points uniform in the unit square,
      joined when closer than `radius`); it must be connected.
    radius: the random geometric graph's radius.
    start_spread: start times are drawn uniform in [0, start_spread] s.
    seed: seeds the start times and the random geometric graph.
    """

    size: int = 10
    graph: str = "ring"
    radius: float = 0.3
    start_spread: float = 5.0
    seed: int = 0


@dataclasses.dataclass
class TeamConfig:
    """The team (`team`); UAV ids are 1-based in every output.

    start_times: t_start^i of eq. (2), one per UAV, s (2 to 10 000 UAVs).
    edges: the undirected communication graph as pairs of ids; it must be connected.
    generate: a GenerateConfig; when given, start_times and edges are generated from it
      (and replace any given).
    layout: how the coordination systems are laid out in the Diagram: `per_uav` (one
      sub-diagram per UAV, the paper's block diagram), `team` (one sub-diagram for the
      whole team; with a transport, each UAV's flight systems in a sub-diagram of their
      own) or `auto` (per_uav up to builder.AUTO_TEAM_SIZE UAVs, team above).
    """

    start_times: list[float] = dataclasses.field(default_factory=lambda: [2.0, 4.0, 7.0])
    edges: list[list[int]] = dataclasses.field(default_factory=lambda: [[1, 2], [2, 3]])
    generate: typing.Optional[GenerateConfig] = None
    layout: str = "auto"


@dataclasses.dataclass
class OutputConfig:
    """What a run records (`output`).

    log_period: sampling of the time series, s (0: every Simulator step, which includes
      the instant before and after every event).
    compare_continuous: also solve the continuous protocol (3) on the same team for Fig. 4
      (in closed form, at the log times).
    figures: draw the PNG figures.
    """

    log_period: float = 0.0
    compare_continuous: bool = True
    figures: bool = True


@dataclasses.dataclass
class RadioFailure:
    """A radio failure: UAV `uav` (1-based) stops broadcasting at time `at` (s); it still
    receives."""

    uav: int = 1
    at: float = 0.0


@dataclasses.dataclass
class CableBreak:
    """A cable break: cable `cable` (1-based, UAV i's) breaks at time `at` (s)."""

    cable: int = 1
    at: float = 0.0


@dataclasses.dataclass
class FaultsConfig:
    """Faults to inject (`faults`).

    radio_failures: a list of RadioFailure.
    cable_breaks: a list of CableBreak (transport only).
    on_cable_break: continue (the run reports the break and goes on) or stop (the run
      ends there, as failed).
    """

    radio_failures: list[RadioFailure] = dataclasses.field(default_factory=list)
    cable_breaks: list[CableBreak] = dataclasses.field(default_factory=list)
    on_cable_break: str = "continue"


def _default_simulator_config() -> SimulatorConfig:
    # Witness isolation is 0.01 * accuracy seconds wide: 1e-8 s here.
    return SimulatorConfig(accuracy=1e-6, max_step_size=0.1)


@dataclasses.dataclass
class Scenario:
    """One run; the defaults are the simulation of Section IV. Load one with
    `load_scenario`; every key can be overridden (`--set key.path=value`).

    description: a line shown by `stcpf-drake scenarios`.
    duration: the simulated time, s.
    team: a TeamConfig.
    coordination: the protocol: !SelfTriggered (eqs. 4-5), !Periodic or !Continuous
      (eq. 3).
    network: the links between the UAVs: !Ideal (the paper's) or !Lossy.
    simulator: Drake's SimulatorConfig (integration_scheme, max_step_size, accuracy, ...);
      the accuracy is also the context's: the witness window is 0.01 * accuracy s.
    output: an OutputConfig.
    transport: a TransportConfig for the physics of Section V, or None.
    faults: a FaultsConfig.
    """

    description: str = ""
    duration: float = 30.0
    team: TeamConfig = dataclasses.field(default_factory=TeamConfig)
    coordination: Protocol = dataclasses.field(default_factory=SelfTriggered)
    simulator: SimulatorConfig = dataclasses.field(default_factory=_default_simulator_config)
    output: OutputConfig = dataclasses.field(default_factory=OutputConfig)
    transport: typing.Optional[TransportConfig] = None
    faults: FaultsConfig = dataclasses.field(default_factory=FaultsConfig)
    network: Network = dataclasses.field(default_factory=Ideal)

    @property
    def n(self) -> int:
        return len(self.team.start_times)

    def graph(self) -> CommunicationGraph:
        try:
            return CommunicationGraph.from_edges(self.n, self.team.edges)
        except ValueError as error:
            raise ScenarioError(str(error)) from None

    def to_yaml(self) -> str:
        """The scenario as a file writes it, every variant with its tag (Drake's dump
        leaves out the tag of a Union's first alternative)."""
        return tagged_yaml(current_tags(Scenario, yaml_load(data=yaml_dump_typed(self)), self))


def bundled(folder: str) -> list[str]:
    """Names of the YAML files the package ships in `folder` (scenarios, studies)."""
    files = (resources.files("stcpf_drake") / folder).iterdir()
    return sorted(p.name[:-5] for p in files if p.name.endswith(".yaml"))


def bundled_scenarios() -> list[str]:
    """Names of the scenarios shipped with the package."""
    return bundled("scenarios")


def resolve_file(name_or_path: str | Path, folder: str) -> Path | None:
    """The file at `name_or_path`, or the package's `folder`/<name>.yaml; None if neither."""
    path = Path(name_or_path)
    if path.is_file():
        return path
    bundled = resources.files("stcpf_drake") / folder / f"{name_or_path}.yaml"
    return Path(str(bundled)) if bundled.is_file() else None


def read_yaml_file(path: Path, what: str, instead: str):
    """The plain data of the YAML file at `path` (a `what`: scenario, sweep file), for every
    file the package reads from the command line; a ScenarioError naming the file if it does
    not parse or holds no key (empty, comments only, or `{}`), which would otherwise run
    defaults nobody wrote. `instead` says what to do then."""
    try:
        plain = yaml_load(filename=str(path))
    except (RuntimeError, yaml.YAMLError) as error:
        raise ScenarioError(f"{path}: {error}") from None
    if plain is None or plain == {}:
        raise ScenarioError(f"{path}: this {what} file holds no key (it is empty, or only "
                            f"comments, or {{}}); {instead}")
    return plain


def scenario_path(name_or_path: str | Path) -> Path:
    """A bundled scenario's file, or the given path if it exists."""
    path = resolve_file(name_or_path, "scenarios")
    if path is None:
        close = difflib.get_close_matches(str(name_or_path), bundled_scenarios(), n=1)
        hint = f"did you mean {close[0]!r}? " if close else ""
        raise ScenarioError(
            f"no scenario file {str(name_or_path)!r} and no bundled scenario of that name; "
            f"{hint}bundled: {', '.join(bundled_scenarios())}")
    return path


def _overlay_yaml(dotted: str, value) -> str:
    """`a.b.c`, `v` -> `a: {b: {c: v}}` for an override on the command line; a bare tag
    `!Periodic` is the variant with its defaults, `!Periodic {}`. A value that is not text
    (a number, a bool, a list from Python) is written as JSON, which YAML reads alike."""
    if not isinstance(value, str):
        value = json.dumps(value)
    text = f"{value} {{}}" if re.fullmatch(r"\s*![A-Za-z_]\w*\s*", value) else value
    for key in reversed(dotted.split(".")):
        if not key.isidentifier():
            raise ScenarioError(f"override {dotted}={value}: {key!r} is not a key name")
        text = f"{{{key}: {text}}}"
    return text[1:-1]


EMPTY_SCENARIO_HINT = ("name a bundled scenario instead (`stcpf-drake scenarios` lists them, "
                       "e.g. paper_simulation), or write at least one key it changes from the "
                       "defaults, e.g. `duration: 10.0`")


def load_scenario(name_or_path: "str | Path | None" = "paper_simulation", *,
                  overrides: dict[str, object] | None = None,
                  data: str | None = None) -> Scenario:
    """Loads and validates a scenario.

    name_or_path: a bundled name (see `bundled_scenarios()`) or a YAML file (a file with
      no key is refused, see `read_yaml_file`).
    overrides: dotted keys to YAML values, e.g. {"coordination.k": "0.8"}, or to Python
      numbers, bools and lists, e.g. {"team.generate.size": 100}.
    data: YAML text read on top of the file (or of the defaults if
      name_or_path is None).
    """
    scenario = Scenario()
    sources = []
    if name_or_path is not None:
        path = scenario_path(name_or_path)
        sources.append((str(path), None, dict(filename=str(path))))
    if data is not None:
        sources.append(("the given YAML text", None, dict(data=data)))
    for key, value in (overrides or {}).items():
        sources.append((f"override {key}={value}", key, dict(data=_overlay_yaml(key, value))))
    for where, key, source in sources:
        if "filename" in source:
            plain = read_yaml_file(Path(source["filename"]), "scenario", EMPTY_SCENARIO_HINT)
        else:
            try:
                plain = yaml_load(**source)
            except (RuntimeError, yaml.YAMLError) as error:
                raise ScenarioError(f"{where}: {error}") from None
        if plain is None:           # an empty text: nothing to change
            continue
        plain = current_tags(Scenario, plain, scenario)
        error = schema_error(Scenario, plain, choices=_choices)
        if error is not None:
            raise ScenarioError(f"{where}: {error}")
        if key is not None and key.startswith("transport.") and scenario.transport is None:
            raise ScenarioError(
                f"{where}: this scenario has no `transport` section (it runs the coordination "
                f"alone), and {key} would add the whole transport physics of Section V with "
                "its defaults. Start from a transport scenario instead, e.g. "
                f"`stcpf-drake run paper_experiment --set {key}={value}`, or write a "
                "scenario file with a `transport:` section")
        try:
            scenario = yaml_load_typed(schema=Scenario, defaults=scenario,
                                       data=yaml_dump(plain))
        except (RuntimeError, ValueError, TypeError, AssertionError, AttributeError,
                yaml.YAMLError) as error:
            raise ScenarioError(f"{where}: {error}") from None
        if "filename" in source:
            _search_beside(scenario, Path(source["filename"]))
    generate_team(scenario)
    validate(scenario)
    return scenario


def _search_beside(scenario: Scenario, path: Path):
    """A law of your own is looked for beside the scenario file that names it."""
    trigger = getattr(scenario.coordination, "trigger", None)
    folder = str(path.resolve().parent)
    if isinstance(trigger, OwnLaw) and folder not in trigger.search_path:
        trigger.search_path.append(folder)


def generate_team(scenario: Scenario) -> Scenario:
    """Fills team.start_times and team.edges from team.generate, if given."""
    g = scenario.team.generate
    if g is None:
        return scenario
    check(isinstance(g.size, int) and 2 <= g.size <= MAX_TEAM_SIZE, "team.generate.size",
          g.size, f"2 to {MAX_TEAM_SIZE} UAVs")
    non_negative("team.generate.start_spread", g.start_spread)
    positive("team.generate.radius", g.radius)
    try:
        graph = CommunicationGraph.generate(g.size, g.graph, radius=g.radius, seed=g.seed)
    except ValueError as error:
        raise ScenarioError(str(error)) from None
    rng = np.random.default_rng(g.seed)
    scenario.team.start_times = [float(x) for x in np.round(
        rng.uniform(0.0, g.start_spread, g.size), 3)]
    scenario.team.edges = [list(e) for e in graph.edges]
    if scenario.transport is not None and not scenario.transport.formation:
        scenario.transport.formation = regular_polygon(g.size, scenario.transport)
    return scenario


def regular_polygon(n: int, transport) -> list[list[float]]:
    """n formation offsets on a circle whose chords to neighbours are 12 m, like the paper's
    triangle, capped so every cable can still lift the payload."""
    radius = min(6.0 / math.sin(math.pi / n), 0.6 * transport.cable.initial_length)
    return [[radius * math.sin(2 * math.pi * i / n), radius * math.cos(2 * math.pi * i / n), 0.0]
            for i in range(n)]


def validate(scenario: Scenario) -> Scenario:
    """Checks a scenario; raises ScenarioError naming the first bad key. Each section's
    variant checks its own keys (`validate` of the configs)."""
    positive("duration", scenario.duration)
    starts = scenario.team.start_times
    check(2 <= len(starts) <= MAX_TEAM_SIZE, "team.start_times", f"{len(starts)} entries",
          f"give one start time per UAV, 2 to {MAX_TEAM_SIZE} UAVs")
    for i, t in enumerate(starts):
        non_negative(f"team.start_times[{i}]", t)
        check(t < scenario.duration, f"team.start_times[{i}]", t,
              f"UAV {i + 1} would start after the run ends (duration {scenario.duration})")
    scenario.graph()
    one_of("team.layout", scenario.team.layout, LAYOUTS)
    check(scenario.output.log_period > 0 or scenario.n <= MAX_TEAM_LOGGED_EVERY_STEP,
          "output.log_period", scenario.output.log_period,
          f"0 logs all {scenario.n} UAVs at every Simulator step, which grows without "
          f"bound for a team this large; set a period (e.g. output.log_period: 0.1)")
    scenario.coordination.validate("coordination")
    sim = scenario.simulator
    one_of("simulator.integration_scheme", sim.integration_scheme, GetIntegrationSchemes())
    positive("simulator.accuracy", sim.accuracy)
    positive("simulator.max_step_size", sim.max_step_size)
    check(sim.start_time == 0, "simulator.start_time", sim.start_time,
          "the mission begins at t = 0 (gamma_i(0) = 0); shift team.start_times instead")
    non_negative("output.log_period", scenario.output.log_period)
    if scenario.transport is not None:
        scenario.transport.validate(scenario.n, scenario.duration, scenario.simulator)
    validate_faults(scenario)
    scenario.network.validate("network", scenario.coordination)
    return scenario


def validate_faults(scenario: Scenario):
    f = scenario.faults
    for i, failure in enumerate(f.radio_failures):
        check(isinstance(failure.uav, int) and 1 <= failure.uav <= scenario.n,
              f"faults.radio_failures[{i}].uav", failure.uav, f"a UAV id from 1 to {scenario.n}")
        non_negative(f"faults.radio_failures[{i}].at", failure.at)
    for i, br in enumerate(f.cable_breaks):
        check(scenario.transport is not None, f"faults.cable_breaks[{i}]", br.cable,
              "cables exist only in a transport scenario")
        check(isinstance(br.cable, int) and 1 <= br.cable <= scenario.n,
              f"faults.cable_breaks[{i}].cable", br.cable, f"a cable id from 1 to {scenario.n}")
        positive(f"faults.cable_breaks[{i}].at", br.at)
    one_of("faults.on_cable_break", f.on_cable_break, CABLE_BREAK_ACTIONS)


def _choices(schema, name: str):
    """The names a string field of the scenario allows, for the messages of a wrong type."""
    return {(ChatteringConfig, "action"): CHATTERING_ACTIONS,
            (GenerateConfig, "graph"): GRAPH_KINDS, (TeamConfig, "layout"): LAYOUTS,
            (FaultsConfig, "on_cable_break"): CABLE_BREAK_ACTIONS, (Circle, "ramp"): RAMPS,
            (Waypoints, "ramp"): RAMPS,
            (PayloadConfig, "start"): PAYLOAD_STARTS,
            (TransportConfig, "replay_camera"): REPLAY_CAMERAS,
            (MultibodyPlantConfig, "contact_model"): CONTACT_MODELS,
            (SimulatorConfig, "integration_scheme"): tuple(GetIntegrationSchemes()),
            }.get((schema, name))
