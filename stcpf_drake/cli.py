"""The command line: `stcpf-drake run | sweep | tune | studies | scenarios | plot | compare
| diagrams | onboard | launch`.

Exit codes: 0 done; 2 bad input (a scenario, a sweep file, a folder: nothing ran);
3 a run stopped or failed, some points of a sweep failed, or no trial of a tune met its
constraints; 130 interrupted (Ctrl-C or SIGTERM: what was finished is saved).
"""
from __future__ import annotations

import argparse
import math
import json
import os
import shlex
import signal
import sys
import threading
import time
from pathlib import Path

from .provenance import DRAKE_VERSION, __version__
from .scenario import ScenarioError, bundled_scenarios, load_scenario, scenario_path

EXIT_BAD_INPUT, EXIT_STOPPED, EXIT_INTERRUPTED = 2, 3, 130
STUDY_FILES = "docs/studies.md in the package's source"   # the sweep and tune files' keys


def _interrupt(signum, frame):
    raise KeyboardInterrupt


class Progress:
    """Shows t / duration and the wall time elapsed since it was made (the run's build
    included, unlike the Simulator's wall time of the summary) on stderr: redrawn in
    place on a terminal, a line every few seconds otherwise; silent for runs shorter than
    a second."""

    def __init__(self, stream=None, every: float = 1.0):
        # stderr when made, not when this module was imported (a caller may redirect it)
        self._stream, self._every = sys.stderr if stream is None else stream, every
        self._start = self._last = time.perf_counter()
        self._tty = self._stream.isatty()
        self._shown = False

    def __call__(self, t: float, duration: float):
        now = time.perf_counter()
        if now - self._last < (0.1 if self._tty else 5.0) or now - self._start < self._every:
            return
        self._last, self._shown = now, True
        line = f"  t = {t:8.2f} / {duration:g} s  ({100 * t / duration:5.1f} %)  " \
               f"elapsed {now - self._start:6.1f} s"
        self._stream.write(("\r" + line) if self._tty else line + "\n")
        self._stream.flush()

    def close(self):
        if self._shown and self._tty:
            self._stream.write("\n")


def _overrides(pairs: list[str]) -> dict[str, str]:
    out = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key:
            raise ScenarioError(f"--set {pair!r}: write KEY=VALUE, e.g. coordination.k=0.8")
        out[key] = value
    return out


LISTED_UAVS = 12      # the summary printed lists each UAV's figures up to this team size


def _bounce_line(bounce: dict | None) -> str | None:
    """The line that says how much more than the rope the plant's steps damp the payload's
    bounce on its bead chains (`physics.config.cable_bounce`), and what damps it less; None
    where they damp it within `faithful_within` of the rope, as a massless cable's always
    do."""
    if not bounce or bounce["step_damping_ratio"] <= (1.0 + bounce["faithful_within"]) \
            * bounce["rope_damping_ratio"]:
        return None
    if bounce["rope_damping_ratio"] > 1e-9:          # an undamped rope's: round-off
        advice = "transport.cable.model.substeps: null sub-steps the plant as the rope's " \
            "damping needs"
    else:
        advice = "more sub-steps (transport.cable.model.substeps) damp it less"
    step = f"{1e3 * bounce['time_step_s']:.3g} ms" + (
        f", {bounce['substeps']} in each transport.plant.time_step"
        if bounce["substeps"] > 1 else "")
    return (f"cable bounce: the plant's step ({step}) damps the payload's bounce on its "
            f"cables ({bounce['natural_frequency_rad_s']:.0f} rad/s) at "
            f"{bounce['step_damping_ratio']:.2f} of critical, the rope's "
            f"{bounce['rope_damping_ratio']:.3f}; {advice}")


def _table_one_entry(row: dict) -> str:
    """A UAV's entry of Table I on one line: its broadcasts against 10 Hz continuous
    broadcasting, and the paper's row beside it."""
    if row["continuous_10Hz"] == 0:
        return f"UAV {row['uav']} not started"
    paper = f"paper's row {row['paper_row']}: {row['paper_broadcasts']}" \
        if row["paper_row"] else None
    fewer = None if row["reduction"] is None else f"{100 * row['reduction']:.1f} % fewer"
    notes = "; ".join(x for x in (fewer, paper) if x)
    return f"UAV {row['uav']} {row['self_triggered']} of {row['continuous_10Hz']}" + (
        f" ({notes})" if notes else "")


def _print_summary(s: dict):
    print(f"{s['status']}: {s['sim_time_s']:g} s simulated, Simulator wall time "
          f"{s['wall_time_s']:.3f} s (its advance alone)")
    counts, gamma = s["broadcasts"], s["final_gamma"]
    if len(gamma) <= LISTED_UAVS:
        if counts[0] is not None:
            print("broadcasts per UAV: " + " / ".join(str(b) for b in counts))
        print("final gamma: " + ", ".join(f"{g:.4f}" for g in gamma))
    else:       # a large team: the range, its UAVs one by one in the results files
        if counts[0] is not None:
            print(f"broadcasts: {sum(counts)} in all, {min(counts)} to {max(counts)} per UAV "
                  "(events.csv has each)")
        print(f"final gamma: {min(gamma):.4f} to {max(gamma):.4f}, mean "
              f"{sum(gamma) / len(gamma):.4f} (summary.json has each)")
    if s["max_disagreement"] is not None:
        print(f"max disagreement over the last 10 %: {s['max_disagreement']:.3g}")
    if "transport" in s:
        tr = s["transport"]
        lift, at = tr["lift_off_time_s"], tr["cable_tension_max_at_s"]
        print(f"payload lift-off: {'never' if lift is None else f't = {lift:.1f} s'}; "
              f"cable tension {tr['cable_tension_min_N']:.2f} to "
              f"{tr['cable_tension_max_N']:.1f} N"
              + ("" if at is None else f" (at t = {at:.2f} s)")
              + f"; {tr['cable_events']} slack/taut switches")
        line = _bounce_line(tr.get("cable_bounce"))
        if line:
            print(line)
        if tr.get("cable_breaks"):
            print("cable breaks: " + ", ".join(f"cable {b['cable']} at t = {b['time_s']:.3f} s"
                                               for b in tr["cable_breaks"]))
        for key, label in (("path_following_error_m", "path-following"),
                           ("formation_error_m", "formation-keeping")):
            if key in tr:
                print(f"{label} error after lift-off, max / RMS per UAV (m): " + ", ".join(
                    f"{m:.2f} / {r:.2f}" for m, r in zip(tr[key]["max"], tr[key]["rms"])))
        print("Table I: " + "; ".join(_table_one_entry(row) for row in tr["table_I"]))
        if "online_path" in tr:
            online = tr["online_path"]
            lost = " / ".join("never whole" if x is None else f"{x:.1f}"
                              for x in online["time_lost_s"])
            print(f"path in flight: {online['segments']} segments; copies sent per UAV "
                  + " / ".join(map(str, online["copies_sent"]))
                  + f" ({online['copies_lost']} lost); stood still "
                  + " / ".join(f"{x:.1f}" for x in online["held_still_s"])
                  + f" s; time lost {lost} s")
        if "broadcasts_by_check" in s:
            print("broadcasts by trigger check: " + "; ".join(
                f"{k}: {' / '.join(map(str, v))}" for k, v in s["broadcasts_by_check"].items()))


def _run(args) -> int:
    from .results import prepare_folder, run_scenario, write_failure
    scenario = load_scenario(args.scenario, overrides=_overrides(args.set))
    zeno = scenario.coordination.zeno(scenario.graph().rho2)
    if zeno["holds"] is False:
        print(f"warning: this trigger is not known to be Zeno-free: {zeno['condition']}",
              file=sys.stderr)
    if args.no_figures:
        scenario.output.figures = False
    out = Path(args.out) if args.out else Path("results") / scenario_path(args.scenario).stem
    removed = prepare_folder(out, force=args.force)
    if removed:
        print(f"replacing the run in {out}/: removed its {len(removed)} files "
              f"({', '.join(removed)})", file=sys.stderr)
    progress = Progress()
    signal.signal(signal.SIGTERM, _interrupt)      # a kill stops the run like Ctrl-C
    try:
        outcome = run_scenario(scenario, out, progress=progress, command=args.command_line)
    except (KeyboardInterrupt, ScenarioError):
        raise
    except Exception as error:    # a fault of the package: say it, keep what was written
        write_failure(out, scenario, error, args.command_line)
        print(f"failed: {type(error).__name__}: {error}\n(the traceback is in "
              f"{out}/summary.json; results in {out}/)", file=sys.stderr)
        return EXIT_STOPPED
    finally:
        progress.close()
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
    s = outcome.summary
    _print_summary(s)
    print(f"results in {out}/" + (f" (the replay: {out}/replay.html)"
                                  if (out / "replay.html").exists() else ""))
    if s["status"] != "completed":
        print(f"{s['status']}: {s['reason']}", file=sys.stderr)
        return EXIT_INTERRUPTED if s["status"] == "interrupted" else EXIT_STOPPED
    return 0


def _link(args):
    from .onboard.process import Link
    from .onboard.wire import read_key
    if not (math.isfinite(args.rate) and args.rate > 0):
        raise ScenarioError(f"--rate {args.rate}: expected a number > 0 (mission seconds "
                            "per wall second)")
    if not (math.isfinite(args.clock_tolerance) and args.clock_tolerance >= 0):
        raise ScenarioError(f"--clock-tolerance {args.clock_tolerance}: expected a number "
                            ">= 0 (wall seconds)")
    if not 0 < len(args.channel.encode()) <= 63:
        raise ScenarioError(f"--channel {args.channel!r}: expected a name of 1 to 63 bytes")
    return Link(url=args.lcm_url, channel=args.channel,
                key=read_key(args.key_file) if args.key_file else None,
                tolerance=args.clock_tolerance)


def _onboard_folder(args, scenario_name: str) -> Path:
    return Path(args.out) if args.out else \
        Path("results") / f"{scenario_path(scenario_name).stem}_onboard"


def _epoch(t0: str | None) -> float:
    """--t0: now if not given; with `-`, read from standard input once this process is
    ready (it prints `ready`), as `launch` gives it."""
    if t0 is None:
        return time.time()
    if t0 == "-":
        print("ready", flush=True)
        t0 = sys.stdin.readline().strip()
    try:
        epoch = float(t0)
    except ValueError:
        epoch = math.nan
    if not math.isfinite(epoch):
        raise ScenarioError(f"--t0 {t0!r}: expected a time in seconds since the Unix epoch "
                            "(e.g. `date +%s.%N`), or - to read it from standard input")
    return epoch


def _onboard(args) -> int:
    from .onboard.process import run_onboard
    from .onboard.wire import DROP_REASONS
    scenario = load_scenario(args.scenario, overrides=_overrides(args.set))
    out = Path(args.out) if args.out else _onboard_folder(args, args.scenario) / f"uav{args.uav}"
    link = _link(args)
    progress = None if args.quiet else Progress()
    signal.signal(signal.SIGTERM, _interrupt)      # a kill stops the run like Ctrl-C
    try:
        done = run_onboard(scenario, args.uav, out, epoch=lambda: _epoch(args.t0), rate=args.rate,
                           link=link, progress=progress, command=args.command_line,
                           force=args.force)
    finally:
        if progress is not None:
            progress.close()
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
    s = done.summary
    if not args.quiet:
        lat = s["latency_s"]
        print(f"UAV {args.uav} {s['status']}: joined at t = {s['joined_at']:.3f} s, "
              f"{s['broadcasts'][0]} broadcasts, gamma = {s['final_gamma'][0]:.4f} at "
              f"t = {s['sim_time_s']:.3f} s; {lat['count']} packets taken"
              + (f", latency median {1e3 * lat['median']:.2f} ms, max {1e3 * lat['max']:.2f} ms"
                 if lat["count"] else ""))
        dropped = {k: v for k, v in s["verdicts"].items() if v and k in DROP_REASONS}
        if dropped:
            print("dropped: " + ", ".join(f"{v} {k}" for k, v in dropped.items()))
        print(f"results in {out}/")
    if s["status"] != "completed":
        print(f"{s['status']}: {s['reason']}", file=sys.stderr)
        return EXIT_INTERRUPTED if s["status"] == "interrupted" else EXIT_STOPPED
    return 0


def _station(args) -> int:
    from .onboard.process import open_lcm
    from .onboard.segments import SEGMENT_SUFFIX, run_station
    from .physics.plant import online_path
    scenario = load_scenario(args.scenario, overrides=_overrides(args.set))
    if scenario.transport is None:
        raise ScenarioError(f"{args.scenario}: a scenario without transport has no path for "
                            "a station to send; give one whose transport.path is !Waypoints "
                            "with online: !Scheduled or !Ahead (e.g. online_path)")
    if not online_path(scenario.transport):
        raise ScenarioError("transport.path.online: the scenario's path is known at take-off "
                            "(no segments for a station to send); give a path of !Waypoints "
                            "with online: !Scheduled or !Ahead")
    link = _link(args)
    lcm = open_lcm(link.url)
    epoch = _epoch(args.t0)
    signal.signal(signal.SIGTERM, _interrupt)      # a kill stops it and saves what it did
    try:
        done = run_station(scenario, epoch=epoch, rate=args.rate, lcm=lcm,
                           channel=link.channel + SEGMENT_SUFFIX, key=link.key)
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "station.json").write_text(json.dumps(done, indent=2) + "\n")
    if not args.quiet:
        for k, segment in enumerate(done["segments"], start=1):
            print(f"segment {k}: sent at t = {segment['time_s']:.3f} s to UAVs "
                  f"{segment['to']} ({segment['copies']} copies), receipts from UAVs "
                  f"{', '.join(segment['receipts_s']) or 'none'}")
    return EXIT_INTERRUPTED if done["status"] == "interrupted" else 0


def _launch(args) -> int:
    from .onboard.launch import launch
    out = _onboard_folder(args, args.scenario)
    link = _link(args)
    if not (math.isfinite(args.lead_in) and args.lead_in >= 0):
        raise ScenarioError(f"--lead-in {args.lead_in}: expected a number >= 0 (wall seconds)")
    signal.signal(signal.SIGTERM, _interrupt)      # a kill stops the team like Ctrl-C
    try:
        outcome = launch(args.scenario, out, overrides=_overrides(args.set), rate=args.rate,
                         link=link, key_file=args.key_file, lead=args.lead_in,
                         command=args.command_line, force=args.force)
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
    s = outcome.summary
    _print_summary(s)
    onboard = s["onboard"]
    lat, skew = onboard["latency_s"], onboard["clock_skew_s"]["max_abs"]
    if lat["count"]:
        print(f"latency over {lat['count']} packets: median {1e3 * lat['median']:.2f} ms, "
              f"max {1e3 * lat['max']:.2f} ms" + ("" if skew is None else
                                                 f"; clock skew at most {1e6 * skew:.0f} µs"))
    dropped = {k: v for k, v in onboard["dropped"].items() if v}
    if dropped:
        print("dropped: " + ", ".join(f"{v} {k}" for k, v in dropped.items()))
    for uav in onboard["uavs"]:
        if uav["status"] != "completed":
            print(f"UAV {uav['uav']} {uav['status']} at t = {uav['at']:.3f} s: {uav['reason']}",
                  file=sys.stderr)
    print(f"results in {out}/ (each UAV's own in {out}/uav<i>/)")
    if s["status"] != "completed":
        return EXIT_INTERRUPTED if s["status"] == "interrupted" else EXIT_STOPPED
    return 0


def _sweep(args) -> int:
    from .sweep import FAILED, METRICS, read_table, run_sweep, sweep_path, table_text
    out = Path(args.out) if args.out else Path("results") / "sweeps" / sweep_path(args.sweep).stem
    signal.signal(signal.SIGTERM, _interrupt)      # a kill stops the sweep like Ctrl-C
    try:
        table = run_sweep(args.sweep, out, workers=args.workers, engine=args.engine,
                          scheduler=args.scheduler, retry_failed=args.retry_failed)
    except KeyboardInterrupt:
        done = len(read_table(out / "sweep.csv"))
        print(f"interrupted: the workers are stopped; {done} finished rows are in "
              f"{out / 'sweep.csv'}; run the same command again to go on", file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
    print(table_text(args.sweep, table), end="")
    print(f"table: {table}")
    failed = [r for r in read_table(table) if r["status"] == FAILED]
    if failed:
        print(f"{len(failed)} point{'s' if len(failed) > 1 else ''} failed (status `failed`, "
              "the reason in the table's `reason` column); a rerun skips them, "
              "`--retry-failed` runs them again:", file=sys.stderr)
        for row in failed:
            point = ", ".join(f"{k}={v}" for k, v in row.items()
                              if k != "run_id" and k not in METRICS)
            print(f"  {row['run_id']} ({point}): {row['reason']}", file=sys.stderr)
        return EXIT_STOPPED
    return 0


def _tune(args) -> int:
    from .tune import front_text, load_tune, run_tune
    tune = load_tune(args.scenario, params=args.param, sets=_overrides(args.set),
                     objectives=args.objective, trials=args.trials, sampler=args.sampler,
                     constraints=None if args.constraint is None else
                     [c for c in args.constraint if c != "none"], seed=args.seed,
                     workers=args.workers, engine=args.engine, scheduler=args.scheduler)
    out = Path(args.out) if args.out else Path("results") / "tune" / Path(args.scenario).stem
    signal.signal(signal.SIGTERM, _interrupt)      # a kill stops the study like Ctrl-C
    try:
        result = run_tune(tune, out)
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
    print(front_text(tune, result), end="")
    print(f"trials: {out / 'trials.csv'}; front: {out / 'pareto.csv'}, {out / 'pareto.png'}, "
          f"a scenario.yaml for each point in {out / 'pareto'}/")
    failed = sum(r["state"] == "FAIL" for r in result.trials)
    if failed:
        print(f"{failed} trial{'s' if failed > 1 else ''} failed (their reason in trials.csv)",
              file=sys.stderr)
    if result.interrupted:
        print(f"interrupted: the workers are stopped; the finished trials are in "
              f"{out / 'study.db'}; run the same command again to go on", file=sys.stderr)
        return EXIT_INTERRUPTED
    if not result.pareto:
        print("no trial completed within the constraints: no Pareto front", file=sys.stderr)
        return EXIT_STOPPED
    return 0


def _studies(args) -> int:
    from .sweep import bundled_studies
    for name, description in bundled_studies().items():
        print(f"{name:24s} {description}")
    return 0


def _scenarios(args) -> int:
    if args.reference:
        from .reference import reference
        sys.stdout.write(reference())
        return 0
    for name in bundled_scenarios():
        print(f"{name:24s} {load_scenario(name).description}")
    return 0


def _plot(args) -> int:
    from .results import replot
    for name in replot(args.folder):
        print(f"wrote {Path(args.folder) / name}")
    return 0


def _compare(args) -> int:
    from .analysis.compare import compare_runs, comparison_text
    from .results import load_run
    print(comparison_text(compare_runs(load_run(args.a), load_run(args.b)), args.a, args.b),
          end="")
    return 0


def _diagrams(args) -> int:
    from .diagrams import export_diagrams
    return export_diagrams(Path(args.out), args.scenario, _overrides(args.set))


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: a whole number of processes, at least 1")
    return value


def _add_link_options(command):
    from .onboard.process import DEFAULT_CHANNEL, DEFAULT_URL
    command.add_argument("--rate", type=float, default=1.0,
                         help="mission seconds per wall second (default 1: real time)")
    command.add_argument("--lcm-url", default=DEFAULT_URL,
                         help=f"the LCM URL (default {DEFAULT_URL}: multicast on this host)")
    command.add_argument("--channel", default=DEFAULT_CHANNEL,
                         help=f"the team's LCM channel (default {DEFAULT_CHANNEL})")
    command.add_argument("--key-file", help="a file holding the team's shared key: packets "
                                            "are signed (HMAC-SHA256) and unsigned ones dropped")
    command.add_argument("--clock-tolerance", type=float, default=0.05, metavar="S",
                         help="how far (wall s) a packet's t_k may lie ahead of this "
                              "host's clock (default 0.05)")
    command.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                         help="override a scenario key")
    command.add_argument("--force", action="store_true",
                         help="replace files of this package's names that no summary lists")


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="stcpf-drake",
        description="Self-triggered cooperative path following as a Drake hybrid diagram.",
        epilog="Exit codes: 0 done; 2 bad input (nothing ran); 3 a run stopped or failed, or "
               "some points of a sweep failed; 130 interrupted (what was finished is saved).")
    parser.add_argument("--version", action="version",
                        version=f"stcpf-drake {__version__} (drake {DRAKE_VERSION})")
    commands = parser.add_subparsers(dest="command", required=True)
    run = commands.add_parser("run", help="run a scenario and save its results")
    run.add_argument("scenario", nargs="?", default="paper_simulation",
                     help="a bundled scenario name (see `scenarios`) or a YAML file "
                          "(default: paper_simulation)")
    run.add_argument("--out", help="results folder (default: results/<scenario>); the run "
                                   "there before is replaced")
    run.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                     help="override a scenario key, e.g. --set coordination.k=0.8")
    run.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    run.add_argument("--force", action="store_true",
                     help="replace files of this package's names in --out that no summary.json "
                          "lists (a run killed before it finished)")
    run.set_defaults(handler=_run)
    from .sweep import bundled_studies
    studies = bundled_studies()
    sweep = commands.add_parser(
        "sweep", help="run a base scenario over a grid of overlays",
        description="Runs a base scenario over a grid (or a random sample) of overlays, in "
                    "parallel, into a resumable table. Bundled studies: " + "; ".join(
                        f"{name}: {text}" for name, text in studies.items()),
        epilog="Ctrl-C or SIGTERM stops the workers at once and keeps every finished row "
               "(exit 130); a rerun skips the rows done. A point that raises is a row with "
               "status `failed` and its reason; the others run, and the exit status is 3.")
    sweep.add_argument("sweep", help=f"a bundled study ({', '.join(studies)}) or a sweep YAML "
                                     f"file (its keys: {STUDY_FILES})")
    sweep.add_argument("--out", help="folder of the table (default: results/sweeps/<file>)")
    sweep.add_argument("--workers", type=_positive_int,
                       help="processes (default: the file's, or one per core)")
    sweep.add_argument("--engine", choices=["local", "dask"], help="default: the file's, or local")
    sweep.add_argument("--scheduler", help="a Dask scheduler address (engine dask)")
    sweep.add_argument("--retry-failed", action="store_true",
                       help="run the points the table holds as failed again")
    sweep.set_defaults(handler=_sweep)
    from .tune import CONSTRAINTS, SAMPLERS
    tune = commands.add_parser(
        "tune", help="search scenario keys for the Pareto front of broadcasts and consensus",
        description="Searches scenario keys over ranges with an Optuna multi-objective "
                    "sampler for the trials no other dominates (all objectives minimised), "
                    "into a resumable study (FOLDER/study.db). Writes trials.csv, pareto.csv, "
                    "pareto.png (with the scenario's own parameters, 10 Hz periodic "
                    "broadcasting and the continuous protocol marked) and "
                    "pareto/trial_<n>/scenario.yaml for each Pareto point.",
        epilog="A rerun into the same folder continues the study: it runs only the trials "
               "missing to --trials. Ctrl-C or SIGTERM keeps every finished trial (exit 130). "
               "A trial whose parameters are refused or whose run fails is a failed trial; "
               f"the study goes on. The tune file's keys: {STUDY_FILES}.")
    tune.add_argument("scenario", help="a bundled scenario, a scenario YAML file, or a tune "
                                       "file (with `base` and `params`)")
    tune.add_argument("--param", action="append", default=[], metavar="KEY=LO:HI[:log]",
                      help="a scenario key and its range, e.g. coordination.k=0.1:2 or "
                           "coordination.trigger.alpha=0.01:1:log (:int for whole numbers)")
    tune.add_argument("--trials", type=int, help="trials in the study in all")
    tune.add_argument("--objective", action="append", default=[], metavar="KEY",
                      help="a summary key to minimise (twice or more; default: "
                           "broadcasts_total and max_disagreement, for a transport "
                           "broadcasts_total and transport.formation_error_m.rms)")
    tune.add_argument("--constraint", action="append", choices=list(CONSTRAINTS) + ["none"],
                      help="what a trial on the front must meet (default: all of "
                           + "; ".join(f"{k}: {v}" for k, v in CONSTRAINTS.items()) + ")")
    tune.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                      help="override a scenario key in every trial, e.g. --set duration=20")
    tune.add_argument("--sampler", choices=SAMPLERS, help="default: tpe")
    tune.add_argument("--seed", type=int, help="the sampler's seed (default 0)")
    tune.add_argument("--out", help="folder of the study (default: results/tune/<scenario>)")
    tune.add_argument("--workers", type=_positive_int,
                      help="trials run at once (default: the file's, or one per core)")
    tune.add_argument("--engine", choices=["local", "dask"], help="default: local")
    tune.add_argument("--scheduler", help="a Dask scheduler address (engine dask)")
    tune.set_defaults(handler=_tune)
    commands.add_parser("studies", help="list the bundled studies (for `sweep`)").set_defaults(
        handler=_studies)
    scenarios = commands.add_parser("scenarios", help="list the bundled scenarios")
    scenarios.add_argument("--reference", action="store_true",
                           help="print instead the reference of every scenario key, as "
                                "Markdown (docs/scenarios.md)")
    scenarios.set_defaults(handler=_scenarios)
    plot = commands.add_parser("plot", help="redraw the figures of a results folder from its "
                                            "files")
    plot.add_argument("folder", help="a folder written by `stcpf-drake run`")
    plot.set_defaults(handler=_plot)
    compare = commands.add_parser(
        "compare", help="compare two runs: broadcasts, event times, gamma",
        description="Prints for two results folders the broadcast counts, the event-time "
                    "differences (matched per UAV) and the gamma differences (final, and the "
                    "largest over their common log times).")
    compare.add_argument("a", help="a results folder")
    compare.add_argument("b", help="another results folder")
    compare.set_defaults(handler=_compare)
    onboard = commands.add_parser(
        "onboard", help="run one UAV's coordination in real time, its packets on LCM",
        description="Runs the clock, broadcaster and consensus of UAV I alone, in real time "
                    "from the wall-clock epoch --t0, publishing each broadcast on LCM and "
                    "taking its neighbours' packets from there. Writes events.csv and "
                    "packets.csv as things happen, and timeseries.npz, scenario.yaml and "
                    "summary.json.",
        epilog="Ctrl-C or SIGTERM stops the UAV and saves its folder (exit 130).")
    onboard.add_argument("scenario", help="a bundled scenario name or a YAML file")
    onboard.add_argument("--uav", type=int, required=True, metavar="I",
                         help="the UAV this process is (1-based)")
    _add_link_options(onboard)
    onboard.add_argument("--t0", help="the wall-clock time of the mission's t = 0, s since "
                                      "the Unix epoch (default: now), the same for every UAV "
                                      "of the team; `-`: read it from standard input once "
                                      "ready")
    onboard.add_argument("--out", help="results folder (default: "
                                       "results/<scenario>_onboard/uav<I>)")
    onboard.add_argument("--quiet", action="store_true", help="no progress, no summary lines")
    onboard.set_defaults(handler=_onboard)
    station = commands.add_parser(
        "station", help="send a path's segments to an onboard team, as a ground station",
        description="For a scenario whose path arrives during the flight "
                    "(transport.path.online): sends each segment at its mission time, on "
                    "the team's segment channel (--channel + _SEGMENTS), to the UAVs in the "
                    "station's range, and again until each has sent its receipt.")
    station.add_argument("scenario", help="a bundled scenario name or a YAML file")
    _add_link_options(station)
    station.add_argument("--t0", help="the wall-clock time of the mission's t = 0 (default: "
                                      "now); `-`: read it from standard input once ready")
    station.add_argument("--out", help="a folder for station.json (what it sent, and when "
                                       "each receipt came)")
    station.add_argument("--quiet", action="store_true", help="no summary lines")
    station.set_defaults(handler=_station)
    launch = commands.add_parser(
        "launch", help="run a team as one onboard process per UAV on this machine",
        description="Starts one `onboard` process per UAV with a shared epoch, shows their "
                    "progress from the team's channel, and merges their folders into the "
                    "usual results (events.csv, timeseries.npz, summary.json, the figures), "
                    "with each UAV's status, the network's latency and the clocks' skew.",
        epilog="A process that dies is that UAV's radio failure: the others go on. Ctrl-C or "
               "SIGTERM stops every process and merges what they saved (exit 130).")
    launch.add_argument("scenario", nargs="?", default="paper_simulation",
                        help="a bundled scenario name or a YAML file (default: paper_simulation)")
    _add_link_options(launch)
    launch.add_argument("--lead-in", type=float, default=1.0, metavar="S",
                        help="wall seconds from the moment every process is ready to the "
                             "mission's t = 0 (default 1)")
    launch.add_argument("--out", help="results folder (default: results/<scenario>_onboard)")
    launch.set_defaults(handler=_launch)
    diagrams = commands.add_parser(
        "diagrams", help="export the GraphViz diagrams",
        description="Without a scenario: the diagrams of paper_simulation and "
                    "paper_experiment, as committed in diagrams/. With one: its Diagram and "
                    "its first UAV's.")
    diagrams.add_argument("scenario", nargs="?", help="a bundled scenario or a YAML file")
    diagrams.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                          help="override a scenario key")
    diagrams.add_argument("--out", default="diagrams", help="folder (default: diagrams)")
    diagrams.set_defaults(handler=_diagrams)
    return parser


def main(argv: list[str] | None = None) -> int:
    import matplotlib
    matplotlib.use("Agg")     # the command line draws into files, with or without a display
    argv = sys.argv[1:] if argv is None else list(argv)
    # Ctrl-C interrupts a run even when the command was started with SIGINT ignored (a
    # background job of a shell script, a test runner's worker): Python installs its
    # handler only where SIGINT is not ignored already.
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN and \
            threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.default_int_handler)
    args = _parser().parse_args(argv)
    args.command_line = shlex.join(["stcpf-drake"] + argv)
    from .results import FolderError
    from .onboard.wire import KeyFileError
    try:
        return args.handler(args)
    except ScenarioError as error:
        what = {"sweep": "sweep", "tune": "study"}.get(args.command, "scenario")
        print(f"stcpf-drake: bad {what}: {error}",
              file=sys.stderr)
        return EXIT_BAD_INPUT
    except (FolderError, KeyFileError) as error:
        print(f"stcpf-drake: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("stcpf-drake: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:        # `stcpf-drake scenarios | head`: the reader has all it wanted
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except Exception as error:     # never a traceback at a user: what failed, and where
        print(f"stcpf-drake {args.command}: failed: {type(error).__name__}: {error}",
              file=sys.stderr)
        return EXIT_STOPPED


if __name__ == "__main__":
    sys.exit(main())
