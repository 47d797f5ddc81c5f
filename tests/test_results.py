"""Results folders: one run each, with provenance; read back, redrawn and compared."""
import base64
import copy
import csv
import datetime
import importlib.metadata
import io
import json
import re
import subprocess
from pathlib import Path
from types import SimpleNamespace

import matplotlib
import matplotlib.pyplot as plt
import numpy as np
import pytest
from PIL import Image
from pydrake.common.yaml import yaml_load

import stcpf_drake
from stcpf_drake import load_outcome, load_run, load_scenario, run_scenario, simulate
from stcpf_drake.analysis.compare import compare_runs, match_events, scenario_differences
from stcpf_drake.analysis.metrics import max_disagreement, summary
from stcpf_drake.analysis.network import COLUMNS, packet_log, packet_summary
from stcpf_drake.analysis.transport import table_one, transport_summary
from stcpf_drake.cli import EXIT_BAD_INPUT, EXIT_STOPPED, main
from stcpf_drake.results import (COORDINATION_FIGURES, OUTPUT_FILES, TRANSPORT_FIGURES,
                                 FolderError, cable_events_csv, figures, other_check,
                                 prepare_folder, table_one_markdown, write_failure,
                                 write_figures, write_results)

SHORT_TRANSPORT = {"duration": "4.0", "team.start_times": "[0.5, 1.0, 1.5]"}
NO_FIGURES = {"output.figures": "false"}
TABLE_ONE = ["UAV", "mission duration (s)", "10 Hz continuous", "self-triggered", "reduction"]
PAPER_COLUMNS = ["paper: row", "paper: duration (s)", "paper: broadcasts"]
PAPER_NOTE = ("Table I's durations are 160 s minus the starts of UAVs 3, 2, 1: its rows run "
              "opposite to the starts, so UAV i is the paper's row 4 - i.")


@pytest.fixture(scope="module")
def paper_outcome():
    """paper_simulation run and summed up without a folder (and without figures)."""
    return run_scenario(load_scenario("paper_simulation", overrides=NO_FIGURES))


def counts_in(folder: Path) -> list[int]:
    """Broadcasts per UAV, counted from events.csv."""
    with open(folder / "events.csv") as f:
        uavs = [int(row["uav"]) for row in csv.DictReader(f)]
    return [uavs.count(i) for i in range(1, max(uavs) + 1)]


def assert_same_run(got, want):
    """Every field of two Runs alike: the scenario by its YAML, the arrays bit for bit."""
    assert got.scenario.to_yaml() == want.scenario.to_yaml()
    assert (got.status, got.message, got.t_end, got.wall_time) == \
        (want.status, want.message, want.t_end, want.wall_time)
    assert (got.dwell_imposed, got.statistics) == (want.dwell_imposed, want.statistics)
    assert got.final_gamma.shape == want.final_gamma.shape
    assert np.array_equal(got.final_gamma, want.final_gamma)
    assert len(got.broadcasts) == len(want.broadcasts)
    for mine, theirs in zip(got.broadcasts, want.broadcasts):
        assert (mine is None) == (theirs is None)
        assert mine is None or (mine.shape == theirs.shape and np.array_equal(mine, theirs))
    for got_arrays, want_arrays in ((got.series, want.series), (got.physics, want.physics)):
        assert (got_arrays is None) == (want_arrays is None)
        assert set(got_arrays or ()) == set(want_arrays or ())
        for key in want_arrays or ():
            assert np.array_equal(got_arrays[key], want_arrays[key], equal_nan=True), key


def read_table_one(text: str):
    """Table I's markdown read back: its header's names, each row's cells as numbers (None
    where empty; a reduction in % as written) and the lines after the table."""
    lines = text.split("\n")
    assert lines[-1] == "" and lines[-2] != ""           # ends with one line end
    table = [line for line in lines if line.startswith("|")]
    assert lines[:len(table)] == table and all(line.endswith("|") for line in table)
    header, rule, *rows = [[cell.strip() for cell in line[1:-1].split("|")] for line in table]
    assert rule == ["---"] * len(header)

    def number(cell):
        return None if cell == "" else float(cell.removesuffix(" %"))
    return header, [[number(cell) for cell in row] for row in rows], lines[len(table):-1]


def assert_table_one(text: str, rows: list[dict]):
    """The markdown gives the summary's Table I rows, and the paper's columns and the note
    on its rows exactly when the paper applies."""
    header, written, after = read_table_one(text)
    paper = rows[0]["paper_row"] is not None
    assert header == TABLE_ONE + (PAPER_COLUMNS if paper else [])
    assert after == (["", PAPER_NOTE] if paper else [])
    keys = ["uav", "duration_s", "continuous_10Hz", "self_triggered", "reduction"] + (
        ["paper_row", "paper_duration_s", "paper_broadcasts"] if paper else [])
    assert len(written) == len(rows)
    for row, cells in zip(rows, written):
        want = [row[key] for key in keys]
        if want[4] is not None:
            want[4] *= 100.0                               # written in %, to 0.1
        assert len(cells) == len(want)
        for cell, value in zip(cells, want):
            assert (cell is None and value is None) or abs(cell - value) <= 0.05, (cells, want)


def test_a_rerun_replaces_the_previous_run_and_keeps_other_files(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", "paper_simulation", "--out", str(out), "--set", "network=!Lossy",
                 "--set", "network.loss=0.2"]) == 0
    assert {"packets.csv", "fig4_gamma.png"} <= {p.name for p in out.iterdir()}
    (out / "notes.txt").write_text("mine")
    capsys.readouterr()
    assert main(["run", "paper_simulation", "--out", str(out), "--no-figures"]) == 0
    err = capsys.readouterr().err
    assert "replacing the run in" in err and "packets.csv" in err
    names = {p.name for p in out.iterdir()}
    assert names == {"events.csv", "summary.json", "timeseries.npz", "scenario.yaml",
                     "notes.txt"}
    saved = json.loads((out / "summary.json").read_text())
    assert saved["files"] == sorted(names - {"summary.json", "notes.txt"})
    assert (out / "notes.txt").read_text() == "mine"


def test_the_files_a_summary_lists_are_cleared_and_nothing_else(tmp_path):
    listed = ["replay.html", "physics.npz", "table1.md", "fig7_path_derivative.png"]
    for name in listed + ["mine.png", "results.csv", ".summary.json.partial"]:
        (tmp_path / name).write_text("x")
    (tmp_path / "summary.json").write_text(json.dumps(
        {"status": "completed", "scenario": {}, "files": listed}))
    removed = prepare_folder(tmp_path)
    assert sorted(removed) == sorted(listed + ["summary.json", ".summary.json.partial"])
    assert {p.name for p in tmp_path.iterdir()} == {"mine.png", "results.csv"}


def test_only_the_temporary_files_of_the_projects_names_are_cleared(tmp_path):
    """A temporary file is ".<name>.partial" for a name the project writes: a hidden file,
    and a ".partial" of another name or without the leading dot, are someone else's."""
    others = [".notes", ".mine.partial", "events.csv.partial", "~events.csv.partial",
              ".events.csv"]
    for name in others + [".events.csv.partial"]:
        (tmp_path / name).write_text("x")
    assert prepare_folder(tmp_path) == [".events.csv.partial"]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(others)


@pytest.mark.parametrize("previous", [
    {"status": "completed"}, {"scenario": {}},
    {"status": "completed", "scenario": {}, "files": ["events.csv"]}],
    ids=["no scenario", "no status", "another list"])
def test_a_file_that_no_summary_of_a_run_lists_is_refused(tmp_path, previous):
    """A summary.json is a run's only with both its status and its scenario, and the run's
    files are those it lists: table1.md is in none of these folders' lists."""
    for name in ("events.csv", "table1.md"):
        (tmp_path / name).write_text("x")
    (tmp_path / "summary.json").write_text(json.dumps(previous))
    with pytest.raises(FolderError, match="table1.md"):
        prepare_folder(tmp_path)
    assert (tmp_path / "table1.md").read_text() == "x"


def test_a_summary_without_a_list_of_files_is_of_a_run_of_every_name(tmp_path):
    """A summary of a run written before summaries listed their files: every file of the
    project's names is that run's, and is cleared; others stay."""
    names = ["events.csv", "table1.md", "fig4_gamma.png", "mine.txt"]
    for name in names:
        (tmp_path / name).write_text("x")
    (tmp_path / "summary.json").write_text(json.dumps({"status": "completed", "scenario": {}}))
    assert prepare_folder(tmp_path) == sorted(names[:3] + ["summary.json"])
    assert [p.name for p in tmp_path.iterdir()] == ["mine.txt"]


def test_a_run_is_written_into_a_new_folder_made_with_its_parents(tmp_path, paper_outcome):
    """prepare_folder and write_results make a folder that does not exist, and its
    parents; the run written there reads back."""
    assert prepare_folder(tmp_path / "a" / "b") == [] and (tmp_path / "a" / "b").is_dir()
    out = write_results(tmp_path / "c" / "d", paper_outcome)
    assert counts_in(out) == paper_outcome.summary["broadcasts"]
    assert_same_run(load_run(out), paper_outcome.run)


def test_a_failure_is_written_into_a_folder_made_for_it_with_its_traceback(tmp_path):
    """write_failure makes the folder (its parents too) and keeps the traceback as Python
    prints it."""
    try:
        raise ValueError("boom")
    except ValueError as error:
        out = write_failure(tmp_path / "a" / "b", load_scenario("paper_simulation"), error)
    saved = json.loads((out / "summary.json").read_text())
    assert saved["status"] == "failed" and saved["reason"] == "ValueError: boom"
    lines = saved["traceback"].splitlines()
    assert lines[0] == "Traceback (most recent call last):"
    assert lines[1].startswith("  File ") and lines[-1] == "ValueError: boom"
    assert saved["files"] == ["scenario.yaml"]


@pytest.mark.parametrize("summary_text", [None, '{"my": "own json"}'])
def test_files_of_its_names_that_no_summary_lists_are_refused_without_force(
        tmp_path, capsys, summary_text):
    (tmp_path / "events.csv").write_text("uav,time,gamma\n")
    if summary_text:
        (tmp_path / "summary.json").write_text(summary_text)
    with pytest.raises(FolderError, match="--force"):
        prepare_folder(tmp_path)
    assert main(["run", "paper_simulation", "--out", str(tmp_path)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "events.csv" in err and "--force" in err and "Traceback" not in err
    assert (tmp_path / "events.csv").read_text() == "uav,time,gamma\n"
    assert main(["run", "paper_simulation", "--out", str(tmp_path), "--force",
                 "--no-figures"]) == 0
    assert counts_in(tmp_path) == [18, 19, 12]


def test_run_scenario_refuses_files_of_its_names_that_no_summary_lists_unless_forced(
        tmp_path):
    """run_scenario prepares its folder itself (`prepare_folder`), before the run: a file of
    the project's names that no summary lists is refused, and replaced with force."""
    (tmp_path / "table1.md").write_text("mine")
    scenario = load_scenario("paper_simulation", overrides=NO_FIGURES)
    with pytest.raises(FolderError, match="table1.md"):
        run_scenario(scenario, tmp_path)
    assert [p.name for p in tmp_path.iterdir()] == ["table1.md"]
    outcome = run_scenario(scenario, tmp_path, force=True)
    assert not (tmp_path / "table1.md").exists()
    assert counts_in(tmp_path) == outcome.summary["broadcasts"]


def test_the_version_and_the_provenance_of_a_run(tmp_path, capsys):
    version = importlib.metadata.version("stcpf-drake")
    assert stcpf_drake.__version__ == version
    with pytest.raises(SystemExit):
        main(["--version"])
    assert capsys.readouterr().out.split() == [
        "stcpf-drake", version, "(drake", importlib.metadata.version("drake") + ")"]
    before = datetime.datetime.now(datetime.timezone.utc).replace(microsecond=0)
    argv = ["run", "paper_simulation", "--out", str(tmp_path), "--no-figures"]
    assert main(argv) == 0
    saved = json.loads((tmp_path / "summary.json").read_text())["provenance"]
    assert saved["stcpf_drake"] == version
    assert saved["drake"] == importlib.metadata.version("drake")
    assert before <= datetime.datetime.fromisoformat(saved["date"])
    assert saved["command"] == "stcpf-drake " + " ".join(argv)
    checkout = Path(stcpf_drake.__file__).resolve().parent.parent
    if (checkout / ".git").exists():
        head = subprocess.run(["git", "-C", str(checkout), "rev-parse", "HEAD"],
                              capture_output=True, text=True).stdout.strip()
        assert saved["git_commit"] == head and isinstance(saved["git_dirty"], bool)


def test_a_reloaded_run_has_the_same_values_and_summary(tmp_path):
    """load_outcome gives back the Run written, field by field, and the continuous reference
    beside it, of which the summary holds the final gamma and disagreement; summary.json
    holds the scenario of scenario.yaml, laid out one key a line, two spaces a level."""
    outcome = run_scenario(load_scenario("paper_simulation"), tmp_path)
    loaded = load_outcome(tmp_path)
    text = (tmp_path / "summary.json").read_text()
    saved = json.loads(text)
    assert loaded.summary == saved and text == json.dumps(saved, indent=2) + "\n"
    assert summary(loaded.run) == {key: saved[key] for key in summary(loaded.run)}
    assert_same_run(loaded.run, outcome.run)
    assert_same_run(loaded.reference, outcome.reference)
    assert saved["continuous_reference"] == {
        "final_gamma": list(loaded.reference.series["gamma"][:, -1]),
        "max_disagreement": max_disagreement(loaded.reference)}
    assert saved["scenario"] == yaml_load(data=(tmp_path / "scenario.yaml").read_text())


def test_a_continuous_run_reads_back_without_broadcasts_or_a_reference(tmp_path):
    """A run of the continuous protocol (3) has no broadcasts (None, not an empty list) and
    is its own continuous protocol: no reference is solved beside it, none is read back."""
    scenario = load_scenario("continuous", overrides={"duration": "8.0", **NO_FIGURES})
    outcome = run_scenario(scenario, tmp_path)
    loaded = load_outcome(tmp_path)
    assert loaded.summary["broadcasts"] == [None] * 3
    assert outcome.reference is None and loaded.reference is None
    assert "continuous_reference" not in loaded.summary
    assert_same_run(loaded.run, outcome.run)


def test_a_reloaded_transport_run_gives_the_same_transport_figures(tmp_path):
    """A transport run read back: the same Run (its physics too) and transport figures;
    table1.md gives the summary's Table I, cable_events.csv the run's switches (none);
    no continuous reference where the scenario asks for none."""
    scenario = load_scenario("paper_experiment", overrides=SHORT_TRANSPORT)
    outcome = run_scenario(scenario, tmp_path)
    loaded = load_outcome(tmp_path)
    run = loaded.run
    saved = json.loads((tmp_path / "summary.json").read_text())
    assert_same_run(run, outcome.run)
    assert outcome.reference is None and loaded.reference is None
    assert_table_one((tmp_path / "table1.md").read_text(), saved["transport"]["table_I"])
    with open(tmp_path / "cable_events.csv") as f:
        reader = csv.DictReader(f)
        assert list(reader) == [] and reader.fieldnames == ["time", "cable", "taut"]
    assert json.loads(json.dumps(transport_summary(run))) == saved["transport"]
    assert summary(run) == {key: saved[key] for key in summary(run)}
    written = {p.name for p in tmp_path.iterdir()}
    assert written <= set(OUTPUT_FILES) and sorted(written - {"summary.json"}) == saved["files"]


def test_a_transport_on_the_dynamic_law_keeps_its_results(tmp_path, capsys):
    """The dynamic law runs on its witness only: after its flight no other trigger check
    is made (it would be refused as a bad scenario, losing the run's files); the run's
    results are written, with no broadcasts by check."""
    sets = [f"{key}={value}" for key, value in SHORT_TRANSPORT.items()]
    sets.append("coordination.trigger=!Dynamic {}")
    assert main(["run", "paper_experiment", "--out", str(tmp_path), "--no-figures"]
                + [arg for value in sets for arg in ("--set", value)]) == 0
    assert "broadcasts by trigger check" not in capsys.readouterr().out
    saved = json.loads((tmp_path / "summary.json").read_text())
    assert saved["status"] == "completed" and "broadcasts_by_check" not in saved
    assert saved["broadcasts"] == [len(b) for b in load_run(tmp_path).broadcasts]


def test_a_transport_with_a_cable_break_keeps_its_results(tmp_path, capsys):
    """The checks after the flight (the other trigger check, the continuous reference)
    take the coordination alone: a cable break, which needs cables, is left out of them,
    not refused after the flight as a bad scenario (which lost the run's files); the
    command line says when the cable broke."""
    sets = [f"{key}={value}" for key, value in SHORT_TRANSPORT.items()]
    sets.append("faults.cable_breaks=[{cable: 1, at: 2.0}]")
    assert main(["run", "paper_experiment", "--out", str(tmp_path), "--no-figures"]
                + [arg for value in sets for arg in ("--set", value)]) == 0
    assert "cable breaks: cable 1 at t = 2.000 s" in capsys.readouterr().out
    run = load_run(tmp_path)
    assert run.status == "completed"
    assert list(run.physics["cable_broken_at"][:1]) == [2.0]
    by_check = json.loads((tmp_path / "summary.json").read_text())["broadcasts_by_check"]
    assert by_check["witness"] == [len(b) for b in run.broadcasts]
    assert len(by_check["control_tick"]) == 3


@pytest.mark.parametrize("scenario, overrides", [("paper_simulation", {}),
                                                 ("paper_experiment", SHORT_TRANSPORT)],
                         ids=["coordination", "transport"])
def test_plot_redraws_the_same_figures_from_the_files(tmp_path, capsys, scenario, overrides):
    run_scenario(load_scenario(scenario, overrides=overrides), tmp_path)
    pngs = {p.name: p.read_bytes() for p in tmp_path.glob("*.png")}
    assert len(pngs) == len(COORDINATION_FIGURES if scenario == "paper_simulation"
                            else TRANSPORT_FIGURES)
    for name in pngs:
        (tmp_path / name).unlink()
    assert main(["plot", str(tmp_path)]) == 0
    assert {p.name: p.read_bytes() for p in tmp_path.glob("*.png")} == pngs


def test_plot_adds_the_figures_of_a_run_without_them_to_its_list_of_files(tmp_path):
    assert main(["run", "paper_simulation", "--out", str(tmp_path), "--no-figures"]) == 0
    assert main(["plot", str(tmp_path)]) == 0
    listed = json.loads((tmp_path / "summary.json").read_text())["files"]
    assert {"fig4_gamma.png", "fig5_broadcasts.png"} <= set(listed)
    assert listed == sorted(p.name for p in tmp_path.iterdir() if p.name != "summary.json")


def test_match_events_pairs_nearest_times_and_leaves_extras_out():
    ia, ib = match_events(np.array([1.0, 2.0, 3.0]), np.array([0.2, 1.05, 2.0, 2.9, 7.0]))
    assert ia.tolist() == [0, 1, 2] and ib.tolist() == [1, 2, 3]
    ia, ib = match_events(np.array([1.0]), np.array([]))
    assert len(ia) == len(ib) == 0


def test_compare_a_run_with_itself_shows_no_difference(tmp_path, capsys):
    run_scenario(load_scenario("paper_simulation"), tmp_path)
    run = load_run(tmp_path)
    c = compare_runs(run, run)
    assert c["scenario"] == []
    for row, n in zip(c["uavs"], counts_in(tmp_path)):
        assert row["broadcasts"] == [n, n]
        assert row["events"] == {"matched": n, "unmatched_a": 0, "unmatched_b": 0,
                                 "max_dt": 0.0, "median_dt": 0.0}
    assert c["final_gamma"] == [0.0] * 3 and c["max_gamma_difference"] == [0.0] * 3
    assert main(["compare", str(tmp_path), str(tmp_path)]) == 0
    assert "scenario keys that differ: none" in capsys.readouterr().out


def test_compare_names_a_changed_variant_by_its_tag_and_its_keys_by_path():
    a = load_scenario("paper_simulation")
    b = load_scenario("paper_simulation", overrides={"coordination": "!Periodic {period: 0.2}"})
    differences = scenario_differences(SimpleNamespace(scenario=a), SimpleNamespace(scenario=b))
    assert ("coordination", "!SelfTriggered", "!Periodic") in differences
    assert ("coordination.period", None, 0.2) in differences
    assert ("coordination.trigger.alpha", 0.5, None) in differences
    assert not any(key.endswith("_tag") or key == "coordination.k" for key, _, _ in differences)


def test_compare_two_variants_reports_their_counts_and_differences(tmp_path, capsys):
    a, b = tmp_path / "a", tmp_path / "b"
    assert main(["run", "paper_simulation", "--out", str(a), "--no-figures"]) == 0
    assert main(["run", "paper_simulation", "--out", str(b), "--no-figures",
                 "--set", "coordination.trigger.alpha=0.4"]) == 0
    capsys.readouterr()
    assert main(["compare", str(a), str(b)]) == 0
    text = capsys.readouterr().out
    assert "coordination.trigger.alpha: 0.5 -> 0.4" in text
    c = compare_runs(load_run(a), load_run(b))
    assert compare_runs(a, str(b)) == c             # folders are read as load_run reads them
    assert [row["broadcasts"] for row in c["uavs"]] == [list(p) for p in zip(counts_in(a),
                                                                            counts_in(b))]
    for row in c["uavs"]:
        e = row["events"]
        assert e["matched"] + e["unmatched_a"] == row["broadcasts"][0]
        assert e["matched"] + e["unmatched_b"] == row["broadcasts"][1]
    first, second = (json.loads((f / "summary.json").read_text())["final_gamma"] for f in (a, b))
    assert c["final_gamma"] == [y - x for x, y in zip(first, second)]
    assert all(m >= abs(f) for m, f in zip(c["max_gamma_difference"], c["final_gamma"]))
    lines = text.splitlines()
    header = next(i for i, line in enumerate(lines) if line.startswith("UAV"))
    for line, (na, nb) in zip(lines[header + 1:header + 4], zip(counts_in(a), counts_in(b))):
        assert line.split()[1:4] == [str(na), str(nb), f"{nb - na:+d}"]


@pytest.mark.parametrize("command", [["plot"], ["compare", "."]])
def test_plot_and_compare_of_a_folder_without_a_run_say_so(tmp_path, capsys, command):
    assert main(command[:1] + [str(tmp_path)] + command[1:]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "holds no complete run" in err and "Traceback" not in err


@pytest.mark.parametrize("command", [["plot"], ["compare", "."]])
def test_plot_and_compare_of_a_folder_that_does_not_exist_say_so(tmp_path, capsys, command):
    missing, file = tmp_path / "nope", tmp_path / "a_file"
    file.write_text("")
    for path, says in ((missing, "no such folder"), (file, "not a folder")):
        assert main(command[:1] + [str(path)] + command[1:]) == EXIT_BAD_INPUT
        err = capsys.readouterr().err
        assert f"{path}: {says}" in err and "summary.json" not in err
        assert "Traceback" not in err


def test_an_unexpected_error_in_a_run_is_a_failed_status_not_a_traceback(tmp_path, capsys,
                                                                        monkeypatch):
    import stcpf_drake.results as results

    def broken(*args, **kwargs):
        raise ZeroDivisionError("a fault inside the package")
    monkeypatch.setattr(results, "simulate", broken)
    assert main(["run", "paper_simulation", "--out", str(tmp_path)]) == EXIT_STOPPED
    err = capsys.readouterr().err
    assert "ZeroDivisionError: a fault inside the package" in err and "Traceback" not in err
    saved = json.loads((tmp_path / "summary.json").read_text())
    assert saved["status"] == "failed"
    assert saved["reason"] == "ZeroDivisionError: a fault inside the package"
    assert "Traceback" in saved["traceback"] and saved["provenance"]["command"]
    assert (tmp_path / "scenario.yaml").exists()
    with pytest.raises(FolderError, match="failed before it produced results"):
        load_run(tmp_path)
    monkeypatch.undo()
    assert main(["run", "paper_simulation", "--out", str(tmp_path), "--no-figures"]) == 0


def test_the_other_trigger_check_counts_what_the_paper_layout_counts():
    """The other check after a flight runs the coordination alone in the team layout with
    a log of two samples: the control tick's broadcasts of paper_experiment's team are those
    of the per-UAV systems with the full log, bit for bit."""
    scenario = load_scenario("paper_experiment")
    other = other_check(scenario)
    assert other.transport is None and other.team.layout == "team"
    assert other.coordination.check.name == "control_tick"
    paper = copy.deepcopy(other)
    paper.team.layout, paper.output.log_period = "per_uav", scenario.output.log_period
    cheap, full = simulate(other), simulate(paper)
    assert len(cheap.series["t"]) == 2 and len(full.series["t"]) > 3000
    for mine, theirs in zip(cheap.broadcasts, full.broadcasts):
        np.testing.assert_array_equal(mine, theirs)


def test_the_other_check_of_the_control_tick_is_the_witness():
    """other_check turns a control tick's check into the witness (and the witness into the
    control tick, above), and leaves the scenario it is given as it was."""
    scenario = load_scenario("paper_experiment",
                             overrides={"coordination.check": "!ControlTick {tick: 0.1}"})
    assert other_check(scenario).coordination.check.name == "witness"
    assert scenario.coordination.check.name == "control_tick"


def test_an_interrupted_run_is_summed_up_without_the_checks_of_a_whole_run():
    """A run stopped part way (Ctrl-C, here from its progress callback, which reports the
    run's times against its duration) gets neither the continuous reference nor the other
    trigger check, which are of a whole run."""
    reported = []

    def progress(t, duration):
        reported.append(duration)
        if t >= 1.0:
            raise KeyboardInterrupt
    scenario = load_scenario("paper_experiment", overrides={
        **SHORT_TRANSPORT, **NO_FIGURES, "output.compare_continuous": "true"})
    outcome = run_scenario(scenario, progress=progress)
    assert outcome.run.status == "interrupted" and 1.0 <= outcome.run.t_end < 1.1
    assert reported and set(reported) == {4.0}
    assert outcome.reference is None
    assert not {"continuous_reference", "broadcasts_by_check"} & set(outcome.summary)


def test_an_online_path_run_writes_its_copies_and_its_packets(tmp_path):
    """A path that arrives in flight, over a lossy network: the summary has each UAV's
    copies of the path's segments beside its broadcasts, and the packets as the run's
    packet log counts them; packets.csv parses back to that log."""
    scenario = load_scenario("online_path", overrides={
        **SHORT_TRANSPORT, **NO_FIGURES, "transport.path.online":
        "!Scheduled {known: 3, segments: [{points: 2, time: 0.2, to: [1]}]}"})
    outcome = run_scenario(scenario, tmp_path)
    run = load_run(tmp_path)
    saved = json.loads((tmp_path / "summary.json").read_text())
    copies = transport_summary(run)["online_path"]["copies_sent"]
    assert saved["segments_sent"] == copies and sum(copies) > 0
    assert saved["packets"] == packet_summary(run) and saved["packets"]["lost"] > 0
    text = (tmp_path / "packets.csv").read_text()
    assert text.endswith("\n") and not text.endswith("\n\n")
    header, *rows = csv.reader(io.StringIO(text))
    assert tuple(header) == COLUMNS
    assert np.array_equal([[float(v) for v in row] for row in rows], packet_log(outcome.run))


def test_the_replay_holds_the_flight(tmp_path):
    """With transport.meshcat the flight is recorded in Meshcat as it is flown: replay.html
    holds the commands that draw the plant's bodies, and their animation."""
    scenario = load_scenario("paper_experiment", overrides={
        "duration": "1.0", "team.start_times": "[0.2, 0.4, 0.6]", "transport.meshcat": "true",
        **NO_FIGURES})
    run_scenario(scenario, tmp_path)
    html = (tmp_path / "replay.html").read_text()
    commands = [base64.b64decode(data) for data in
                re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html)]
    assert any(b"/drake/visualizer/" in command for command in commands)
    assert any(b"set_animation" in command for command in commands)


def test_fig4_draws_the_continuous_reference_dashed_beside_the_run(paper_outcome):
    """Fig. 4's left panel: each UAV's gamma_i solid, and beside it, dashed, the continuous
    protocol's on the same team at its own times."""
    (name, make), _ = figures(paper_outcome)
    assert name == "fig4_gamma.png"
    fig = make()
    lines = fig.axes[0].get_lines()
    dashed = [line for line in lines if line.get_linestyle() == "--"]
    plt.close(fig)
    reference = paper_outcome.reference.series
    assert len(lines) == 6 and len(dashed) == 3
    for line, gamma in zip(dashed, reference["gamma"]):
        assert np.array_equal(line.get_xdata(), reference["t"])
        assert np.array_equal(line.get_ydata(), gamma)


def test_the_figures_are_pngs_at_120_dpi_whatever_matplotlibs_defaults(tmp_path, paper_outcome):
    """write_figures saves PNGs at 120 dpi, also where matplotlib is set to save another
    format and resolution by default."""
    with matplotlib.rc_context({"savefig.format": "svg", "savefig.dpi": 72}):
        assert write_figures(tmp_path, paper_outcome) == list(COORDINATION_FIGURES)
    for name in COORDINATION_FIGURES:
        with Image.open(tmp_path / name) as image:
            assert image.format == "PNG" and tuple(map(round, image.info["dpi"])) == (120, 120)


@pytest.fixture
def parent_stays(monkeypatch, tmp_path):
    """This process's pid. Should it call os._exit (only a forked process may), its test
    fails; so does it if a forked process comes back from what forked it to the test's end
    (there it exits)."""
    import os
    parent, real_exit, returned = os.getpid(), os._exit, tmp_path / "a forked process returned"

    def exit_forked(code):
        if os.getpid() == parent:
            pytest.fail("write_figures ended the process that called it")
        real_exit(code)
    monkeypatch.setattr(os, "_exit", exit_forked)
    yield parent
    if os.getpid() != parent:
        returned.touch()
        real_exit(0)
    assert not returned.exists()


def test_figures_drawn_beside_a_forked_process_are_those_of_one(tmp_path, paper_outcome,
                                                               monkeypatch, parent_stays):
    """write_figures with a forked process drawing every other figure writes the same
    bytes as one process drawing them all (one processor)."""
    forked, alone = tmp_path / "forked", tmp_path / "alone"
    forked.mkdir(), alone.mkdir()
    assert write_figures(forked, paper_outcome) == list(COORDINATION_FIGURES)
    monkeypatch.setattr("os.cpu_count", lambda: 1)
    assert write_figures(alone, paper_outcome) == list(COORDINATION_FIGURES)
    for name in COORDINATION_FIGURES:
        assert (forked / name).read_bytes() == (alone / name).read_bytes(), name


def test_a_figure_the_forked_process_fails_on_is_drawn_here_or_its_error_raised(
        tmp_path, monkeypatch, parent_stays):
    """The figure a forked process fails on is drawn by this one; one that fails here
    too raises its error here, as without the fork. The forked process exits either way."""
    import os
    import stcpf_drake.results as results
    parent = parent_stays

    def drawn(fails):
        def make():
            if fails(os.getpid()):
                raise RuntimeError("cannot draw")
            fig = plt.figure()
            plt.plot([0, 1])
            return fig
        return make
    monkeypatch.setattr("os.cpu_count", lambda: 2)
    monkeypatch.setattr(results, "figures", lambda outcome: [
        ("a.png", drawn(lambda pid: False)), ("b.png", drawn(lambda pid: pid != parent))])
    assert write_figures(tmp_path, None) == ["a.png", "b.png"]
    assert (tmp_path / "b.png").read_bytes()[:4] == b"\x89PNG"
    monkeypatch.setattr(results, "figures", lambda outcome: [
        ("a.png", drawn(lambda pid: False)), ("c.png", drawn(lambda pid: True))])
    with pytest.raises(RuntimeError, match="cannot draw"):
        write_figures(tmp_path, None)


@pytest.mark.parametrize("cpus", [2, 1, None])
def test_figures_are_split_between_two_processes_where_there_are_two_processors(
        tmp_path, monkeypatch, parent_stays, cpus):
    """Five figures: with two processors this process draws the first, third and fifth and a
    forked one the second and fourth (slowly), each once, all of them in the folder when
    write_figures returns, and the forked process exits (it returns to no caller); with
    one processor, or a count unknown, this process draws them all."""
    import os
    import time
    import stcpf_drake.results as results
    parent, names, drawn = parent_stays, [f"{c}.png" for c in "abcde"], tmp_path / "drawn"
    drawn.mkdir()
    (tmp_path / "figures").mkdir()

    def maker(name):
        def make():
            (drawn / f"{name} {os.getpid()}").touch()
            if os.getpid() != parent:
                time.sleep(0.3)
            fig = plt.figure()
            plt.plot([0, 1])
            return fig
        return make
    monkeypatch.setattr("os.cpu_count", lambda: cpus)
    monkeypatch.setattr(results, "figures", lambda outcome: [(n, maker(n)) for n in names])
    assert write_figures(tmp_path / "figures", None) == names
    assert all((tmp_path / "figures" / name).exists() for name in names)
    here = sorted(m.name.split()[0] for m in drawn.iterdir() if m.name.endswith(f" {parent}"))
    assert len(list(drawn.iterdir())) == 5
    assert here == (names[0::2] if cpus == 2 else names)


@pytest.mark.parametrize("case", ["the paper's", "another run", "continuous"])
def test_table_one_reads_back_as_the_summarys_rows(case):
    """Table I's markdown (of analysis.transport.table_one's rows): the summary's numbers,
    with the paper's columns and the note on its rows only for a run of the paper's whole
    experiment (160 s); the reduction left empty where there are no broadcasts to count
    (the continuous protocol's, here on the paper's team)."""
    counts = {"the paper's": (62, 54, 41), "another run": (7, 5, 3), "continuous": None}[case]
    run = SimpleNamespace(scenario=load_scenario("paper_experiment"),
                          t_end=100.0 if case == "another run" else 160.0,
                          broadcasts=[None] * 3 if counts is None else
                          [np.zeros((k, 2)) for k in counts])
    rows = table_one(run)
    assert (rows[0]["paper_row"] is not None) == (case != "another run")
    assert_table_one(table_one_markdown({"transport": {"table_I": rows}}), rows)


def test_cable_events_csv_reads_back_as_the_runs_switches():
    """cable_events.csv: its header, then a row per slack/taut switch, its time exact and
    the cable and its new mode as integers."""
    events = np.array([[0.1 + 0.2, 1.0, 0.0], [1.5, 3.0, 1.0], [2.0, 1.0, 1.0]])
    text = cable_events_csv(SimpleNamespace(physics={"cable_events": events}))
    assert text.endswith("\n") and not text.endswith("\n\n")
    reader = csv.DictReader(io.StringIO(text))
    rows = [(float(r["time"]), int(r["cable"]), int(r["taut"])) for r in reader]
    assert reader.fieldnames == ["time", "cable", "taut"]
    assert rows == [tuple(e) for e in events]
