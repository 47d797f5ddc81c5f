import csv
import json

import numpy as np

from stcpf_drake.cli import EXIT_BAD_INPUT, EXIT_STOPPED, main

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
    assert "18 / 19 / 12" in capsys.readouterr().out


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
