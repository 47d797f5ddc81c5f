"""Threshold laws of the user's (coordination.triggers.ThresholdLaw), chosen by import path
or given as a class: the restarting clock written as one gives the built-in's events; a
state-dependent law after Dimarogonas, Frazzoli & Johansson 2012 gives the events of the
independent event-driven solution (exact_reference.solve); the search on a law known by
its values cannot step over a crossing its bound allows; bad laws get clear answers."""
import math

import numpy as np
import pytest

import user_laws
from exact_reference import random_connected_edges, solve
from stcpf_drake import ScenarioError, load_scenario, simulate
from stcpf_drake.cli import EXIT_BAD_INPUT, main
from stcpf_drake.coordination.config import OwnLaw
from stcpf_drake.coordination.triggers import march_bounded, scan

QUIET = {"output.compare_continuous": "false"}


def with_law(law: str, params: str, base="paper_simulation", **overrides):
    return load_scenario(base, data=f'coordination: {{trigger: !OwnLaw {{law: "{law}", '
                         f'params: {params}}}}}', overrides={**QUIET, **overrides})


def max_gap(got, want) -> float:
    assert [len(b) for b in got] == [len(b) for b in want]
    return max(float(np.abs(np.asarray(g) - np.asarray(w)).max()) for g, w in zip(got, want))


@pytest.mark.parametrize("law", ["user_laws:RestartingClock", "user_laws:RestartingClockScanned"])
@pytest.mark.parametrize("layout", ["per_uav", "team"])
def test_the_restarting_clock_as_a_user_law_gives_the_builtins_events(law, layout):
    """By its values and a bound on its rate (`march_bounded`), or by a scan at 1 ms: the
    same broadcasts (t_k and gamma_i(t_k)) as the closed-form march, within 1e-9."""
    builtin = simulate(load_scenario("paper_simulation", overrides={
        **QUIET, "team.layout": layout}))
    user = simulate(with_law(law, "{alpha: 0.5, beta: 2.0}", **{"team.layout": layout}))
    assert builtin.status == user.status == "completed", user.message
    assert [len(b) for b in builtin.broadcasts] == [18, 19, 12]
    assert max_gap(user.broadcasts, builtin.broadcasts) < 1e-9
    np.testing.assert_allclose(user.final_gamma, builtin.final_gamma, atol=1e-9)
    # the analysis evaluates the user's law as the built-in's
    np.testing.assert_allclose(user.series["threshold"], builtin.series["threshold"],
                               atol=1e-9, equal_nan=True)


def test_a_user_law_on_a_random_team_with_a_dwell():
    rng = np.random.default_rng(7)
    n = 6
    starts = np.round(np.sort(rng.uniform(0.0, 4.0, n)), 3).tolist()
    team = (f"duration: 12.0\nteam: {{start_times: {starts}, "
            f"edges: {random_connected_edges(rng, n)}, layout: team}}\n"
            "coordination: {k: 0.9, trigger: {alpha: 0.7, beta: 1.5}, dwell: 0.2}\n")
    builtin = simulate(load_scenario(None, data=team, overrides=QUIET))
    user = simulate(load_scenario(None, data=team, overrides={
        **QUIET, "coordination.trigger": '!OwnLaw {law: "user_laws:RestartingClock"}',
        "coordination.trigger.params": "{alpha: 0.7, beta: 1.5}"}))
    assert user.status == "completed", user.message
    assert max_gap(user.broadcasts, builtin.broadcasts) < 1e-9


def mixed_reference(scenario, c0, sigma):
    return solve(scenario.team.start_times, scenario.team.edges, scenario.coordination.k,
                 scenario.duration, lambda t, tk, lii, z: c0 + sigma * np.abs(z), sees=True)


@pytest.mark.parametrize("layout", ["per_uav", "team"])
def test_a_state_dependent_law_matches_the_independent_solution(layout):
    """c0 + sigma |z_i|, z_i = sum_j (gamma-hat_i - gamma-hat_j) from the packets UAV i
    holds: it jumps when a packet comes, and where that makes |e_i| exceed it at once
    UAV i broadcasts at that instant (10 such pairs on the paper's team)."""
    scenario = with_law("user_laws:Mixed", "{c0: 0.01, sigma: 0.2}", **{"team.layout": layout})
    run = simulate(scenario)
    assert run.status == "completed", run.message
    events, gamma = mixed_reference(scenario, 0.01, 0.2)
    assert [len(e) for e in events] == [26, 22, 16]
    assert max_gap(run.broadcasts, events) < 1e-9
    np.testing.assert_allclose(run.final_gamma, gamma, atol=1e-9)
    times = [b[:, 0] for b in run.broadcasts]
    together = sum(int(np.isin(times[i], times[j]).sum()) for i, j in ((0, 1), (1, 2)))
    assert together == 10
    # the threshold it logged is c0 + sigma |z_i|, z_i = -mu_i / k (eq. 4) from the log
    s = run.series
    sent = ~np.isnan(s["threshold"])
    want = 0.01 + 0.2 * np.abs(s["mu"]) / scenario.coordination.k
    np.testing.assert_allclose(s["threshold"][sent], want[sent], rtol=1e-9, atol=1e-12)
    for i, start in enumerate(scenario.team.start_times):        # NaN until a first packet
        assert sent[i, s["t"] > start + 1e-6].all() and not sent[i, s["t"] < start].any()


def test_a_law_class_given_from_python():
    """The class itself, defined here, in place of an import path: the run's scenario
    then names it by its path, and the events are those of the module's law."""

    class Local(user_laws.Mixed):
        pass

    scenario = load_scenario("paper_simulation", overrides={**QUIET, "duration": "12"})
    scenario.coordination.trigger = OwnLaw(law=Local, params={"c0": 0.01, "sigma": 0.2})
    run = simulate(scenario)
    assert run.status == "completed", run.message
    assert scenario.coordination.trigger.law.endswith(":test_a_law_class_given_from_python"
                                                      ".<locals>.Local")
    by_path = simulate(with_law("user_laws:Mixed", "{c0: 0.01, sigma: 0.2}", duration="12"))
    assert max_gap(run.broadcasts, by_path.broadcasts) == 0.0


class Notch:
    """1 - depth * a triangle of half-width `width` about `at`: steepest slope
    depth / width."""

    def __init__(self, at=0.5013, width=0.01, depth=0.9):
        self.at, self.width, self.depth = at, width, depth

    def __call__(self, s):
        return 1.0 - self.depth * max(0.0, 1.0 - abs(s - self.at) / self.width)


def test_the_bounded_search_cannot_step_over_a_narrow_crossing():
    """|e_i| = 0.15 (mu = 0) meets the notch only within 0.56 ms of its tip: the search on
    the rate bound -depth / width finds the first crossing to round-off; a scan whose
    step (4 ms) is wider than the crossing misses it, as documented."""
    notch = Notch()
    root = notch.at - notch.width * (1.0 - 0.85 / notch.depth)     # 1 - 0.9 (1 - u) = 0.15
    s, crossed = march_bounded(notch, -notch.depth / notch.width, 0.0, 0.0, 0.15, 0.0, 0.0,
                               1.0, 100_000)
    assert crossed and 0.0 <= s - root < 1e-12
    s, crossed = scan(notch, 4e-3, 0.0, 0.0, 0.15, 0.0, 0.0, 1.0, 100_000)
    assert crossed and s == math.inf
    # with e_i quadratic (mu = -0.3 + 0.4 t from e = 0.05 at t = 0)
    s, crossed = march_bounded(notch, -notch.depth / notch.width, 0.0, 0.0, 0.05, -0.3, 0.4,
                               1.0, 100_000)
    gap = lambda x: notch(x) - abs(0.05 + 0.3 * x - 0.2 * x * x)      # noqa: E731
    grid = np.linspace(0.0, s - 1e-12, 200_001)
    assert crossed and gap(s) <= 0.0 and min(gap(x) for x in grid) > 0.0


@pytest.mark.parametrize("coordination, key, words", [
    ('trigger: !OwnLaw {law: "no_such_module:Law"}', "coordination.trigger.law",
     "no_such_module"),
    ('trigger: !OwnLaw {law: "user_laws:Absent"}', "coordination.trigger.law",
     "has no 'Absent'"),
    ('trigger: !OwnLaw {law: "user_laws:NoThreshold", params: {c0: 1}}',
     "coordination.trigger.law", "no method threshold"),
    ('trigger: !OwnLaw {law: "math:pi"}', "coordination.trigger.law", "not a class"),
    ('trigger: !OwnLaw {law: "user_laws:Mixed", params: {c0: 0.01, sigma: 0.2, sigam: 1}}',
     "coordination.trigger.params.sigam", "its parameters are: c0, sigma"),
    ('trigger: !OwnLaw {law: "user_laws:Mixed", params: {c0: 0.01}}',
     "coordination.trigger.params.sigma", "missing"),
    ('trigger: !OwnLaw {law: "user_laws:Mixed", params: {c0: 0.01, sigma: abc}}',
     "coordination.trigger.params.sigma", "expected a number"),
    ('trigger: !Seyboth {params: {c0: 0.1}}', "coordination.trigger.params",
     "params is a key of the own law"),
    ('trigger: !OwnLaw {law: "user_laws:Mixed", params: {c0: 0.01, sigma: 0.2}}, '
     'check: !ControlTick {}', "coordination.check", "witness only"),
    ('trigger: !OwnLaw {law: magic}', "coordination.trigger.law", '"module:Class"'),
])
def test_a_bad_law_is_a_scenario_error_naming_the_key(coordination, key, words, tmp_path,
                                                      capsys):
    with pytest.raises(ScenarioError) as error:
        load_scenario("paper_simulation", data=f"coordination: {{{coordination}}}")
    assert str(error.value).split(" = ")[0].split(": ")[-1] == key or \
        f"{key}:" in str(error.value), str(error.value)
    assert words in str(error.value)
    path = tmp_path / "bad.yaml"
    path.write_text(f"coordination: {{{coordination}}}\n")
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == EXIT_BAD_INPUT
    assert key in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("law, says", [("Raises", "raised ZeroDivisionError in threshold"),
                                       ("NaNAfter", "gave NaN in threshold")])
def test_a_law_that_fails_during_a_run_fails_it_naming_the_law_and_the_time(law, says):
    """The run ends `failed` where the law first failed, with the log and broadcasts up to
    then; the message names the law, the UAV and the time it was asked for."""
    run = simulate(with_law(f"user_laws:{law}", "{after: 6.5}"))
    assert run.status == "failed"
    assert f"the trigger law user_laws:{law} {says}(t = " in run.message
    asked = float(run.message.split("(t = ")[1].split(" s)")[0])
    assert asked > 6.5 and 6.0 < run.t_end <= asked
    assert f"at t = {run.t_end:.9f} s" in run.message
    assert run.series["t"][-1] == pytest.approx(run.t_end, abs=1e-6)
    assert sum(len(b) for b in run.broadcasts) > 10
    assert np.all(run.broadcasts[0][:, 0] <= run.t_end)


def test_a_user_law_checked_on_the_control_tick():
    """Eq. (5) evaluated every tick, as the experiment ran it: the user's restarting clock
    sends what the built-in sends, and one that gives NaN fails the run at that tick."""
    tick = {"coordination.check": "!ControlTick"}
    builtin = simulate(load_scenario("paper_simulation", overrides={**QUIET, **tick}))
    user = simulate(with_law("user_laws:RestartingClock", "{alpha: 0.5, beta: 2.0}", **tick))
    assert user.status == "completed" and max_gap(user.broadcasts, builtin.broadcasts) == 0.0
    failed = simulate(with_law("user_laws:NaNAfter", "{after: 5.0}", **tick))
    assert failed.status == "failed"
    assert "the trigger law user_laws:NaNAfter gave NaN for UAV 1 at t = 5.100000000 s" \
        in failed.message


def test_a_law_is_found_beside_the_scenario_file_that_names_it(tmp_path, monkeypatch):
    """A module next to the scenario file, the command run from elsewhere: the law is
    imported from the file's folder, and the run's scenario says where it looked."""
    folder = tmp_path / "study"
    folder.mkdir()
    (folder / "beside_laws.py").write_text(
        "import numpy as np\n\n\nclass Fixed:\n    def __init__(self, c0):\n"
        "        self.c0 = c0\n\n    def threshold(self, t, t_k, view):\n"
        "        return self.c0 + 0.0 * np.asarray(t)\n\n    def form(self, t_k, view):\n"
        "        return self.c0, 0.0, 0.0, 0.0\n")
    (folder / "mine.yaml").write_text(
        "duration: 10.0\ncoordination: {trigger: !OwnLaw {law: \"beside_laws:Fixed\", "
        "params: {c0: 0.05}}}\noutput: {compare_continuous: false}\n")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    monkeypatch.setattr("sys.path", list(__import__("sys").path))
    scenario = load_scenario(folder / "mine.yaml")
    assert scenario.coordination.trigger.search_path == [str(folder.resolve())]
    fixed = simulate(scenario)
    seyboth = simulate(load_scenario("paper_simulation", overrides={
        **QUIET, "duration": "10", "coordination.trigger": "!Seyboth {c0: 0.05, c1: 0.0}"}))
    assert fixed.status == "completed" and max_gap(fixed.broadcasts, seyboth.broadcasts) == 0.0


def test_the_rate_bound_finds_a_crossing_narrower_than_the_scan_step():
    """A law whose threshold dips below zero for 0.4 ms half a second after each broadcast
    (user_laws.NarrowDip) must fire in every dip: each UAV broadcasts every 0.5 s (less
    the dip's lead, a few width) from its start to the end, 57 / 53 / 47 times in 30 s.
    Its bound on the rate lets the foresight march through the dip; scanned every 1 ms
    the same law misses most dips (51 / 9 / 47)."""
    width = 2e-4
    run = simulate(load_scenario("paper_simulation", data=(
        "coordination: {trigger: !OwnLaw {law: \"user_laws:NarrowDip\", params: "
        f"{{at: 0.5, width: {width}, floor: -0.5}}}}}}\noutput: {{compare_continuous: false}}")))
    assert run.status == "completed", run.message
    for start, events in zip(run.scenario.team.start_times, run.broadcasts):
        assert events[0, 0] == pytest.approx(start, abs=1e-9)
        assert len(events) == int((30.0 - start) / 0.5) + 1
        gaps = np.diff(events[:, 0])
        assert np.all((gaps > 0.5 - 2.0 * width) & (gaps < 0.5))
