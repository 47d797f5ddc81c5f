"""Mutation testing of the coordination's flows, triggers, consensus law and networks, the
cables and the wiring of a run's results, with mutmut (docs/mutation.md).

mutmut (`pip install mutmut==3.8.1`) makes one small change at a time (an operator, a
constant, an argument, a name) in the modules that `[tool.mutmut]` of pyproject.toml
names and runs, for each, the tests of its selection that reach the changed function,
fastest first: a change that none of them fails on survives. Numba's JIT is off for the
run (NUMBA_DISABLE_JIT=1), so the functions that the massless cables and a large team
run compiled run as the module has them, changed. One worker by default (a 2-core
machine). It prints, and rewrites results/mutation.json (results/mutation_bead_chains.json
for `--bead-chains`, results/mutation_<hash>.json for other `--tests`): per module the
mutants killed, timed out, survived, reached by no test, untested and in all, the score
(killed or timed out, over those tested), and the names of the survivors.

    python benchmarks/mutation.py [--only MODULE ...] [--resume] [--max-children 1]
    python benchmarks/mutation.py --tests TEST ... [--deselect TEST ...] --mutants NAME ...
    python benchmarks/mutation.py --bead-chains [--max-children 1]
    python benchmarks/mutation.py --report [--tests TEST ... | --bead-chains]

`--only flows consensus` tests the mutants of those modules alone (by the module's name,
the others' are left untested, or as the run before left them with `--resume`);
`--resume` keeps the mutants/ folder of the run before: mutmut reuses its measure of which
tests reach which function, and its results for the functions that did not change, but
for the mutants named (`--only`, `--mutants`), which it tests anew; without it every
mutant is made and tested anew.
`--tests` runs with those tests (pytest's ids, less those of `--deselect`) for pyproject's
selection, in a folder of its own, build/mutation/<hash of the tests>/, whose
pyproject.toml is the tree's with that selection (mutmut's results hold for one
selection); `--mutants` names the mutants to test, by mutmut's names or globs of them
(`'stcpf_drake.physics.cables.x_chain*'`). `--bead-chains` is such a run: the mutants of
the bead chains' step and of the bodies' kinematics (`BEAD_CHAINS`), whose tests in
pyproject's selection take minutes a survivor. `--report` runs nothing: it counts what
mutants/ holds (that folder's, with `--tests` or `--bead-chains`), as a stopped run left
it.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
import time
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RESULTS = Path(__file__).resolve().parent / "results"
KILLED = {1, 3}          # mutmut's exit codes of a failed test run (3: pytest's error)
TIMEOUT = {36, 24, -24, 152, 255}
NO_TESTS = 33
CABLES = "stcpf_drake.physics.cables."
# `--bead-chains`: the cables' functions that the bead chains and the bodies' kinematics
# run, which every flight reaches, against tests/test_cables.py less its flights (their
# covering tests run for minutes a survivor without the JIT; these, seconds).
BEAD_CHAINS = dict(
    tests=["tests/test_cables.py"],
    deselect=[f"tests/test_cables.py::test_{name}" for name in (
        "a_light_bead_cable_flies_the_massless_cables_payload",
        "a_bead_cable_holding_a_payload_matches_the_catenary_and_the_balances",
        "a_transverse_pulse_travels_a_taut_cable_at_sqrt_tension_over_density",
        "the_replay_draws_every_piece_of_a_bead_cable",
        "a_massless_cable_carries_its_weight_as_the_bead_chain_does",
        "reeling_in_2_m_lifts_the_hanging_payload_by_2_m")],
    mutants=[CABLES + name for name in (
        "x_chain_linear_step__*", "x_chain_step__*", "x_cholesky3*", "x_body_frame__*",
        "x_attachment__*", "x_add_wrench__*", "x_fault_of__*", "x_step_map__*",
        "xǁCableSystemǁ__init__*", "xǁCableSystemǁ_record_extremes*", "xǁCableSystemǁ_whole*",
        "xǁBeadChainsǁstep*", "xǁBeadChainsǁ__init__*")])


def module_of(meta: Path, mutants: Path) -> str:
    """The module's path in the tree, from mutmut's results file beside its copy."""
    return meta.relative_to(mutants).as_posix().removesuffix(".meta")


def run_folder(tests: list[str]) -> Path:
    """The folder in which mutmut runs with `tests` for pyproject's selection."""
    return ROOT / "build" / "mutation" / hashlib.sha1("\n".join(tests).encode()).hexdigest()[:8]


def prepare(folder: Path, tests: list[str]):
    """The tree's package and tests linked into `folder`, and its pyproject.toml with the
    selection replaced by `tests`."""
    folder.mkdir(parents=True, exist_ok=True)
    for name in ("stcpf_drake", "tests"):
        if not (folder / name).exists():
            (folder / name).symlink_to(ROOT / name)
    selection = "pytest_add_cli_args_test_selection = [\n" + "".join(
        f"    {json.dumps(test)},\n" for test in tests) + "]\n"
    text, count = re.subn(r"^pytest_add_cli_args_test_selection = \[.*?^\]\n", selection,
                          (ROOT / "pyproject.toml").read_text(), flags=re.S | re.M)
    if count != 1:
        sys.exit("pyproject.toml has no pytest_add_cli_args_test_selection to replace")
    (folder / "pyproject.toml").write_text(text)


def tally(codes: dict) -> dict:
    """Killed, timed out, survived (exit code 0), reached by no test of the selection, not
    tested (yet, or not in `--only`), the score and the survivors' names."""
    killed = sum(code in KILLED for code in codes.values())
    timeout = sum(code in TIMEOUT for code in codes.values())
    survived = sorted(name for name, code in codes.items() if code == 0)
    no_tests = sum(code == NO_TESTS for code in codes.values())
    untested = sum(code is None for code in codes.values())
    tested = len(codes) - untested
    return {"killed": killed, "timeout": timeout, "survived": len(survived),
            "no_tests": no_tests, "untested": untested, "total": len(codes),
            "score": round((killed + timeout) / tested, 4) if tested else None,
            "survivors": survived}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--resume", action="store_true",
                        help="keep mutants/ of the run before (its coverage, and its results "
                             "for the functions unchanged but those named)")
    parser.add_argument("--max-children", type=int, default=1,
                        help="mutmut's workers (default 1: a 2-core machine)")
    parser.add_argument("--report", action="store_true",
                        help="run no test: count what mutants/ holds (a run stopped part "
                             "way) and write its results file")
    parser.add_argument("--only", nargs="+", default=[], metavar="MODULE",
                        help="test the mutants of these modules alone (flows, cables, ...)")
    parser.add_argument("--tests", nargs="+", default=[], metavar="TEST",
                        help="with these tests for pyproject's selection, in a folder of its own")
    parser.add_argument("--deselect", nargs="+", default=[], metavar="TEST",
                        help="less these tests (with --tests)")
    parser.add_argument("--mutants", nargs="+", default=[], metavar="NAME",
                        help="test these mutants alone (mutmut's names, or globs of them)")
    parser.add_argument("--bead-chains", action="store_true",
                        help="the bead chains' and the kinematics' mutants, with "
                             "tests/test_cables.py less its flights")
    args = parser.parse_args(argv)
    try:
        tool = f"mutmut {version('mutmut')}"
    except PackageNotFoundError:
        sys.exit("mutmut is not installed: pip install mutmut==3.8.1")
    if args.bead_chains:
        if args.tests or args.deselect or args.mutants:
            parser.error("--bead-chains gives the tests and the mutants: give none")
        args.tests, args.deselect, args.mutants = (BEAD_CHAINS[key] for key in
                                                   ("tests", "deselect", "mutants"))
    names = [f"stcpf_drake.*{module}.*" for module in args.only] + args.mutants
    if args.deselect and not args.tests:
        parser.error("--deselect narrows --tests: give the tests too")
    tests = args.tests + [arg for test in args.deselect for arg in ("--deselect", test)]
    where = run_folder(tests) if tests else ROOT
    mutants = where / "mutants"
    wall = None
    if not args.report:
        if tests:
            prepare(where, tests)
        if not args.resume:
            shutil.rmtree(mutants, ignore_errors=True)
        env = dict(os.environ, NUMBA_DISABLE_JIT="1")
        start = time.perf_counter()
        mutants.mkdir(exist_ok=True)
        with open(mutants / "run.log", "w") as log:
            code = subprocess.run([sys.executable, "-m", "mutmut", "run", "--max-children",
                                   str(args.max_children), *names], cwd=where, env=env,
                                  stdout=log, stderr=subprocess.STDOUT).returncode
        wall = round(time.perf_counter() - start)
        if code != 0:
            sys.exit(f"mutmut failed ({code}): see {mutants / 'run.log'}")
    modules = {}
    for meta in sorted(mutants.rglob("*.py.meta")):
        modules[module_of(meta, mutants)] = tally(
            json.loads(meta.read_text())["exit_code_by_key"])
    if not modules:
        sys.exit(f"{mutants} holds no results: run it without --report first")
    record = "mutation.json" if not tests else \
        "mutation_bead_chains.json" if args.bead_chains else f"mutation_{where.name}.json"
    (RESULTS / record).write_text(json.dumps({
        "tool": tool, "max_children": None if args.report else args.max_children,
        "cpu_count": os.cpu_count(), "resumed": args.resume, "report": args.report,
        "only": args.only, "tests": tests, "mutants": args.mutants,
        "wall_time_s": wall,
        "modules": modules}, indent=2) + "\n")
    print(f"{tool}, " + (f"what {mutants.relative_to(ROOT)} holds" if args.report else
                         f"{args.max_children} worker(s), {wall} s"))
    print(f"{'module':40} {'killed':>6} {'timeout':>7} {'survived':>8} {'no test':>7} "
          f"{'untested':>8} {'total':>5} {'score':>6}")
    for name, row in modules.items():
        score = "-" if row["score"] is None else f"{row['score']:.1%}"
        print(f"{name:40} {row['killed']:6} {row['timeout']:7} {row['survived']:8} "
              f"{row['no_tests']:7} {row['untested']:8} {row['total']:5} {score:>6}")
        for survivor in row["survivors"]:
            print(f"    survived: {survivor}")


if __name__ == "__main__":
    try:
        main()
    except KeyboardInterrupt:
        sys.exit("interrupted: mutants/ keeps what mutmut tested (--report counts it)")
    except BrokenPipeError:          # `... --report | head`: the reader has what it wanted
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
