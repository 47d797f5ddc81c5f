"""The command line: `stcpf-drake run | scenarios | diagrams`."""
from __future__ import annotations

import argparse
import signal
import sys
import time
from pathlib import Path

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


def _run(args) -> int:
    from .results import run_scenario
    scenario = load_scenario(args.scenario, overrides=_overrides(args.set))
    from .coordination.triggers import zeno_condition
    zeno = zeno_condition(scenario.coordination, scenario.graph().rho2)
    if zeno["holds"] is False:
        print(f"warning: this trigger is not known to be Zeno-free: {zeno['condition']}",
              file=sys.stderr)
    if args.no_figures:
        scenario.output.figures = False
    out = Path(args.out) if args.out else Path("results") / scenario_path(args.scenario).stem
    progress = Progress()
    signal.signal(signal.SIGTERM, _interrupt)      # a kill stops the run like Ctrl-C
    try:
        outcome = run_scenario(scenario, out, progress=progress)
    finally:
        progress.close()
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
    s = outcome.summary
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
    print(f"results in {out}/")
    if s["status"] != "completed":
        print(f"{s['status']}: {s['reason']}", file=sys.stderr)
        return EXIT_INTERRUPTED if s["status"] == "interrupted" else EXIT_STOPPED
    return 0


def _sweep(args) -> int:
    from .sweep import run_sweep
    out = Path(args.out) if args.out else Path("results") / "sweeps" / Path(args.sweep).stem
    table = run_sweep(args.sweep, out, workers=args.workers, engine=args.engine,
                      scheduler=args.scheduler)
    print(f"table: {table}")
    return 0


def _scenarios(args) -> int:
    for name in bundled_scenarios():
        print(f"{name:24s} {load_scenario(name).description}")
    return 0


def _diagrams(args) -> int:
    from .diagrams import export_diagrams
    return export_diagrams(Path(args.out))


def main(argv: list[str] | None = None) -> int:
    import matplotlib
    matplotlib.use("Agg")     # the command line draws into files, with or without a display
    parser = argparse.ArgumentParser(
        prog="stcpf-drake",
        description="Self-triggered cooperative path following as a Drake hybrid diagram.")
    commands = parser.add_subparsers(dest="command", required=True)
    run = commands.add_parser("run", help="run a scenario and save its results")
    run.add_argument("scenario", nargs="?", default="paper_simulation",
                     help="a bundled scenario name (see `scenarios`) or a YAML file "
                          "(default: paper_simulation)")
    run.add_argument("--out", help="results folder (default: results/<scenario>)")
    run.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                     help="override a scenario key, e.g. --set coordination.k=0.8")
    run.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    run.set_defaults(handler=_run)
    sweep = commands.add_parser("sweep", help="run a base scenario over a grid of overlays")
    sweep.add_argument("sweep", help="a sweep YAML file (see stcpf_drake/sweep.py)")
    sweep.add_argument("--out", help="folder of the table (default: results/sweeps/<file>)")
    sweep.add_argument("--workers", type=int, help="processes (default: the file's, or one per core)")
    sweep.add_argument("--engine", choices=["local", "dask"], help="default: the file's, or local")
    sweep.add_argument("--scheduler", help="a Dask scheduler address (engine dask)")
    sweep.set_defaults(handler=_sweep)
    listing = commands.add_parser("scenarios", help="list the bundled scenarios")
    listing.set_defaults(handler=_scenarios)
    diagrams = commands.add_parser("diagrams", help="export the GraphViz diagrams")
    diagrams.add_argument("--out", default="diagrams", help="folder (default: diagrams)")
    diagrams.set_defaults(handler=_diagrams)
    args = parser.parse_args(argv)
    try:
        return args.handler(args)
    except ScenarioError as error:
        print(f"stcpf-drake: bad scenario: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
