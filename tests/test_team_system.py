"""The team layout's coordination on the ideal network as one system (TeamCoordination):
the events of the systems it replaces, of the exact solution, and of a fresh Context."""
import numpy as np
import pytest

from exact_reference import solve, threshold_of
from stcpf_drake import ScenarioError, load_scenario, simulate
from stcpf_drake.builder import build
from stcpf_drake.coordination import kernels
from stcpf_drake.coordination.team import TeamCoordination
from stcpf_drake.simulation import advance, make_simulator


def team(size: int, graph: str = "random_geometric", duration: float = 10.0, extra=None):
    """A team of `size` in the team layout: a ring, or the first connected random
    geometric graph from seed 3 at about the connectivity radius."""
    radius = f"radius: {1.6 * np.sqrt(np.log(size + 1) / size):.3f}, " \
        if graph == "random_geometric" else ""
    for seed in range(3, 100):
        try:
            return load_scenario("paper_simulation", data=(
                f"duration: {duration}\nteam: {{layout: team, generate: {{size: {size}, "
                f"graph: {graph}, {radius}seed: {seed}, start_spread: 4.0}}}}\n"
                "output: {compare_continuous: false, log_period: 0.1}\n"), overrides=extra)
        except ScenarioError:
            if graph != "random_geometric":
                raise
    raise AssertionError("no connected graph")


def test_the_team_layout_is_one_system_on_the_ideal_network():
    ideal = build(team(8))
    assert {s.get_name() for s in ideal.diagram.GetSystems()} == {"team", "telemetry", "log"}
    assert isinstance(ideal.diagram.GetSubsystemByName("team"), TeamCoordination)
    lossy = build(team(8, extra={"network": "!Lossy {loss: 0.1}"}))
    assert {s.get_name() for s in lossy.diagram.GetSystems()} == {
        "team", "network", "schedule", "telemetry", "log"}


@pytest.mark.parametrize("graph,size", [("ring", 40), ("random_geometric", 40)])
def test_one_system_gives_the_events_of_the_systems_apart(graph, size):
    """The one system (ideal network) against the clocks, broadcaster, consensus law and
    network apart (a lossy network that loses nothing and delivers at once): 40 UAVs,
    so the compiled kernels run."""
    one = simulate(team(size, graph))
    apart = simulate(team(size, graph, extra={"network": "!Lossy {loss: 0.0}"}))
    assert one.status == apart.status == "completed"
    assert sum(len(b) for b in one.broadcasts) > 5 * size
    for i, (a, b) in enumerate(zip(one.broadcasts, apart.broadcasts), start=1):
        assert len(a) == len(b), f"UAV {i}"
        np.testing.assert_allclose(a, b, atol=1e-9, rtol=0, err_msg=f"UAV {i}")


def test_the_team_system_matches_the_exact_solution():
    scenario = team(12, duration=12.0)
    run = simulate(scenario)
    c = scenario.coordination
    events, gamma = solve(scenario.team.start_times, scenario.team.edges, c.k,
                          scenario.duration, threshold_of(c.trigger))
    for i, (got, want) in enumerate(zip(run.broadcasts, events), start=1):
        want = np.array(want).reshape(-1, 2)
        assert len(got) == len(want), f"UAV {i}"
        np.testing.assert_allclose(got, want, atol=1e-8, rtol=0, err_msg=f"UAV {i}")
    np.testing.assert_allclose(run.final_gamma, gamma, atol=1e-8)


def test_a_fresh_context_is_a_fresh_run():
    """Everything that changes lives in the Context: a second Simulator on the same
    Diagram, and the first one run again from a fresh Context, give the same events."""
    built = build(team(10))
    first = make_simulator(built)
    advance(first, built, 6.0)
    once = built.coordination.broadcasts(first.get_context())
    second = make_simulator(built)
    advance(second, built, 6.0)
    again = built.coordination.broadcasts(second.get_context())
    assert sum(len(b) for b in once) > 30
    for a, b in zip(once, again):
        np.testing.assert_array_equal(a, b)


def test_a_period_of_5_ms_broadcasts_every_5_ms():
    run = simulate(load_scenario("periodic", overrides={
        "team.layout": "team", "coordination.period": "0.005", "duration": "9.0"}))
    assert run.status == "completed", run.message
    for b, start in zip(run.broadcasts, run.scenario.team.start_times):
        assert b[0, 0] == pytest.approx(start, abs=1e-12)
        np.testing.assert_allclose(np.diff(b[:, 0]), 0.005, atol=1e-9)
        assert len(b) >= int((9.0 - start) / 0.005) - 1


def test_a_radio_that_fails_sends_nothing_more():
    run = simulate(team(8, extra={"faults.radio_failures": "[{uav: 3, at: 6.0}]"}))
    assert run.status == "completed"
    assert run.broadcasts[2][-1, 0] < 6.0 and len(run.broadcasts[2]) > 3
    assert max(b[-1, 0] for b in run.broadcasts) > 9.0


def test_a_broadcast_asks_the_law_at_most_three_times(monkeypatch):
    """The law's witness is evaluated at the end of the step that takes the event and at
    the midpoint where isolation fires it (`kernels.watch_min`), and the law once in the
    event (`kernels.team_due`): before the team's soonest foreseen broadcast the witness
    is the time left to it, read from the state."""
    calls = {"watch_min": 0, "team_due": 0}
    scenario = team(20)
    table = kernels.for_links(2 * len(scenario.team.edges))
    assert table is kernels.compiled_kernels()
    for name in calls:
        def call(*args, kernel=getattr(table, name), name=name):
            calls[name] += 1
            return kernel(*args)
        monkeypatch.setattr(table, name, call)
    run = simulate(scenario)
    broadcasts = sum(len(b) for b in run.broadcasts)
    assert broadcasts > 200 and calls["team_due"] <= broadcasts
    assert calls["watch_min"] + calls["team_due"] <= 3.05 * calls["team_due"], calls


def test_a_chattering_dwell_in_the_team_system_is_the_per_uav_one():
    """`as_printed_dwell`: the guard gives chattering UAVs a dwell inside the event, whose
    rows are foreseen again in the same update; the per-UAV systems give the same events."""
    runs = [simulate(load_scenario("as_printed_dwell", overrides={"team.layout": layout}))
            for layout in ("team", "per_uav")]
    assert all(run.status == "completed" for run in runs), [run.message for run in runs]
    assert any(at is not None for at in runs[0].dwell_imposed)
    assert runs[0].dwell_imposed == runs[1].dwell_imposed
    for mine, theirs in zip(runs[0].broadcasts, runs[1].broadcasts):
        assert len(mine) == len(theirs)
        np.testing.assert_allclose(mine, theirs, rtol=0, atol=1e-9)
