"""Bad input, injected faults, interruptions, determinism and open ports."""
import csv
import json
import math
import os
import select
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from exact_reference import solve, threshold_function
from test_laws import assert_same_events, reference
from stcpf_drake import load_scenario, simulate
from stcpf_drake.cli import EXIT_INTERRUPTED, main
from stcpf_drake.coordination.config import Continuous
from stcpf_drake.results import events_csv
from stcpf_drake.scenario import ScenarioError


def yaml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return ".nan" if math.isnan(v) else (".inf" if v == math.inf else
                                             "-.inf" if v == -math.inf else repr(v))
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(yaml_value(x) for x in v) + "]"
    if isinstance(v, dict):                  # a variant's tag, as yaml_load reads it: _tag
        tag = f"{v['_tag']} " if "_tag" in v else ""
        return tag + "{" + ", ".join(f"{k}: {yaml_value(x)}" for k, x in v.items()
                                     if k != "_tag") + "}"
    return str(v)


@st.composite
def valid_scenarios(draw):
    n = draw(st.integers(2, 6))
    order = draw(st.permutations(range(1, n + 1)))
    edges = {tuple(sorted((order[i], order[draw(st.integers(0, i - 1))]))) for i in range(1, n)}
    protocol = draw(st.sampled_from(["!SelfTriggered", "!SelfTriggered", "!Periodic",
                                     "!Continuous"]))
    coordination = {"_tag": protocol, "k": draw(st.floats(0.1, 2.0))}
    if protocol == "!Periodic":
        coordination["period"] = draw(st.floats(0.05, 0.5))
    elif protocol == "!SelfTriggered":
        coordination["trigger"] = draw(st.sampled_from([
            {"_tag": "!RestartingClock", "alpha": draw(st.floats(0.1, 2.0)),
             "beta": draw(st.floats(0.2, 4.0))},
            {"_tag": "!Seyboth", "c0": draw(st.floats(0.005, 0.1)),
             "c1": draw(st.floats(0.05, 1.0)), "rate": draw(st.floats(0.05, 1.0))}]))
    return {
        "duration": draw(st.floats(6.0, 10.0)),
        "team": {"start_times": [draw(st.floats(0.0, 5.0)) for _ in range(n)],
                 "edges": [list(e) for e in sorted(edges)]},
        "coordination": coordination,
        "output": {"compare_continuous": False, "figures": False},
    }


@settings(max_examples=12, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(valid_scenarios())
def test_random_valid_scenarios_run_as_the_exact_solution_does(data):
    """Random teams, graphs, start times, protocols and laws: each run completes, and its
    broadcasts and final gamma are the exact event-driven solution's
    (exact_reference.solve; the continuous protocol, which it does not solve, ends finite).
    Derandomized, so the examples are the same on every machine."""
    scenario = load_scenario(None, data=yaml_value(data))
    run = simulate(scenario)
    assert run.status == "completed", run.message
    if isinstance(scenario.coordination, Continuous):
        assert np.all(np.isfinite(run.final_gamma))
    else:
        assert_same_events(run, *reference(scenario))


BAD = {
    ("duration",): ["fast", -1.0, 0.0, math.nan, math.inf, [], {}],
    ("team", "start_times"): ["x", [], [math.nan, 1.0, 2.0], [-1.0, 0.0, 1.0], [1.0],
                              [0.5] * 1500, [1.0, 2.0, math.inf]],
    ("team", "edges"): [[], [[1]], [[1, 1], [1, 2], [2, 3]], [[1, 99], [1, 2], [2, 3]],
                        "edges", [[1, "b"], [2, 3]], [[1, 2]], [[1, 2.5], [2, 3]]],
    ("coordination", "protocol"): ["", "gossip", 3, []],
    ("coordination", "k"): ["big", 0.0, -1.0, math.nan, math.inf, [1.0]],
    ("coordination", "trigger", "law"): ["x", 1, ""],
    ("coordination", "trigger", "c0"): [0.1],
    ("coordination", "period"): [0.1],
    ("network", "delay"): [0.1],
    ("coordination", "trigger", "alpha"): [0.0, -1.0, math.nan, math.inf, "a"],
    ("coordination", "trigger", "beta"): [0.0, -2.0, math.nan],
    ("coordination", "chattering", "max_rate"): [0.0, -5.0, math.nan],
    ("simulator", "accuracy"): [0.0, -1e-6, math.nan, "tight"],
    ("output", "log_period"): [-1.0, math.nan],
    ("durationn",): [30.0],
    ("coordination", "trigerr"): [{}],
}


@settings(max_examples=80, deadline=None)
@given(st.sampled_from(sorted(BAD, key=str)).flatmap(
    lambda key: st.tuples(st.just(key), st.sampled_from(BAD[key]))))
def test_mutated_scenarios_give_a_validation_error(mutation):
    key, value = mutation
    data = {"duration": 30.0, "team": {"start_times": [2.0, 4.0, 7.0], "edges": [[1, 2], [2, 3]]},
            "coordination": {"k": 0.5, "trigger": {"alpha": 0.5, "beta": 2.0}}}
    node = data
    for part in key[:-1]:
        node = node.setdefault(part, {})
    node[key[-1]] = value
    with pytest.raises(ScenarioError):
        load_scenario(None, data=yaml_value(data))


def test_radio_failure_leaves_the_others_in_consensus():
    scenario = load_scenario("paper_simulation", data="faults: {radio_failures: [{uav: 3, at: 12.0}]}")
    run = simulate(scenario)
    assert run.status == "completed"
    assert np.all(run.broadcasts[2][:, 0] < 12.0)               # UAV 3 sent nothing after
    assert np.sum(run.broadcasts[0][:, 0] > 12.0) > 2           # the others went on
    gamma = run.series["gamma"]
    assert abs(gamma[0, -1] - gamma[1, -1]) < 0.1


def test_a_very_late_start_still_matches_the_exact_solution():
    scenario = load_scenario("paper_simulation", data="team: {start_times: [2.0, 4.0, 25.0]}")
    run = simulate(scenario)
    exact, gamma = solve([2.0, 4.0, 25.0], [(1, 2), (2, 3)], 0.5, 30.0,
                         threshold_function("restarting_clock"))
    for got, want in zip(run.broadcasts, exact):
        np.testing.assert_allclose(got, np.array(want), atol=1e-6)
    np.testing.assert_allclose(run.final_gamma, gamma, atol=1e-6)


HANGING = """
duration: 5.0
team: {start_times: [4.0, 4.5, 4.9]}
output: {log_period: 0.02, compare_continuous: false, figures: false}
transport: {payload: {start: hanging}, path: {start_altitude: 20.0},
            wind: {mean: [0.0, 0.0, 0.0], gust_intensity: 0.0}}
"""


def test_a_broken_cable_is_reported_and_the_others_carry_the_payload():
    scenario = load_scenario("paper_experiment", data=HANGING
                             + "faults: {cable_breaks: [{cable: 1, at: 2.0}]}")
    run = simulate(scenario)
    assert run.status == "completed"
    p = run.physics
    assert p["cable_broken_at"][0] == pytest.approx(2.0)
    after = p["t"] > 2.0
    assert np.all(p["tension"][0, after] == 0.0)
    assert p["tension"][1:, after].mean() > p["tension"][1:, ~after].mean()


def test_a_cable_break_can_stop_the_run():
    scenario = load_scenario("paper_experiment", data=HANGING
                             + "faults: {cable_breaks: [{cable: 2, at: 1.5}], on_cable_break: stop}")
    run = simulate(scenario)
    assert run.status == "failed" and "cable 2 broke at t = 1.500" in run.message
    assert run.t_end == pytest.approx(1.5)


def first_progress(process, timeout: float = 60.0) -> bytes:
    """The run's stderr up to its first progress line (about 5 s into its advance): from
    then on it is under way, however fast or loaded the machine."""
    seen, deadline = b"", time.monotonic() + timeout
    while b"elapsed" not in seen:
        ready, _, _ = select.select([process.stderr], [], [], max(0.0, deadline - time.monotonic()))
        chunk = os.read(process.stderr.fileno(), 4096) if ready else b""
        assert chunk, f"no progress from the run: {seen.decode()[-2000:]}"
        seen += chunk
    return seen


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_an_interrupted_run_saves_what_it_has(tmp_path, sig):
    """A run of 120 s of as_printed_dwell (some 16 s of advance) signalled once it reports
    progress."""
    out = tmp_path / "cut"
    process = subprocess.Popen(
        [sys.executable, "-m", "stcpf_drake.cli", "run", "as_printed_dwell", "--out", str(out),
         "--no-figures", "--set", "duration=120"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    before = first_progress(process)
    process.send_signal(sig)
    _, err = process.communicate(timeout=60)
    assert process.returncode == EXIT_INTERRUPTED, (before + err).decode()[-2000:]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and 0 < summary["sim_time_s"] < 120.0
    with open(out / "events.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == sum(summary["broadcasts"])
    assert not list(out.glob(".*partial"))


def test_same_scenario_same_events_bit_for_bit_from_the_api_and_the_cli(tmp_path):
    scenario = load_scenario("paper_experiment", data=HANGING.replace(
        "gust_intensity: 0.0", "gust_intensity: 0.5, seed: 3"))
    first, second = simulate(scenario), simulate(scenario)
    assert events_csv(first) == events_csv(second)
    np.testing.assert_array_equal(first.physics["uav_position"], second.physics["uav_position"])
    path = tmp_path / "s.yaml"
    path.write_text(scenario.to_yaml())
    assert main(["run", str(path), "--out", str(tmp_path / "cli"), "--no-figures"]) == 0
    assert (tmp_path / "cli" / "events.csv").read_text() == events_csv(first)


def listening_sockets() -> int:
    """The TCP sockets this process listens on (the machine's others, such as a notebook
    kernel in another test worker, are not counted)."""
    mine = set()
    for fd in os.listdir("/proc/self/fd"):
        try:
            target = os.readlink(f"/proc/self/fd/{fd}")
        except OSError:
            continue
        if target.startswith("socket:["):
            mine.add(target[len("socket:["):-1])
    count = 0
    for name in ("/proc/net/tcp", "/proc/net/tcp6"):
        if os.path.exists(name):
            with open(name) as f:
                count += sum(1 for line in f.readlines()[1:]
                             if line.split()[3] == "0A" and line.split()[9] in mine)
    return count


def test_a_run_without_visualisation_opens_no_port():
    before = listening_sockets()
    simulate(load_scenario("paper_experiment", data=HANGING))
    assert listening_sockets() == before


def test_an_error_inside_a_run_is_a_failed_run_with_everything_saved(tmp_path, capsys,
                                                                      monkeypatch):
    """Any system raising in the middle of a run (here the consensus law, at t > 5 s):
    status `failed` with the message, exit 3, no traceback, and the broadcasts and the log
    up to then saved."""
    from stcpf_drake.coordination import ConsensusLaw
    calc = ConsensusLaw._calc_flow

    def failing(self, context):
        if context.get_time() > 5.0:
            raise ValueError("a fault injected into the consensus law")
        return calc(self, context)
    monkeypatch.setattr(ConsensusLaw, "_calc_flow", failing)
    run = simulate(load_scenario("paper_simulation"))
    assert run.status == "failed" and "a fault injected into the consensus law" in run.message
    assert 5.0 < run.t_end < 6.0 and run.series["t"][-1] <= run.t_end
    assert sum(len(b) for b in run.broadcasts) > 3
    out = tmp_path / "failed"
    assert main(["run", "paper_simulation", "--out", str(out)]) == 3
    err = capsys.readouterr().err
    assert "Traceback" not in err and "a fault injected into the consensus law" in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed" and "injected" in summary["reason"]
    with open(out / "events.csv") as f:
        assert len(list(csv.DictReader(f))) == sum(summary["broadcasts"]) > 3
    series = np.load(out / "timeseries.npz")
    assert 5.0 < series["t"][-1] < 6.0
