"""A study's runner: the reference runs, then the trials asked of Optuna's sampler and run
as a sweep runs its points (local worker processes or Dask), told back to the study in
FOLDER/study.db, which a rerun continues; one study runs in a folder at a time."""
from __future__ import annotations

import contextlib
import fcntl
import functools
import hashlib
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

from ..results import FolderError, _atomic_write
from ..scenario import ScenarioError, load_scenario
from ..sweep import FAILED, _run_dask, _run_local, deferred_stops, point_row, run_yaml
from .report import TuneResult, write_outputs
from .spec import (MISSING, REFERENCES, Tune, describe, import_optuna, numbers, objective,
                   violations)

NSGA2_POPULATION = 20
STUDY = "tune"
LOCK = ".study.lock"


def _run(tune: Tune, tasks, record):
    """Runs (run id, scenario text) tasks as a sweep runs its points, each to its summary
    (a failed row if it raises); `tasks` is drawn from as workers come free."""
    job = functools.partial(point_row, compute=run_yaml)
    if tune.engine == "dask":
        _run_dask(tasks, record, tune.workers, tune.scheduler, job=job, in_flight=tune.workers)
    else:
        _run_local(tasks, record, tune.workers, job=job)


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
    optuna = import_optuna()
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
    optuna = import_optuna()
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
    optuna = import_optuna()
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
    optuna = import_optuna()
    held = _held_study(tune, out)
    study = optuna.create_study(storage=_storage(out), study_name=STUDY, load_if_exists=True,
                                directions=["minimize"] * len(tune.objectives),
                                sampler=_sampler(tune, 0 if held is None else len(held.trials)))
    if held is None:
        study.set_user_attr("tune", tune.identity())
    return study


@contextlib.contextmanager
def _locked(out: Path):
    """Holds out/.study.lock, one study in a folder at a time, and removes it however the
    study ends. A lock taken on a file its holder removed in the meantime is taken again
    on the file now there, so two studies never hold two files of that name."""
    path = out / LOCK
    while True:
        lock = open(path, "a")
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            lock.close()
            raise FolderError(f"another `stcpf-drake tune` is running on {out}; wait for it "
                              "or give another --out") from None
        try:
            if os.stat(path).st_ino == os.fstat(lock.fileno()).st_ino:
                break
        except FileNotFoundError:
            pass
        lock.close()
    try:
        yield
    finally:
        path.unlink()      # while held: a study that opened it meanwhile takes a new one
        lock.close()


def run_tune(tune: Tune, out: str | Path, stream=None) -> TuneResult:
    """Runs (or continues) a study into `out` and writes its files (docs/studies.md lists
    them). A KeyboardInterrupt (Ctrl-C; the command line turns a SIGTERM into one)
    stops the workers at once: the files are written for the trials finished by then,
    and the result says it was interrupted. Progress goes to `stream` (default stderr)."""
    trial_module = import_optuna().trial
    Trial, TrialState = trial_module.Trial, trial_module.TrialState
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
                         f"{describe(trial.params)}: {outcome} "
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
