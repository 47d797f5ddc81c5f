"""A study's specification: the tune file and the command line's `--param` texts read and
checked into a `Tune`, and what its objectives, constraints and reference runs read from a
run's summary (docs/studies.md has the tune file's keys)."""
from __future__ import annotations

import dataclasses
import hashlib
import math
import os
import warnings
from pathlib import Path

from pydrake.common.yaml import yaml_load

from ..coordination.config import Continuous, Ideal, Periodic
from ..scenario import ScenarioError, load_scenario, scenario_path
from ..sweep import _text, broadcasts_total

TUNE_KEYS = {"description", "base", "overrides", "params", "objectives", "constraints",
             "trials", "sampler", "seed", "workers", "engine", "scheduler"}
DEFAULT_OBJECTIVES = ("broadcasts_total", "max_disagreement")
TRANSPORT_OBJECTIVES = ("broadcasts_total", "transport.formation_error_m.rms")
CONSTRAINTS = {
    "zeno": "the trigger law's Zeno condition holds (summary `zeno.holds`)",
    "completed": "the run's status is `completed` (no chattering stop, no fault)",
}
SAMPLERS = ("tpe", "nsga2", "random")


def import_optuna():
    """Optuna, imported (on first use: it takes a while) without the warning that tqdm gives
    in a notebook lacking ipywidgets when Optuna imports it: that is about Optuna's progress
    bar of `optimize`, which a study, asking and telling its trials, never shows."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="IProgress not found")
        import optuna
    return optuna


def _periodic(scenario):
    scenario.coordination = Periodic(k=scenario.coordination.k, period=0.1)


def _continuous(scenario):
    """The continuous protocol (3) on the ideal network, as results.continuous_reference
    has it (no packets to delay or lose), with the scenario's physics, if any."""
    scenario.coordination = Continuous(k=scenario.coordination.k)
    scenario.network = Ideal()


# The reference runs of pareto.png: the scenario as given, 10 Hz periodic broadcasting
# (the paper's baseline of Table I) and the continuous protocol (3).
REFERENCES = {"own": ("its own parameters", None),
              "periodic": ("periodic broadcasting, 0.1 s (10 Hz)", _periodic),
              "continuous": ("continuous protocol", _continuous)}


def _number(value: float) -> str:
    """A number as short as it reads back exactly."""
    return f"{value:g}" if float(f"{value:g}") == value else repr(value)


@dataclasses.dataclass(frozen=True)
class Param:
    """A scenario key searched over [low, high], uniformly or log-uniformly; `integer`
    for a whole-number key."""

    key: str
    low: float
    high: float
    log: bool = False
    integer: bool = False

    def text(self) -> str:
        flags = (":log" if self.log else "") + (":int" if self.integer else "")
        return f"{self.key}={_number(self.low)}:{_number(self.high)}{flags}"

    def suggest(self, trial):
        if self.integer:
            return trial.suggest_int(self.key, int(self.low), int(self.high), log=self.log)
        return trial.suggest_float(self.key, self.low, self.high, log=self.log)

    def distribution(self):
        distributions = import_optuna().distributions
        if self.integer:
            return distributions.IntDistribution(int(self.low), int(self.high), log=self.log)
        return distributions.FloatDistribution(self.low, self.high, log=self.log)

    def probes(self) -> list:
        """Values tried before the study starts: its ends and its middle."""
        middle = math.sqrt(self.low * self.high) if self.log else (self.low + self.high) / 2
        values = [self.low, middle, self.high]
        return [int(round(v)) for v in values] if self.integer else values


PARAM_FORM = "write KEY=LO:HI or KEY=LO:HI:log (LO < HI; log needs LO > 0; :int for a " \
             "whole-number key), e.g. coordination.k=0.1:2 or " \
             "coordination.trigger.alpha=0.01:1:log"


def parse_param(text: str, where: str = "--param") -> Param:
    """`KEY=LO:HI[:log][:int]` -> Param; ScenarioError naming `text` if it is not one."""
    key, sep, spec = str(text).partition("=")
    parts = spec.split(":")
    flags = set(parts[2:])
    bad = f"{where} {text!r}: {PARAM_FORM}"
    if not sep or not key.strip() or len(parts) < 2 or not flags <= {"log", "int"} \
            or len(flags) != len(parts) - 2:
        raise ScenarioError(bad)
    try:
        low, high = float(parts[0]), float(parts[1])
    except ValueError:
        raise ScenarioError(bad) from None
    integer = "int" in flags
    if not (math.isfinite(low) and math.isfinite(high) and low < high) \
            or ("log" in flags and low <= 0) \
            or (integer and not (low.is_integer() and high.is_integer())):
        raise ScenarioError(bad)
    return Param(key.strip(), low, high, "log" in flags, integer)


def _file_param(key: str, value) -> Param:
    """A tune file's `KEY: [LO, HI(, log)(, int)]` (or `KEY: "LO:HI:log"`)."""
    if isinstance(value, list):
        value = ":".join(str(v) for v in value)
    return parse_param(f"{key}={value}", where="params:")


@dataclasses.dataclass
class Tune:
    """What a study searches (the tune file's keys: docs/studies.md)."""

    base: str
    overrides: dict[str, str]             # scenario key -> YAML text, for every run
    params: list[Param]
    objectives: list[str]
    constraints: list[str]
    trials: int
    sampler: str = "tpe"
    seed: int = 0
    workers: int = 1
    engine: str = "local"
    scheduler: str | None = None

    def scenario_text(self, values: dict | None = None, **extra) -> str:
        """The scenario of a trial (its parameters' `values`), as YAML; ScenarioError if
        the scenario refuses them."""
        overrides = dict(self.overrides)
        overrides.update({k: _text(v) for k, v in {**(values or {}), **extra}.items()})
        return load_scenario(self.base, overrides=overrides).to_yaml()

    def identity(self) -> dict:
        """What a study in a folder must match for a rerun to continue it."""
        return {"scenario": hashlib.sha1(self.scenario_text().encode()).hexdigest(),
                "params": [p.text() for p in self.params], "objectives": self.objectives,
                "constraints": self.constraints}


def is_tune_file(name_or_path) -> bool:
    """A YAML file of a tune (with `params` or `base`), not a scenario."""
    path = Path(name_or_path)
    if path.suffix not in (".yaml", ".yml") or not path.is_file():
        return False
    try:
        data = yaml_load(filename=str(path))
    except Exception:              # not YAML: left to the scenario loader to say why
        return False
    return isinstance(data, dict) and bool({"params", "base"} & set(data))


def _whole(name: str, value, least: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < least:
        raise ScenarioError(f"{name} = {value!r}: a whole number >= {least}")
    return value


def load_tune(scenario: str, *, params=(), sets: dict[str, str] | None = None,
              objectives=(), constraints=None, trials=None, sampler=None, seed=None,
              workers=None, engine=None, scheduler=None) -> Tune:
    """The tune of a scenario (or a tune file) with the command line's options on top;
    ScenarioError naming what is wrong. `params` are `KEY=LO:HI[:log]` texts."""
    spec = {}
    if is_tune_file(scenario):
        spec = yaml_load(filename=str(scenario))
        unknown = set(spec) - TUNE_KEYS
        if unknown:
            raise ScenarioError(f"{scenario}: unknown keys {sorted(unknown)}; allowed: "
                                f"{sorted(TUNE_KEYS)}")
        if "base" not in spec:
            raise ScenarioError(f"{scenario}: `base` (a scenario name or path) is required")
        base = str(spec["base"])
        if not Path(base).is_absolute() and (Path(scenario).parent / base).is_file():
            base = str(Path(scenario).parent / base)       # relative to the tune file
        if not isinstance(spec.get("params", {}), dict) or \
                not isinstance(spec.get("overrides") or {}, dict):
            raise ScenarioError(f"{scenario}: `params` and `overrides` are mappings of "
                                "scenario keys")
    else:
        base = scenario
    scenario_path(base)                              # ScenarioError if there is none
    overrides = {k: _text(v) for k, v in (spec.get("overrides") or {}).items()}
    overrides.update(sets or {})
    searched = {p.key: p for p in (_file_param(k, v) for k, v in
                                   (spec.get("params") or {}).items())}
    searched.update({p.key: p for p in map(parse_param, params)})
    if not searched:
        raise ScenarioError("nothing to search: give --param KEY=LO:HI (e.g. "
                            "--param coordination.k=0.1:2), or `params` in a tune file")
    tune = Tune(base=base, overrides=overrides, params=list(searched.values()),
                objectives=[], constraints=[], trials=0)
    own = load_scenario(base, overrides=overrides)    # ScenarioError on a bad --set
    objectives = list(objectives) or list(spec.get("objectives") or (
        TRANSPORT_OBJECTIVES if own.transport is not None else DEFAULT_OBJECTIVES))
    if len(objectives) < 2 or len(set(objectives)) != len(objectives):
        raise ScenarioError(f"objectives {objectives}: two or more different summary keys, "
                            f"e.g. {' '.join(f'--objective {o}' for o in DEFAULT_OBJECTIVES)}")
    constraints = list(spec.get("constraints", list(CONSTRAINTS)) if constraints is None
                       else constraints)
    unknown = [c for c in constraints if c not in CONSTRAINTS]
    if unknown:
        raise ScenarioError(f"constraints {unknown}: unknown; known: {', '.join(CONSTRAINTS)}")
    trials = trials if trials is not None else spec.get("trials")
    if trials is None:
        raise ScenarioError("how many trials? give --trials N (or `trials` in a tune file)")
    sampler = sampler or spec.get("sampler", "tpe")
    if sampler not in SAMPLERS:
        raise ScenarioError(f"sampler = {sampler!r}: allowed: {', '.join(SAMPLERS)}")
    engine = engine or spec.get("engine", "local")
    if engine not in ("local", "dask"):
        raise ScenarioError(f"engine = {engine!r}: allowed: local, dask")
    tune = dataclasses.replace(
        tune, objectives=objectives, constraints=constraints,
        trials=_whole("trials", trials, 1), sampler=sampler,
        seed=_whole("seed", seed if seed is not None else spec.get("seed", 0), 0),
        workers=_whole("workers", workers or spec.get("workers") or os.cpu_count() or 1, 1),
        engine=engine, scheduler=scheduler or spec.get("scheduler"))
    for param in tune.params:
        _probe(tune, param)
    return tune


def _probe(tune: Tune, param: Param):
    """Refuses a parameter none of whose probes the scenario takes (a misspelt key, a
    range wholly outside what the key allows); a range partly refused is left to the
    study, whose refused trials fail."""
    errors = []
    for value in param.probes():
        try:
            tune.scenario_text({param.key: value})
            return
        except ScenarioError as error:
            errors.append(str(error))
    raise ScenarioError(f"--param {param.text()}: the scenario refuses every value tried "
                        f"({', '.join(f'{v:g}' for v in param.probes())}): {errors[0]}")


def numbers(summary: dict, prefix: str = "") -> list[str]:
    """The keys of a summary that name numbers (or lists of numbers): what an objective
    may be."""
    out = ["broadcasts_total"] if not prefix else []
    for key, value in summary.items():
        if key in ("scenario", "provenance", "simulator"):
            continue
        if isinstance(value, dict):
            out += numbers(value, f"{prefix}{key}.")
        elif isinstance(value, (int, float)) and not isinstance(value, bool) or (
                isinstance(value, list) and value and all(
                    isinstance(v, (int, float)) or v is None for v in value)):
            out.append(prefix + key)
    return out


MISSING = object()


def objective(summary: dict, name: str):
    """The value of objective `name` in a run's summary: `broadcasts_total` (the sweep
    table's column), or a dotted summary key; a per-UAV list counts its worst (largest)
    UAV. None where the run has no such number, MISSING where the summary has no such key."""
    if name == "broadcasts_total":
        if "broadcasts" not in summary:
            return MISSING
        total = broadcasts_total(summary)
        return None if total is None else float(total)
    value = summary
    for part in name.split("."):
        if not isinstance(value, dict) or part not in value:
            return MISSING
        value = value[part]
    if isinstance(value, list):
        value = None if not value or None in value else max(value)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    return float(value)


def violations(summary: dict, constraints: list[str]) -> dict[str, float]:
    """Each constraint's value for Optuna: 0 where it holds, 1 where it does not."""
    checks = {"zeno": lambda: (summary.get("zeno") or {}).get("holds") is True,
              "completed": lambda: summary.get("status") == "completed"}
    return {name: 0.0 if checks[name]() else 1.0 for name in constraints}


def describe(values: dict) -> str:
    """Parameter values as `key=value` text, for the progress and the front."""
    return ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}"
                     for k, v in values.items())
