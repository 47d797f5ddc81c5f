"""Running a scenario end to end and saving what it produced.

`run_scenario` runs the scenario (and, for Fig. 4, solves the continuous protocol on
the same team) and `write_results` saves, each file atomically (written
beside its place, then renamed):

- events.csv       one row per broadcast: uav, time, gamma
- summary.json     the figures of merit and the scenario as loaded
- timeseries.npz   t, gamma, gamma_hat, mu, error, threshold, started (N x T)
- scenario.yaml    the scenario as loaded, ready to run again
- fig4_gamma.png, fig5_broadcasts.png

and for a transport scenario also

- physics.npz      positions, velocities, desired positions, velocity commands, rotor
                   thrusts, cable tensions and stretch, payload pose (see collect_physics)
- cable_events.csv one row per slack/taut switch: time, cable, taut
- table1.md        Table I: broadcasts per UAV against 10 Hz continuous broadcasting
- fig7_path_derivative.png ... fig13_formation_error.png, fig14_cables.png
- replay.html      the Meshcat replay (with transport.meshcat: true)

and on a lossy network, packets.csv: every packet on every link, sent, lost or delivered,
its delay, and whether the receiver discarded it as older than the one it held.

A results folder holds one run: `prepare_folder` clears the files of the run before it
(those its summary.json lists, by their names only), and refuses files of the project's
names that no summary lists unless forced. `load_run` and `load_outcome` read a folder back.
"""
from __future__ import annotations

import copy
import csv
import dataclasses
import io
import json
import os
import traceback
from pathlib import Path
from typing import Callable

import numpy as np
from pydrake.common.yaml import yaml_load

from .analysis.metrics import max_disagreement, summary
from .analysis.transport import transport_summary
from .coordination.config import (Continuous, ControlTick, Ideal, Lossy, SelfTriggered,
                                  Witness)
from .coordination.flows import continuous_protocol
from .provenance import provenance
from .scenario import Scenario, ScenarioError, load_scenario
from .simulation import Run, simulate

COORDINATION_FIGURES = ("fig4_gamma.png", "fig5_broadcasts.png")
TRANSPORT_FIGURES = ("fig7_path_derivative.png", "fig8_path_3d.png", "fig9_10_consensus.png",
                     "fig11_mu.png", "fig12_broadcasts.png", "fig13_formation_error.png",
                     "fig14_cables.png")
# Every name the project writes into a results folder; nothing else is ever removed.
OUTPUT_FILES = ("events.csv", "summary.json", "timeseries.npz", "scenario.yaml", "physics.npz",
                "cable_events.csv", "table1.md", "packets.csv", "replay.html") \
    + COORDINATION_FIGURES + TRANSPORT_FIGURES


@dataclasses.dataclass
class Outcome:
    """A run with what its results folder holds beside it."""

    run: Run
    reference: Run | None       # the continuous protocol on the same team, for Fig. 4
    summary: dict               # summary.json
    replay_html: str | None = None


class FolderError(ValueError):
    """A results folder that cannot be written or read; the message says why and what to do."""


def coordination_alone(scenario: Scenario) -> Scenario:
    """A copy of the scenario without its physics (which feeds nothing back into gamma):
    no transport, and so none of the cable faults."""
    alone = copy.deepcopy(scenario)
    alone.transport = None
    alone.faults.cable_breaks = []
    return alone


def continuous_reference(scenario: Scenario) -> Scenario:
    """The same team under the continuous protocol (3), k_c = k, on the ideal network
    (continuous communication has no packets to delay or lose), with no physics."""
    reference = coordination_alone(scenario)
    reference.coordination = Continuous(k=scenario.coordination.k)
    reference.network = Ideal()
    return reference


def continuous_run(scenario: Scenario, times) -> Run:
    """The continuous protocol on the scenario's team (`continuous_reference`) at the log
    times of its run, and on to its duration if the run ended before: eq. (3) solved in
    closed form (`flows.continuous_protocol`), not simulated, since it has no events."""
    reference = continuous_reference(scenario)
    t = np.asarray(times, dtype=float)
    end = t[-1] if len(t) else 0.0
    if end < scenario.duration:
        t = np.concatenate([t, np.linspace(end, scenario.duration, 101)[1 if len(t) else 0:]])
    graph = scenario.graph()
    gamma = continuous_protocol(np.array(graph.edges, dtype=np.int64).reshape(-1, 2) - 1,
                                scenario.team.start_times, reference.coordination.k, t)
    return Run(scenario=reference, status="completed", message="", t_end=float(t[-1]),
               wall_time=0.0, broadcasts=[None] * scenario.n, final_gamma=gamma[:, -1],
               series={"t": t, "gamma": gamma}, dwell_imposed=[None] * scenario.n,
               statistics={})


def other_check(scenario: Scenario) -> Scenario:
    """The coordination alone, its trigger checked the other way (witness <-> control
    tick; a law checked by its witness only, the dynamic one, has no other way): the
    physics feeds nothing back into gamma, so this gives the other counts. Only
    its broadcasts are read: in the team layout (the same events as per_uav's, in fewer
    systems), its log keeping the start and the end alone."""
    other = coordination_alone(scenario)
    other.coordination.check = ControlTick() if isinstance(other.coordination.check, Witness) \
        else Witness()
    other.output.log_period = other.duration
    other.team.layout = "team"
    return other


def _ours(name: str) -> bool:
    """A file name the project writes, or the temporary name of one being written."""
    return name in OUTPUT_FILES or (name.startswith(".") and name.endswith(".partial")
                                    and name[1:-len(".partial")] in OUTPUT_FILES)


def _previous_files(out: Path) -> list[str] | None:
    """The files that the run in `out` wrote, from its summary.json; None if there is no
    summary of a run there."""
    try:
        previous = json.loads((out / "summary.json").read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(previous, dict) or "status" not in previous or "scenario" not in previous:
        return None
    listed = previous.get("files", OUTPUT_FILES)   # older summaries have no list
    return [name for name in listed if name in OUTPUT_FILES] + ["summary.json"]


def prepare_folder(out_dir: str | Path, *, force: bool = False) -> list[str]:
    """Makes `out_dir` ready for a new run and returns the names of the files removed: those
    the previous run there wrote (its summary.json lists them), and the temporary files of
    an interrupted write. Files of the project's names that no summary lists (a run killed
    before its summary) are removed only with `force`, else FolderError. Files of any
    other name are never touched."""
    out = Path(out_dir)
    if not out.is_dir():
        if out.exists():
            raise FolderError(f"{out} is a file, not a folder; give another --out")
        try:
            out.mkdir(parents=True)
        except OSError as error:
            raise FolderError(f"{out} cannot be made a folder ({error.strerror}); give "
                              "another --out") from None
        return []
    present = {p.name for p in out.iterdir() if p.is_file() and _ours(p.name)}
    listed = set(_previous_files(out) or ())
    stray = sorted(n for n in present - listed if not n.endswith(".partial"))
    if stray and not force:
        raise FolderError(
            f"{out} holds {', '.join(stray)}, of the names this package writes, but no "
            "summary.json of a run lists them; move them away, choose another --out, or "
            "give --force to replace them")
    removed = sorted(present)
    for name in removed:
        (out / name).unlink()
    return removed


def run_scenario(scenario: Scenario, out_dir: str | Path | None = None, *,
                 progress: Callable[[float, float], None] | None = None,
                 force: bool = False, command: str | None = None) -> Outcome:
    """Runs a scenario and, if out_dir is given, writes its results there (replacing the
    run written there before: see `prepare_folder`, and `force`). `command` is recorded
    in the summary's provenance."""
    if out_dir is not None:
        prepare_folder(out_dir, force=force)
    meshcat = None
    if scenario.transport is not None and scenario.transport.meshcat:
        from .visualization import make_meshcat
        meshcat = make_meshcat()
    run = simulate(scenario, progress=progress, meshcat=meshcat)
    whole = run.status != "interrupted"
    reference = None
    if whole and scenario.output.compare_continuous and \
            not isinstance(scenario.coordination, Continuous):
        reference = continuous_run(scenario, run.series["t"])
    result = summary(run)
    if reference is not None:
        result["continuous_reference"] = {
            "final_gamma": [float(g) for g in reference.final_gamma],
            "max_disagreement": max_disagreement(reference),
        }
    if scenario.transport is not None:
        result["transport"] = transport_summary(run)
        if "online_path" in result["transport"]:      # beside the broadcasts, per UAV
            result["segments_sent"] = result["transport"]["online_path"]["copies_sent"]
        if whole and isinstance(scenario.coordination, SelfTriggered) \
                and not scenario.coordination.trigger.witness_only:
            other = simulate(other_check(scenario))
            result["broadcasts_by_check"] = {
                scenario.coordination.check.name: result["broadcasts"],
                other.scenario.coordination.check.name: [len(b) for b in other.broadcasts]}
    if isinstance(scenario.network, Lossy):
        from .analysis.network import packet_summary
        result["packets"] = packet_summary(run)
    result["scenario"] = yaml_load(data=scenario.to_yaml())
    result["provenance"] = provenance(command)
    outcome = Outcome(run, reference, result, meshcat.StaticHtml() if meshcat else None)
    if out_dir is not None:
        write_results(out_dir, outcome)
    return outcome


def _atomic_write(path: Path, data: bytes):
    temporary = path.with_name(f".{path.name}.partial")
    with open(temporary, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(temporary, path)


def events_csv(run: Run) -> str:
    lines = ["uav,time,gamma"]
    for i, events in enumerate(run.broadcasts, start=1):
        if events is not None:
            lines += [f"{i},{float(t)!r},{float(g)!r}" for t, g in events]
    return "\n".join(lines) + "\n"


def cable_events_csv(run: Run) -> str:
    lines = ["time,cable,taut"]
    lines += [f"{float(t)!r},{int(c)},{int(k)}" for t, c, k in run.physics["cable_events"]]
    return "\n".join(lines) + "\n"


def table_one_markdown(summary: dict) -> str:
    """Table I of a transport run; with the paper's rows beside the UAVs they describe
    where the paper applies (see analysis.transport.paper_table_one)."""
    rows = summary["transport"]["table_I"]
    paper = rows[0]["paper_row"] is not None
    lines = ["| UAV | mission duration (s) | 10 Hz continuous | self-triggered | reduction |"
             + (" paper: row | paper: duration (s) | paper: broadcasts |" if paper else ""),
             "|---" * (8 if paper else 5) + "|"]
    for row in rows:
        reduction = "" if row["reduction"] is None else f"{100 * row['reduction']:.1f} %"
        counted = "" if row["self_triggered"] is None else row["self_triggered"]
        line = (f"| {row['uav']} | {row['duration_s']:.1f} | {row['continuous_10Hz']} | "
                f"{counted} | {reduction} |")
        if paper:
            line += (f" {row['paper_row']} | {row['paper_duration_s']} | "
                     f"{row['paper_broadcasts']} |")
        lines.append(line)
    if paper:
        lines.append("\nTable I's durations are 160 s minus the starts of UAVs 3, 2, 1: its rows "
                     "run opposite to the starts, so UAV i is the paper's row 4 - i.")
    return "\n".join(lines) + "\n"


def figures(outcome: Outcome) -> list[tuple[str, Callable]]:
    """(file name, function drawing the figure) for the figures of a run: Figs. 4-5, or
    Figs. 7-13 and the cables' Fig. 14 for a transport run."""
    from .analysis import plots, transport_plots as tp
    run = outcome.run
    if run.physics is None:
        makers = [lambda: plots.figure_gamma(run, outcome.reference),
                  lambda: plots.figure_broadcasts(run)]
        return list(zip(COORDINATION_FIGURES, makers))
    makers = [lambda: tp.figure_path_derivative(run), lambda: tp.figure_path_3d(run),
              lambda: tp.figure_consensus(run), lambda: tp.figure_mu(run),
              lambda: plots.figure_broadcasts(run), lambda: tp.figure_errors(run),
              lambda: tp.figure_cables(run)]
    return list(zip(TRANSPORT_FIGURES, makers))


def _draw(out_dir: str | Path, makers: list[tuple[str, Callable]]):
    """Draws each figure of `makers` into `out_dir`, written atomically."""
    import matplotlib.pyplot as plt
    for name, make in makers:
        fig = make()
        buffer = io.BytesIO()
        fig.savefig(buffer, format="png", dpi=120)
        plt.close(fig)
        _atomic_write(Path(out_dir) / name, buffer.getvalue())


def write_figures(out_dir: str | Path, outcome: Outcome) -> list[str]:
    """Draws the run's figures into `out_dir`; returns their names. matplotlib draws on one
    processor: where there are more, a forked process draws every other figure beside this
    one (it shares the run, nothing is copied); should it fail, this process draws those
    too, so that an error is raised here, as it would be without it."""
    import matplotlib.pyplot  # noqa: F401  (imported once, before the fork)
    makers = figures(outcome)
    theirs = makers[1::2] if hasattr(os, "fork") and (os.cpu_count() or 1) > 1 else []
    pid = os.fork() if theirs else -1
    if pid == 0:                                       # the forked process
        code = 1
        try:
            _draw(out_dir, theirs)
            code = 0
        finally:
            os._exit(code)
    try:
        _draw(out_dir, makers[0::2] if theirs else makers)
    finally:
        failed = pid > 0 and os.waitstatus_to_exitcode(os.waitpid(pid, 0)[1]) != 0
    if failed:
        _draw(out_dir, theirs)
    return [name for name, _ in makers]


def _write_summary(out: Path, summary: dict):
    """summary.json, written last: a summary.json present means the rest is complete. It
    lists the project's files in the folder, which are the run's (see prepare_folder)."""
    summary["files"] = sorted(p.name for p in out.iterdir() if p.name in OUTPUT_FILES
                              and p.name != "summary.json")
    _atomic_write(out / "summary.json", (json.dumps(summary, indent=2) + "\n").encode())


def write_results(out_dir: str | Path, outcome: Outcome) -> Path:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    run = outcome.run
    _atomic_write(out / "events.csv", events_csv(run).encode())
    arrays = dict(run.series)
    if outcome.reference is not None:
        arrays["continuous_t"] = outcome.reference.series["t"]
        arrays["continuous_gamma"] = outcome.reference.series["gamma"]
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    _atomic_write(out / "timeseries.npz", buffer.getvalue())
    _atomic_write(out / "scenario.yaml", run.scenario.to_yaml().encode())
    if run.physics is not None:
        buffer = io.BytesIO()
        np.savez_compressed(buffer, **run.physics)
        _atomic_write(out / "physics.npz", buffer.getvalue())
        _atomic_write(out / "cable_events.csv", cable_events_csv(run).encode())
        _atomic_write(out / "table1.md", table_one_markdown(outcome.summary).encode())
    if isinstance(run.scenario.network, Lossy):
        from .analysis.network import COLUMNS, packet_log
        rows = [",".join(COLUMNS)] + [",".join(repr(float(v)) for v in r) for r in packet_log(run)]
        _atomic_write(out / "packets.csv", ("\n".join(rows) + "\n").encode())
    if outcome.replay_html is not None:
        _atomic_write(out / "replay.html", outcome.replay_html.encode())
    if run.scenario.output.figures:
        write_figures(out, outcome)
    _write_summary(out, outcome.summary)
    return out


def write_failure(out_dir: str | Path, scenario: Scenario, error: BaseException,
                  command: str | None = None) -> Path:
    """The summary.json of a run that raised: status `failed`, the error as its reason and
    its traceback, beside whatever the run had written."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    _atomic_write(out / "scenario.yaml", scenario.to_yaml().encode())
    _write_summary(out, {
        "status": "failed", "reason": f"{type(error).__name__}: {error}",
        "traceback": "".join(traceback.format_exception(error)),
        "scenario": yaml_load(data=scenario.to_yaml()), "provenance": provenance(command)})
    return out


def _read(out: Path, name: str):
    path = out / name
    if not path.is_file():
        raise FolderError(f"{out} holds no complete run: {name} is missing"
                          + ("" if (out / "summary.json").exists() else
                             " (a results folder of `stcpf-drake run` has a summary.json)"))
    if name.endswith(".json"):
        return json.loads(path.read_text())
    if name.endswith(".npz"):
        with np.load(path) as data:
            return {key: data[key] for key in data.files}
    return path.read_text()


def load_outcome(folder: str | Path) -> Outcome:
    """A results folder read back: the Run rebuilt from its files (bit for bit the values
    saved), the continuous reference of Fig. 4 if it was run, and summary.json."""
    out = Path(folder)
    if not out.is_dir():
        raise FolderError(f"{out}: " + ("not a folder" if out.exists() else "no such folder")
                          + "; give a results folder written by `stcpf-drake run`")
    summary_ = _read(out, "summary.json")
    if summary_.get("status") == "failed" and "traceback" in summary_:
        raise FolderError(f"{out} holds a run that failed before it produced results: "
                          f"{summary_['reason']}")
    try:
        scenario = load_scenario(out / "scenario.yaml")
    except ScenarioError as error:
        raise FolderError(f"{out}/scenario.yaml: {error}") from None
    series = _read(out, "timeseries.npz")
    continuous = {"t": series.pop("continuous_t", None), "gamma": series.pop("continuous_gamma",
                                                                            None)}
    broadcasts = [None if count is None else np.zeros((0, 2)) for count in summary_["broadcasts"]]
    events = {}
    for row in csv.DictReader(io.StringIO(_read(out, "events.csv"))):
        events.setdefault(int(row["uav"]) - 1, []).append((float(row["time"]), float(row["gamma"])))
    for i, rows in events.items():
        broadcasts[i] = np.array(rows)
    run = Run(scenario=scenario, status=summary_["status"], message=summary_["reason"] or "",
              t_end=summary_["sim_time_s"], wall_time=summary_["wall_time_s"],
              broadcasts=broadcasts, final_gamma=np.array(summary_["final_gamma"]),
              series=series, dwell_imposed=summary_["dwell_imposed_at"],
              statistics=summary_["simulator"],
              physics=_read(out, "physics.npz") if scenario.transport is not None else None)
    reference = None
    if continuous["t"] is not None:
        ref = continuous_reference(scenario)
        reference = Run(scenario=ref, status="completed", message="", t_end=float(
            continuous["t"][-1]), wall_time=0.0, broadcasts=[None] * run.n,
            final_gamma=continuous["gamma"][:, -1], series=continuous,
            dwell_imposed=[None] * run.n, statistics={})
    return Outcome(run, reference, summary_)


def replot(folder: str | Path) -> list[str]:
    """Redraws the figures of a results folder from its files; returns their names."""
    outcome = load_outcome(folder)
    names = write_figures(folder, outcome)
    _write_summary(Path(folder), outcome.summary)     # its list of files
    return names


def load_run(folder: str | Path) -> Run:
    """The Run a results folder holds (see `load_outcome`)."""
    return load_outcome(folder).run
