"""The coordination's variants as typed configs: the protocols (eq. 3, eqs. 4-5 and the
periodic baseline), the threshold laws of eq. (5) and their kin, how a trigger is checked,
and the networks between the UAVs.

Each variant is its own dataclass, read by Drake's `yaml_load_typed` from its YAML tag
(`coordination: !SelfTriggered {...}`, `trigger: !Seyboth {...}`, `network: !Lossy
{...}`). It holds only its own keys, so a key of another variant is refused, not ignored;
it checks its own values (`validate`) and makes what it configures. The Unions at the end
are the registries: a new built-in law is one config class here (listed in `LAWS`) and
one law class in `triggers.py`.
"""
import dataclasses
import math
import typing

import numpy as np

from ..checks import ScenarioError, check, non_negative, one_of, positive, probability
from . import triggers
from .broadcaster import ContinuousBroadcaster, ControlTickBroadcaster, TriggeredBroadcaster
from .dynamic import DynamicTrigger
from .network import IdealNetwork, LossyNetwork, burst_key, packet_fate
from .team import TeamCoordination
from .triggers import GroupThreshold
from .witnesses import PeriodicTrigger, ThresholdTrigger

# Keys that would name a variant instead of its tag (`law`, `protocol`, `model`): each is
# refused with what to write.
_LAW_IS_A_TAG = ("the law is the tag of coordination.trigger, e.g. `trigger: !Seyboth "
                 "{c0: 0.001}` (one of !RestartingClock, !AsPrinted, !Seyboth, !Dynamic, "
                 "!OwnLaw)")
_PROTOCOL_IS_A_TAG = ("the protocol is the tag of coordination, e.g. `coordination: !Periodic "
                      "{k: 0.5, period: 0.1}` (one of !SelfTriggered, !Periodic, !Continuous)")


# --- The threshold laws of eq. (5) ------------------------------------------------------

@dataclasses.dataclass
class RestartingClock:
    """alpha / sqrt(l_ii) exp(-beta (t - t_k) / 2): eq. (5) on the clock of eq. (14),
    restarted at every broadcast (`!RestartingClock`; the paper's reading).

    alpha, beta: the threshold's alpha > 0 and beta > 0.
    """

    RETIRED_KEYS: typing.ClassVar[dict] = {"law": _LAW_IS_A_TAG}
    name: typing.ClassVar[str] = "restarting_clock"
    kind: typing.ClassVar[str] = "law"
    witness_only: typing.ClassVar[bool] = False    # !ControlTick checks it as well

    alpha: float = 0.5
    beta: float = 2.0

    def validate(self, key: str, protocol):
        positive(f"{key}.alpha", self.alpha)
        positive(f"{key}.beta", self.beta)

    def make(self):
        return triggers.RestartingClock(self.alpha, self.beta)

    def zeno(self, rho2: float) -> dict:
        return {"condition": "restarting clock: intervals are at least tau_inf > 0, eq. (14)",
                "holds": True}


@dataclasses.dataclass
class AsPrinted(RestartingClock):
    """alpha / sqrt(l_ii) exp(-beta t / 2): eq. (5) as printed, t absolute
    (`!AsPrinted`).

    alpha, beta: the threshold's alpha > 0 and beta > 0.
    """

    name: typing.ClassVar[str] = "as_printed"

    def make(self):
        return triggers.AsPrinted(self.alpha, self.beta)

    def zeno(self, rho2: float) -> dict:
        return {"condition": "as printed: none; the threshold decays with absolute time and "
                "the intervals with it (set coordination.dwell > 0)", "holds": False}


@dataclasses.dataclass
class Seyboth:
    """Seyboth et al. 2013 (ref. [18]): c0 + c1 exp(-rate t), t absolute (`!Seyboth`).

    c0, c1: >= 0, not both 0; rate: > 0.
    """

    RETIRED_KEYS: typing.ClassVar[dict] = {"law": _LAW_IS_A_TAG}
    name: typing.ClassVar[str] = "seyboth"
    kind: typing.ClassVar[str] = "law"
    witness_only: typing.ClassVar[bool] = False

    c0: float = 0.0
    c1: float = 0.5
    rate: float = 0.5

    def validate(self, key: str, protocol):
        non_negative(f"{key}.c0", self.c0)
        non_negative(f"{key}.c1", self.c1)
        check(self.c0 + self.c1 > 0, f"{key}.c0 + c1", self.c0 + self.c1,
              "must be > 0, or the threshold is zero from the start")
        positive(f"{key}.rate", self.rate)

    def make(self):
        return triggers.Seyboth(self.c0, self.c1, self.rate)

    def zeno(self, rho2: float) -> dict:
        holds = self.c0 > 0 or (0 < self.rate < rho2)
        return {"condition": "Seyboth et al. 2013: c0 > 0, or c0 = 0 and 0 < rate < rho2(L) "
                f"= {rho2:.3g}", "holds": bool(holds)}


@dataclasses.dataclass
class Dynamic:
    """The dynamic triggering law of Yi et al. 2019: each UAV's internal variable eta_i,
    eta_i' = -beta eta_i + delta (sigma z_i^2 - e_i^2), broadcasts when
    eta_i + theta (sigma z_i^2 - e_i^2) reaches 0 (`!Dynamic`; witness only).

    sigma, theta, beta: > 0; delta: in [0, 1]; eta0: the initial eta_i, > 0.
    """

    RETIRED_KEYS: typing.ClassVar[dict] = {"law": _LAW_IS_A_TAG}
    name: typing.ClassVar[str] = "dynamic"
    kind: typing.ClassVar[str] = "law"
    witness_only: typing.ClassVar[bool] = True     # its eta_i flows between checks

    sigma: float = 0.5
    theta: float = 1.0
    delta: float = 0.5
    eta0: float = 0.1
    beta: float = 2.0

    def validate(self, key: str, protocol):
        for name in ("sigma", "theta", "eta0", "beta"):
            positive(f"{key}.{name}", getattr(self, name))
        check(isinstance(self.delta, (int, float)) and 0.0 <= self.delta <= 1.0,
              f"{key}.delta", self.delta, "must lie in [0, 1]")
        check(isinstance(protocol.check, Witness), "coordination.check",
              _tagged(protocol.check), "the dynamic law runs on its witness only")

    def make(self):
        return None               # no threshold: its state is eta_i (`DynamicTrigger`)

    def zeno(self, rho2: float) -> dict:
        holds = self.beta > 0 and 0 <= self.delta <= 1 and \
            self.theta > (1 - self.delta) / self.beta and self.eta0 > 0
        return {"condition": "dynamic (Yi et al. 2019): beta > 0, delta in [0, 1], "
                f"theta > (1 - delta) / beta = {(1 - self.delta) / self.beta:.3g}, eta0 > 0",
                "holds": bool(holds)}


# Law classes given from Python (not by import path), by the import path they are named by.
_GIVEN_LAWS: dict[str, type] = {}


@dataclasses.dataclass
class OwnLaw:
    """A threshold law of your own (`!OwnLaw`): a class following
    coordination.triggers.ThresholdLaw.

    law: its import path "module:Class", found on the Python path, beside the scenario
      file that names it, or in the current directory (from Python the class itself may
      be given; one that no import finds, e.g. defined in a notebook, runs in that
      process only).
    params: the keyword arguments of its constructor (numbers).
    search_path: folders searched for its module after the Python path, before the
      current directory; the folder of the scenario file that names the law is added.
    """

    name: typing.ClassVar[str] = "own"
    kind: typing.ClassVar[str] = "law"
    witness_only: typing.ClassVar[bool] = False

    law: str = ""
    params: dict[str, float] = dataclasses.field(default_factory=dict)
    search_path: list[str] = dataclasses.field(default_factory=list)

    @property
    def label(self) -> str:
        return self.law

    def law_class(self, key: str = "coordination.trigger"):
        """The class at `law` (kept under its import path when given from Python)."""
        law = self.law
        if isinstance(law, type):
            path = triggers.law_path(law)
            _GIVEN_LAWS[path] = law
            self.law = law = path
        allowed = ("the import path \"module:Class\" of a class following "
                   "stcpf_drake.coordination.triggers.ThresholdLaw")
        check(isinstance(law, str) and ":" in law, f"{key}.law", law, allowed)
        cls = _GIVEN_LAWS.get(law)
        if cls is None:
            try:
                cls = triggers.import_law(law, folders=self.search_path)
            except ValueError as error:
                raise ScenarioError(f"{key}.law = {law!r}: {error}; {allowed}") from None
        problems = triggers.check_law_class(cls)
        check(not problems, f"{key}.law", law, "not a threshold law: " + "; ".join(problems)
              + " (see stcpf_drake.coordination.triggers.ThresholdLaw)")
        return cls

    def make(self, key: str = "coordination.trigger"):
        cls = self.law_class(key)
        required, optional, anything = triggers.law_parameters(cls)
        params = dict(self.params)
        for name in params:
            check(anything or name in required + optional, f"{key}.params.{name}",
                  params[name], f"not a parameter of {self.law}; its parameters are: "
                  f"{', '.join(required + optional) or 'none'}")
        missing = [name for name in required if name not in params]
        if missing:
            raise ScenarioError(
                f"{key}.params.{missing[0]}: missing; {self.law} needs {', '.join(required)}"
                + (f" (and takes {', '.join(optional)})" if optional else ""))
        try:
            instance = cls(**params)
        except Exception as error:     # noqa: BLE001 - a law that refuses its params
            raise ScenarioError(f"{key}.params = {params!r}: {self.law}({', '.join(params)}) "
                                f"raised {type(error).__name__}: {error}") from None
        check(callable(getattr(instance, "threshold", None)), f"{key}.law", self.law,
              "its instances have no method threshold(t, t_k, view)")
        return instance

    def validate(self, key: str, protocol):
        law = self.make(key)
        check(isinstance(protocol.check, Witness) or not getattr(law, "uses_packets", False),
              "coordination.check", _tagged(protocol.check),
              f"the law {self.law} reads the packets (uses_packets); it runs on its witness "
              "only")

    def zeno(self, rho2: float) -> dict:
        return {"condition": f"{self.law}: a law of your own, no guarantee known (set "
                "coordination.dwell > 0 for one)", "holds": None}


# --- How a trigger is checked ----------------------------------------------------------

@dataclasses.dataclass
class Witness:
    """The trigger in continuous time: its witness function is isolated by Drake's
    Simulator (`!Witness`)."""

    name: typing.ClassVar[str] = "witness"
    kind: typing.ClassVar[str] = "check"

    def validate(self, key: str):
        pass


@dataclasses.dataclass
class ControlTick:
    """The trigger evaluated at every control tick, as the experiment ran it
    (`!ControlTick`).

    tick: the control tick, s.
    """

    name: typing.ClassVar[str] = "control_tick"
    kind: typing.ClassVar[str] = "check"

    tick: float = 0.1

    def validate(self, key: str):
        positive(f"{key}.tick", self.tick)


# The registries of the laws and the checks: the alternatives of each Union, the first
# one the default.
LAWS = (RestartingClock, AsPrinted, Seyboth, Dynamic, OwnLaw)
CHECKS = (Witness, ControlTick)
Law = typing.Union[LAWS]
Check = typing.Union[CHECKS]

CHATTERING_ACTIONS = ("stop", "dwell")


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

    def validate(self, key: str):
        positive(f"{key}.max_rate", self.max_rate)
        positive(f"{key}.window", self.window)
        check(self.max_rate * self.window >= 1, f"{key}.max_rate * window",
              self.max_rate * self.window, "must be >= 1 broadcast")
        one_of(f"{key}.action", self.action, CHATTERING_ACTIONS)
        positive(f"{key}.dwell", self.dwell)


# --- The protocols ----------------------------------------------------------------------

@dataclasses.dataclass
class SelfTriggered:
    """Self-triggered broadcasting, eqs. (4)-(5) (`coordination: !SelfTriggered`): a UAV
    broadcasts gamma_i when its error reaches its threshold.

    k: k of eq. (4).
    trigger: the threshold law: !RestartingClock, !AsPrinted, !Seyboth, !Dynamic or
      !OwnLaw.
    check: how the trigger is checked: !Witness (continuous time) or !ControlTick.
    dwell: a minimum time between two broadcasts of one UAV, s (0 for none).
    chattering: a ChatteringConfig.
    """

    RETIRED_KEYS: typing.ClassVar[dict] = {"protocol": _PROTOCOL_IS_A_TAG}
    name: typing.ClassVar[str] = "self_triggered"
    kind: typing.ClassVar[str] = "protocol"

    k: float = 0.5
    trigger: Law = dataclasses.field(default_factory=RestartingClock)
    check: Check = dataclasses.field(default_factory=Witness)
    dwell: float = 0.0
    chattering: ChatteringConfig = dataclasses.field(default_factory=ChatteringConfig)

    @property
    def law_name(self) -> str:
        """The law as messages and results name it: a built-in one's name, or the import
        path of one of your own."""
        return self.trigger.law if isinstance(self.trigger, OwnLaw) else self.trigger.name

    def validate(self, key: str = "coordination"):
        positive(f"{key}.k", self.k)
        self.trigger.validate(f"{key}.trigger", self)
        self.check.validate(f"{key}.check")
        non_negative(f"{key}.dwell", self.dwell)
        self.chattering.validate(f"{key}.chattering")

    def threshold(self, degrees, uavs=None) -> GroupThreshold | None:
        """The threshold law of eq. (5) for UAVs of the given degrees l_ii (and ids);
        None for the dynamic law, which has none (`DynamicTrigger`: its witness is eta_i's)."""
        law = self.trigger.make()
        if law is None:
            return None
        return GroupThreshold(law, np.atleast_1d(np.asarray(degrees, dtype=float)), uavs,
                              name=getattr(self.trigger, "label", None))

    def broadcaster(self, group, *, isolation: float, horizon: float, scan: float,
                    silent_from: dict):
        ch = self.chattering
        guard = dict(max_rate=ch.max_rate, window=ch.window, action=ch.action,
                     chatter_dwell=ch.dwell)
        if isinstance(self.trigger, Dynamic):
            tr = self.trigger
            return TriggeredBroadcaster(
                group, DynamicTrigger(group, sigma=tr.sigma, theta=tr.theta, delta=tr.delta,
                                      beta=tr.beta, eta0=tr.eta0),
                isolation=isolation, dwell=self.dwell, horizon=horizon, scan=scan,
                silent_from=silent_from, **guard)
        law = self.threshold(group.degrees, group.uavs)
        if isinstance(self.check, ControlTick):
            return ControlTickBroadcaster(group, law, self.check.tick, silent_from=silent_from)
        return TriggeredBroadcaster(
            group, ThresholdTrigger(law), isolation=isolation, dwell=self.dwell,
            horizon=horizon, silent_from=silent_from, **guard)

    def team_system(self, group, links, *, isolation: float, horizon: float,
                    silent_from: dict):
        """The team's coordination in one system (`team.TeamCoordination`) for a law with
        a closed form on its witness; None for the others (the dynamic law, a law known by
        its values or reading the packets, the control tick), whose systems are apart."""
        law = self.threshold(group.degrees, group.uavs)
        if law is None or not law.closed or law.uses_packets \
                or not isinstance(self.check, Witness):
            return None
        ch = self.chattering
        return TeamCoordination(
            group, links, k=self.k, threshold=law, isolation=isolation, dwell=self.dwell,
            max_rate=ch.max_rate, window=ch.window, action=ch.action, chatter_dwell=ch.dwell,
            horizon=horizon, silent_from=silent_from)

    def zeno(self, rho2: float) -> dict:
        """The condition under which this trigger is free of Zeno behaviour, and whether
        it holds (None where no such guarantee is known)."""
        if self.dwell > 0:
            return {"condition": f"dwell {self.dwell:g} s > 0: intervals are at least the "
                    "dwell", "holds": True}
        return self.trigger.zeno(rho2)


@dataclasses.dataclass
class Periodic:
    """Periodic broadcasting (`coordination: !Periodic`), the baseline the paper compares
    its broadcast counts against: every UAV broadcasts every `period` s.

    k: k of eq. (4).
    period: the broadcast period, s.
    """

    RETIRED_KEYS: typing.ClassVar[dict] = {"protocol": _PROTOCOL_IS_A_TAG}
    name: typing.ClassVar[str] = "periodic"
    kind: typing.ClassVar[str] = "protocol"

    k: float = 0.5
    period: float = 0.1

    def validate(self, key: str = "coordination"):
        positive(f"{key}.k", self.k)
        positive(f"{key}.period", self.period)

    def threshold(self, degrees, uavs=None):
        return None

    def broadcaster(self, group, *, isolation: float, horizon: float, scan: float,
                    silent_from: dict):
        # No chattering guard: the period, not a law, decides each broadcast, at any rate.
        return TriggeredBroadcaster(group, PeriodicTrigger(self.period), isolation=isolation,
                                    horizon=horizon, silent_from=silent_from, max_rate=math.inf)

    def team_system(self, group, links, *, isolation: float, horizon: float,
                    silent_from: dict):
        return TeamCoordination(group, links, k=self.k, period=self.period,
                                isolation=isolation, horizon=horizon, silent_from=silent_from)

    def zeno(self, rho2: float) -> dict:
        return {"condition": "periodic: broadcasts are not triggered by the error",
                "holds": True}


@dataclasses.dataclass
class Continuous:
    """The continuous protocol, eq. (3) (`coordination: !Continuous`): every UAV knows its
    neighbours' gamma at every instant.

    k: k_c of eq. (3).
    """

    RETIRED_KEYS: typing.ClassVar[dict] = {"protocol": _PROTOCOL_IS_A_TAG}
    name: typing.ClassVar[str] = "continuous"
    kind: typing.ClassVar[str] = "protocol"

    k: float = 0.5

    def validate(self, key: str = "coordination"):
        positive(f"{key}.k", self.k)

    def threshold(self, degrees, uavs=None):
        return None

    def broadcaster(self, group, **unused):
        return ContinuousBroadcaster(group)

    def team_system(self, group, links, **unused):
        return None               # gamma is continuous state: its clocks are apart

    def zeno(self, rho2: float) -> dict:
        return {"condition": "continuous: broadcasts are not triggered by the error",
                "holds": True}


# --- The networks -----------------------------------------------------------------------

_MODEL_IS_A_TAG = ("the network is the tag of network, e.g. `network: !Lossy {delay: 0.1, "
                   "loss: 0.2}` (one of !Ideal, !Lossy)")


@dataclasses.dataclass
class Ideal:
    """The paper's network (`network: !Ideal`): a packet reaches every neighbour at the
    instant it is sent, and none is lost."""

    RETIRED_KEYS: typing.ClassVar[dict] = {"model": _MODEL_IS_A_TAG}
    name: typing.ClassVar[str] = "ideal"
    kind: typing.ClassVar[str] = "network"

    def validate(self, key: str, protocol):
        pass

    def make(self, graph, groups, *, offset: float, protocol):
        return IdealNetwork(groups, areas=not isinstance(protocol, Continuous))

    def fate(self, stream: int):
        """The fate of other traffic on the links (`packet_fate`'s): never lost, at once."""
        return lambda sender, receiver, count, chain: (False, 0.0, 0)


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
class Lossy:
    """Links with delay, jitter and loss (`network: !Lossy`).

    delay, jitter: a packet arrives delay + U[0, jitter) s after it was sent.
    loss: the probability that a link loses a packet, or
    burst: a BurstLossConfig for bursts of loss.
    seed: the draws are a function of it, the link and the packet's count, so a run is
      reproducible.
    """

    RETIRED_KEYS: typing.ClassVar[dict] = {"model": _MODEL_IS_A_TAG}
    name: typing.ClassVar[str] = "lossy"
    kind: typing.ClassVar[str] = "network"

    delay: float = 0.0
    jitter: float = 0.0
    loss: float = 0.0
    burst: typing.Optional[BurstLossConfig] = None
    seed: int = 0

    def validate(self, key: str, protocol):
        non_negative(f"{key}.delay", self.delay)
        non_negative(f"{key}.jitter", self.jitter)
        probability(f"{key}.loss", self.loss, below_one=True)
        if self.burst is not None:
            for name in ("p_good_to_bad", "p_bad_to_good", "loss_good", "loss_bad"):
                probability(f"{key}.burst.{name}", getattr(self.burst, name))
        check(not isinstance(protocol, Continuous), key, _tagged(self),
              "continuous communication (coordination: !Continuous) has no packets to delay "
              "or lose: use network: !Ideal {}")

    def make(self, graph, groups, *, offset: float, protocol):
        return LossyNetwork(graph, groups, offset=offset, delay=self.delay,
                            jitter=self.jitter, loss=self.loss, burst=self.burst,
                            seed=self.seed)

    def fate(self, stream: int):
        """The fate of other traffic on the links: `packet_fate` on draws of `stream`."""
        burst = burst_key(self.burst)
        return lambda sender, receiver, count, chain: packet_fate(
            self.seed, self.loss, self.delay, self.jitter, burst, sender, receiver, count,
            chain, stream)


# The registries: the alternatives of each Union, the first one the default.
PROTOCOLS = (SelfTriggered, Periodic, Continuous)
NETWORKS = (Ideal, Lossy)
Protocol = typing.Union[PROTOCOLS]
Network = typing.Union[NETWORKS]


def _tagged(variant) -> str:
    """A variant as YAML writes it: `!ControlTick {tick: 0.1}`."""
    values = ", ".join(f"{f.name}: {getattr(variant, f.name)!r}"
                       for f in dataclasses.fields(variant))
    return f"!{type(variant).__name__} {{{values}}}"


def law_names() -> tuple[str, ...]:
    """The built-in laws' names (the ones results and figures are labelled with)."""
    return tuple(law.name for law in LAWS if law is not OwnLaw)
