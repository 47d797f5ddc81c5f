"""The command line: `stcpf-drake run | sweep | studies | scenarios | plot | compare | diagrams`.

Exit codes: 0 done; 2 bad input (a scenario, a sweep file, a folder: nothing ran);
3 a run stopped or failed, or some points of a sweep failed; 130 interrupted (Ctrl-C or
SIGTERM: what was finished is saved).
"""
from __future__ import annotations

import argparse
import shlex
import signal
import sys
import time
from pathlib import Path

from .provenance import DRAKE_VERSION, __version__
from .scenario import ScenarioError, bundled_scenarios, load_scenario, scenario_path

EXIT_BAD_INPUT, EXIT_STOPPED, EXIT_INTERRUPTED = 2, 3, 130


def _interrupt(signum, frame):
    raise KeyboardInterrupt


class Progress:
    """Shows t / duration on stderr: redrawn in place on a terminal, a line
    every few seconds otherwise; silent for runs shorter than a second."""

    def __init__(self, stream=sys.stderr, every: float = 1.0):
        self._stream, self._every = stream, every
        self._start = self._last = time.perf_counter()
        self._tty = stream.isatty()
        self._shown = False

    def __call__(self, t: float, duration: float):
        now = time.perf_counter()
        if now - self._last < (0.1 if self._tty else 5.0) or now - self._start < self._every:
            return
        self._last, self._shown = now, True
        line = f"  t = {t:8.2f} / {duration:g} s  ({100 * t / duration:5.1f} %)  " \
               f"wall {now - self._start:6.1f} s"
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


def _print_summary(s: dict):
    print(f"{s['status']}: {s['sim_time_s']:g} s simulated in {s['wall_time_s']:.3f} s wall")
    if s["broadcasts"][0] is not None:
        print("broadcasts per UAV: " + " / ".join(str(b) for b in s["broadcasts"]))
    print("final gamma: " + ", ".join(f"{g:.4f}" for g in s["final_gamma"]))
    print(f"max disagreement over the last 10 %: {s['max_disagreement']:.3g}")
    if "transport" in s:
        tr = s["transport"]
        lift = tr["lift_off_time_s"]
        print(f"payload lift-off: {'never' if lift is None else f't = {lift:.1f} s'}; "
              f"cable tension {tr['cable_tension_min_N']:.2f} to {tr['cable_tension_max_N']:.1f} N; "
              f"{tr['cable_events']} slack/taut switches")
        for key, label in (("path_following_error_m", "path-following"),
                           ("formation_error_m", "formation-keeping")):
            if key in tr:
                print(f"{label} error after lift-off, max / RMS per UAV (m): " + ", ".join(
                    f"{m:.2f} / {r:.2f}" for m, r in zip(tr[key]["max"], tr[key]["rms"])))
        print("Table I: " + "; ".join(
            f"UAV {row['uav']} {row['self_triggered']} of {row['continuous_10Hz']} "
            f"({100 * row['reduction']:.1f} % fewer"
            + (f"; paper's row {row['paper_row']}: {row['paper_broadcasts']})"
               if row["paper_row"] else ")")
            for row in tr["table_I"]))
        if "broadcasts_by_check" in s:
            print("broadcasts by trigger check: " + "; ".join(
                f"{k}: {' / '.join(map(str, v))}" for k, v in s["broadcasts_by_check"].items()))


def _run(args) -> int:
    from .results import prepare_folder, run_scenario, write_failure
    scenario = load_scenario(args.scenario, overrides=_overrides(args.set))
    from .coordination.triggers import zeno_condition
    zeno = zeno_condition(scenario.coordination, scenario.graph().rho2)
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
    print(f"results in {out}/")
    if s["status"] != "completed":
        print(f"{s['status']}: {s['reason']}", file=sys.stderr)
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


def _studies(args) -> int:
    from .sweep import bundled_studies
    for name, description in bundled_studies().items():
        print(f"{name:24s} {description}")
    return 0


def _scenarios(args) -> int:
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
                                     "file (format: stcpf_drake/sweep.py)")
    sweep.add_argument("--out", help="folder of the table (default: results/sweeps/<file>)")
    sweep.add_argument("--workers", type=_positive_int,
                       help="processes (default: the file's, or one per core)")
    sweep.add_argument("--engine", choices=["local", "dask"], help="default: the file's, or local")
    sweep.add_argument("--scheduler", help="a Dask scheduler address (engine dask)")
    sweep.add_argument("--retry-failed", action="store_true",
                       help="run the points the table holds as failed again")
    sweep.set_defaults(handler=_sweep)
    commands.add_parser("studies", help="list the bundled studies (for `sweep`)").set_defaults(
        handler=_studies)
    commands.add_parser("scenarios", help="list the bundled scenarios").set_defaults(
        handler=_scenarios)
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
    args = _parser().parse_args(argv)
    args.command_line = shlex.join(["stcpf-drake"] + argv)
    from .results import FolderError
    try:
        return args.handler(args)
    except ScenarioError as error:
        print(f"stcpf-drake: bad {'sweep' if args.command == 'sweep' else 'scenario'}: {error}",
              file=sys.stderr)
        return EXIT_BAD_INPUT
    except FolderError as error:
        print(f"stcpf-drake: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("stcpf-drake: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as error:     # never a traceback at a user: what failed, and where
        print(f"stcpf-drake {args.command}: failed: {type(error).__name__}: {error}",
              file=sys.stderr)
        return EXIT_STOPPED


if __name__ == "__main__":
    sys.exit(main())
