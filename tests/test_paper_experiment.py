"""Section V end to end, from the command line: the whole 160 s paper_experiment, and a
team of six, against the figures docs/paper.md prints, each within the range its
sensitivity to round-off needs (benchmarks/sensitivity.py)."""
import json
import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pytest

from stcpf_drake import load_scenario
from stcpf_drake.analysis.transport import drift_on_the_ground, paper_table_one
from stcpf_drake.physics import resting_height

SENSITIVITY = Path(__file__).resolve().parent.parent / "benchmarks" / "results" / \
    "sensitivity.json"
STEADY_AFTER_S = 5.0     # steady flight: this long after lift-off, as sensitivity.py counts it

# The printed figures, named as benchmarks/sensitivity.py names them: a number is exact
# (the coordination's events, which 1e-12 of perturbation does not move, and what follows
# from them alone), a pair (low, high) the range a run on any machine must fall in: the
# range `python benchmarks/sensitivity.py` measured over its 17 runs (each perturbed by
# 1e-12, or with numpy's or OpenBLAS's kernels of another CPU), widened on each side by its
# own width and by half the printed digit. test_the_accepted_ranges_cover_the_measured_ones
# holds them to the committed measurement.
SECTION_V = {
    "paper_experiment": {
        "broadcasts[1]": 59,
        "broadcasts[2]": 73,
        "broadcasts[3]": 33,
        "other check: broadcasts[1]": 63,
        "other check: broadcasts[2]": 74,
        "other check: broadcasts[3]": 41,
        "last_finish_time_s": 152.25,
        "lift_off_time_s": 54.66,
        "path_following_error_m.max[1]": (0.679, 0.690),
        "path_following_error_m.max[2]": (0.798, 0.809),
        "path_following_error_m.max[3]": (0.710, 0.721),
        "path_following_error_m.rms[1]": (0.1418, 0.1429),
        "path_following_error_m.rms[2]": (0.1666, 0.1677),
        "path_following_error_m.rms[3]": (0.1423, 0.1434),
        "formation_error_m.max[1]": (0.169, 0.180),
        "formation_error_m.max[2]": (0.181, 0.192),
        "formation_error_m.max[3]": (0.151, 0.162),
        "formation_error_m.rms[1]": (0.0470, 0.0481),
        "formation_error_m.rms[2]": (0.0623, 0.0634),
        "formation_error_m.rms[3]": (0.0461, 0.0472),
        "cable_tension_max_N": (57.73, 57.84),
        "cable_tension_mean_steady_N": (7.6254, 7.6265),
    },
    "transport_six": {
        "broadcasts before 60 s[1]": 30,
        "broadcasts before 60 s[2]": 38,
        "broadcasts before 60 s[3]": 33,
        "broadcasts before 60 s[4]": 41,
        "broadcasts before 60 s[5]": 30,
        "broadcasts before 60 s[6]": 27,
        "lift_off_time_s": 11.8,
        "last_finish_time_s": 108.85,
        "broadcasts[1]": (68, 80),
        "broadcasts[2]": (69, 90),
        "broadcasts[3]": (63, 81),
        "broadcasts[4]": (82, 88),
        "broadcasts[5]": (65, 77),
        "broadcasts[6]": (54, 66),
        "broadcasts, total": (422, 464),
        "path_following_error_m.max, largest": (0.683, 0.694),
        "formation_error_m.max, largest": (0.228, 0.239),
        "cable_tension_max_N": (71.79, 71.90),
        "cable_tension_mean_steady_N": (8.1474, 8.1486),
    },
}
EXACT_TO = 1e-9      # an exact figure read from a log sample or a float sum


def printed_figures(summary: dict, out: Path) -> dict[str, float]:
    """The figures of a run's folder, named as benchmarks/sensitivity.py names them."""
    tr = summary["transport"]
    figures = {"lift_off_time_s": tr["lift_off_time_s"],
               "last_finish_time_s": max(tr["finish_time_s"]),
               "cable_tension_max_N": tr["cable_tension_max_N"]}
    for label, counts in (("", summary["broadcasts"]),
                          ("other check: ", summary["broadcasts_by_check"]["control_tick"])):
        figures |= {f"{label}broadcasts[{i + 1}]": n for i, n in enumerate(counts)}
        figures[f"{label}broadcasts, total"] = sum(counts)
    events = np.loadtxt(out / "events.csv", delimiter=",", skiprows=1, ndmin=2)
    for i in range(len(summary["broadcasts"])):
        figures[f"broadcasts before 60 s[{i + 1}]"] = int(np.sum(
            (events[:, 0] == i + 1) & (events[:, 1] < 60.0)))
    for key in ("path_following_error_m", "formation_error_m"):
        for stat in ("max", "rms"):
            figures |= {f"{key}.{stat}[{i + 1}]": v for i, v in enumerate(tr[key][stat])}
            figures[f"{key}.{stat}, largest"] = max(tr[key][stat])
    physics = np.load(out / "physics.npz")
    steady = physics["t"] >= tr["lift_off_time_s"] + STEADY_AFTER_S
    figures["cable_tension_mean_steady_N"] = float(physics["tension"][:, steady].mean())
    return figures


def assert_printed(name: str, figures: dict[str, float]):
    wrong = {}
    for key, want in SECTION_V[name].items():
        got = figures[key]
        if isinstance(want, tuple):
            if not want[0] <= got <= want[1]:
                wrong[key] = (got, want)
        elif abs(got - want) > EXACT_TO:
            wrong[key] = (got, want)
    assert not wrong, f"{name}: figure: (this run, printed): {wrong}"


def test_the_accepted_ranges_cover_the_measured_ones():
    """Every range of SECTION_V holds the whole range benchmarks/sensitivity.py measured,
    and every figure held exact did not move there."""
    measured = json.loads(SENSITIVITY.read_text())["scenarios"]
    for name, figures in SECTION_V.items():
        for key, want in figures.items():
            m = measured[name]["figures"][key]
            if isinstance(want, tuple):
                assert want[0] <= m["min"] and m["max"] <= want[1], (name, key, m, want)
            else:
                assert m["spread"] == 0.0 and abs(m["shipped"] - want) <= EXACT_TO, \
                    (name, key, m, want)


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


@pytest.mark.slow
def test_the_payload_lifts_off_and_the_team_finishes_by_160_s(experiment):
    outcome, _ = experiment
    tr = outcome.summary["transport"]
    assert outcome.summary["status"] == "completed"
    assert 37.4 < tr["lift_off_time_s"] < 70.0
    assert all(t is not None and t <= 160.0 for t in tr["finish_time_s"])
    assert np.linalg.norm(tr["payload_final_position"][:2]) > 5.0      # it travelled
    assert tr["cable_tension_min_N"] >= 0.0                            # no cable pushes


@pytest.mark.slow
def test_the_payload_stays_where_it_was_put_until_the_cables_pull(experiment):
    """The whole run's physics: on the ground, while no cable pulls it with more than a
    rope's weight (1.37 N; hanging slack, each pulls it with about 0.5 N), the payload
    moves less than 1 cm in the wind, all the way to the lift-off."""
    outcome, out = experiment
    physics = dict(np.load(out / "physics.npz"))
    transport = load_scenario("paper_experiment").transport
    rope = transport.cable.density * 9.81 * transport.cable.initial_length
    moved, samples = drift_on_the_ground(physics, resting_height(transport), slack=rope)
    assert samples * 0.05 > 50.0                         # slack for 50 s of the 54.64 s
    assert moved < 0.01


@pytest.mark.slow
def test_it_follows_the_path_in_formation(experiment):
    tr = experiment[0].summary["transport"]
    assert max(tr["path_following_error_m"]["rms"]) < 0.5
    assert max(tr["formation_error_m"]["rms"]) < 0.2


@pytest.mark.slow
def test_the_printed_figures_of_section_v(experiment):
    """docs/paper.md's table of `stcpf-drake run paper_experiment`: the coordination's
    figures exact, the flight's within the range their sensitivity needs."""
    outcome, out = experiment
    assert_printed("paper_experiment", printed_figures(outcome.summary, out))


@pytest.mark.slow
def test_the_steady_cable_tension_is_the_static_share_of_the_payload(experiment):
    """In steady flight the N cables hold m g / N each, on average, and their own weight W:
    the payload hangs under the formation's centre, each cable from |r_i - r_mean| less the
    attachment's radius, out over its length, and a taut rope's pull at the payload holds
    m g / N up, at the UAV m g / N + W, their horizontal parts alike, its mean (the chord's)
    along its slant."""
    outcome, out = experiment
    scenario = load_scenario("paper_experiment")
    tr, physics = scenario.transport, np.load(out / "physics.npz")
    r = np.asarray(tr.formation)
    reach = np.linalg.norm((r - r.mean(axis=0))[:, :2], axis=1) - tr.payload.attach_radius
    L = tr.cable.initial_length
    share, rope = tr.payload.mass * 9.81 / len(r), tr.cable.density * 9.81 * L
    across = (share + rope / 2) * reach / np.sqrt(L ** 2 - reach ** 2)
    steady = physics["t"] >= outcome.summary["transport"]["lift_off_time_s"] + STEADY_AFTER_S
    for end, up in (("tension", share + rope), ("tension_payload", share)):
        static = np.hypot(across, up)
        each = physics[end][:, steady].mean(axis=1)
        assert each.mean() == pytest.approx(static.mean(), rel=0.01)      # the team's share


@pytest.mark.slow
def test_the_cables_split_the_load_as_newtons_law_for_the_payload_says(experiment):
    """How the load is shared follows from the payload's motion alone: at every 0.2 s of
    steady flight, m a = sum of the ropes' pulls along their chords, less half each rope's
    weight, + m g + the drag on the payload and half the drag on each cable (area
    |w - v| (w - v), and across the chord for a cable, in the gust field at the bodies);
    three chords, three pulls. Their mean at each payload attachment matches the tension
    the cables pulled with within 3 %; the horizontal drag on nearly vertical cables
    shifts 40 % of the load between them (5.2 to 8.5 N)."""
    from stcpf_drake.physics import GRAVITY, GustField
    from stcpf_drake.physics.aero import cable_drag_area
    outcome, out = experiment
    tr, physics = load_scenario("paper_experiment").transport, np.load(out / "physics.npz")
    t, x = physics["t"], physics["payload_position"]
    v = np.gradient(x, t, axis=1)
    a = np.gradient(v, t, axis=1)
    field, area = GustField.of(tr.wind), cable_drag_area(tr.wind, tr.cable)
    m, L = tr.payload.mass, tr.cable.initial_length
    W = tr.cable.density * GRAVITY * L
    steady = np.nonzero(t >= outcome.summary["transport"]["lift_off_time_s"]
                        + STEADY_AFTER_S)[0][::4]                 # every 0.2 s
    balanced = []
    for k in steady:
        relative = field.at(x[:, k], t[k]) - v[:, k]
        drag = tr.wind.payload_drag_area * np.linalg.norm(relative) * relative
        chords = physics["chain"][:, 0, :, k] - physics["chain"][:, 1, :, k]
        chords /= np.linalg.norm(chords, axis=1)[:, None]
        for i, e in enumerate(chords):
            flow = 0.5 * (field.at(physics["uav_position"][i, :, k], t[k]) + relative
                          - physics["uav_velocity"][i, :, k])     # at the cable's middle
            across = flow - (flow @ e) * e
            drag = drag + 0.5 * area * L * np.linalg.norm(across) * across
        pulls = np.linalg.solve(chords.T, m * a[:, k] + [0.0, 0.0, m * GRAVITY + 1.5 * W]
                                - drag)
        balanced.append(np.linalg.norm(pulls[:, None] * chords - [0.0, 0.0, W / 2], axis=1))
    pulled = physics["tension_payload"][:, steady].mean(axis=1)
    np.testing.assert_allclose(pulled, np.mean(balanced, axis=0), rtol=0.03)
    assert pulled.max() - pulled.min() > 0.3 * pulled.mean()


@pytest.mark.slow
def test_broadcasts_are_cut_by_more_than_90_percent(experiment):
    outcome, out = experiment
    rows = outcome.summary["transport"]["table_I"]
    assert all(r["reduction"] > 0.9 and r["continuous_10Hz"] > 1000 for r in rows)
    by_check = outcome.summary["broadcasts_by_check"]
    assert set(by_check) == {"witness", "control_tick"}
    assert json.loads((out / "summary.json").read_text())["broadcasts"] == by_check["witness"]
    for name in ("physics.npz", "cable_events.csv", "table1.md", "events.csv"):
        assert (out / name).exists()


@pytest.mark.slow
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


@pytest.mark.slow
def test_six_uavs_lift_a_payload_sized_to_the_team(tmp_path):
    """docs/paper.md's figures of `stcpf-drake run transport_six` (140 s): its broadcasts
    exact up to 60 s, and after that within the range their sensitivity needs."""
    assert len(load_scenario("transport_six").transport.formation) == 6
    outcome = run_from_the_command_line("transport_six", tmp_path)
    tr = outcome.summary["transport"]
    assert outcome.summary["status"] == "completed"
    assert_printed("transport_six", printed_figures(outcome.summary, tmp_path))
    assert tr["cable_tension_min_N"] >= 0.0
    assert all(r["paper_row"] is None for r in tr["table_I"])
    assert "paper" not in (tmp_path / "table1.md").read_text()


@pytest.mark.slow
def test_the_six_uav_rings_events_drift_from_the_exact_solution_only_as_it_converges():
    """transport_six's coordination against the exact event-driven solution: equal up to
    round-off at first (8e-14 s over the first 10 s, measured), then the crossings grow
    shallower as the team converges and a few ulps move them further (1.6e-9 s by 40 s,
    9e-8 s by 60 s, measured), as docs/paper.md says."""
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
        np.testing.assert_allclose(ours[:len(early), 0], early, atol=1e-7, rtol=0)
    print("largest drift from the exact solution per 10 s:",
          ", ".join(f"{10 * w}-{10 * w + 10} s {d:.1e} s" for w, d in sorted(drift.items())))
    assert drift[0] < 1e-11
    assert drift[3] < 1e-7 and drift[5] < 1e-5
