"""The Drake systems one at a time, on groups of one UAV and of several."""
import copy
import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from stcpf_drake import build_diagram, bundled_scenarios, load_scenario, simulate
from stcpf_drake.builder import build
from stcpf_drake.coordination import (BroadcastRecord, ConsensusLaw, ExponentialThreshold,
                                      IdealNetwork, MissionClocks, ThresholdTrigger,
                                      TriggeredBroadcaster, TriggerSchedule, make_groups)
from stcpf_drake.coordination.kernels import march
from stcpf_drake.coordination.flows import mu_area_at
from stcpf_drake.coordination.packet import AREA, ARRIVAL, ENTRY_SIZE
from stcpf_drake.graph import CommunicationGraph

WINDOW = 1e-8


def lone_uav(start: float):
    """A group of one UAV with no neighbours."""
    return make_groups(CommunicationGraph.from_edges(1, []), [start], "per_uav")[0]


def clock_and_broadcaster(mu, threshold, start=0.0, gamma0=None):
    """A UAV's clock and broadcaster under a constant mu (mu_affine = [mu, 0]), watched
    as a team of one."""
    group = lone_uav(start)
    builder = DiagramBuilder()
    mu_affine = builder.AddSystem(ConstantVectorSource([mu, 0.0]))
    since = builder.AddSystem(ConstantVectorSource([0.0]))
    area = builder.AddSystem(ConstantVectorSource([0.0]))      # the integral of mu to 0
    clock = builder.AddSystem(MissionClocks(group))
    broadcaster = builder.AddSystem(TriggeredBroadcaster(
        group, ThresholdTrigger(threshold), isolation=WINDOW))
    schedule = builder.AddSystem(TriggerSchedule(["uav1"]))
    for system in (clock, broadcaster):
        builder.Connect(mu_affine.get_output_port(), system.GetInputPort("mu_affine"))
        builder.Connect(since.get_output_port(), system.GetInputPort("mu_since"))
        builder.Connect(area.get_output_port(), system.GetInputPort("mu_area"))
    builder.Connect(clock.GetOutputPort("gamma"), broadcaster.GetInputPort("gamma"))
    for name in ("packets", "sampled_area"):
        builder.Connect(broadcaster.GetOutputPort(name), clock.GetInputPort(name))
    builder.Connect(broadcaster.GetOutputPort("next_broadcast"),
                    schedule.GetInputPort("uav1_next_broadcast"))
    builder.Connect(schedule.GetOutputPort("next_broadcast"),
                    broadcaster.GetInputPort("team_next_broadcast"))
    simulator = Simulator(builder.Build())
    context = simulator.get_mutable_context()
    context.SetAccuracy(1e-6)
    if gamma0 is not None:
        clock.set_initial_gamma(clock.GetMyMutableContextFromRoot(context), [gamma0])
    return simulator, clock, broadcaster


def test_trigger_times_match_the_analytic_crossing():
    """Constant mu: e = -mu tau after each broadcast, so every interval solves
    |mu| tau = a exp(-beta tau / 2); a plain AdvanceTo, no step hints."""
    mu, a, beta = -0.2, 0.5, 2.0
    threshold = ExponentialThreshold(alpha=a, beta=beta, l_ii=np.array([1.0]), restarting=True)
    simulator, _, broadcaster = clock_and_broadcaster(mu, threshold)
    simulator.AdvanceTo(10.0)
    events = broadcaster.broadcasts(broadcaster.GetMyContextFromRoot(simulator.get_context()))[0]
    lo, hi = 0.0, 10.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if abs(mu) * mid < a * math.exp(-beta * mid / 2) else (lo, mid)
    tau = 0.5 * (lo + hi)
    assert len(events) > 10
    np.testing.assert_allclose(np.diff(events[:, 0]), tau, atol=1e-9)
    np.testing.assert_allclose(events[:, 1], (1 + mu) * events[:, 0], atol=1e-9)


def test_error_keeps_its_precision_when_gamma_is_large():
    """gamma = 1e9: gamma-hat - gamma would carry errors of ulp(1e9) ~ 1e-7; e_i, reset
    anchored anew at every broadcast and evaluated from there, keeps full relative
    precision."""
    mu = 3e-9
    threshold = ExponentialThreshold(alpha=1.0, beta=1e-3, l_ii=np.array([1.0]), restarting=True)
    simulator, _, broadcaster = clock_and_broadcaster(mu, threshold, gamma0=1e9)
    simulator.AdvanceTo(2.5)
    sub = broadcaster.GetMyContextFromRoot(simulator.get_context())
    error = broadcaster.GetOutputPort("error").Eval(sub)[0]
    assert error == pytest.approx(-mu * 2.5, rel=1e-12)


def test_a_threshold_of_1e_13_is_met_where_foreseen():
    """Eq. (5) as printed at t ~ 28 s: a threshold of 4e-13 and |mu| = 1e-10. The error
    is of the threshold's size, so its round-off relative to e_i, not to gamma_i,
    decides: every broadcast lands where the foresight said, at the analytic crossing."""
    mu = 1e-10
    threshold = ExponentialThreshold(alpha=0.5, beta=2.0, l_ii=np.array([1.0]), restarting=False)
    simulator, _, broadcaster = clock_and_broadcaster(mu, threshold, start=28.0)
    simulator.AdvanceTo(28.2)
    events = broadcaster.broadcasts(broadcaster.GetMyContextFromRoot(simulator.get_context()))[0]
    assert len(events) > 5
    for t_prev, t_next in zip(events[:-1, 0], events[1:, 0]):
        # |mu| (t - t_prev) = 0.5 exp(-t) at t_next
        assert abs(mu * (t_next - t_prev) - 0.5 * math.exp(-t_next)) < 1e-6 * 0.5 * math.exp(-t_next)


def test_clock_waits_for_its_start_and_starts_exactly():
    """A lone UAV (no neighbours, so mu = 0): gamma holds at 0 until t_start = 1.3, then
    runs at rate 1 from exactly there, and the first packet is (0, 1.3, 1), under a
    plain AdvanceTo (the start's kink is in gamma's closed form)."""
    threshold = ExponentialThreshold(alpha=10.0, beta=0.1, l_ii=np.array([1.0]), restarting=True)
    simulator, clock, broadcaster = clock_and_broadcaster(0.0, threshold, start=1.3)
    context = simulator.get_mutable_context()
    gamma = clock.GetOutputPort("gamma")
    simulator.AdvanceTo(1.0)
    assert gamma.Eval(clock.GetMyContextFromRoot(context))[0] == 0.0
    assert clock.GetOutputPort("started").Eval(clock.GetMyContextFromRoot(context))[0] == 0.0
    simulator.AdvanceTo(3.0)
    assert gamma.Eval(clock.GetMyContextFromRoot(context))[0] == pytest.approx(1.7, abs=1e-12)
    packet = broadcaster.GetOutputPort("packets").Eval(broadcaster.GetMyContextFromRoot(context))
    np.testing.assert_allclose(packet, [0.0, 1.3, 1.0])


def test_ideal_network_delivers_the_neighbours_packets_to_each_group():
    graph = CommunicationGraph.from_edges(3, [[1, 2], [2, 3]])
    for layout in ("per_uav", "team"):
        groups = make_groups(graph, [0.0, 0.0, 0.0], layout)
        network = IdealNetwork(groups)
        context = network.CreateDefaultContext()
        packets = {j: [10.0 * j, j, 1.0] for j in (1, 2, 3)}
        for g in groups:
            network.GetInputPort(f"{g.name}_packets").FixValue(
                context, np.concatenate([packets[j] for j in g.uavs]))
            network.GetInputPort(f"{g.name}_estimate_area").FixValue(context, -0.5 * g.uavs)
        inbox = np.concatenate([network.GetOutputPort(f"{g.name}_inbox").Eval(context)
                                for g in groups]).reshape(-1, ENTRY_SIZE)
        # links in CSR order: 2->1, 1->2, 3->2, 2->3; the arrival is the packet's own t_k,
        # the area the sender's own
        np.testing.assert_array_equal(inbox[:, :3], [packets[2], packets[1], packets[3],
                                                     packets[2]])
        np.testing.assert_array_equal(inbox[:, ARRIVAL], [2.0, 1.0, 3.0, 2.0])
        np.testing.assert_array_equal(inbox[:, AREA], [-1.0, -0.5, -1.5, -1.0])


@pytest.mark.parametrize("layout", ["per_uav", "team"])
def test_consensus_law_is_minus_k_l_gamma_hat(layout):
    """mu = -k L gamma-hat (eq. 4) on a random graph, as a + b t, UAVs that have not sent
    counting as gamma-hat = 0."""
    rng = np.random.default_rng(3)
    graph = CommunicationGraph.generate(7, "random_geometric", radius=0.8, seed=2)
    groups = make_groups(graph, np.zeros(7), layout)
    packets = np.column_stack([rng.uniform(0, 5, 7), rng.uniform(0, 3, 7),
                               rng.integers(0, 3, 7)]).astype(float)
    t, k = 4.2, 0.7
    hat = np.where(packets[:, 2] > 0, packets[:, 0] + t - packets[:, 1], 0.0)
    expected = -k * graph.laplacian @ hat
    network = IdealNetwork(groups)
    net_context = network.CreateDefaultContext()
    for g in groups:
        network.GetInputPort(f"{g.name}_packets").FixValue(net_context, packets[g.uavs - 1].reshape(-1))
        network.GetInputPort(f"{g.name}_estimate_area").FixValue(net_context, np.zeros(g.n))
    got = []
    for g in groups:
        law = ConsensusLaw(g, k)
        context = law.CreateDefaultContext()
        law.GetInputPort("own_packets").FixValue(context, packets[g.uavs - 1].reshape(-1))
        law.GetInputPort("inbox").FixValue(
            context, network.GetOutputPort(f"{g.name}_inbox").Eval(net_context))
        coefficients = law.GetOutputPort("mu_affine").Eval(context).reshape(-1, 2)
        got.append(coefficients[:, 0] + coefficients[:, 1] * t)
    np.testing.assert_allclose(np.concatenate(got), expected, atol=1e-12)


def test_diagram_reads_like_the_paper():
    diagram = build_diagram(load_scenario("paper_simulation"))
    names = {s.get_name() for s in diagram.GetSystems()}
    assert {"uav1", "uav2", "uav3", "network", "schedule", "telemetry", "log"} <= names
    uav = diagram.GetSubsystemByName("uav2")
    assert {s.get_name() for s in uav.GetSystems()} == {"mission_clock", "broadcaster",
                                                         "consensus"}
    team = build_diagram(load_scenario("paper_simulation", overrides={"team.layout": "team"}))
    assert {s.get_name() for s in team.GetSystems()} == {"team", "telemetry", "log"}
    telemetry = team.GetSubsystemByName("telemetry")
    assert telemetry.get_input_port(0).get_name() == "team_gamma"


def test_auto_layout_follows_the_team_size():
    from stcpf_drake.builder import AUTO_TEAM_SIZE
    small = build(load_scenario("paper_simulation"))
    large = build(load_scenario("paper_simulation", data=(
        f"team: {{generate: {{size: {AUTO_TEAM_SIZE + 1}, graph: ring}}}}\n"
        "output: {log_period: 0.1}")))
    assert small.coordination.layout == "per_uav" and len(small.coordination.groups) == 3
    assert large.coordination.layout == "team" and len(large.coordination.groups) == 1


@pytest.mark.parametrize("smooth", [True, False])
def test_foresight_march_lands_just_past_the_crossing(smooth):
    """The march of the foresight, against scipy's root, for an error that grows (smooth)
    or first shrinks through zero (a kink of |e_i|): never before it, at most 2e-13
    relative after, and a lower bound at every step."""
    from scipy.optimize import brentq
    form = (0.0, 0.5, 1.0, 10.0)              # threshold 0.5 exp(-(s - 10))
    e, a, b = (0.01, -0.2, -0.01) if smooth else (0.05, 0.2, 0.0)

    def w(s):
        return 0.5 * math.exp(-(s - 10.0)) - abs(e - (s - 10.0) * (a + 0.5 * b * (s + 10.0)))
    grid = np.linspace(10.0, 14.0, 40001)
    first = grid[np.argmax([w(s) <= 0 for s in grid])]
    root = brentq(w, first - 1e-4, first, xtol=1e-15, rtol=8.9e-16)
    s, crossed = 10.0, False
    while not crossed:
        previous = s
        s, crossed = march(form, s, 10.0, e, a, b, 100.0, 1)
        assert previous <= root + 2e-13 * root
    assert root <= s <= root + 2e-13 * root
    assert w(s) <= 0.0


def test_a_fresh_context_is_a_fresh_run_and_a_clone_branches():
    """The broadcast record is shared by the copies of a Context's state and read up to
    each Context's own count: a fresh Context starts empty, and a cloned one that goes
    on keeps its own history."""
    built = build(load_scenario("paper_simulation", overrides={"duration": "10"}))
    from stcpf_drake.simulation import advance, make_simulator
    simulator = make_simulator(built)
    simulator.Initialize()
    advance(simulator, built, 5.0)
    fork = simulator.get_context().Clone()
    advance(simulator, built, 10.0)
    first = built.coordination.broadcasts(simulator.get_context())
    again = make_simulator(built)
    again.reset_context(fork)
    again.Initialize()
    advance(again, built, 10.0)
    for a, b in zip(first, built.coordination.broadcasts(again.get_context())):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)
    fresh = built.diagram.CreateDefaultContext()
    assert all(len(b) == 0 for b in built.coordination.broadcasts(fresh))


def test_record_forks_only_where_a_context_branched():
    record = BroadcastRecord(2)
    counts = np.zeros(2)
    record = record.appended(0, counts, 1.0, 10.0)
    counts[0] = 1
    same = record.appended(1, counts, 2.0, 20.0)
    assert same is record
    stale = record.appended(0, np.zeros(2), 3.0, 30.0)   # a Context still at count 0
    assert stale is not record
    np.testing.assert_array_equal(stale.rows(0, 1), [[3.0, 30.0]])
    np.testing.assert_array_equal(record.rows(0, 1), [[1.0, 10.0]])
    assert copy.deepcopy(record) is record


@pytest.mark.parametrize("layout", ["per_uav", "team"])
def test_a_simulator_of_your_own_gives_what_simulate_gives(layout):
    """The Drake user's way: `build`, `make_simulator`, `advance` and the Built's
    accessors give `simulate`'s events and log exactly; a bare `AdvanceTo` gives the same
    broadcasts, each dated by the witness isolation alone."""
    from stcpf_drake.simulation import advance, make_simulator
    scenario = load_scenario("paper_simulation", overrides={"team.layout": layout})
    reference = simulate(scenario)
    built = build(scenario)
    simulator = make_simulator(built)
    simulator.Initialize()
    assert advance(simulator, built, scenario.duration).succeeded()
    context = simulator.get_context()
    for mine, theirs in zip(built.coordination.broadcasts(context), reference.broadcasts):
        np.testing.assert_array_equal(mine, theirs)
    np.testing.assert_array_equal(built.coordination.final_gamma(context), reference.final_gamma)
    np.testing.assert_array_equal(built.series(context)["gamma"], reference.series["gamma"])
    if layout == "per_uav":
        bare = make_simulator(built)
        bare.Initialize()
        bare.AdvanceTo(scenario.duration)
        for mine, theirs in zip(built.coordination.broadcasts(bare.get_context()),
                                reference.broadcasts):
            assert mine.shape == theirs.shape
            np.testing.assert_allclose(mine[:, 0], theirs[:, 0], rtol=0, atol=1e-6)


def test_progress_does_not_change_a_run():
    """A run reporting its progress (as the command line does) steps as one that does not:
    the control tick's checks coincide with the arrivals of a 0.1 s network delay, which
    an AdvanceTo cut at a progress report used to order the other way."""
    scenario = load_scenario("experiment_timing", overrides={
        "team.edges": "[[1, 2], [2, 3], [1, 3]]", "coordination.check": "!ControlTick",
        "network": "!Lossy {delay: 0.1}"})
    seen = []
    quiet, reported = simulate(scenario), simulate(scenario, progress=lambda t, T: seen.append(t))
    assert len(seen) >= 50 and seen == sorted(seen) and seen[-1] == scenario.duration
    for a, b in zip(quiet.broadcasts, reported.broadcasts):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("layout", ["per_uav", "team"])
@pytest.mark.parametrize("name", bundled_scenarios())
def test_a_bundled_diagram_has_no_continuous_state_but_the_continuous_protocols(name, layout):
    """Between two events every flow of the coordination has a closed form, so only the
    continuous protocol, eq. (3), integrates: its clocks, gamma_i of each UAV (a
    continuous plant, `transport.plant.time_step: 0`, would add its own)."""
    scenario = load_scenario(name, overrides={"team.layout": layout})
    diagram = build(scenario).diagram
    expected = scenario.n if scenario.coordination.name == "continuous" else 0
    assert diagram.num_continuous_states() == expected


@pytest.mark.parametrize("layout", ["per_uav", "team"])
def test_mu_area_is_the_integral_of_mu_over_the_packets_history(layout):
    """The consensus law's `mu_area` (with `flows.mu_area_at`) against quadrature of eq.
    (4)'s mu_i = -k sum_j l_ij gamma-hat_j(s) over a random history of packets, each UAV
    silent until its first: the areas carry the history, whatever packets came when."""
    from scipy.integrate import quad
    rng = np.random.default_rng(5)
    graph = CommunicationGraph.generate(6, "random_geometric", radius=0.9, seed=4)
    groups = make_groups(graph, np.zeros(6), layout)
    k, t_end = 0.6, 7.5
    history = {j: [] for j in range(1, 7)}            # (t_k, gamma_k) of each packet
    for j in history:
        times = np.sort(rng.uniform(0.0, 7.0, rng.integers(0, 5)))
        history[j] = [(t, t - rng.uniform(0, 2)) for t in times]

    def hat(j, s):
        held = [p for p in history[j] if p[0] <= s]
        return held[-1][1] + s - held[-1][0] if held else 0.0

    def mu(i, s):
        return -k * sum(graph.laplacian[i - 1, j - 1] * hat(j, s) for j in history)

    def lead_area(j, t):                                # of gamma-hat_j - s up to t
        return quad(lambda s: hat(j, s) - s, 0.0, t, points=[p[0] for p in history[j]],
                    limit=200, epsabs=1e-13)[0]

    packets = np.array([[*(history[j][-1][::-1]), len(history[j])] if history[j] else
                        [0.0, 0.0, 0.0] for j in history])
    areas = np.array([lead_area(j, history[j][-1][0]) if history[j] else 0.0 for j in history])
    network = IdealNetwork(groups)
    net_context = network.CreateDefaultContext()
    for g in groups:
        network.GetInputPort(f"{g.name}_packets").FixValue(net_context,
                                                           packets[g.uavs - 1].reshape(-1))
        network.GetInputPort(f"{g.name}_estimate_area").FixValue(net_context, areas[g.uavs - 1])
    for g in groups:
        law = ConsensusLaw(g, k)
        context = law.CreateDefaultContext()
        law.GetInputPort("own_packets").FixValue(context, packets[g.uavs - 1].reshape(-1))
        law.GetInputPort("own_areas").FixValue(context, areas[g.uavs - 1])
        law.GetInputPort("inbox").FixValue(
            context, network.GetOutputPort(f"{g.name}_inbox").Eval(net_context))
        ab = law.GetOutputPort("mu_affine").Eval(context).reshape(-1, 2)
        got = mu_area_at(t_end, law.GetOutputPort("mu_since").Eval(context),
                         law.GetOutputPort("mu_area").Eval(context), ab[:, 0], ab[:, 1])
        points = sorted(p[0] for j in history for p in history[j])
        expected = [quad(lambda s: mu(i, s), 0.0, t_end, points=points, limit=200,
                         epsabs=1e-13)[0] for i in g.uavs]
        np.testing.assert_allclose(got, expected, atol=1e-10)


def test_a_first_packet_on_the_control_tick_carries_gamma_at_that_tick():
    """Eq. (5) checked on a 0.1 s tick: a UAV that starts at 0.23 s first broadcasts at the
    tick of 0.3 s, and its packet holds gamma_i there, 0.07 s of its clock (mu = 0: a lone
    UAV), so that gamma-hat_i = gamma_i from then on."""
    from stcpf_drake.coordination import ControlTickBroadcaster
    group = lone_uav(0.23)
    builder = DiagramBuilder()
    zero = builder.AddSystem(ConstantVectorSource([0.0]))
    mu = builder.AddSystem(ConstantVectorSource([0.0, 0.0]))
    clock = builder.AddSystem(MissionClocks(group))
    broadcaster = builder.AddSystem(ControlTickBroadcaster(
        group, ExponentialThreshold(alpha=0.5, beta=2.0, l_ii=np.array([1.0]), restarting=True),
        tick=0.1))
    for system in (clock, broadcaster):
        builder.Connect(mu.get_output_port(), system.GetInputPort("mu_affine"))
        for name in ("mu_since", "mu_area"):
            builder.Connect(zero.get_output_port(), system.GetInputPort(name))
    builder.Connect(clock.GetOutputPort("gamma"), broadcaster.GetInputPort("gamma"))
    for name in ("packets", "sampled_area"):
        builder.Connect(broadcaster.GetOutputPort(name), clock.GetInputPort(name))
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(0.35)
    context = simulator.get_context()
    packet = broadcaster.GetOutputPort("packets").Eval(broadcaster.GetMyContextFromRoot(context))
    np.testing.assert_allclose(packet, [0.07, 0.3, 1.0], atol=1e-12)
    gamma = clock.GetOutputPort("gamma").Eval(clock.GetMyContextFromRoot(context))
    np.testing.assert_allclose(gamma, [0.12], atol=1e-12)
    error = broadcaster.GetOutputPort("error").Eval(broadcaster.GetMyContextFromRoot(context))
    np.testing.assert_allclose(error, [0.0], atol=1e-12)
