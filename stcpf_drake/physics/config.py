"""The tethered transport of Section V as typed configs: the quadrotors, the payload, the
cables and their models, the path, the control, the wind, the plant; each checks its own
values, and `TransportConfig.validate` what the team can physically do (lift the payload,
reach it with the cables, keep the cables stable at the plant step), with the physics'
own models."""
import copy
import dataclasses
import math
import typing

import numpy as np
from pydrake.multibody.plant import MultibodyPlantConfig

from ..checks import at_fixed_step, check, non_negative, one_of, positive
from ..mission.path import MAX_LENGTH, MissionPath, WaypointPath
from ..mission.plan import Plan
from ..mission.relay import Release, plan_lengths
from .aero import DRYDEN_HEIGHTS, level_flight_drag_area
from .cables import (MAX_SUBSTEPS, Rope, bounce, coupling_stable, largest_stable_step,
                     sub_stepped)
from .plant import (CORNER_RADIUS, initial_positions, mission_path, payload_attachments,
                    resting_height, rope)
from .quadrotor import GRAVITY, QuadrotorModel

RAMPS = ("printed", "raised_cosine")
MAX_BEADS = 200
CONTACT_MODELS = ("point", "hydroelastic", "hydroelastic_with_fallback")
PAYLOAD_STARTS = ("ground", "hanging")
REPLAY_CAMERAS = ("follow", "fixed")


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
class Massless:
    """A massless rope (`transport.cable.model: !Massless`): one tension-only
    spring-damper between the UAV and the payload, softened where the rope sags under its
    weight (`transport.cable.density`), which it hangs half on each end."""

    name: typing.ClassVar[str] = "massless"
    kind: typing.ClassVar[str] = "cable model"

    def validate(self, key: str, plant_step: float):
        pass


@dataclasses.dataclass
class Beads:
    """A rope with mass (`transport.cable.model: !Beads`): `segments` point-mass beads
    joined by segments + 1 tension-only spring-dampers with the rope's EA and damping per
    unit length, stepped with the plant; its mass is `transport.cable.density`'s.

    segments: the number of beads, 1 to 200.
    substeps: the plant's steps in each transport.plant.time_step, 1 to 1000, or null for
      the fewest at which the payload's bounce on the chain damps at the rope's own ratio
      with at least half of it the rope's (`cables.sub_stepped`: 9 for the default rope at
      10 ms).
    """

    RETIRED_KEYS: typing.ClassVar[dict] = {
        "density": "the rope's mass per length is a key of the cable, for either model: "
                   "transport.cable.density"}

    name: typing.ClassVar[str] = "beads"
    kind: typing.ClassVar[str] = "cable model"

    segments: int = 8
    substeps: typing.Optional[int] = None

    def validate(self, key: str, plant_step: float):
        check(isinstance(self.segments, int) and 1 <= self.segments <= MAX_BEADS,
              f"{key}.segments", self.segments,
              f"the number of beads: an integer from 1 to {MAX_BEADS}")
        check(self.substeps is None or (isinstance(self.substeps, int)
                                        and 1 <= self.substeps <= MAX_SUBSTEPS),
              f"{key}.substeps", self.substeps, f"plant steps in each "
              f"transport.plant.time_step: an integer from 1 to {MAX_SUBSTEPS}, or null for "
              "as many as the bounce's damping needs")
        check(plant_step > 0.0, "transport.plant.time_step", plant_step,
              "the beads are stepped with the plant: transport.cable.model !Beads needs a "
              "discrete plant (time_step > 0)")


# The cable models: the alternatives of the Union, the first one the default.
CABLE_MODELS = (Massless, Beads)
CableModel = typing.Union[CABLE_MODELS]


@dataclasses.dataclass
class CableConfig:
    """A tension-only rope, one per UAV (`transport.cable`). The default is Samson's
    AmSteel-Blue of 5/32 in (4 mm), a 12-strand braid of Dyneema SK78, from its
    specifications (docs/design.md, Cables): 4 000 lbf (17.8 kN) average strength, 0.6 lb
    per 100 ft (8.9 g/m), elastic elongation 0.46, 0.70 and 0.96 % at 10, 20 and 30 % of
    its strength. Its E is derived: the secant modulus on the nominal area at the load the
    rope carries, the static share of the payload (6.4 N), on the power law through those
    three points (strain 0.0209 (T / strength)^0.663): 4.66 GPa, EA 58.5 kN, 4.2 kN/m
    over 14 m.

    length: m, or a schedule: a list of [t, L] points (joined linearly, held before the
      first and after the last) or a `!Reel {start, rate, begin, end}`.
    rope_length: the rope the winch holds, m (null: the length at t = 0).
    diameter: m; youngs_modulus: Pa, on the nominal area pi diameter^2 / 4.
    damping_ratio: damping as a fraction of critical for the payload's share at the
      initial length.
    breaking_strain: the strain (d - L) / L at which it breaks (the default 0.15: 8.8 kN
      at the default EA, half the rope's strength; the rope itself, stiffer as it is
      loaded, breaks near 3 %).
    density: the rope's mass per length, kg/m, for either model (0: a weightless rope,
      massless only; the default AmSteel-Blue's 8.9 g/m).
    model: `!Massless {}` (one spring-damper carrying the rope's weight) or
      `!Beads {segments, substeps}` (a chain of point-mass beads).
    """

    RETIRED_KEYS: typing.ClassVar[dict] = {
        "segments": "a key of the bead model: model: !Beads {segments: 8}"}

    length: typing.Union[list[list[float]], float, int, Reel] = 14.0
    diameter: float = 0.004
    youngs_modulus: float = 4.66e9
    damping_ratio: float = 0.1
    breaking_strain: float = 0.15
    density: float = 0.0089
    model: CableModel = dataclasses.field(default_factory=Massless)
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
class Circle:
    """The mission path of Section V (`transport.path: !Circle`, the default): a climb, then
    a circle, each speed a plateau of 2 m/s between two cosine ramps.

    start_altitude: the path starts at [0, 0, start_altitude], m.
    ramp: `printed` (the speed ramps as printed, cos(2 (gamma - a) / pi)) or
      `raised_cosine` (the exact half period over 5 s).
    radius: the radius of the circle the path turns on, m.
    """

    name: typing.ClassVar[str] = "circle"
    kind: typing.ClassVar[str] = "mission path"

    start_altitude: float = 12.3
    ramp: str = "printed"
    radius: float = 30.0

    def mission(self) -> MissionPath:
        return MissionPath(start=(0.0, 0.0, self.start_altitude), ramp=self.ramp,
                           radius=self.radius)

    @property
    def start_key(self) -> tuple[str, object]:
        """The key (and its value) that sets where the path starts."""
        return "transport.path.start_altitude", self.start_altitude

    def validate(self, transport, n: int, duration: float):
        positive("transport.path.radius", self.radius)


# The lateral acceleration a turn may ask of a UAV at the plateau speed, as a share of what
# the inner loop's tilt limit gives, g tan(max_tilt): the rest is for the wind, the cables'
# pull and the path follower's corrections.
TURN_SHARE = 0.5
MAX_CLIMB_DEG = 60.0     # a steeper path has no heading to turn the formation with


@dataclasses.dataclass
class Known:
    """Every waypoint known to every UAV at take-off (`transport.path.online: !Known`, the
    default)."""

    name: typing.ClassVar[str] = "known"
    kind: typing.ClassVar[str] = "online path"
    during_flight: typing.ClassVar[bool] = False

    def releases(self, path: "Waypoints", scenario) -> list:
        return []

    def validate(self, path: "Waypoints", n: int, duration: float):
        pass


@dataclasses.dataclass
class Segment:
    """Waypoints the ground station sends during the flight (an entry of
    `transport.path.online.segments`).

    points: how many of the path's waypoints it adds, after those before it.
    time: when the station sends it, s.
    to: the UAVs in the station's range then, 1-based ids.
    gamma: the mission time from which it applies: a UAV that holds it earlier changes its
      plan there, not before (0: at once).
    """

    points: int = 1
    time: float = 0.0
    to: list[int] = dataclasses.field(default_factory=lambda: [1])
    gamma: float = 0.0


def _check_online_common(key: str, known: int, resend_after: float, points: int):
    check(isinstance(known, int) and 2 <= known <= points, f"{key}.known", known,
          f"give 2 to {points} (the path's waypoints): the start and the waypoint after it "
          "at least")
    positive(f"{key}.resend_after", resend_after)


def _check_uavs(key: str, uavs, n: int):
    check(isinstance(uavs, list) and len(uavs) > 0 and len(set(uavs)) == len(uavs)
          and all(isinstance(i, int) and 1 <= i <= n for i in uavs), key, uavs,
          f"give the UAVs in the station's range, each once, ids 1 to {n}")


@dataclasses.dataclass
class Scheduled:
    """A path whose waypoints after the first `known` arrive during the flight, segment by
    segment at given times (`transport.path.online: !Scheduled`), from a ground station to
    the UAVs in its range, and from them over the team's network (`network`) to the rest.

    known: the waypoints every UAV holds at take-off, the start included (2 at least;
      a UAV flies up to the one before the last it holds, so with 2 the team waits at the
      start for the first segment).
    segments: the rest of `points`, in order, each a Segment (they may be sent in any
      order; a UAV flies the ones it holds in a row from the start).
    resend_after: a copy of a segment whose receipt has not come back this long after it
      was sent is sent again, s (longer than a round trip of the network, or copies are
      sent again before their receipts could be back).
    """

    name: typing.ClassVar[str] = "scheduled"
    kind: typing.ClassVar[str] = "online path"
    during_flight: typing.ClassVar[bool] = True

    known: int = 3
    segments: list[Segment] = dataclasses.field(default_factory=list)
    resend_after: float = 1.5

    def releases(self, path: "Waypoints", scenario) -> list[Release]:
        return [Release(s.points, float(s.time), tuple(s.to), float(s.gamma))
                for s in self.segments]

    def validate(self, path: "Waypoints", n: int, duration: float):
        key = "transport.path.online"
        _check_online_common(key, self.known, self.resend_after, len(path.points))
        for k, segment in enumerate(self.segments):
            at = f"{key}.segments[{k}]"
            check(isinstance(segment.points, int) and segment.points >= 1, f"{at}.points",
                  segment.points, "a segment adds one waypoint or more")
            non_negative(f"{at}.time", segment.time)
            check(segment.time < duration, f"{at}.time", segment.time,
                  f"the station would send it after the run's end (duration {duration:g} s): "
                  "send it earlier or fly longer")
            check(math.isfinite(segment.gamma), f"{at}.gamma", segment.gamma,
                  "give the mission time it applies from, s")
            _check_uavs(f"{at}.to", segment.to, n)
        counts = [segment.points for segment in self.segments]
        given = self.known + sum(counts)
        check(given == len(path.points), f"{key}.segments", f"{given} waypoints",
              f"known {self.known} + the segments' {' + '.join(map(str, counts)) or 0} = "
              f"{given}, and the path has {len(path.points)}: give each waypoint after the "
              "first `known` in one segment")


@dataclasses.dataclass
class Ahead:
    """A path whose ground station sends each waypoint after the first `known` on its own,
    `lead` s before the team needs it on the path's schedule (`transport.path.online:
    !Ahead`), to the UAVs `to`, and from them over the team's network (`network`) to the
    rest. The schedule is the path known at take-off's: the team needs a waypoint at the
    mission time at which its plan without it would begin to ramp down, taken as t less the
    team's mean start time; the station keeps to it whatever happens (a waypoint that comes
    late delays the team, and the ones after it then come earlier before their need). A
    negative lead sends each late.

    known: the waypoints every UAV holds at take-off, the start included (2 at least).
    lead: how long before it is needed each waypoint is sent, s.
    to: the UAVs in the station's range, 1-based ids.
    resend_after: a copy whose receipt has not come back this long after it was sent is
      sent again, s.
    """

    name: typing.ClassVar[str] = "ahead"
    kind: typing.ClassVar[str] = "online path"
    during_flight: typing.ClassVar[bool] = True

    known: int = 3
    lead: float = 10.0
    to: list[int] = dataclasses.field(default_factory=lambda: [1])
    resend_after: float = 1.5

    def releases(self, path: "Waypoints", scenario) -> list[Release]:
        mission = path.mission()
        offset = float(np.mean(scenario.team.start_times))
        singles = [Release(1, 0.0, tuple(self.to))] * (len(path.points) - self.known)
        needs = [Plan.start(mission.up, length, mission.speed, mission.ramp).down
                 for length in plan_lengths(mission, self.known, singles)[:-1]]
        return [Release(1, max(0.0, need + offset - self.lead), tuple(self.to))
                for need in needs]

    def validate(self, path: "Waypoints", n: int, duration: float):
        key = "transport.path.online"
        _check_online_common(key, self.known, self.resend_after, len(path.points))
        check(math.isfinite(self.lead), f"{key}.lead", self.lead, "give a lead in s")
        _check_uavs(f"{key}.to", self.to, n)


ONLINE = (Known, Scheduled, Ahead)
OnlineConfig = typing.Union[ONLINE]


@dataclasses.dataclass
class Waypoints:
    """A mission path through waypoints (`transport.path: !Waypoints`): quintic pieces
    through `points`, each waypoint's heading and curvature those of the circle through it
    and its neighbours (the heading and curvature continuous), flown along its length with
    the paper's speed profile, a cosine ramp up, a plateau and a ramp down that ends at the
    last point; the formation's offsets turn with the path's heading. The path up to a
    waypoint depends on the waypoints up to the next one only, so it can arrive during the
    flight (`online`): a UAV flies up to the waypoint before the last it holds.

    points: the payload's reference positions [x, y, z], m, the first where the mission
      starts (two at least, no two in a row the same).
    speed: the plateau's speed along the path, m/s.
    start: the mission time gamma at which the ramp up begins, s.
    ramp: `printed` or `raised_cosine`, as the circle's.
    online: `!Known {}` (every waypoint known at take-off), `!Scheduled` or `!Ahead` (the
      waypoints after the first few sent during the flight).
    """

    name: typing.ClassVar[str] = "waypoints"
    kind: typing.ClassVar[str] = "mission path"

    points: list[list[float]] = dataclasses.field(
        default_factory=lambda: [[0.0, 0.0, 12.3], [40.0, 0.0, 24.0], [80.0, 20.0, 24.0],
                                 [80.0, 70.0, 24.0]])
    speed: float = 2.0
    start: float = 5.0
    ramp: str = "printed"
    online: OnlineConfig = dataclasses.field(default_factory=Known)

    def mission(self) -> WaypointPath:
        return WaypointPath(tuple(tuple(float(v) for v in point) for point in self.points),
                            speed=self.speed, up=self.start, ramp=self.ramp)

    @property
    def start_key(self) -> tuple[str, object]:
        """The key (and its value) that sets where the path starts."""
        return "transport.path.points[0]", self.points[0]

    def validate(self, transport, n: int, duration: float):
        key = "transport.path.points"
        check(isinstance(self.points, list) and len(self.points) >= 2, key, self.points,
              "give two waypoints at least, each [x, y, z] in metres")
        for i, point in enumerate(self.points):
            check(len(point) == 3 and all(math.isfinite(v) for v in point), f"{key}[{i}]",
                  point, "a waypoint is [x, y, z] in metres")
        for i in range(1, len(self.points)):
            gap = math.dist(self.points[i - 1], self.points[i])
            check(gap > 1e-3, f"{key}[{i}]", self.points[i],
                  f"the same point as waypoint {i - 1}: give each waypoint once")
        positive("transport.path.speed", self.speed)
        non_negative("transport.path.start", self.start)
        path = self.mission()
        check(path.length <= MAX_LENGTH, key, f"a path {path.length:.0f} m long",
              f"a path may be {MAX_LENGTH / 1000:g} km long at most: give fewer or nearer "
              "waypoints")
        steepest, near = path.steepest()
        check(steepest <= MAX_CLIMB_DEG, f"{key}[{near}]", self.points[near],
              f"the path climbs or descends at {steepest:.0f} degrees there; the formation "
              f"turns with the path's heading, which a path steeper than {MAX_CLIMB_DEG:g} "
              "degrees hardly has: spread the waypoints out horizontally")
        kappa, near = path.curvature()
        reach = max((math.hypot(r[0], r[1]) for r in transport.formation), default=0.0)
        lateral = self.speed ** 2 * kappa * (1.0 + kappa * reach)   # the outermost UAV's
        limit = TURN_SHARE * GRAVITY * math.tan(math.radians(transport.control.max_tilt_deg))
        radius = 1.0 / kappa if kappa > 0.0 else math.inf
        check(lateral <= limit, f"{key}[{near}]", self.points[near],
              f"the path turns with a radius of {radius:.1f} m there, which asks "
              f"{lateral:.2f} m/s^2 of the outermost UAV at {self.speed:g} m/s; a turn may "
              f"ask {limit:.2f} (half of g tan(control.max_tilt_deg)): spread the waypoints "
              "out or lower transport.path.speed")
        self.online.validate(self, n, duration)


# The mission paths: the alternatives of the Union, the first one the default.
PATHS = (Circle, Waypoints)
MissionPathConfig = typing.Union[PATHS]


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


# The Matrice 210's published top speed in P-mode (61.2 km/h) and its P-mode tilt limit,
# 30 degrees (the default control.max_tilt_deg): DJI's Matrice 200 series specifications.
M210_TOP_SPEED = 17.0


@dataclasses.dataclass
class WindConfig:
    """Wind (`transport.wind`): a steady wind carrying a frozen field of low-altitude
    Dryden gusts (MIL-F-8785C; `physics.aero`), each body in it where it is. The force on a
    body is drag_area |w - v| (w - v), drag_area = rho Cd A / 2 (kg/m); each cable takes
    the cross-flow drag of its length: a massless one passes it on to its ends, a chain of
    beads takes it on each of its pieces.

    mean: the steady wind [x, y, z], m/s; the gusts move with it.
    gust_intensity: the horizontal gusts' standard deviation sigma_u = sigma_v, m/s (0:
      none); the vertical one's is sigma_u (0.177 + 0.000823 h)^0.4, h in feet (0.60 sigma_u
      at 36 m).
    gust_height: h, the height the Dryden scales are taken at, m (3.05 to 305): L_u = L_v =
      h / (0.177 + 0.000823 h)^1.2 (170 m at the default 36 m, the height Section V's UAVs
      fly at) and L_w = h.
    uav_drag_area: kg/m; the default holds a 4.6 kg M210 at its published top speed,
      17 m/s, at its 30 degree tilt limit: m g tan(30 deg) / 17^2.
    payload_drag_area: kg/m (the default 0.3 m cube face on, Cd 1.05, rho 1.225 kg/m^3).
    cable_drag_coefficient: the cables' Cd across the flow, on their diameter (a circular
      cylinder's 1.2 at a 4 mm rope's Reynolds numbers, 10^2 to 10^4; Hoerner 1965).
    seed: seeds the gusts.
    """

    RETIRED_KEYS: typing.ClassVar[dict] = {
        "gust_time_constant": "the gusts are a frozen Dryden field: a point sees them change "
                              "over L / |mean|, with the scales L of gust_height (170 m at "
                              "36 m); drop the key, or set gust_height"}

    mean: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    gust_intensity: float = 0.0
    gust_height: float = 36.0
    uav_drag_area: float = round(level_flight_drag_area(
        QuadrotorConfig.mass, ControlConfig.max_tilt_deg, M210_TOP_SPEED), 4)
    payload_drag_area: float = 0.058
    cable_drag_coefficient: float = 1.2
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
      CableConfig, Circle (or Waypoints), ControlConfig and WindConfig.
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
    path: MissionPathConfig = dataclasses.field(default_factory=Circle)
    control: ControlConfig = dataclasses.field(default_factory=ControlConfig)
    wind: WindConfig = dataclasses.field(default_factory=WindConfig)
    meshcat: bool = False
    replay_camera: str = "follow"     # follow (the team, through the flight) | fixed
    min_altitude: float = 0.3

    def validate(self, n: int, duration: float, simulator):
        validate_transport(self, n, duration, simulator)



def validate_transport(t: TransportConfig, n: int, duration: float, simulator):
    """The checks of the `transport` section (physics of Section V) for a team of n over
    `duration` s, with the physics' own models: the team's lift, the cables' reach and
    their stability at the plant step."""
    one_of("transport.path.ramp", t.path.ramp, RAMPS)
    _validate_cable(t, duration)
    check(len(t.formation) == n, "transport.formation", f"{len(t.formation)} offsets",
          f"give one offset r_i per UAV ({n}, one per team.start_times), or none with "
          "team.generate for a regular polygon")
    for i, r in enumerate(t.formation):
        check(len(r) == 3 and all(math.isfinite(v) for v in r), f"transport.formation[{i}]",
              r, "an offset is [x, y, z] in metres")
    t.path.validate(t, n, duration)
    q, p, cable = t.quadrotor, t.payload, t.cable
    length = cable.initial_length
    for key, value in (("quadrotor.mass", q.mass), ("quadrotor.wheelbase", q.wheelbase),
                       ("quadrotor.max_takeoff_mass", q.max_takeoff_mass),
                       ("quadrotor.thrust_to_weight", q.thrust_to_weight),
                       ("payload.mass", p.mass),
                       ("cable.diameter", cable.diameter),
                       ("cable.youngs_modulus", cable.youngs_modulus),
                       ("cable.breaking_strain", cable.breaking_strain),
                       ("control.period", t.control.period),
                       ("control.inner_period", t.control.inner_period),
                       ("control.position_gain", t.control.position_gain),
                       ("control.max_speed", t.control.max_speed),
                       ("control.velocity_gain", t.control.velocity_gain),
                       ("control.attitude_frequency", t.control.attitude_frequency),
                       ("control.attitude_damping", t.control.attitude_damping),
                       ("control.max_tilt_deg", t.control.max_tilt_deg)):
        positive(f"transport.{key}", value)
    for key, value in (("quadrotor.yaw_moment_ratio", q.yaw_moment_ratio),
                       ("quadrotor.attachment", q.attachment),
                       ("payload.attach_radius", p.attach_radius),
                       ("cable.damping_ratio", cable.damping_ratio),
                       ("control.velocity_integral_gain", t.control.velocity_integral_gain),
                       ("wind.gust_intensity", t.wind.gust_intensity),
                       ("wind.uav_drag_area", t.wind.uav_drag_area),
                       ("wind.payload_drag_area", t.wind.payload_drag_area),
                       ("wind.cable_drag_coefficient", t.wind.cable_drag_coefficient),
                       ("plant.time_step", t.plant.time_step)):
        non_negative(f"transport.{key}", value)
    check(q.max_takeoff_mass > q.mass, "transport.quadrotor.max_takeoff_mass",
          q.max_takeoff_mass, f"must exceed the quadrotor's mass ({q.mass} kg)")
    check(t.control.max_tilt_deg < 80, "transport.control.max_tilt_deg", t.control.max_tilt_deg,
          "must be below 80 degrees")
    check(t.control.inner_period <= t.control.period, "transport.control.inner_period",
          t.control.inner_period, f"must not exceed control.period ({t.control.period} s)")
    check(len(p.size) == 3 and all(math.isfinite(v) and v > 2 * CORNER_RADIUS for v in p.size),
          "transport.payload.size", p.size,
          f"the box's edges [x, y, z] in metres, each finite and more than {2 * CORNER_RADIUS:g}")
    half = min(p.size[0], p.size[1]) / 2.0
    check(p.point_mass or p.attach_radius <= half, "transport.payload.attach_radius",
          p.attach_radius, f"must lie on the payload's top face: at most {half:g} m, half its "
          "shorter edge (transport.payload.size)")
    check(len(t.wind.mean) == 3 and all(math.isfinite(v) for v in t.wind.mean),
          "transport.wind.mean", t.wind.mean, "a wind velocity is [x, y, z] in m/s")
    low, high = DRYDEN_HEIGHTS
    check(isinstance(t.wind.gust_height, (int, float)) and low <= t.wind.gust_height <= high,
          "transport.wind.gust_height", t.wind.gust_height,
          f"the low-altitude Dryden model holds from {low:.2f} to {high:.1f} m (10 to "
          "1000 ft): give the height the UAVs fly at, in metres")
    check(p.start in PAYLOAD_STARTS, "transport.payload.start", p.start,
          f"allowed: {', '.join(PAYLOAD_STARTS)}")
    check(t.replay_camera in REPLAY_CAMERAS, "transport.replay_camera", t.replay_camera,
          f"allowed: {', '.join(REPLAY_CAMERAS)}")
    check(t.plant.contact_model in CONTACT_MODELS, "transport.plant.contact_model",
          t.plant.contact_model, f"allowed: {', '.join(CONTACT_MODELS)}")
    model = QuadrotorModel.from_config(q)
    ropes = n * cable.density * cable.initial_length
    team_weight = (n * q.mass + p.mass + ropes) * GRAVITY
    capacity = n * 4 * model.max_rotor_thrust
    check(team_weight < capacity, "transport.payload.mass", p.mass,
          f"the team cannot lift it: {n} UAVs of {q.mass} kg, the payload"
          f"{f' and {ropes:.2f} kg of rope' if ropes else ''} weigh "
          f"{team_weight:.0f} N, the rotors give at most {capacity:.0f} N "
          "(quadrotor.thrust_to_weight x max_takeoff_mass)")
    below = np.array([0.0, 0.0, -q.attachment])
    start = np.asarray(mission_path(t).position(0.0))
    uavs = [start + np.asarray(r, dtype=float) for r in t.formation]
    resting = np.array([start[0], start[1], resting_height(t)])
    start_key, start_value = t.path.start_key
    for i, (uav, attach) in enumerate(zip(uavs, payload_attachments(t))):
        a = uav + below
        b = resting + attach
        horizontal = math.hypot(a[0] - b[0], a[1] - b[1])
        check(length > horizontal, "transport.cable.length", cable.length,
              f"shorter than the {horizontal:.2f} m from UAV {i + 1}'s formation offset to its "
              "attachment on the payload: the payload could never leave the ground")
        check(uav[2] > t.min_altitude, start_key, start_value,
              f"UAV {i + 1} would start below transport.min_altitude ({t.min_altitude} m)")
        if p.start == "ground":
            distance = float(np.linalg.norm(a - b))
            highest = b[2] + math.sqrt(length ** 2 - horizontal ** 2) + q.attachment
            check(distance <= length, start_key, start_value,
                  f"cable {i + 1} would start stretched ({distance:.2f} m > {length:g} m) "
                  f"over the payload on the ground; start at most {highest:.2f} m high")
    if p.start == "hanging":
        z = initial_positions(t)[1][2]
        rest = resting_height(t)
        check(z > rest, start_key, start_value,
              f"too low for the payload to hang: it would be {rest - z:.2f} m into the "
              "ground; use payload.start: ground or fly higher")
    _validate_stability(t, n, duration)
    if t.plant.time_step == 0:
        check(not at_fixed_step(simulator), "simulator.integration_scheme",
              simulator.integration_scheme,
              "a continuous plant (transport.plant.time_step: 0) needs an error-controlled "
              "integrator: set simulator.integration_scheme: runge_kutta3 (with "
              "use_error_control: true)")


def _validate_cable(t: TransportConfig, duration: float):
    """The cable's model and its length schedule: positive, within the rope's length."""
    cable = t.cable
    cable.model.validate("transport.cable.model", t.plant.time_step)
    non_negative("transport.cable.density", cable.density)
    check(cable.density > 0.0 or not isinstance(cable.model, Beads), "transport.cable.density",
          cable.density, "a chain of beads needs a rope with mass: give its kg/m, or use "
          "cable.model: !Massless {} for a weightless rope")
    length = cable.length
    if isinstance(length, Reel):
        for key in ("start", "rate", "begin", "end"):
            value = getattr(length, key)
            check(isinstance(value, (int, float)) and not math.isnan(value)
                  and (key == "end" or math.isfinite(value)), f"transport.cable.length.{key}",
                  value, "must be a number")
        positive("transport.cable.length.start", length.start)
        check(length.begin >= 0.0, "transport.cable.length.begin", length.begin,
              "must be >= 0 s")
        check(length.end > length.begin, "transport.cable.length.end", length.end,
              f"must be after begin ({length.begin} s)")
    elif isinstance(length, list):
        check(len(length) > 0, "transport.cable.length", length,
              "a schedule needs at least one [t, L] point")
        for i, point in enumerate(length):
            check(len(point) == 2 and all(math.isfinite(v) for v in point),
                  f"transport.cable.length[{i}]", point, "a point is [t, L]: a time in s and "
                  "a length in m, both finite")
            check(point[0] >= 0.0 and (i == 0 or point[0] >= length[i - 1][0]),
                  f"transport.cable.length[{i}]", point,
                  "times must be >= 0 and in increasing order")
    else:
        positive("transport.cable.length", length)
    points = cable.length_points(duration)
    rope_length = cable.initial_length if cable.rope_length is None else cable.rope_length
    if cable.rope_length is not None:
        positive("transport.cable.rope_length", cable.rope_length)
    for when, L in points:
        check(L > 0.0, "transport.cable.length", length,
              f"asks for a length of {L:g} m at t = {when:g} s: a cable must be longer than 0")
        check(L <= rope_length, "transport.cable.length", length,
              f"asks for {L:g} m at t = {when:g} s, more than the rope's {rope_length:g} m "
              "(transport.cable.rope_length; null: the length at t = 0)")


def _coupling(t: TransportConfig, n: int, duration: float) -> tuple:
    """What a plant step couples: the rope, the shortest cable length the schedule asks
    (where the coupling is stiffest), the beads (0: massless), each cable's share of the
    payload and the step transport.plant.time_step asks."""
    cable = t.cable
    shortest = min(L for _, L in cable.length_points(duration))
    beads = cable.model.segments if isinstance(cable.model, Beads) else 0
    return rope(t), shortest, beads, t.payload.mass / n, t.plant.time_step


class Stepping(typing.NamedTuple):
    """How the plant steps the cables (a run's, not a key of the scenario).

    step: the plant's step, s.
    substeps: its steps in each transport.plant.time_step.
    rope: the Rope the cables step with (a bead chain's damping less what its steps add to
      the payload's bounce: `cables.sub_stepped`).
    """

    step: float
    substeps: int
    rope: Rope


def stepping(t: TransportConfig, n: int, duration: float) -> Stepping:
    """The Stepping of a team of n on transport `t`: a massless cable's and a continuous
    plant's the plant's step and the rope as it is."""
    the_rope, shortest, beads, share, h = _coupling(t, n, duration)
    if not beads or h == 0.0:
        return Stepping(h, 1, the_rope)
    substeps, stepped = sub_stepped(the_rope, shortest, beads, share, h, t.cable.model.substeps)
    return Stepping(h / substeps, substeps, stepped)


def plant_config(t: TransportConfig, n: int, duration: float) -> MultibodyPlantConfig:
    """transport.plant with the step the plant takes (`stepping`)."""
    config = copy.copy(t.plant)
    config.time_step = stepping(t, n, duration).step
    return config


def _validate_stability(t: TransportConfig, n: int, duration: float):
    """The pull of a cable is applied for a whole plant step: at the shortest length the
    schedule asks, a cable and its share of the payload must be stable at that step."""
    _, shortest, beads, share, h = _coupling(t, n, duration)
    chosen = beads and h > 0.0 and t.cable.model.substeps is None
    if chosen:
        check(t.cable.damping_ratio > 0.0, "transport.cable.damping_ratio",
              t.cable.damping_ratio, "an undamped chain of beads is damped by every plant "
              "step, however short: no number of sub-steps flies it undamped; give "
              "transport.cable.model.substeps (the run says how much its steps damp it)")
    steps = stepping(t, n, duration)
    if chosen:
        check(steps.substeps <= MAX_SUBSTEPS, "transport.plant.time_step", h,
              f"a cable of {beads} beads, {shortest:g} m long, needs {steps.substeps:g} "
              f"sub-steps of this step (more than {MAX_SUBSTEPS}) for the rope to damp its "
              "bounce: a shorter step, a softer or longer rope, or "
              "transport.cable.model.substeps")
    the_rope, step = steps.rope, steps.step
    if step > 0.0 and not coupling_stable(the_rope, shortest, beads, share, step):
        what = f"a cable of {beads} beads" if beads else "a massless cable"
        stable = largest_stable_step(the_rope, shortest, beads, share)
        at = "this step" if steps.substeps == 1 else \
            f"its {steps.substeps} sub-steps of {step:.4g} s"
        more = f", or transport.cable.model.substeps: {math.ceil(h / stable)}" if beads else ""
        check(False, "transport.plant.time_step", h,
              f"{what}, {shortest:g} m long (the shortest the length schedule asks), with its "
              f"share of the payload ({share:.3g} kg) is unstable at {at}: the pull of a "
              f"cable is applied for a whole plant step; it needs a plant step of at most "
              f"{stable:.4g} s{more} (or a longer, softer cable)")


FAITHFUL_DAMPING = 0.35     # how far the step's damping of the bounce may exceed the rope's


def cable_bounce(t: TransportConfig, n: int, duration: float) -> dict | None:
    """The payload's bounce on its cable at the shortest length the schedule asks: its
    damping ratio as the rope's parameters give it and as the plant's steps fly it
    (`cables.bounce`, with the rope the cables step with: `stepping`), its natural
    frequency, the step, the steps in each transport.plant.time_step and the share of the
    rope's damping the cables step with (None for a continuous plant, which steps
    nothing). A massless cable's step damps it within FAITHFUL_DAMPING of the rope's at
    any step it is stable at (tests/test_cables.py)."""
    the_rope, shortest, beads, share, h = _coupling(t, n, duration)
    if h <= 0.0:
        return None
    steps = stepping(t, n, duration)
    rope_zeta, omega = bounce(the_rope, shortest, beads, share)
    step_zeta = bounce(steps.rope, shortest, beads, share, steps.step)[0]
    return {"cable_length_m": shortest, "beads": beads, "natural_frequency_rad_s": omega,
            "rope_damping_ratio": rope_zeta, "step_damping_ratio": step_zeta,
            "time_step_s": steps.step, "substeps": steps.substeps,
            "rope_damping_in_step": steps.rope.damping / the_rope.damping
            if the_rope.damping > 0.0 else 1.0,
            "faithful_within": FAITHFUL_DAMPING}
