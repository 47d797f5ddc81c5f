"""The two layouts of the same Diagram, one sub-diagram per UAV or one for the team,
give the same events; and both give the exact solution's."""
import numpy as np
import pytest

from exact_reference import solve, threshold_of
from stcpf_drake import ScenarioError, load_scenario, simulate
from stcpf_drake.builder import build
from stcpf_drake.coordination.kernels import COMPILE_FROM_LINKS
from stcpf_drake.results import continuous_run
from stcpf_drake.simulation import advance, make_simulator


def team(seed: int, size: int, extra: dict | None = None, duration: float = 10.0):
    rng = np.random.default_rng(seed)
    return load_scenario("paper_simulation", data=(
        f"duration: {duration}\nteam: {{generate: {{size: {size}, graph: random_geometric, "
        f"radius: {rng.uniform(0.45, 0.6):.3f}, seed: {seed}, "
        f"start_spread: {min(4.0, duration - 1.0)}}}}}\n"
        "output: {compare_continuous: false, log_period: 0.1}\n"), overrides=extra)


def both(scenario):
    runs = {}
    for layout in ("per_uav", "team"):
        variant = load_scenario(None, data=scenario.to_yaml(),
                                overrides={"team.layout": layout})
        assert variant.n == scenario.n and variant.team.layout == layout
        runs[layout] = simulate(variant)
        assert runs[layout].status == "completed", runs[layout].message
    return runs["per_uav"], runs["team"]


def assert_same(a, b, tol=1e-9):
    for i, (x, y) in enumerate(zip(a.broadcasts, b.broadcasts), start=1):
        assert len(x) == len(y), f"UAV {i}: {len(x)} against {len(y)} broadcasts"
        np.testing.assert_allclose(x, y, atol=tol, rtol=0, err_msg=f"UAV {i}")
    np.testing.assert_allclose(a.final_gamma, b.final_gamma, atol=tol)


VARIANTS = {
    "ideal": {},
    "lossy": {"network": "!Lossy {delay: 0.1, jitter: 0.05, loss: 0.2, seed: 3}"},
    "dwell": {"coordination.trigger": "!AsPrinted", "coordination.dwell": "0.05"},
    "dynamic": {"coordination.trigger": "!Dynamic"},
}


@pytest.mark.parametrize("variant", sorted(VARIANTS))
@pytest.mark.parametrize("size, seed", [(8, 1), (14, 2), (30, 3)])
def test_both_layouts_give_the_same_events(variant, size, seed):
    if variant == "dynamic" and size > 14:
        pytest.skip("the dynamic law's witnesses are watched at every step: slow at 30")
    per_uav, team_layout = both(team(seed, size, VARIANTS[variant],
                                     duration=5.0 if size < 30 else 3.0))
    assert_same(per_uav, team_layout)


@pytest.mark.parametrize("size, seed", [(5, 4), (9, 5), (12, 6)])
def test_both_layouts_give_the_exact_events(size, seed):
    scenario = team(seed, size)
    events, gamma = solve(scenario.team.start_times, scenario.team.edges,
                          scenario.coordination.k, scenario.duration,
                          threshold_of(scenario.coordination.trigger))
    for run in both(scenario):
        for got, want in zip(run.broadcasts, events):
            want = np.array(want)
            assert len(got) == len(want)
            np.testing.assert_allclose(got, want, atol=1e-9, rtol=0)
        np.testing.assert_allclose(run.final_gamma, gamma, atol=1e-9)


def test_a_compiled_continuous_team_integrates_the_closed_form():
    """A ring of 20 UAVs (40 links: the compiled kernels) under continuous communication,
    eq. (3), in the team layout: its gamma at every log sample is the closed form
    (`results.continuous_run`) to the integrator's accuracy. The ideal network's inbox
    holds no areas there (NaN), which the compiled kernels take as floats like the rest."""
    scenario = load_scenario("continuous", data=(
        "team: {generate: {size: 20, graph: ring}}\nduration: 12.0\n"
        "output: {compare_continuous: false, log_period: 0.1}"),
        overrides={"team.layout": "team"})
    assert 2 * len(scenario.graph().edges) >= COMPILE_FROM_LINKS
    run = simulate(scenario)
    assert run.status == "completed", run.message
    solved = continuous_run(scenario, run.series["t"]).series["gamma"]
    np.testing.assert_allclose(run.series["gamma"], solved, rtol=0, atol=1e-6)


@pytest.mark.slow
def test_a_hundred_uavs_broadcast_alike_in_both_layouts():
    """A ring of 100 UAVs over 10 s: the same broadcast counts in both layouts."""
    scenario = load_scenario("paper_simulation", data=(
        "duration: 10.0\nteam: {generate: {size: 100, graph: ring, seed: 25}}\n"
        "output: {compare_continuous: false, log_period: 0.1}\n"
        "simulator: {integration_scheme: runge_kutta2}"))
    per_uav, team_layout = both(scenario)
    assert [len(b) for b in per_uav.broadcasts] == [len(b) for b in team_layout.broadcasts]


def test_the_transport_flies_alike_in_both_layouts():
    """In the team layout the team's flight is one system of each kind (the desired paths,
    the path followers, the velocity trackers, the rotors), driven by the team's clocks:
    the same broadcasts and the same flight, bit for bit, as the per-UAV sub-diagrams,
    each holding those systems for a group of one (a UAV radio failing halfway
    included)."""
    scenario = load_scenario("paper_experiment", overrides={
        "duration": "56", "faults.radio_failures": "[{uav: 1, at: 53.0}]"})
    per_uav, team_layout = both(scenario)
    for x, y in zip(per_uav.broadcasts, team_layout.broadcasts):
        np.testing.assert_array_equal(x, y)
    assert len(per_uav.broadcasts[0]) and per_uav.broadcasts[0][-1, 0] < 53.0
    assert set(per_uav.physics) == set(team_layout.physics)
    for key, value in per_uav.physics.items():
        np.testing.assert_array_equal(value, team_layout.physics[key], err_msg=key)
    from stcpf_drake import build
    built = build(load_scenario(None, data=scenario.to_yaml(), overrides={"team.layout": "team"}))
    names = {system.get_name() for system in built.diagram.GetSystems()}
    assert {"desired_path", "path_follower", "velocity_tracker", "rotors", "uav_states"} <= names
    assert not {"uav1", "uav2", "uav3", "gamma_split"} & names
    tracker = built.diagram.GetSubsystemByName("velocity_tracker")
    assert tracker.GetInputPort("uav_state").size() == 13 * scenario.n


def test_what_a_layout_cannot_do_is_refused():
    with pytest.raises(ScenarioError, match="team.layout"):
        load_scenario("paper_simulation", overrides={"team.layout": "teams"})
    with pytest.raises(ScenarioError, match="output.log_period"):
        load_scenario("paper_simulation", data="team: {generate: {size: 200, graph: ring}}")


@pytest.mark.parametrize("layout", ["per_uav", "team"])
def test_gamma_rate_is_the_derivative_of_gamma(layout):
    """`gamma_rate` (what a path follower takes as its set point's speed) is d gamma_i/dt of
    the `gamma` the same state gives, eq. (2): between two events gamma_i is a quadratic in
    t, so a central difference of it over +-h is its derivative to round-off; 0 before a
    UAV starts. Checked at several instants of paper_simulation, UAVs before and after their
    starts."""
    scenario = load_scenario("paper_simulation", overrides={"team.layout": layout})
    built = build(scenario)
    simulator = make_simulator(built)
    members = built.coordination.members
    checked = 0
    for t in (1.0, 3.1, 5.37, 9.9, 14.2, 27.5):
        advance(simulator, built, t)
        context = simulator.get_context().Clone()
        rows = []
        for shift in (-1e-4, 0.0, 1e-4):
            context.SetTime(t + shift)
            rows.append([np.concatenate([
                np.atleast_1d(member.get_gamma_output_port().Eval(
                    member.GetMyContextFromRoot(context))) for member in members]),
                np.concatenate([np.atleast_1d(member.get_gamma_rate_output_port().Eval(
                    member.GetMyContextFromRoot(context))) for member in members])])
        (before, _), (_, rate), (after, _) = rows
        started = t >= np.array(scenario.team.start_times)
        np.testing.assert_allclose(rate, (after - before) / 2e-4, rtol=0, atol=1e-7)
        assert np.all(rate[~started] == 0.0) and np.all(rate[started] > 0.5)
        checked += started.sum()
    assert checked >= 12
