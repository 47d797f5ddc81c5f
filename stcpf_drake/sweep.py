"""Parameter sweeps: a base scenario run over a grid or a random sample of overlays.

Each run needs only its scenario, sent as YAML text, not a Drake object, so any process
pool can take it: local processes by default, or Dask distributed (`engine: dask`, with a
scheduler address or a local cluster on 127.0.0.1). Rows are appended to the table as the
runs finish, one whole line each, keyed by a hash of the run's overlay, so re-running a
sweep skips what is done and the table ends with exactly one row per point.

A sweep file:

    base: paper_simulation             # a bundled scenario or a path
    overrides: {network.model: lossy}  # applied to every run (optional)
    grid:                              # every combination (or `random`, below)
      network.delay: [0.0, 0.1, 0.3]
      network.loss: [0.0, 0.25, 0.5]
    random: {samples: 20, seed: 0, keys: {coordination.k: [0.2, 2.0]}}   # uniform ranges
    workers: 2
    engine: local                      # local | dask
    scheduler: null                    # a Dask scheduler address; null: a local cluster
"""
from __future__ import annotations

import csv
import hashlib
import io
import itertools
import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np
from pydrake.common.yaml import yaml_load

from .analysis.metrics import summary
from .scenario import Scenario, ScenarioError, load_scenario, resolve_file
from .simulation import simulate

SWEEP_KEYS = {"base", "overrides", "grid", "random", "workers", "engine", "scheduler"}
METRICS = ("status", "broadcasts_total", "broadcasts", "max_disagreement", "final_gamma_mean",
           "min_inter_event", "packets_lost", "sim_time_s", "wall_time_s")


def run_yaml(scenario_yaml: str) -> dict:
    """Simulates the scenario written in `scenario_yaml` and returns its summary."""
    return summary(simulate(load_scenario(None, data=scenario_yaml)))


def run_many(scenarios: list[Scenario], workers: int | None = None) -> list[dict]:
    """The summaries of `scenarios`, in order, computed by `workers` local processes
    (default: one per core)."""
    texts = [s.to_yaml() for s in scenarios]
    workers = workers or os.cpu_count() or 1
    if workers == 1:
        return [run_yaml(t) for t in texts]
    with ProcessPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(run_yaml, texts))


def metrics_row(scenario_yaml: str) -> dict:
    """One table row's metrics for a scenario (a pure function of its text)."""
    scenario = load_scenario(None, data=scenario_yaml)
    run = simulate(scenario)
    s = summary(run)
    counts = s["broadcasts"]
    lost = None
    if scenario.network.model == "lossy":
        from .analysis.network import packet_summary
        lost = packet_summary(run)["lost"]
    gaps = [g for g in s["min_inter_event"] if g is not None]
    return {"status": s["status"],
            "broadcasts_total": None if None in counts else sum(counts),
            "broadcasts": " ".join(map(str, counts)),
            "max_disagreement": s["max_disagreement"],
            "final_gamma_mean": float(np.mean(s["final_gamma"])),
            "min_inter_event": min(gaps) if gaps else None,
            "packets_lost": lost, "sim_time_s": s["sim_time_s"], "wall_time_s": s["wall_time_s"]}


def _text(value) -> str:
    return json.dumps(value) if isinstance(value, str) else repr(value)


def sweep_path(name_or_path: str | Path) -> Path:
    """A bundled study (delay_loss, scaling) or a sweep file."""
    path = resolve_file(name_or_path, "studies")
    if path is None:
        raise ScenarioError(f"no sweep file {str(name_or_path)!r} and no bundled study of "
                            "that name (delay_loss, scaling)")
    return path


def load_sweep(path: str | Path) -> dict:
    """Reads and checks a sweep file; raises ScenarioError naming the bad key."""
    path = sweep_path(path)
    try:
        sweep = yaml_load(filename=str(path))
    except Exception as error:          # the YAML parser's own errors
        raise ScenarioError(f"{path}: {error}") from None
    if not isinstance(sweep, dict):
        raise ScenarioError(f"{path}: a sweep file is a mapping of {sorted(SWEEP_KEYS)}")
    unknown = set(sweep) - SWEEP_KEYS
    if unknown:
        raise ScenarioError(f"{path}: unknown keys {sorted(unknown)}; allowed: {sorted(SWEEP_KEYS)}")
    if "base" not in sweep:
        raise ScenarioError(f"{path}: `base` (a scenario name or path) is required")
    if ("grid" in sweep) == ("random" in sweep):
        raise ScenarioError(f"{path}: give exactly one of `grid` and `random`")
    if sweep.get("engine", "local") not in ("local", "dask"):
        raise ScenarioError(f"{path}: engine = {sweep['engine']!r}: allowed: local, dask")
    workers = sweep.get("workers", os.cpu_count() or 1)
    if not isinstance(workers, int) or workers < 1:
        raise ScenarioError(f"{path}: workers = {workers!r}: a whole number >= 1")
    return sweep


def points(sweep: dict) -> list[dict[str, object]]:
    """The overlays of a sweep: every grid combination, or the random sample."""
    if "grid" in sweep:
        grid = sweep["grid"]
        if not isinstance(grid, dict) or not grid or not all(
                isinstance(v, list) and v for v in grid.values()):
            raise ScenarioError("grid: a mapping of scenario keys to non-empty lists of values")
        keys = list(grid)
        return [dict(zip(keys, combo)) for combo in itertools.product(*grid.values())]
    r = sweep["random"]
    if not isinstance(r, dict) or not isinstance(r.get("keys"), dict):
        raise ScenarioError("random: {samples: N, seed: S, keys: {key: [low, high]}}")
    rng = np.random.default_rng(r.get("seed", 0))
    out = []
    for _ in range(int(r.get("samples", 10))):
        point = {}
        for key, (low, high) in r["keys"].items():
            point[key] = float(rng.uniform(low, high))
        out.append(point)
    return out


def run_id(overlay: dict) -> str:
    return hashlib.sha1(json.dumps(overlay, sort_keys=True).encode()).hexdigest()[:12]


def _scenario_text(sweep: dict, overlay: dict) -> str:
    overrides = {k: _text(v) for k, v in (sweep.get("overrides") or {}).items()}
    overrides.update({k: _text(v) for k, v in overlay.items()})
    return load_scenario(sweep["base"], overrides=overrides).to_yaml()


def _done(table: Path) -> set[str]:
    """Run ids already in the table; a trailing half line (a killed sweep) is dropped."""
    if not table.exists():
        return set()
    text = table.read_text()
    if text and not text.endswith("\n"):
        text = text[:text.rfind("\n") + 1]
        table.write_text(text)
    return {row["run_id"] for row in csv.DictReader(io.StringIO(text))}


def run_sweep(path: str | Path, out: str | Path, *, workers: int | None = None,
              engine: str | None = None, scheduler: str | None = None,
              stream=sys.stderr) -> Path:
    """Runs (or resumes) a sweep and returns its table, out/sweep.csv."""
    sweep = load_sweep(path)
    overlays = points(sweep)
    keys = list(dict.fromkeys(k for o in overlays for k in o))
    texts = {run_id(o): (o, _scenario_text(sweep, o)) for o in overlays}   # validates all
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    table = out / "sweep.csv"
    columns = ["run_id"] + keys + list(METRICS)
    done = _done(table)
    todo = [rid for rid in texts if rid not in done]
    if not table.exists():
        table.write_text(",".join(columns) + "\n")
    workers = workers or sweep.get("workers") or os.cpu_count() or 1
    engine = engine or sweep.get("engine", "local")
    stream.write(f"sweep: {len(texts)} points, {len(done & set(texts))} done, {len(todo)} to run "
                 f"on {workers} {engine} workers\n")
    start = time.perf_counter()

    def record(rid, metrics, k):
        overlay = texts[rid][0]
        row = [rid] + [overlay.get(key, "") for key in keys] + [metrics[m] for m in METRICS]
        line = io.StringIO()
        csv.writer(line).writerow(["" if v is None else v for v in row])
        with open(table, "a") as f:                       # one whole line per write
            f.write(line.getvalue())
            f.flush()
            os.fsync(f.fileno())
        stream.write(f"  [{k}/{len(todo)}] {rid} {metrics['status']} "
                     f"({time.perf_counter() - start:.1f} s)\n")
        stream.flush()

    if engine == "dask":
        _run_dask(todo, texts, record, workers, scheduler or sweep.get("scheduler"))
    elif workers == 1:
        for k, rid in enumerate(todo, start=1):
            record(rid, metrics_row(texts[rid][1]), k)
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            futures = {pool.submit(metrics_row, texts[rid][1]): rid for rid in todo}
            for k, future in enumerate(as_completed(futures), start=1):
                record(futures[future], future.result(), k)
    return table


def _run_dask(todo, texts, record, workers, scheduler):
    try:
        from dask.distributed import Client, LocalCluster, as_completed as dask_completed
    except ImportError:
        raise ScenarioError("engine: dask needs the optional extra: pip install "
                            "'stcpf-drake[dask]'") from None
    cluster = None if scheduler else LocalCluster(
        n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
        dashboard_address=None)
    with Client(scheduler or cluster) as client:
        futures = {client.submit(metrics_row, texts[rid][1], key=f"run-{rid}"): rid
                   for rid in todo}
        for k, future in enumerate(dask_completed(futures), start=1):
            record(futures[future], future.result(), k)
    if cluster is not None:
        cluster.close()
