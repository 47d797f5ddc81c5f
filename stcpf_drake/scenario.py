"""Scenario files: dataclasses loaded with Drake's `yaml_load_typed`.

A scenario holds everything a run needs; `load_scenario` reads one (a bundled
name or a path), `validate` checks it before any Drake system is built, with
messages that name the key, the value and what is allowed. Misspelt keys are
rejected by `yaml_load_typed` itself.
"""

import dataclasses
import difflib
import math
import typing
from importlib import resources
from pathlib import Path

import numpy as np
import yaml
from pydrake.common.yaml import yaml_dump_typed, yaml_load, yaml_load_typed
from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.analysis import GetIntegrationSchemes, SimulatorConfig

from .graph import GRAPH_KINDS, CommunicationGraph
from .physics.cables import coupling_radius, largest_stable_step
from .physics.plant import (CORNER_RADIUS, initial_positions, mission_path, payload_attachments,
                            resting_height, rope)
from .physics.quadrotor import GRAVITY, QuadrotorModel
from .coordination import triggers
from .schema import schema_error

PROTOCOLS = ("continuous", "periodic", "self_triggered")
LAYOUTS = ("auto", "per_uav", "team")
# Logging every Simulator step stores the whole team at every step: refused above this.
MAX_TEAM_LOGGED_EVERY_STEP = 30
LAWS = ("as_printed", "restarting_clock", "seyboth", "dynamic")
CHECKS = ("witness", "control_tick")
RAMPS = ("printed", "raised_cosine")
CHATTERING_ACTIONS = ("stop", "dwell")
NETWORK_MODELS = ("ideal", "lossy")
CABLE_BREAK_ACTIONS = ("continue", "stop")
MAX_TEAM_SIZE = 10000
CABLE_MODELS = ("massless", "beads")
MAX_BEADS = 200
CONTACT_MODELS = ("point", "hydroelastic", "hydroelastic_with_fallback")
PAYLOAD_STARTS = ("ground", "hanging")
REPLAY_CAMERAS = ("follow", "fixed")


class ScenarioError(ValueError):
    """A scenario that cannot run; the message names the key and what is allowed."""


@dataclasses.dataclass
class GenerateConfig:
    """A generated team (`team.generate`).

    size: the number of UAVs, 2 to 1000.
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

    start_times: t_start^i of eq. (2), one per UAV, s (2 to 1000 UAVs).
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
class TriggerConfig:
    """The triggering law of eq. (5) (`coordination.trigger`).

    law: as_printed (alpha / sqrt(l_ii) exp(-beta t / 2), absolute t), restarting_clock
      (the same with t - t_k, the clock of eq. 14), seyboth (c0 + c1 exp(-rate t)),
      dynamic (Yi et al. 2019: sigma, theta, delta, eta0 and beta), or a law of your own:
      the import path "module:Class" of a class following
      coordination.triggers.ThresholdLaw (from Python, the class itself may be given;
      one that no import finds, e.g. defined in a notebook, runs in that process only).
    params: the keyword arguments of a law of your own's constructor (numbers); the
      built-in laws take theirs from the keys below.
    alpha, beta: the threshold's alpha > 0 and beta > 0 (beta also of the dynamic law).
    c0, c1, rate: the Seyboth threshold c0 + c1 exp(-rate t), c0, c1 >= 0.
    dwell: a minimum time between two broadcasts of one UAV, s (0 for none).
    sigma, theta, delta, eta0: the dynamic law's parameters (eta0: its initial eta_i).
    check: `witness` (continuous time, isolated by the Simulator) or `control_tick`
      (evaluated every `tick` s, as the experiment ran it).
    tick: the control tick, s.
    """

    law: str = "restarting_clock"
    params: dict[str, float] = dataclasses.field(default_factory=dict)
    alpha: float = 0.5
    beta: float = 2.0
    c0: float = 0.0
    c1: float = 0.5
    rate: float = 0.5
    dwell: float = 0.0
    sigma: float = 0.5
    theta: float = 1.0
    delta: float = 0.5
    eta0: float = 0.1
    check: str = "witness"
    tick: float = 0.1


@dataclasses.dataclass
class ChatteringConfig:
    """Chattering (`coordination.chattering`): a UAV broadcasting faster than `max_rate`
    per second, counted over `window` s.

    max_rate: broadcasts per second; window: s (max_rate * window >= 1).
    action: `stop` the run with a message, or impose `dwell` (s) from then on (recorded).
    """

    max_rate: float = 100.0
    window: float = 0.5
    action: str = "stop"
    dwell: float = 0.01


@dataclasses.dataclass
class CoordinationConfig:
    """The consensus protocol (`coordination`).

    protocol: continuous (eq. 3), periodic (every `period` s) or self_triggered (eqs. 4-5).
    k: k of eq. (4), or k_c of eq. (3) for the continuous protocol.
    period: the broadcast period of the periodic protocol, s.
    trigger: the TriggerConfig of the self-triggered protocol.
    chattering: the ChatteringConfig of the self-triggered protocol.
    """

    protocol: str = "self_triggered"
    k: float = 0.5
    period: float = 0.1
    trigger: TriggerConfig = dataclasses.field(default_factory=TriggerConfig)
    chattering: ChatteringConfig = dataclasses.field(default_factory=ChatteringConfig)


@dataclasses.dataclass
class OutputConfig:
    """What a run records (`output`).

    log_period: sampling of the time series, s (0: every Simulator step, which includes
      the instant before and after every event).
    compare_continuous: also run the continuous protocol on the same team for Fig. 4.
    figures: draw the PNG figures.
    """

    log_period: float = 0.0
    compare_continuous: bool = True
    figures: bool = True


@dataclasses.dataclass
class QuadrotorConfig:
    """A DJI Matrice 210 class quadrotor, X configuration, four rotors
    (`transport.quadrotor`).

    mass: kg; wheelbase: the rotor-to-rotor diagonal, m.
    max_takeoff_mass, thrust_to_weight: each rotor's thrust limit is
      thrust_to_weight * max_takeoff_mass * g / 4 (max_takeoff_mass > mass).
    yaw_moment_ratio: rotor drag torque per newton of thrust, m.
    attachment: the cable's attachment point below the body origin, m.
    """

    mass: float = 4.6
    wheelbase: float = 0.643
    max_takeoff_mass: float = 6.14
    thrust_to_weight: float = 1.6
    yaw_moment_ratio: float = 0.016
    attachment: float = 0.15


@dataclasses.dataclass
class PayloadConfig:
    """The payload, a uniform solid box (`transport.payload`), upright: on the ground it
    rests on its bottom face, so it stays where it is put while the cables are slack.

    mass: kg; size: its edges [x, y, z], m.
    point_mass: tie every cable to its centre of mass (no cable then turns it: it flies as
      a point mass); otherwise cable i is tied `attach_radius` (m, on the top face: at most
      half its shorter edge) from the top face's centre toward UAV i.
    start: `ground` (at rest on the ground, as in Section V) or `hanging` (at rest on
      taut cables under the UAVs).
    """

    RETIRED_KEYS: typing.ClassVar[dict] = {
        "radius": "the payload is a box: give its edges, size: [x, y, z] in metres"}

    mass: float = 1.7
    size: list[float] = dataclasses.field(default_factory=lambda: [0.3, 0.3, 0.3])
    point_mass: bool = False
    attach_radius: float = 0.1
    start: str = "ground"


@dataclasses.dataclass
class Reel:
    """A cable reeled at a constant `rate` (m/s, < 0 reels in) from t = `begin` to `end` s,
    `start` m long before."""

    start: float = 14.0
    rate: float = 0.0
    begin: float = 0.0
    end: float = math.inf


@dataclasses.dataclass
class CableConfig:
    """A tension-only rope, one per UAV (`transport.cable`). The default is a 4 mm braided
    nylon (polyamide) rope: E = 2 GPa effective, EA = 25 kN, so 1.8 kN/m over 14 m, 10 g/m.

    length: m, or a schedule: a list of [t, L] points (joined linearly, held before the
      first and after the last) or a `!Reel {start, rate, begin, end}`.
    rope_length: the rope the winch holds, m (null: the length at t = 0).
    diameter: m; youngs_modulus: Pa.
    damping_ratio: damping as a fraction of critical for the payload's share at the
      initial length.
    breaking_strain: the strain (d - L) / L at which it breaks.
    model: `massless` (one spring-damper) or `beads` (`segments` point-mass beads of
      `density` kg/m in all, joined by segments + 1 tension-only spring-dampers with the
      same EA and damping per unit length).
    """

    length: typing.Union[list[list[float]], float, int, Reel] = 14.0
    diameter: float = 0.004
    youngs_modulus: float = 2.0e9
    damping_ratio: float = 0.1
    breaking_strain: float = 0.15
    model: str = "massless"
    segments: int = 8
    density: float = 0.010
    rope_length: typing.Optional[float] = None

    @property
    def initial_length(self) -> float:
        """The length at t = 0 (NaN for a schedule too malformed to tell)."""
        if isinstance(self.length, Reel):
            return self.length.start
        if isinstance(self.length, list):
            first = self.length[0] if self.length else None
            return float(first[1]) if isinstance(first, list) and len(first) == 2 else math.nan
        return float(self.length)

    def length_points(self, duration: float) -> list[tuple[float, float]]:
        """The schedule L(t) over [0, duration] as [t, L] points joined linearly (L held
        before the first and after the last)."""
        length = self.length
        if isinstance(length, Reel):
            end = min(length.end, duration)
            points = [(0.0, length.start)]
            if length.begin < end:
                points += [(length.begin, length.start),
                           (end, length.start + length.rate * (end - length.begin))]
            return points
        if isinstance(length, list):
            return [(float(t), float(L)) for t, L in length]
        return [(0.0, float(length))]


@dataclasses.dataclass
class PathConfig:
    """The mission path of Section V (`transport.path`).

    start_altitude: the path starts at [0, 0, start_altitude], m.
    ramp: `printed` (the speed ramps as printed, cos(2 (gamma - a) / pi)) or
      `raised_cosine` (the exact half period over 5 s).
    radius: the radius of the circle the path turns on, m.
    """

    start_altitude: float = 12.3
    ramp: str = "printed"
    radius: float = 30.0


@dataclasses.dataclass
class ControlConfig:
    """Path following, Problem 1 (`transport.control`).

    period, position_gain, max_speed: the outer loop runs every `period` s:
      v_cmd = dp_d/dgamma * dgamma/dt + position_gain * (p_d - p), at most max_speed m/s.
    inner_period, velocity_gain, velocity_integral_gain, max_tilt_deg: the inner loop,
      every `inner_period` s (<= period), tracks v_cmd with a PI velocity loop, its tilt
      limited to max_tilt_deg (< 80),
    attitude_frequency, attitude_damping: over a geometric SO(3) attitude controller
      (Lee et al. 2010) of this natural frequency (rad/s) and damping ratio.
    """

    period: float = 0.1
    position_gain: float = 0.8
    max_speed: float = 4.0
    inner_period: float = 0.01
    velocity_gain: float = 2.5
    velocity_integral_gain: float = 0.6
    max_tilt_deg: float = 30.0
    attitude_frequency: float = 12.0
    attitude_damping: float = 0.9


@dataclasses.dataclass
class WindConfig:
    """Wind (`transport.wind`): the force on a body is drag_area * |w - v| (w - v), with
    drag_area = rho Cd A / 2 (kg/m).

    mean: the steady wind [x, y, z], m/s.
    gust_intensity, gust_time_constant: first-order (Dryden-like) gusts of this standard
      deviation (m/s) and time constant (s).
    uav_drag_area, payload_drag_area: kg/m (the payload's: the default 0.3 m cube face on,
      Cd 1.05, rho 1.225 kg/m^3).
    seed: seeds the gusts.
    """

    mean: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    gust_intensity: float = 0.0
    gust_time_constant: float = 2.0
    uav_drag_area: float = 0.15
    payload_drag_area: float = 0.058
    seed: int = 0


def _default_plant_config() -> MultibodyPlantConfig:
    # A discrete (SAP) plant at 10 ms: the stiff rope and the resting contact cost a
    # continuous, error-controlled plant more, smaller steps (benchmarks/bench_transport.py).
    # Its output ports are not sampled, so its step is a discrete update: a sampled plant
    # steps in an unrestricted update, and Drake then applies every unrestricted update
    # of the step, the coordination's per-step ones included, whose outputs (each UAV's
    # foresight, consensus and inbox) it would recompute at every plant step.
    return MultibodyPlantConfig(time_step=0.01, contact_model="point",
                                discrete_contact_approximation="lagged",
                                use_sampled_output_ports=False)


@dataclasses.dataclass
class TransportConfig:
    """The tethered transport of Section V in a MultibodyPlant (`transport`; absent: the
    coordination alone).

    plant: Drake's MultibodyPlantConfig (time_step, contact_model, ...).
    quadrotor, payload, cable, path, control, wind: the QuadrotorConfig, PayloadConfig,
      CableConfig, PathConfig, ControlConfig and WindConfig.
    formation: the offsets r_i of eq. (1), one [x, y, z] per UAV, m.
    meshcat: record the flight and save replay.html.
    replay_camera: `follow` (the camera follows the team through the flight) or `fixed`
      (it keeps the start view).
    min_altitude: a UAV lower than this ends the run, m.
    """

    plant: MultibodyPlantConfig = dataclasses.field(default_factory=_default_plant_config)
    quadrotor: QuadrotorConfig = dataclasses.field(default_factory=QuadrotorConfig)
    payload: PayloadConfig = dataclasses.field(default_factory=PayloadConfig)
    cable: CableConfig = dataclasses.field(default_factory=CableConfig)
    # The equilateral triangle of side 12 m about the payload that Section V describes.
    # (The printed r_1 = [0, 6 sqrt 3, 0], r_2,3 = [-+6, -3 sqrt 3, 0] are 12, 16.7 and
    # 16.7 m apart; their y is 1.5 times that of the triangle the text describes.)
    formation: list[list[float]] = dataclasses.field(default_factory=lambda: [
        [0.0, 4.0 * math.sqrt(3.0), 0.0], [-6.0, -2.0 * math.sqrt(3.0), 0.0],
        [6.0, -2.0 * math.sqrt(3.0), 0.0]])
    path: PathConfig = dataclasses.field(default_factory=PathConfig)
    control: ControlConfig = dataclasses.field(default_factory=ControlConfig)
    wind: WindConfig = dataclasses.field(default_factory=WindConfig)
    meshcat: bool = False
    replay_camera: str = "follow"     # follow (the team, through the flight) | fixed
    min_altitude: float = 0.3


@dataclasses.dataclass
class BurstLossConfig:
    """Gilbert-Elliott loss (`network.burst`): a good/bad chain per link, stepped once per
    packet.

    p_good_to_bad, p_bad_to_good: the chain's transition probabilities.
    loss_good, loss_bad: the loss probability in each state.
    """

    p_good_to_bad: float = 0.05
    p_bad_to_good: float = 0.3
    loss_good: float = 0.0
    loss_bad: float = 0.8


@dataclasses.dataclass
class NetworkConfig:
    """The links between the UAVs (`network`).

    model: `ideal` (the paper: instant, lossless) or `lossy`.
    delay, jitter: with `lossy`, a packet arrives delay + U[0, jitter) s after it was sent.
    loss: with `lossy`, the probability that a link loses a packet, or
    burst: a BurstLossConfig for bursts of loss.
    seed: the draws are a function of it, the link and the packet's count, so a run is
      reproducible.
    """

    model: str = "ideal"
    delay: float = 0.0
    jitter: float = 0.0
    loss: float = 0.0
    burst: typing.Optional[BurstLossConfig] = None
    seed: int = 0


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
    team: a TeamConfig; coordination: a CoordinationConfig; network: a NetworkConfig.
    simulator: Drake's SimulatorConfig (integration_scheme, max_step_size, accuracy, ...);
      the accuracy is also the context's: the witness window is 0.01 * accuracy s.
    output: an OutputConfig.
    transport: a TransportConfig for the physics of Section V, or None.
    faults: a FaultsConfig.
    """

    description: str = ""
    duration: float = 30.0
    team: TeamConfig = dataclasses.field(default_factory=TeamConfig)
    coordination: CoordinationConfig = dataclasses.field(default_factory=CoordinationConfig)
    simulator: SimulatorConfig = dataclasses.field(default_factory=_default_simulator_config)
    output: OutputConfig = dataclasses.field(default_factory=OutputConfig)
    transport: typing.Optional[TransportConfig] = None
    faults: FaultsConfig = dataclasses.field(default_factory=FaultsConfig)
    network: NetworkConfig = dataclasses.field(default_factory=NetworkConfig)

    @property
    def n(self) -> int:
        return len(self.team.start_times)

    def graph(self) -> CommunicationGraph:
        try:
            return CommunicationGraph.from_edges(self.n, self.team.edges)
        except ValueError as error:
            raise ScenarioError(str(error)) from None

    def to_yaml(self) -> str:
        return yaml_dump_typed(self)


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


def _overlay_yaml(dotted: str, value: str) -> str:
    """`a.b.c`, `v` -> `a: {b: {c: v}}` for an override on the command line."""
    text = value
    for key in reversed(dotted.split(".")):
        if not key.isidentifier():
            raise ScenarioError(f"override {dotted}={value}: {key!r} is not a key name")
        text = f"{{{key}: {text}}}"
    return text[1:-1]


EMPTY_SCENARIO_HINT = ("name a bundled scenario instead (`stcpf-drake scenarios` lists them, "
                       "e.g. paper_simulation), or write at least one key it changes from the "
                       "defaults, e.g. `duration: 10.0`")


def load_scenario(name_or_path: "str | Path | None" = "paper_simulation", *,
                  overrides: dict[str, str] | None = None,
                  data: str | None = None) -> Scenario:
    """Loads and validates a scenario.

    name_or_path: a bundled name (see `bundled_scenarios()`) or a YAML file (a file with
      no key is refused, see `read_yaml_file`).
    overrides: dotted keys to YAML values, e.g. {"coordination.k": "0.8"}.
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
            scenario = yaml_load_typed(schema=Scenario, defaults=scenario, **source)
        except (RuntimeError, ValueError, TypeError, AssertionError, AttributeError,
                yaml.YAMLError) as error:
            raise ScenarioError(f"{where}: {error}") from None
    generate_team(scenario)
    validate(scenario)
    return scenario


def generate_team(scenario: Scenario) -> Scenario:
    """Fills team.start_times and team.edges from team.generate, if given."""
    g = scenario.team.generate
    if g is None:
        return scenario
    _check(isinstance(g.size, int) and 2 <= g.size <= MAX_TEAM_SIZE, "team.generate.size",
           g.size, f"2 to {MAX_TEAM_SIZE} UAVs")
    _non_negative("team.generate.start_spread", g.start_spread)
    _positive("team.generate.radius", g.radius)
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


# Drake runs these at a fixed step (max_step_size) whatever use_error_control says.
FIXED_STEP_SCHEMES = ("explicit_euler", "runge_kutta2", "semi_explicit_euler")


def at_fixed_step(sim) -> bool:
    """Whether Drake's Simulator runs the SimulatorConfig `sim`'s integrator at a fixed
    step (max_step_size): a fixed-step scheme, or error control off."""
    return not sim.use_error_control or sim.integration_scheme in FIXED_STEP_SCHEMES


def _check(condition: bool, key: str, value, allowed: str):
    if not condition:
        raise ScenarioError(f"{key} = {value!r}: {allowed}")


def _positive(key: str, value):
    _check(isinstance(value, (int, float)) and math.isfinite(value) and value > 0,
           key, value, "must be a finite number > 0")


def _non_negative(key: str, value):
    _check(isinstance(value, (int, float)) and math.isfinite(value) and value >= 0,
           key, value, "must be a finite number >= 0")


def validate(scenario: Scenario) -> Scenario:
    """Checks a scenario; raises ScenarioError naming the first bad key."""
    _positive("duration", scenario.duration)
    starts = scenario.team.start_times
    _check(2 <= len(starts) <= MAX_TEAM_SIZE, "team.start_times", f"{len(starts)} entries",
           f"give one start time per UAV, 2 to {MAX_TEAM_SIZE} UAVs")
    for i, t in enumerate(starts):
        _non_negative(f"team.start_times[{i}]", t)
        _check(t < scenario.duration, f"team.start_times[{i}]", t,
               f"UAV {i + 1} would start after the run ends (duration {scenario.duration})")
    scenario.graph()
    _check(scenario.team.layout in LAYOUTS, "team.layout", scenario.team.layout,
           f"allowed: {', '.join(LAYOUTS)}")
    _check(scenario.output.log_period > 0 or scenario.n <= MAX_TEAM_LOGGED_EVERY_STEP,
           "output.log_period", scenario.output.log_period,
           f"0 logs all {scenario.n} UAVs at every Simulator step, which grows without "
           f"bound for a team this large; set a period (e.g. output.log_period: 0.1)")

    c = scenario.coordination
    _check(c.protocol in PROTOCOLS, "coordination.protocol", c.protocol,
           f"allowed: {', '.join(PROTOCOLS)}")
    _positive("coordination.k", c.k)
    if c.protocol == "periodic":
        _positive("coordination.period", c.period)
    if c.protocol == "self_triggered":
        tr = c.trigger
        if tr.law in LAWS:
            _check(not tr.params, "coordination.trigger.params", tr.params,
                   f"the built-in law {tr.law} takes no params; its parameters are keys of "
                   "coordination.trigger (alpha, beta, c0, c1, rate, sigma, ...)")
        else:
            law = make_law(tr)
            _check(tr.check == "witness" or not getattr(law, "uses_packets", False),
                   "coordination.trigger.check", tr.check,
                   f"the law {tr.law} reads the packets (uses_packets); it runs on its "
                   "witness only")
        if tr.law == "dynamic":
            for key in ("sigma", "theta", "eta0", "beta"):
                _positive(f"coordination.trigger.{key}", getattr(tr, key))
            _check(isinstance(tr.delta, (int, float)) and 0.0 <= tr.delta <= 1.0,
                   "coordination.trigger.delta", tr.delta, "must lie in [0, 1]")
            _check(tr.check == "witness", "coordination.trigger.check", tr.check,
                   "the dynamic law runs on its witness only")
        elif tr.law not in LAWS:
            pass                                 # a law of the user's: checked above
        elif tr.law == "seyboth":
            _non_negative("coordination.trigger.c0", tr.c0)
            _non_negative("coordination.trigger.c1", tr.c1)
            _check(tr.c0 + tr.c1 > 0, "coordination.trigger.c0 + c1", tr.c0 + tr.c1,
                   "must be > 0, or the threshold is zero from the start")
            _positive("coordination.trigger.rate", tr.rate)
        else:
            _positive("coordination.trigger.alpha", tr.alpha)
            _positive("coordination.trigger.beta", tr.beta)
        _non_negative("coordination.trigger.dwell", tr.dwell)
        ch = c.chattering
        _positive("coordination.chattering.max_rate", ch.max_rate)
        _positive("coordination.chattering.window", ch.window)
        _check(ch.max_rate * ch.window >= 1, "coordination.chattering.max_rate * window",
               ch.max_rate * ch.window, "must be >= 1 broadcast")
        _check(ch.action in CHATTERING_ACTIONS, "coordination.chattering.action", ch.action,
               f"allowed: {', '.join(CHATTERING_ACTIONS)}")
        _positive("coordination.chattering.dwell", ch.dwell)

    sim = scenario.simulator
    _check(sim.integration_scheme in GetIntegrationSchemes(), "simulator.integration_scheme",
           sim.integration_scheme, f"allowed: {', '.join(GetIntegrationSchemes())}")
    _positive("simulator.accuracy", sim.accuracy)
    _positive("simulator.max_step_size", sim.max_step_size)
    _check(sim.start_time == 0, "simulator.start_time", sim.start_time,
           "the mission begins at t = 0 (gamma_i(0) = 0); shift team.start_times instead")
    _non_negative("output.log_period", scenario.output.log_period)
    if c.protocol == "self_triggered":
        _check(c.trigger.check in CHECKS, "coordination.trigger.check", c.trigger.check,
               f"allowed: {', '.join(CHECKS)}")
        if c.trigger.check == "control_tick":
            _positive("coordination.trigger.tick", c.trigger.tick)
    if scenario.transport is not None:
        validate_transport(scenario)
    validate_faults(scenario)
    validate_network(scenario)
    return scenario


# Law classes given from Python (not by import path), by the import path they are named by.
_GIVEN_LAWS: dict[str, type] = {}


def make_law(trigger: TriggerConfig, key: str = "coordination.trigger"):
    """The threshold law of a TriggerConfig (triggers.ThresholdLaw): a built-in one by its
    name, or the class at its import path "module:Class" (a class given from Python is
    kept under its path, which `trigger.law` then holds) made with `params`. Raises a
    ScenarioError naming the key for a path that does not import, a class that does not
    follow the protocol and params unknown or missing; None for the dynamic law."""
    law = trigger.law
    if isinstance(law, type):
        path = triggers.law_path(law)
        _GIVEN_LAWS[path] = law
        trigger.law = law = path
    _check(isinstance(law, str), f"{key}.law", law, "expected a name or \"module:Class\"")
    if law == "dynamic":
        return None
    if law in triggers.BUILTIN_LAWS:
        cls, names = triggers.BUILTIN_LAWS[law]
        return cls(*(getattr(trigger, name) for name in names))
    allowed = (f"allowed: {', '.join(LAWS)}, or the import path \"module:Class\" of a law of "
               "your own (see stcpf_drake.coordination.triggers.ThresholdLaw)")
    _check(":" in law, f"{key}.law", law, allowed)
    cls = _GIVEN_LAWS.get(law)
    if cls is None:
        try:
            cls = triggers.import_law(law)
        except ValueError as error:
            raise ScenarioError(f"{key}.law = {law!r}: {error}; {allowed}") from None
    problems = triggers.check_law_class(cls)
    _check(not problems, f"{key}.law", law, "not a threshold law: " + "; ".join(problems)
           + " (see stcpf_drake.coordination.triggers.ThresholdLaw)")
    required, optional, anything = triggers.law_parameters(cls)
    params = dict(trigger.params)
    for name in params:
        _check(anything or name in required + optional, f"{key}.params.{name}", params[name],
               f"not a parameter of {law}; its parameters are: "
               f"{', '.join(required + optional) or 'none'}")
    missing = [name for name in required if name not in params]
    if missing:
        raise ScenarioError(f"{key}.params.{missing[0]}: missing; {law} needs "
                            f"{', '.join(required)}" + (f" (and takes {', '.join(optional)})"
                                                        if optional else ""))
    try:
        instance = cls(**params)
    except Exception as error:     # noqa: BLE001 - a law that refuses its params
        raise ScenarioError(f"{key}.params = {params!r}: {law}({', '.join(params)}) raised "
                            f"{type(error).__name__}: {error}") from None
    _check(callable(getattr(instance, "threshold", None)), f"{key}.law", law,
           "its instances have no method threshold(t, t_k, view)")
    return instance


def validate_network(scenario: Scenario):
    net = scenario.network
    _check(net.model in NETWORK_MODELS, "network.model", net.model,
           f"allowed: {', '.join(NETWORK_MODELS)}")
    _non_negative("network.delay", net.delay)
    _non_negative("network.jitter", net.jitter)
    _check(isinstance(net.loss, (int, float)) and 0.0 <= net.loss < 1.0, "network.loss",
           net.loss, "a probability in [0, 1)")
    if net.burst is not None:
        for key in ("p_good_to_bad", "p_bad_to_good", "loss_good", "loss_bad"):
            value = getattr(net.burst, key)
            _check(isinstance(value, (int, float)) and 0.0 <= value <= 1.0,
                   f"network.burst.{key}", value, "a probability in [0, 1]")
    if net.model == "ideal":
        _check(net.delay == 0 and net.jitter == 0 and net.loss == 0 and net.burst is None,
               "network.model", net.model, "an ideal network has no delay, jitter or loss; "
               "set network.model: lossy")
    _check(scenario.coordination.protocol != "continuous" or net.model == "ideal",
           "network.model", net.model, "continuous communication (coordination.protocol: "
           "continuous) has no packets to delay or lose: use network.model: ideal")

def validate_faults(scenario: Scenario):
    f = scenario.faults
    for i, failure in enumerate(f.radio_failures):
        _check(isinstance(failure.uav, int) and 1 <= failure.uav <= scenario.n,
               f"faults.radio_failures[{i}].uav", failure.uav, f"a UAV id from 1 to {scenario.n}")
        _non_negative(f"faults.radio_failures[{i}].at", failure.at)
    for i, br in enumerate(f.cable_breaks):
        _check(scenario.transport is not None, f"faults.cable_breaks[{i}]", br.cable,
               "cables exist only in a transport scenario")
        _check(isinstance(br.cable, int) and 1 <= br.cable <= scenario.n,
               f"faults.cable_breaks[{i}].cable", br.cable, f"a cable id from 1 to {scenario.n}")
        _positive(f"faults.cable_breaks[{i}].at", br.at)
    _check(f.on_cable_break in CABLE_BREAK_ACTIONS, "faults.on_cable_break", f.on_cable_break,
           f"allowed: {', '.join(CABLE_BREAK_ACTIONS)}")


def validate_transport(scenario: Scenario):
    """The checks of the `transport` section (physics of Section V), with the physics'
    own models: the team's lift, the cables' reach and their stability at the plant step."""
    _check(scenario.transport.path.ramp in RAMPS, "transport.path.ramp",
           scenario.transport.path.ramp, f"allowed: {', '.join(RAMPS)}")
    t = scenario.transport
    n = scenario.n
    _validate_cable(scenario)
    _check(len(t.formation) == n, "transport.formation", f"{len(t.formation)} offsets",
           f"give one offset r_i per UAV ({n}, one per team.start_times), or none with "
           "team.generate for a regular polygon")
    for i, r in enumerate(t.formation):
        _check(len(r) == 3 and all(math.isfinite(v) for v in r), f"transport.formation[{i}]",
               r, "an offset is [x, y, z] in metres")
    q, p, cable = t.quadrotor, t.payload, t.cable
    length = cable.initial_length
    for key, value in (("quadrotor.mass", q.mass), ("quadrotor.wheelbase", q.wheelbase),
                       ("quadrotor.max_takeoff_mass", q.max_takeoff_mass),
                       ("quadrotor.thrust_to_weight", q.thrust_to_weight),
                       ("payload.mass", p.mass),
                       ("cable.diameter", cable.diameter),
                       ("cable.youngs_modulus", cable.youngs_modulus),
                       ("cable.breaking_strain", cable.breaking_strain),
                       ("path.radius", t.path.radius),
                       ("control.period", t.control.period),
                       ("control.inner_period", t.control.inner_period),
                       ("control.position_gain", t.control.position_gain),
                       ("control.max_speed", t.control.max_speed),
                       ("control.velocity_gain", t.control.velocity_gain),
                       ("control.attitude_frequency", t.control.attitude_frequency),
                       ("control.attitude_damping", t.control.attitude_damping),
                       ("control.max_tilt_deg", t.control.max_tilt_deg),
                       ("wind.gust_time_constant", t.wind.gust_time_constant)):
        _positive(f"transport.{key}", value)
    for key, value in (("quadrotor.yaw_moment_ratio", q.yaw_moment_ratio),
                       ("quadrotor.attachment", q.attachment),
                       ("payload.attach_radius", p.attach_radius),
                       ("cable.damping_ratio", cable.damping_ratio),
                       ("control.velocity_integral_gain", t.control.velocity_integral_gain),
                       ("wind.gust_intensity", t.wind.gust_intensity),
                       ("wind.uav_drag_area", t.wind.uav_drag_area),
                       ("wind.payload_drag_area", t.wind.payload_drag_area),
                       ("plant.time_step", t.plant.time_step)):
        _non_negative(f"transport.{key}", value)
    _check(q.max_takeoff_mass > q.mass, "transport.quadrotor.max_takeoff_mass",
           q.max_takeoff_mass, f"must exceed the quadrotor's mass ({q.mass} kg)")
    _check(t.control.max_tilt_deg < 80, "transport.control.max_tilt_deg", t.control.max_tilt_deg,
           "must be below 80 degrees")
    _check(t.control.inner_period <= t.control.period, "transport.control.inner_period",
           t.control.inner_period, f"must not exceed control.period ({t.control.period} s)")
    _check(len(p.size) == 3 and all(math.isfinite(v) and v > 2 * CORNER_RADIUS for v in p.size),
           "transport.payload.size", p.size,
           f"the box's edges [x, y, z] in metres, each finite and more than {2 * CORNER_RADIUS:g}")
    half = min(p.size[0], p.size[1]) / 2.0
    _check(p.point_mass or p.attach_radius <= half, "transport.payload.attach_radius",
           p.attach_radius, f"must lie on the payload's top face: at most {half:g} m, half its "
           "shorter edge (transport.payload.size)")
    _check(len(t.wind.mean) == 3 and all(math.isfinite(v) for v in t.wind.mean),
           "transport.wind.mean", t.wind.mean, "a wind velocity is [x, y, z] in m/s")
    _check(p.start in PAYLOAD_STARTS, "transport.payload.start", p.start,
           f"allowed: {', '.join(PAYLOAD_STARTS)}")
    _check(t.replay_camera in REPLAY_CAMERAS, "transport.replay_camera", t.replay_camera,
           f"allowed: {', '.join(REPLAY_CAMERAS)}")
    _check(t.plant.contact_model in CONTACT_MODELS, "transport.plant.contact_model",
           t.plant.contact_model, f"allowed: {', '.join(CONTACT_MODELS)}")
    model = QuadrotorModel.from_config(q)
    ropes = n * cable.density * cable.initial_length if cable.model == "beads" else 0.0
    team_weight = (n * q.mass + p.mass + ropes) * GRAVITY
    capacity = n * 4 * model.max_rotor_thrust
    _check(team_weight < capacity, "transport.payload.mass", p.mass,
           f"the team cannot lift it: {n} UAVs of {q.mass} kg, the payload"
           f"{f' and {ropes:.2f} kg of rope' if ropes else ''} weigh "
           f"{team_weight:.0f} N, the rotors give at most {capacity:.0f} N "
           "(quadrotor.thrust_to_weight x max_takeoff_mass)")
    below = np.array([0.0, 0.0, -q.attachment])
    start = np.asarray(mission_path(t).position(0.0))
    uavs = [start + np.asarray(r, dtype=float) for r in t.formation]
    resting = np.array([0.0, 0.0, resting_height(t)])
    for i, (uav, attach) in enumerate(zip(uavs, payload_attachments(t))):
        a = uav + below
        b = resting + attach
        horizontal = math.hypot(a[0] - b[0], a[1] - b[1])
        _check(length > horizontal, "transport.cable.length", cable.length,
               f"shorter than the {horizontal:.2f} m from UAV {i + 1}'s formation offset to its "
               "attachment on the payload: the payload could never leave the ground")
        _check(uav[2] > t.min_altitude, "transport.path.start_altitude", t.path.start_altitude,
               f"UAV {i + 1} would start below transport.min_altitude ({t.min_altitude} m)")
        if p.start == "ground":
            distance = float(np.linalg.norm(a - b))
            highest = b[2] + math.sqrt(length ** 2 - horizontal ** 2) + q.attachment
            _check(distance <= length, "transport.path.start_altitude",
                   t.path.start_altitude,
                   f"cable {i + 1} would start stretched ({distance:.2f} m > {length:g} m) "
                   f"over the payload on the ground; start at most {highest:.2f} m high")
    if p.start == "hanging":
        z = initial_positions(t)[1][2]
        rest = resting_height(t)
        _check(z > rest, "transport.path.start_altitude", t.path.start_altitude,
               f"too low for the payload to hang: it would be {rest - z:.2f} m into the "
               "ground; use payload.start: ground or fly higher")
    _validate_stability(scenario)
    sim = scenario.simulator
    if scenario.transport.plant.time_step == 0:
        _check(not at_fixed_step(sim), "simulator.integration_scheme", sim.integration_scheme,
               "a continuous plant (transport.plant.time_step: 0) needs an error-controlled "
               "integrator: set simulator.integration_scheme: runge_kutta3 (with "
               "use_error_control: true)")


def _validate_cable(scenario: Scenario):
    """The cable's model and its length schedule: positive, within the rope's length."""
    t = scenario.transport
    cable = t.cable
    _check(cable.model in CABLE_MODELS, "transport.cable.model", cable.model,
           f"allowed: {', '.join(CABLE_MODELS)}")
    length = cable.length
    if isinstance(length, Reel):
        for key in ("start", "rate", "begin", "end"):
            value = getattr(length, key)
            _check(isinstance(value, (int, float)) and not math.isnan(value)
                   and (key == "end" or math.isfinite(value)), f"transport.cable.length.{key}",
                   value, "must be a number")
        _positive("transport.cable.length.start", length.start)
        _check(length.begin >= 0.0, "transport.cable.length.begin", length.begin,
               "must be >= 0 s")
        _check(length.end > length.begin, "transport.cable.length.end", length.end,
               f"must be after begin ({length.begin} s)")
    elif isinstance(length, list):
        _check(len(length) > 0, "transport.cable.length", length,
               "a schedule needs at least one [t, L] point")
        for i, point in enumerate(length):
            _check(len(point) == 2 and all(math.isfinite(v) for v in point),
                   f"transport.cable.length[{i}]", point, "a point is [t, L]: a time in s and "
                   "a length in m, both finite")
            _check(point[0] >= 0.0 and (i == 0 or point[0] >= length[i - 1][0]),
                   f"transport.cable.length[{i}]", point,
                   "times must be >= 0 and in increasing order")
    else:
        _positive("transport.cable.length", length)
    points = cable.length_points(scenario.duration)
    rope_length = cable.initial_length if cable.rope_length is None else cable.rope_length
    if cable.rope_length is not None:
        _positive("transport.cable.rope_length", cable.rope_length)
    for when, L in points:
        _check(L > 0.0, "transport.cable.length", length,
               f"asks for a length of {L:g} m at t = {when:g} s: a cable must be longer than 0")
        _check(L <= rope_length, "transport.cable.length", length,
               f"asks for {L:g} m at t = {when:g} s, more than the rope's {rope_length:g} m "
               "(transport.cable.rope_length; null: the length at t = 0)")
    if cable.model == "beads":
        _check(isinstance(cable.segments, int) and 1 <= cable.segments <= MAX_BEADS,
               "transport.cable.segments", cable.segments,
               f"the number of beads: an integer from 1 to {MAX_BEADS}")
        _positive("transport.cable.density", cable.density)
        _check(t.plant.time_step > 0.0, "transport.plant.time_step", t.plant.time_step,
               "the beads are stepped with the plant: cable.model beads needs a discrete plant "
               "(time_step > 0)")


def _validate_stability(scenario: Scenario):
    """The pull of a cable is applied for a whole plant step: at the shortest length the
    schedule asks, a cable and its share of the payload must be stable at that step."""
    t, cable = scenario.transport, scenario.transport.cable
    h = t.plant.time_step
    if h > 0.0:
        shortest = min(L for _, L in cable.length_points(scenario.duration))
        beads = cable.segments if cable.model == "beads" else 0
        share = t.payload.mass / scenario.n
        if coupling_radius(rope(t), shortest, beads, share, h) > 1.0:
            what = f"{beads} beads" if beads else "a massless cable"
            _check(False, "transport.plant.time_step", h,
                   f"{what} of {shortest:g} m (the shortest the length schedule asks) with its "
                   f"share of the payload ({share:.3g} kg) is unstable at this step: the pull "
                   "of a cable is applied for a whole plant step; it needs a plant step of at "
                   f"most {largest_stable_step(rope(t), shortest, beads, share):.4g} s "
                   "(or a longer, softer cable)")


def _choices(schema, name: str):
    """The names a string field of the scenario allows, for the messages of a wrong type."""
    return {(CoordinationConfig, "protocol"): PROTOCOLS, (TriggerConfig, "law"): LAWS,
            (TriggerConfig, "check"): CHECKS, (ChatteringConfig, "action"): CHATTERING_ACTIONS,
            (NetworkConfig, "model"): NETWORK_MODELS, (GenerateConfig, "graph"): GRAPH_KINDS,
            (FaultsConfig, "on_cable_break"): CABLE_BREAK_ACTIONS, (PathConfig, "ramp"): RAMPS,
            (PayloadConfig, "start"): PAYLOAD_STARTS,
            (MultibodyPlantConfig, "contact_model"): CONTACT_MODELS,
            (SimulatorConfig, "integration_scheme"): tuple(GetIntegrationSchemes()),
            }.get((schema, name))
