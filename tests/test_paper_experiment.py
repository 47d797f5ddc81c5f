"""Section V end to end, from the command line: the whole 160 s paper_experiment, and a
team of six."""
import json
import subprocess
import sys
import types

import numpy as np
import pytest

from stcpf_drake import load_scenario
from stcpf_drake.analysis.transport import drift_on_the_ground, paper_table_one
from stcpf_drake.physics import resting_height


pytestmark = pytest.mark.slow


def run_from_the_command_line(name, out):
    """`stcpf-drake run NAME --out OUT` as a user types it; its summary.json."""
    done = subprocess.run([sys.executable, "-m", "stcpf_drake.cli", "run", name, "--out",
                           str(out)], capture_output=True, text=True)
    assert done.returncode == 0 and "Traceback" not in done.stderr, done.stderr[-3000:]
    return types.SimpleNamespace(summary=json.loads((out / "summary.json").read_text()))


@pytest.fixture(scope="module")
def experiment(tmp_path_factory):
    out = tmp_path_factory.mktemp("experiment")
    return run_from_the_command_line("paper_experiment", out), out


def test_the_payload_lifts_off_and_the_team_finishes_by_160_s(experiment):
    outcome, _ = experiment
    tr = outcome.summary["transport"]
    assert outcome.summary["status"] == "completed"
    assert 37.4 < tr["lift_off_time_s"] < 70.0
    assert all(t is not None and t <= 160.0 for t in tr["finish_time_s"])
    assert np.linalg.norm(tr["payload_final_position"][:2]) > 5.0      # it travelled
    assert tr["cable_tension_min_N"] >= 0.0                            # no cable pushes


def test_the_payload_stays_where_it_was_put_until_the_cables_pull(experiment):
    """The whole run's physics: on the ground, while no cable pulls it with 0.5 N, the
    payload moves less than 1 cm in the wind, all the way to the lift-off."""
    outcome, out = experiment
    physics = dict(np.load(out / "physics.npz"))
    moved, samples = drift_on_the_ground(physics, resting_height(load_scenario(
        "paper_experiment").transport))
    assert samples * 0.05 > 50.0                         # slack for 50 s of the 54.6 s
    assert moved < 0.01


def test_it_follows_the_path_in_formation(experiment):
    tr = experiment[0].summary["transport"]
    assert max(tr["path_following_error_m"]["rms"]) < 0.5
    assert max(tr["formation_error_m"]["rms"]) < 0.2


def test_the_readme_figures_of_section_v(experiment):
    """The README's table of `stcpf-drake run paper_experiment`, to its printed digits."""
    outcome, _ = experiment
    tr = outcome.summary["transport"]
    assert outcome.summary["broadcasts"] == [59, 73, 33]
    assert outcome.summary["broadcasts_by_check"]["control_tick"] == [63, 74, 41]
    assert tr["lift_off_time_s"] == pytest.approx(54.65, abs=0.01)
    assert max(tr["finish_time_s"]) == pytest.approx(152.25, abs=0.01)
    np.testing.assert_allclose(tr["path_following_error_m"]["max"], [0.74, 0.76, 0.73],
                               atol=0.005)
    np.testing.assert_allclose(tr["path_following_error_m"]["rms"], [0.16, 0.17, 0.16],
                               atol=0.005)
    np.testing.assert_allclose(tr["formation_error_m"]["max"], [0.17, 0.19, 0.16], atol=0.005)
    np.testing.assert_allclose(tr["formation_error_m"]["rms"], [0.04, 0.055, 0.04], atol=0.005)
    assert tr["cable_tension_max_N"] == pytest.approx(23.7, abs=0.05)


def test_broadcasts_are_cut_by_more_than_90_percent(experiment):
    outcome, out = experiment
    rows = outcome.summary["transport"]["table_I"]
    assert all(r["reduction"] > 0.9 and r["continuous_10Hz"] > 1000 for r in rows)
    by_check = outcome.summary["broadcasts_by_check"]
    assert set(by_check) == {"witness", "control_tick"}
    assert json.loads((out / "summary.json").read_text())["broadcasts"] == by_check["witness"]
    for name in ("physics.npz", "cable_events.csv", "table1.md", "events.csv"):
        assert (out / name).exists()


def test_table_one_pairs_each_uav_with_the_paper_row_of_its_own_duration(experiment):
    outcome, out = experiment
    rows = outcome.summary["transport"]["table_I"]
    assert [r["paper_row"] for r in rows] == [3, 2, 1]
    for r in rows:       # the printed durations are 160 s minus the starts, to 0.05 s
        assert abs(r["paper_duration_s"] - r["duration_s"]) < 0.051
    assert "| 1 | 122.6 |" in (out / "table1.md").read_text()
    assert "paper's row 3: 62" in "".join(
        f"paper's row {r['paper_row']}: {r['paper_broadcasts']}" for r in rows)


@pytest.mark.parametrize("name, overrides", [
    ("paper_experiment", {"duration": "60"}),                # not the whole experiment
    ("paper_experiment", {"team.start_times": "[37.4, 43.5, 49.8]"}),
    ("transport_six", {})])
def test_the_paper_column_is_left_out_where_the_paper_does_not_apply(name, overrides):
    assert paper_table_one(load_scenario(name, overrides=overrides)) is None


def test_six_uavs_lift_a_payload_sized_to_the_team(tmp_path):
    """The README's figures of `stcpf-drake run transport_six` (140 s)."""
    assert len(load_scenario("transport_six").transport.formation) == 6
    outcome = run_from_the_command_line("transport_six", tmp_path)
    tr = outcome.summary["transport"]
    assert outcome.summary["status"] == "completed"
    assert outcome.summary["broadcasts"] == [74, 79, 71, 85, 71, 59]
    assert tr["lift_off_time_s"] == pytest.approx(11.8, abs=0.01)
    assert max(tr["finish_time_s"]) == pytest.approx(108.85, abs=0.01)
    assert max(tr["path_following_error_m"]["max"]) == pytest.approx(0.68, abs=0.005)
    assert max(tr["formation_error_m"]["max"]) == pytest.approx(0.23, abs=0.005)
    assert tr["cable_tension_min_N"] >= 0.0
    assert tr["cable_tension_max_N"] == pytest.approx(41.3, abs=0.05)
    assert all(r["paper_row"] is None for r in tr["table_I"])
    assert "paper" not in (tmp_path / "table1.md").read_text()


def test_the_six_uav_rings_events_drift_from_the_exact_solution_only_as_it_converges():
    """transport_six's coordination against the exact event-driven solution: equal up to
    round-off at first (5e-12 s over the first 10 s, measured), then the crossings grow
    shallower as the team converges and a few ulps move them further (4e-6 s by 60 s,
    measured), as the README says."""
    from exact_reference import solve, threshold_function
    from stcpf_drake import simulate
    from stcpf_drake.results import coordination_alone
    scenario = coordination_alone(load_scenario("transport_six", overrides={"duration": "60"}))
    run = simulate(scenario)
    exact, _ = solve(scenario.team.start_times, scenario.team.edges, scenario.coordination.k,
                     scenario.duration, threshold_function("restarting_clock"))
    drift = {}
    for ours, theirs in zip(run.broadcasts, exact):
        theirs = np.asarray(theirs)
        for k in range(min(len(ours), len(theirs))):
            window = int(theirs[k, 0] // 10)
            drift[window] = max(drift.get(window, 0.0), abs(ours[k, 0] - theirs[k, 0]))
        early = theirs[theirs[:, 0] < 40.0, 0]
        np.testing.assert_allclose(ours[:len(early), 0], early, atol=1e-6, rtol=0)
    print("largest drift from the exact solution per 10 s:",
          ", ".join(f"{10 * w}-{10 * w + 10} s {d:.1e} s" for w, d in sorted(drift.items())))
    assert drift[0] < 1e-10
    assert drift[3] < 1e-6 and drift[5] < 1e-4
