"""Tuning: the Pareto set of communication against synchronisation over scenario keys.

A study searches chosen scenario keys over ranges (uniform, or log-uniform) with an
Optuna multi-objective sampler for the trials no other trial dominates, in two or more
objectives read from each run's summary (the summary.json of `stcpf-drake run`): by
default the team's broadcasts (`broadcasts_total`) and `max_disagreement`, the trade-off
of Remark 2; for a transport, the broadcasts and the formation-keeping error after
lift-off (`transport.formation_error_m.rms`, its worst UAV). Trials that break a
constraint (`zeno`: the law's Zeno condition holds, `completed`: the run's status is
completed) are kept but never on the front.

A trial runs as a sweep's point does (sweep.run_yaml), in local worker processes or on a
Dask cluster. The study lives in FOLDER/study.db (SQLite): a rerun continues it, running
only the trials still missing to --trials (and those an interruption left unfinished,
with their own parameters); Ctrl-C or SIGTERM keeps every finished trial. A trial whose
parameters the scenario refuses, or whose run raises, is a failed trial (its reason
recorded); the study goes on.

The folder then holds trials.csv (a row a trial: its number, state, parameters, each
objective under its summary key, feasibility, the run's status and reason), pareto.csv
(the front's rows), pareto.png (the front among every trial, with the scenario's own
parameters, 10 Hz periodic broadcasting and the continuous protocol marked, from
references.json), and pareto/trial_<n>/scenario.yaml for each Pareto point, ready for
`stcpf-drake run`.

A tune file (given instead of a scenario; the command line's options override it):

    description: "what the study shows"       # optional
    base: paper_simulation                    # a bundled scenario or a path
    overrides: {duration: 20.0}               # applied to every run (optional)
    params:                                   # KEY: [LO, HI] or [LO, HI, log] (or int)
      coordination.k: [0.1, 2.0]
      coordination.trigger.alpha: [0.01, 1.0, log]
    objectives: [broadcasts_total, max_disagreement]   # summary keys (optional)
    constraints: [zeno, completed]            # (optional; these by default)
    trials: 40
    sampler: tpe                              # tpe | nsga2 | random
    seed: 0
    workers: 2
    engine: local                             # local | dask
    scheduler: null                           # a Dask scheduler address
"""
from __future__ import annotations

import contextlib
import dataclasses
import fcntl
import functools
import hashlib
import io
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np
from pydrake.common.yaml import yaml_load

from .results import FolderError, _atomic_write
from .scenario import ScenarioError, load_scenario, scenario_path
from .sweep import (FAILED, _rewrite, _run_dask, _run_local, _text, broadcasts_total,
                    deferred_stops, point_row, read_table, run_yaml)
from .tables import aligned

TUNE_KEYS = {"description", "base", "overrides", "params", "objectives", "constraints",
             "trials", "sampler", "seed", "workers", "engine", "scheduler"}
DEFAULT_OBJECTIVES = ("broadcasts_total", "max_disagreement")
TRANSPORT_OBJECTIVES = ("broadcasts_total", "transport.formation_error_m.rms")
CONSTRAINTS = {
    "zeno": "the trigger law's Zeno condition holds (summary `zeno.holds`)",
    "completed": "the run's status is `completed` (no chattering stop, no fault)",
}
SAMPLERS = ("tpe", "nsga2", "random")
NSGA2_POPULATION = 20
STUDY = "tune"


def _periodic(scenario):
    scenario.coordination.protocol = "periodic"
    scenario.coordination.period = 0.1


def _continuous(scenario):
    """The continuous protocol (3) on the ideal network, as results.continuous_reference
    has it (no packets to delay or lose), with the scenario's physics, if any."""
    scenario.coordination.protocol = "continuous"
    scenario.network = type(scenario.network)()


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
        from optuna.distributions import FloatDistribution, IntDistribution
        if self.integer:
            return IntDistribution(int(self.low), int(self.high), log=self.log)
        return FloatDistribution(self.low, self.high, log=self.log)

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
    """What a study searches (see the module's docstring for the tune file)."""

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


def dominates(a, b) -> bool:
    """a is no worse than b in every objective and better in one (all minimised)."""
    return all(x <= y for x, y in zip(a, b)) and any(x < y for x, y in zip(a, b))


def _run(tune: Tune, tasks, record):
    """Runs (run id, scenario text) tasks as a sweep runs its points, each to its summary
    (a failed row if it raises); `tasks` is drawn from as workers come free."""
    job = functools.partial(point_row, compute=run_yaml)
    if tune.engine == "dask":
        _run_dask(tasks, record, tune.workers, tune.scheduler, job=job, in_flight=tune.workers)
    else:
        _run_local(tasks, record, tune.workers, job=job)


def _describe(values: dict) -> str:
    return ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}"
                     for k, v in values.items())


def _outcome(summary: dict, names: list[str]) -> str:
    return ", ".join(f"{n} {'-' if v is None or v is MISSING else f'{v:.4g}'}"
                     for n, v in ((n, objective(summary, n)) for n in names))


def run_references(tune: Tune, out: Path, stream, start: float) -> dict:
    """The reference runs of pareto.png (REFERENCES): name -> its run's summary (a failed
    row if it failed), from out/references.json where it holds them for these same
    scenarios, else run now and saved there (those that did not fail). The progress
    counts the seconds from `start` (time.perf_counter), the study's."""
    path = out / "references.json"
    try:
        saved = json.loads(path.read_text())
    except (OSError, ValueError):
        saved = {}
    texts = {}
    for name, (_, change) in REFERENCES.items():
        scenario = load_scenario(tune.base, overrides=tune.overrides)
        if change is not None:
            change(scenario)
        texts[name] = scenario.to_yaml()
    digests = {name: hashlib.sha1(text.encode()).hexdigest() for name, text in texts.items()}
    found = {name: saved[name]["summary"] for name in texts if name in saved
             and saved[name].get("scenario_sha1") == digests[name]}
    names = {f"reference-{name}-{digests[name][:8]}": name for name in texts}

    def record(rid, summary, _):
        name = names[rid]
        found[name] = {k: v for k, v in summary.items() if k not in ("scenario", "provenance")}
        stream.write(f"  reference {REFERENCES[name][0]}: " + (
            f"failed: {summary['reason']}" if summary["status"] == FAILED else
            f"{summary['status']}, {_outcome(summary, tune.objectives)}")
            + f" ({time.perf_counter() - start:.1f} s into the study)\n")
        stream.flush()

    _run(tune, [(rid, texts[name]) for rid, name in names.items() if name not in found],
         record)
    _atomic_write(path, (json.dumps({
        name: {"scenario_sha1": digests[name], "summary": summary}
        for name, summary in found.items() if summary["status"] != FAILED}, indent=2)
        + "\n").encode())
    return {name: found[name] for name in REFERENCES}


def _check_objectives(tune: Tune, references: dict):
    """Refuses an objective that the summary of the scenario's own run does not hold."""
    own = references["own"]
    if own.get("status") == FAILED:
        return
    for name in tune.objectives:
        if objective(own, name) is MISSING:
            hint = " (a transport's errors after lift-off are there once the payload has " \
                "lifted off: is the run long enough?)" if name.startswith("transport.") else ""
            raise ScenarioError(f"objective {name!r}: no such number in the summary of a run "
                                f"of this scenario{hint}; it has: {', '.join(numbers(own))}")


def _sampler(tune: Tune, finished: int):
    """The study's sampler, seeded from the study's seed and its trials so far: a rerun
    draws new points, not the first ones again."""
    import optuna
    seed = int(np.random.SeedSequence([tune.seed, finished]).generate_state(1)[0])
    if tune.sampler == "nsga2":
        return optuna.samplers.NSGAIISampler(seed=seed, population_size=NSGA2_POPULATION)
    if tune.sampler == "random":
        return optuna.samplers.RandomSampler(seed=seed)
    return optuna.samplers.TPESampler(seed=seed)


def _storage(out: Path):
    """out/study.db, written ahead (WAL): a commit survives the process's end, however it
    ends, without waiting for the disk at every trial."""
    import sqlite3
    import optuna
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    path = out.resolve() / "study.db"

    def connect():
        connection = sqlite3.connect(path, timeout=60)
        connection.execute("PRAGMA journal_mode=WAL")
        connection.execute("PRAGMA synchronous=NORMAL")
        return connection
    return optuna.storages.RDBStorage(f"sqlite:///{path}", engine_kwargs={"creator": connect})


def _held_study(tune: Tune, out: Path):
    """The study that out/study.db holds (None if none), if it searches the same
    scenario, parameters, objectives and constraints; else FolderError."""
    import optuna
    if not (out / "study.db").is_file():
        return None
    storage = _storage(out)
    if STUDY not in optuna.study.get_all_study_names(storage):
        return None
    study = optuna.load_study(study_name=STUDY, storage=storage)
    identity, held = tune.identity(), study.user_attrs.get("tune", {})
    if held != identity:
        differ = [k for k in identity if held.get(k) != identity[k]]
        raise FolderError(
            f"{out}/study.db holds a study of another {', '.join(differ)}"
            + "".join(f"; {k} there: {held.get(k)}" for k in differ if k != "scenario")
            + "; give another --out, or remove study.db to start afresh")
    return study


def open_study(tune: Tune, out: Path):
    """The study in out/study.db, created or continued (see _held_study), with a sampler
    seeded for the trials it holds."""
    import optuna
    held = _held_study(tune, out)
    study = optuna.create_study(storage=_storage(out), study_name=STUDY, load_if_exists=True,
                                directions=["minimize"] * len(tune.objectives),
                                sampler=_sampler(tune, 0 if held is None else len(held.trials)))
    if held is None:
        study.set_user_attr("tune", tune.identity())
    return study


@contextlib.contextmanager
def _locked(out: Path):
    with open(out / ".study.lock", "w") as lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise FolderError(f"another `stcpf-drake tune` is running on {out}; wait for it "
                              "or give another --out") from None
        yield


@dataclasses.dataclass
class TuneResult:
    """What a study wrote: its folder, trials, front and references."""

    out: Path
    trials: list[dict]              # trials.csv's rows
    pareto: list[dict]              # pareto.csv's rows
    references: dict                # name -> summary
    interrupted: bool = False


def run_tune(tune: Tune, out: str | Path, stream=None) -> TuneResult:
    """Runs (or continues) a study into `out` and writes its files (see the module's
    docstring). A KeyboardInterrupt (Ctrl-C; the command line turns a SIGTERM into one)
    stops the workers at once: the files are written for the trials finished by then,
    and the result says it was interrupted. Progress goes to `stream` (default stderr)."""
    from optuna.trial import Trial, TrialState
    stream = stream or sys.stderr
    start = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    with _locked(out):
        _held_study(tune, out)               # a study of another search: refused first
        stream.write(f"tune: references ({', '.join(v[0] for v in REFERENCES.values())})\n")
        references = run_references(tune, out, stream, start)
        _check_objectives(tune, references)
        study = open_study(tune, out)
        unfinished = study.get_trials(deepcopy=False, states=(TrialState.RUNNING,))
        new = max(0, tune.trials - len(study.trials))
        todo = len(unfinished) + new
        stream.write(f"tune: {tune.trials} trials, {len(study.trials) - len(unfinished)} "
                     f"done, {todo} to run" + (f" ({len(unfinished)} left unfinished before, "
                                               "run again)" if unfinished else "")
                     + f" on {tune.workers} {tune.engine} worker"
                     f"{'s' if tune.workers > 1 else ''}; {tune.sampler} sampler; objectives "
                     f"{', '.join(tune.objectives)}; constraints "
                     f"{', '.join(tune.constraints) or 'none'}\n")
        distributions = {p.key: p.distribution() for p in tune.params}
        pending, count = {}, [0]

        def finish(trial, summary):
            """Tells the study how a trial ended: complete with its objectives and
            constraints, or failed (it raised, was refused, or lacks an objective)."""
            values = [objective(summary, n) for n in tune.objectives]
            lacking = [n for n, v in zip(tune.objectives, values)
                       if not isinstance(v, float) or not math.isfinite(v)]
            reason = summary.get("reason")
            state = TrialState.FAIL if summary["status"] == FAILED or lacking \
                else TrialState.COMPLETE
            if summary["status"] != FAILED and lacking:
                reason = (f"status {summary['status']}" + (f" ({reason})" if reason else "")
                          + f": no {', '.join(lacking)}")
            with deferred_stops():
                trial.set_user_attr("status", summary["status"])
                trial.set_user_attr("reason", reason)
                if state == TrialState.COMPLETE:
                    for name, value in violations(summary, tune.constraints).items():
                        trial.set_constraint(name, value)
                    study.tell(trial, values)
                else:
                    study.tell(trial, state=TrialState.FAIL)
            count[0] += 1
            broken = [n for n, v in violations(summary, tune.constraints).items() if v > 0]
            outcome = (f"failed: {reason}" if state == TrialState.FAIL else
                       _outcome(summary, tune.objectives)
                       + (f"; breaks {', '.join(broken)}" if broken else ""))
            stream.write(f"  [{count[0]}/{todo}] trial {trial.number}: "
                         f"{_describe(trial.params)}: {outcome} "
                         f"({time.perf_counter() - start:.1f} s into the study)\n")
            stream.flush()

        def tasks():
            for n in range(todo):
                with deferred_stops():
                    trial = Trial(study, unfinished[n]._trial_id) if n < len(unfinished) \
                        else study.ask(distributions)
                    values = {p.key: p.suggest(trial) for p in tune.params}
                try:
                    text = tune.scenario_text(values)
                except ScenarioError as error:       # refused: a failed trial
                    finish(trial, {"status": FAILED, "reason": f"refused: {error}"})
                    continue
                rid = f"trial-{trial.number}-{hashlib.sha1(text.encode()).hexdigest()[:8]}"
                pending[rid] = trial
                yield rid, text

        interrupted = False
        try:
            _run(tune, tasks(), lambda rid, summary, k: finish(pending.pop(rid), summary))
        except KeyboardInterrupt:
            interrupted = True
        result = write_outputs(tune, out, study, references)
        result.interrupted = interrupted
        return result


def _params(frozen, tune: Tune) -> dict:
    return {p.key: frozen.params.get(p.key) for p in tune.params}


def trial_rows(tune: Tune, study) -> list[dict]:
    """trials.csv: a row a trial."""
    rows = []
    for t in study.get_trials(deepcopy=False):
        values = t.values if t.values is not None else [None] * len(tune.objectives)
        broken = [k for k, v in t.constraints.items() if v > 0]
        rows.append({"number": t.number, "state": t.state.name, **_params(t, tune),
                     **dict(zip(tune.objectives, values)),
                     "feasible": "" if t.values is None else str(not broken).lower(),
                     "violates": " ".join(broken), "status": t.user_attrs.get("status", ""),
                     "reason": t.user_attrs.get("reason") or ""})
    return rows


def write_outputs(tune: Tune, out: Path, study, references: dict) -> TuneResult:
    """trials.csv, pareto.csv, pareto/trial_<n>/scenario.yaml and pareto.png."""
    rows = trial_rows(tune, study)
    columns = list(rows[0]) if rows else ["number", "state"] + [p.key for p in tune.params] \
        + tune.objectives + ["feasible", "violates", "status", "reason"]
    _rewrite(out / "trials.csv", columns, rows)
    front = sorted(study.best_trials, key=lambda t: tuple(t.values))
    by_number = {r["number"]: r for r in rows}
    pareto = []
    folder = out / "pareto"
    for t in front:
        place = folder / f"trial_{t.number:04d}"
        place.mkdir(parents=True, exist_ok=True)
        described = ", ".join(f"{n} = {v:.4g}" for n, v in zip(tune.objectives, t.values))
        text = tune.scenario_text(_params(t, tune), description=(
            f"Pareto point of a tune of {Path(tune.base).stem}: trial {t.number}, "
            f"{described}"))
        _atomic_write(place / "scenario.yaml", text.encode())
        pareto.append({**by_number[t.number], "scenario": str(place.relative_to(out) /
                                                              "scenario.yaml")})
    kept = {f"trial_{t.number:04d}" for t in front}
    for old in folder.glob("trial_*") if folder.is_dir() else []:
        if old.name not in kept and (old / "scenario.yaml").is_file():
            (old / "scenario.yaml").unlink()
            with contextlib.suppress(OSError):
                old.rmdir()
    _rewrite(out / "pareto.csv", [c for c in columns if c not in ("violates", "feasible")]
             + ["scenario"], pareto)
    figure_pareto(tune, rows, pareto, references, out / "pareto.png")
    return TuneResult(out, read_table(out / "trials.csv"), read_table(out / "pareto.csv"),
                      references)


def _short_names(keys: list[str]) -> dict[str, str]:
    last = [k.rsplit(".", 1)[-1] for k in keys]
    return {k: (s if last.count(s) == 1 else k) for k, s in zip(keys, last)}


def own_values(tune: Tune) -> dict:
    """The searched keys' values in the scenario as given."""
    plain = yaml_load(data=tune.scenario_text())
    out = {}
    for p in tune.params:
        value = plain
        for part in p.key.split("."):
            value = value.get(part) if isinstance(value, dict) else None
        out[p.key] = value
    return out


def figure_pareto(tune: Tune, rows: list[dict], pareto: list[dict], references: dict,
                  path: Path):
    """pareto.png: every trial with objectives (feasible, infeasible), the front, and
    the reference runs; a panel per pair of objectives."""
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter
    names = tune.objectives
    pairs = [(i, j) for i in range(len(names)) for j in range(i + 1, len(names))]
    fig, axes = plt.subplots(1, len(pairs), figsize=(7.5 * len(pairs), 5.2), squeeze=False)
    done = [r for r in rows if r["state"] == "COMPLETE"]
    front_numbers = {r["number"] for r in pareto}
    short = _short_names([p.key for p in tune.params])
    own = ", ".join(f"{short[k]} = {v:g}" for k, v in own_values(tune).items()
                    if isinstance(v, (int, float)))
    marks = {"own": ("*", "k", 16), "periodic": ("s", "tab:green", 9),
             "continuous": ("D", "tab:purple", 8)}
    for ax, (i, j) in zip(axes[0], pairs):
        x, y = names[i], names[j]
        for feasible, style in ((False, dict(marker="x", color="0.6", ls="",
                                             label="trial breaking a constraint")),
                                (True, dict(marker="o", color="tab:blue", ls="", alpha=0.5,
                                            label="trial"))):
            pick = [r for r in done if (r["feasible"] == "true") == feasible
                    and r["number"] not in front_numbers]
            if pick:
                ax.plot([r[x] for r in pick], [r[y] for r in pick], **style)
        front = sorted(pareto, key=lambda r: r[x])
        if front:
            ax.plot([r[x] for r in front], [r[y] for r in front], "o", color="tab:red",
                    ms=7, label=f"Pareto front ({len(front)} trials)")
            if len(names) == 2:
                ax.step([r[x] for r in front], [r[y] for r in front], where="post",
                        color="tab:red", lw=1)
        for name, (marker, color, size) in marks.items():
            label = REFERENCES[name][0] + (f" ({own})" if name == "own" else "")
            summary = references.get(name) or {}
            if summary.get("status") == FAILED:
                continue
            vx, vy = objective(summary, x), objective(summary, y)
            vx, vy = (None if v is MISSING else v for v in (vx, vy))
            if vx is not None and vy is not None:
                ax.plot([vx], [vy], marker=marker, color=color, ms=size, ls="",
                        label=label)
            elif vy is not None:
                ax.axhline(vy, color=color, ls=":", label=f"{label} (no {x})")
            elif vx is not None:
                ax.axvline(vx, color=color, ls=":", label=f"{label} (no {y})")
        for axis, key in ((ax.xaxis, x), (ax.yaxis, y)):
            seen = [float(r[key]) for r in done] + [
                v for s in references.values() if s.get("status") != FAILED
                for v in [objective(s, key)] if isinstance(v, float)]
            positive = [v for v in seen if v > 0]
            if positive and len(positive) == len(seen) and max(positive) > 10 * min(positive):
                (ax.set_xscale if axis is ax.xaxis else ax.set_yscale)("log")
                axis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
                axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
                axis.set_minor_formatter(NullFormatter())
        ax.set_xlabel(x)
        ax.set_ylabel(y)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    searched = ", ".join(f"{short[p.key]} in [{p.low:g}, {p.high:g}]"
                         + (" (log)" if p.log else "") for p in tune.params)
    fig.suptitle(f"{Path(tune.base).stem}: {len(rows)} trials, {len(pareto)} on the Pareto "
                 f"front (all objectives minimised)\n{searched}", fontsize=10)
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110)
    plt.close(fig)
    _atomic_write(path, buffer.getvalue())


def front_text(tune: Tune, result: TuneResult) -> str:
    """The Pareto front as aligned text, and where the scenario's own parameters stand."""
    keys = [p.key for p in tune.params]
    short = _short_names(keys)
    lines = [[r["number"]] + [f"{float(r[k]):.4g}" for k in keys]
             + [f"{float(r[o]):.4g}" for o in tune.objectives] for r in result.pareto]
    text = aligned(["trial"] + [short[k] for k in keys] + tune.objectives, lines)
    own = result.references.get("own") or {}
    values = [objective(own, o) for o in tune.objectives]
    if all(isinstance(v, float) for v in values):
        beaten = [r for r in result.pareto
                  if dominates([float(r[o]) for o in tune.objectives], values)]
        text += (f"its own parameters ({_describe(own_values(tune))}): "
                 + ", ".join(f"{o} {v:.4g}" for o, v in zip(tune.objectives, values))
                 + (f"; dominated by {len(beaten)} of the {len(result.pareto)} Pareto points "
                    f"(trial{'s' if len(beaten) > 1 else ''} "
                    f"{', '.join(r['number'] for r in beaten)})" if beaten else
                    "; no Pareto point dominates it") + "\n")
    return text
