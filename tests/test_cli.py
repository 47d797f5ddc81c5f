import contextlib
import csv
import io
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from stcpf_drake.cli import EXIT_BAD_INPUT, EXIT_STOPPED, Progress, main
from stcpf_drake.scenario import bundled_scenarios
from stcpf_drake.sweep import bundled_studies

SUMMARY_KEYS = {"broadcasts", "final_gamma", "max_disagreement", "min_inter_event", "tau_inf",
                "sim_time_s", "wall_time_s", "scenario", "status"}


def test_run_writes_every_output(tmp_path, capsys):
    out = tmp_path / "paper"
    assert main(["run", "paper_simulation", "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert SUMMARY_KEYS <= set(summary)
    assert summary["scenario"]["team"]["start_times"] == [2.0, 4.0, 7.0]
    with open(out / "events.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == sum(summary["broadcasts"])
    assert {int(r["uav"]) for r in rows} == {1, 2, 3}
    series = np.load(out / "timeseries.npz")
    for key in ("t", "gamma", "gamma_hat", "mu", "error", "threshold"):
        assert series[key].shape[-1] == series["t"].shape[0]
    assert (out / "fig4_gamma.png").stat().st_size > 10_000
    assert (out / "fig5_broadcasts.png").stat().st_size > 5_000
    printed = capsys.readouterr().out
    assert "18 / 19 / 12" in printed
    assert printed.startswith(f"completed: 30 s simulated, Simulator wall time "
                              f"{summary['wall_time_s']:.3f} s (its advance alone)\n")


def test_the_progress_names_its_clock_the_elapsed_time():
    """The progress counts the wall time since the run began (its build included), which
    is not the Simulator's wall time the summary gives: it says `elapsed`."""
    stream = io.StringIO()
    stream.isatty = lambda: True          # redrawn at once, as on a terminal
    progress = Progress(stream, every=0.0)
    time.sleep(0.15)
    progress(12.0, 30.0)
    line = stream.getvalue().lstrip("\r")
    assert line.startswith("  t =    12.00 / 30 s  ( 40.0 %)  elapsed ")
    assert float(line.split("elapsed")[1].split()[0]) >= 0.1 and "wall" not in line


def test_the_progress_writes_to_the_stderr_of_when_it_is_made():
    """A default Progress writes to sys.stderr as it is when the run starts, so a caller
    that redirects stderr (or a test harness that closed the one of its import) gets the
    lines."""
    stream = io.StringIO()
    stream.isatty = lambda: True
    with contextlib.redirect_stderr(stream):
        progress = Progress(every=0.0)
        time.sleep(0.15)
        progress(3.0, 30.0)
    assert stream.getvalue().startswith("\r  t =     3.00 / 30 s")


def test_bad_scenario_exits_with_the_key_and_runs_nothing(tmp_path, capsys):
    out = tmp_path / "never"
    assert main(["run", "paper_simulation", "--out", str(out),
                 "--set", "coordination.k=-1"]) == EXIT_BAD_INPUT
    assert "coordination.k" in capsys.readouterr().err
    assert not out.exists()


def test_chattering_run_stops_with_a_message_and_keeps_its_results(tmp_path, capsys):
    out = tmp_path / "chatter"
    assert main(["run", "as_printed", "--out", str(out), "--no-figures"]) == EXIT_STOPPED
    assert "chattering" in capsys.readouterr().err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "stopped" and "UAV" in summary["reason"]
    assert summary["sim_time_s"] < 30.0


def test_a_transport_run_shows_no_drake_warning_about_deformable_contact(tmp_path):
    process = subprocess.run(
        [sys.executable, "-m", "stcpf_drake.cli", "run", "paper_experiment", "--out",
         str(tmp_path), "--no-figures", "--set", "duration=3.0",
         "--set", "team.start_times=[0.5, 1.0, 1.5]"], capture_output=True, text=True)
    assert process.returncode == 0, process.stderr
    assert "WARNING" not in process.stderr and "half spaces" not in process.stderr


def test_diagrams_of_a_scenario_of_ones_own(tmp_path, capsys):
    mine = tmp_path / "mine.yaml"
    mine.write_text("team: {start_times: [0.0, 1.0, 2.0, 3.0], "
                    "edges: [[1, 2], [2, 3], [3, 4]], layout: per_uav}\n")
    assert main(["diagrams", str(mine), "--out", str(tmp_path / "d")]) == 0
    top = (tmp_path / "d" / "mine.dot").read_text()
    assert "uav4" in top and "uav5" not in top
    assert (tmp_path / "d" / "mine_uav1.dot").read_text().startswith("digraph")
    mine.write_text(mine.read_text().replace("layout: per_uav", "layout: auto"))
    assert main(["diagrams", str(mine), "--out", str(tmp_path / "t")]) == 0   # 4 UAVs: team
    top = (tmp_path / "t" / "mine.dot").read_text()
    assert "uav1" not in top and "team" in top                 # one system: no inside
    assert not (tmp_path / "t" / "mine_inside.dot").exists()
    mine.write_text(mine.read_text() + "network: !Lossy {loss: 0.1}\n")
    assert main(["diagrams", str(mine), "--out", str(tmp_path / "l")]) == 0   # five systems
    assert (tmp_path / "l" / "mine_inside.dot").read_text().startswith("digraph")
    assert main(["diagrams", "no_such", "--out", str(tmp_path / "e")]) == EXIT_BAD_INPUT
    assert "bundled" in capsys.readouterr().err
    assert main(["diagrams", str(mine), "--out", str(mine)]) == EXIT_BAD_INPUT   # a file
    assert capsys.readouterr().err == (f"stcpf-drake: {mine} is a file, not a folder; give "
                                       "another --out\n")


def test_the_user_guide_names_every_bundled_scenario_and_study():
    guide = (Path(__file__).resolve().parent.parent / "docs" / "guide.md").read_text()
    bundled = guide[guide.index("Bundled scenarios"):].split("\n\n")[0]
    for name in bundled_scenarios() + list(bundled_studies()):
        assert f"`{name}`" in bundled, name


def test_a_large_teams_summary_is_printed_as_ranges(tmp_path, capsys):
    out = tmp_path / "big"
    assert main(["run", "paper_simulation", "--set", "team.generate.size=20", "--set",
                 "duration=8", "--no-figures", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    counts = summary["broadcasts"]
    assert (f"broadcasts: {sum(counts)} in all, {min(counts)} to {max(counts)} per UAV"
            in printed)
    assert f"mean {sum(summary['final_gamma']) / 20:.4f}" in printed
    assert "broadcasts per UAV" not in printed


@pytest.mark.parametrize("text", ["", "# nothing yet\n\n# still nothing\n"],
                         ids=["empty", "comments only"])
@pytest.mark.parametrize("command", ["run", "diagrams"])
def test_a_scenario_file_with_no_key_exits_2_and_runs_nothing(tmp_path, capsys, text, command):
    path = tmp_path / "empty.yaml"
    path.write_text(text)
    out = tmp_path / "never"
    assert main([command, str(path), "--out", str(out)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert f"bad scenario: {path}: " in err and "no key" in err
    assert "bundled scenario" in err and "at least one key" in err
    assert not out.exists()


def test_table_one_of_a_run_ended_before_a_uav_started_counts_nothing_for_it():
    """A run interrupted at 40 s, before UAV 3's start at 49.7 s: its row has no mission,
    no continuous broadcasts and no reduction (not a negative count), and the command's
    line says it had not started; the others are counted from their starts at 10 Hz."""
    import types
    from stcpf_drake.analysis.transport import table_one
    from stcpf_drake import load_scenario
    from stcpf_drake.cli import _table_one_entry
    scenario = load_scenario("paper_experiment")
    run = types.SimpleNamespace(scenario=scenario, t_end=40.0,
                                broadcasts=[np.array([38.0, 39.0]), np.array([]), np.array([])])
    rows = table_one(run)
    assert [r["continuous_10Hz"] for r in rows] == [27, 0, 0]      # 37.4 s to 40 s: 2.6 s
    assert [r["duration_s"] for r in rows] == pytest.approx([2.6, 0.0, 0.0])
    assert rows[0]["reduction"] == pytest.approx(1.0 - 2 / 27)
    assert rows[1]["reduction"] is None and rows[2]["reduction"] is None
    assert [_table_one_entry(r) for r in rows] == [
        "UAV 1 2 of 27 (92.6 % fewer)", "UAV 2 not started", "UAV 3 not started"]


@pytest.mark.parametrize("data, says", [
    ("", None),
    ("transport: {cable: {model: !Beads {}}}", None),
    ("transport: {cable: {model: !Beads {substeps: 1}}}",
     r"^cable bounce: the plant's step \(10 ms\) damps the payload's bounce on its cables "
     r"\(83 rad/s\) at 0\.4\d of critical, the rope's 0\.097; transport\.cable\.model\."
     r"substeps: null sub-steps the plant as the rope's damping needs$"),
    ("transport: {cable: {model: !Beads {substeps: 4}, damping_ratio: 0.0}}",
     r"^cable bounce: the plant's step \(2\.5 ms, 4 in each transport\.plant\.time_step\) "
     r".* the rope's 0\.000; more sub-steps \(transport\.cable\.model\.substeps\) damp it less$"),
    ("transport: {plant: {time_step: 0.02}}", None),
], ids=["massless", "beads", "one_step", "undamped", "coarse_massless"])
def test_the_run_says_where_its_steps_damp_the_bounce_and_what_damps_it_less(data, says):
    """`stcpf-drake run`'s cable bounce line: none at the defaults (a massless cable at
    10 ms, beads sub-stepped) nor for a massless cable at a coarse step (20 ms); beads in
    one step, or undamped in 4, name the sub-steps."""
    import re
    from stcpf_drake import load_scenario
    from stcpf_drake.cli import _bounce_line
    from stcpf_drake.physics.config import cable_bounce
    scenario = load_scenario("paper_experiment", data=data) if data else \
        load_scenario("paper_experiment")
    line = _bounce_line(cable_bounce(scenario.transport, scenario.n, scenario.duration))
    assert (line is None) if says is None else re.search(says, line), line
