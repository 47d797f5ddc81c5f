"""The coordination layer against an exact solution and the paper's invariants."""
import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import LeafSystem
from scipy.linalg import expm

from exact_reference import laplacian, random_connected_edges, random_law, solve, threshold_of
from stcpf_drake import load_scenario, simulate
from stcpf_drake.analysis import lyapunov, tau_inf
from stcpf_drake.coordination.config import Continuous, Ideal
from stcpf_drake.coordination.flows import FlowAnchors, continuous_protocol
from stcpf_drake.results import continuous_run
from stcpf_drake.simulation import isolation_window

PAPER_COUNTS = (18, 18, 12)
SPEC_FINAL_GAMMA = (24.6954, 24.7078, 24.6950)    # SPEC.md, exact event-driven solution


@pytest.fixture(scope="module")
def paper_run():
    return simulate(load_scenario("paper_simulation"))


def reference_of(scenario):
    c = scenario.coordination
    return solve(scenario.team.start_times, scenario.team.edges, c.k, scenario.duration,
                 threshold_of(c.trigger), dwell=c.dwell)


def assert_events_match(run, reference_events, tol=1e-6):
    for i, (got, want) in enumerate(zip(run.broadcasts, reference_events), start=1):
        want = np.array(want)
        assert len(got) == len(want), f"UAV {i}: {len(got)} broadcasts, exact {len(want)}"
        np.testing.assert_allclose(got[:, 0], want[:, 0], atol=tol, rtol=0,
                                   err_msg=f"UAV {i} broadcast times")
        np.testing.assert_allclose(got[:, 1], want[:, 1], atol=tol, rtol=0,
                                   err_msg=f"UAV {i} broadcast gammas")


def test_paper_simulation_reproduces_section_iv(paper_run):
    counts = [len(b) for b in paper_run.broadcasts]
    assert all(abs(c - p) <= 2 for c, p in zip(counts, PAPER_COUNTS)), counts
    np.testing.assert_allclose(paper_run.final_gamma, SPEC_FINAL_GAMMA, atol=1e-4)
    assert paper_run.status == "completed" and paper_run.t_end == 30.0


def test_paper_events_match_exact_solution(paper_run):
    events, gamma = reference_of(paper_run.scenario)
    assert_events_match(paper_run, events)
    np.testing.assert_allclose(paper_run.final_gamma, gamma, atol=1e-6)


@pytest.mark.parametrize("seed", range(6))
def test_random_cases_match_exact_solution(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 7))
    law = ["restarting_clock", "restarting_clock", "seyboth"][seed % 3]
    starts = np.round(np.sort(rng.uniform(0.0, 6.0, n)), 3).tolist()
    yaml = (f"duration: 15.0\nteam: {{start_times: {starts}, "
            f"edges: {random_connected_edges(rng, n)}}}\n"
            f"coordination: {{k: {rng.uniform(0.2, 1.5):.3f}, "
            f"trigger: {random_law(rng, law)}}}\n")
    scenario = load_scenario(None, data=yaml)
    run = simulate(scenario)
    events, gamma = reference_of(scenario)
    assert_events_match(run, events)
    np.testing.assert_allclose(run.final_gamma, gamma, atol=1e-6)


def test_step_hints_do_not_change_events(paper_run):
    plain = simulate(paper_run.scenario, hints=False)
    assert_events_match(plain, [b.tolist() for b in paper_run.broadcasts])


def test_error_stays_below_threshold(paper_run):
    """|e_i| <= threshold on every logged sample, up to what the isolation window allows
    (|mu_i| times the window)."""
    s = paper_run.series
    allowance = np.abs(s["mu"]) * isolation_window(paper_run.scenario) + 1e-12
    live = ~np.isnan(s["threshold"])
    assert live.sum() > 300
    assert np.all(np.abs(s["error"][live]) <= s["threshold"][live] + allowance[live])
    # and the error really reaches the threshold before each broadcast
    assert np.max(np.abs(s["error"][live]) / s["threshold"][live]) > 0.999


def test_error_is_the_estimate_minus_gamma(paper_run):
    s = paper_run.series
    live = ~np.isnan(s["threshold"])
    np.testing.assert_allclose(s["error"][live], (s["gamma_hat"] - s["gamma"])[live], atol=1e-12)


def test_average_mission_time_grows_at_rate_one(paper_run):
    """Eq. (7): once all UAVs have started, d gamma-bar / dt = 1."""
    s = paper_run.series
    after = s["t"] > 7.0
    t, mean = s["t"][after], s["gamma"][:, after].mean(axis=0)
    drift = (mean - t) - (mean[0] - t[0])      # gamma-bar(t) - t stays constant
    assert np.abs(drift).max() < 1e-9
    np.testing.assert_allclose(s["mu"][:, after].sum(axis=0), 0.0, atol=1e-12)


def test_restarting_clock_intervals_respect_zeno_bound(paper_run):
    """Eq. (14): every inter-event time once all have started is >= tau_inf."""
    bounds = tau_inf(paper_run)
    for i, (events, bound) in enumerate(zip(paper_run.broadcasts, bounds), start=1):
        times = events[:, 0]
        gaps = np.diff(times[times >= 7.0])
        assert bound > 0 and gaps.min() >= bound, (i, gaps.min(), bound)


def test_continuous_protocol_matches_matrix_exponential():
    scenario = load_scenario("continuous")
    run = simulate(scenario)
    n, k = scenario.n, scenario.coordination.k
    lap = laplacian(n, scenario.team.edges)
    starts = np.array(scenario.team.start_times)
    t_log, gamma_log = run.series["t"], run.series["gamma"]
    # gamma' = D_S (1 - k L gamma) between start times: an affine ODE, solved exactly.
    knots = np.unique(np.concatenate([[0.0], starts, [scenario.duration]]))
    z = np.concatenate([np.zeros(n), [1.0]])
    for a, b in zip(knots[:-1], knots[1:]):
        d = np.diag((starts <= a).astype(float))
        m = np.zeros((n + 1, n + 1))
        m[:n, :n], m[:n, n] = -k * d @ lap, np.diag(d)
        inside = (t_log >= a) & (t_log <= b)
        exact = np.array([(expm(m * (t - a)) @ z)[:n] for t in t_log[inside]]).T
        np.testing.assert_allclose(gamma_log[:, inside], exact, atol=2e-6)
        z = expm(m * (b - a)) @ z
    np.testing.assert_allclose(run.final_gamma, z[:n], atol=2e-6)


def _affine_exponential(n, edges, starts, k, times):
    """gamma of eq. (3) at `times` by the matrix exponential of the affine ODE per phase."""
    lap = laplacian(n, [(i + 1, j + 1) for i, j in edges])
    knots = np.unique(np.concatenate([[0.0], starts, [times.max()]]))
    z, out = np.concatenate([np.zeros(n), [1.0]]), np.zeros((n, len(times)))
    for a, b in zip(knots[:-1], knots[1:]):
        m = np.zeros((n + 1, n + 1))
        d = np.diag((starts <= a).astype(float))
        m[:n, :n], m[:n, n] = -k * d @ lap, np.diag(d)
        for column in np.flatnonzero((times > a) & (times <= b)):
            out[:, column] = (expm(m * (times[column] - a)) @ z)[:n]
        z = expm(m * (b - a)) @ z
    return out


@pytest.mark.parametrize("n, graph, k", [pytest.param(200, "ring", 0.5, marks=pytest.mark.slow),
                                         (20, "complete", 0.5),
                                         (40, "random_geometric", 2.0), (2, "path", 0.1)])
def test_continuous_protocol_in_closed_form_matches_matrix_exponential(n, graph, k):
    """`flows.continuous_protocol` (the series edge by edge on a sparse team, the modes of
    L on a dense one) against the matrix exponential, to round-off."""
    scenario = load_scenario(data=f"team: {{generate: {{size: {n}, graph: {graph}, "
                             "radius: 0.4}}\nduration: 12.0\noutput: {log_period: 0.1}")
    edges = np.array(scenario.graph().edges) - 1
    starts = np.array(scenario.team.start_times)
    times = np.concatenate([[0.0], np.sort(np.random.default_rng(n).uniform(0, 12, 40)),
                            starts[:5], [12.0]])
    gamma = continuous_protocol(edges, starts, k, times)
    np.testing.assert_allclose(gamma, _affine_exponential(n, edges, starts, k, times),
                               rtol=0, atol=1e-11)


def test_continuous_reference_of_a_run_is_the_closed_form_the_simulator_integrates():
    """Fig. 4's continuous protocol (`results.continuous_run`) is solved, not simulated;
    Drake's integration of the same ODE (the `continuous` scenario's clocks) converges on it
    as its accuracy tightens."""
    scenario = load_scenario("paper_simulation")
    reference = continuous_run(scenario, np.linspace(0.0, scenario.duration, 301))
    assert isinstance(reference.scenario.coordination, Continuous)
    gaps = []
    for accuracy in (1e-4, 1e-8):
        run = simulate(load_scenario("continuous", overrides={
            "simulator.accuracy": accuracy, "coordination.k": scenario.coordination.k,
            "duration": scenario.duration}))
        solved = continuous_run(scenario, run.series["t"]).series["gamma"]
        gaps.append(np.abs(run.series["gamma"] - solved).max())
    assert gaps[1] < 1e-6 and gaps[1] < gaps[0] / 100, gaps
    np.testing.assert_array_equal(reference.final_gamma, reference.series["gamma"][:, -1])


@pytest.mark.parametrize("logged", ["to the end", "ending early", "nothing"])
def test_continuous_reference_at_the_log_times_and_on_to_the_duration(logged):
    """`results.continuous_run` solves eq. (3) at the log's times, and on to the duration in
    100 equal steps if the log ends before it (from t = 0 if nothing was logged): its gamma
    against the matrix exponential, in a completed Run of the continuous protocol on the
    ideal network, without broadcasts, whose end and final gamma are its last time's."""
    scenario = load_scenario("paper_simulation")
    end = scenario.duration
    steps, early = np.arange(1, 101) / 100, np.linspace(0.0, 12.0, 37)
    times, expected = {
        "to the end": (np.linspace(0.0, end, 61),) * 2,
        "ending early": (early, np.concatenate([early, 12.0 + (end - 12.0) * steps])),
        "nothing": (np.zeros(0), np.concatenate([[0.0], end * steps]))}[logged]
    reference = continuous_run(scenario, times)
    t, gamma = reference.series["t"], reference.series["gamma"]
    np.testing.assert_allclose(t, expected, rtol=0, atol=1e-12)
    assert t[-1] == end and reference.t_end == end
    exact = _affine_exponential(scenario.n, np.array(scenario.graph().edges) - 1,
                                np.array(scenario.team.start_times), scenario.coordination.k,
                                expected)
    np.testing.assert_allclose(gamma, exact, rtol=0, atol=1e-11)
    np.testing.assert_allclose(reference.final_gamma, exact[:, -1], rtol=0, atol=1e-11)
    assert isinstance(reference.scenario.coordination, Continuous)
    assert isinstance(reference.scenario.network, Ideal)
    assert (reference.status, reference.message, reference.wall_time) == ("completed", "", 0.0)
    assert reference.broadcasts == reference.dwell_imposed == [None] * scenario.n
    assert reference.statistics == {} and reference.physics is None


@pytest.mark.parametrize("period", [0.1, pytest.param(0.005, marks=pytest.mark.slow)])
def test_periodic_broadcasts_on_the_period(period):
    """Every `period` s from t_start on, at any rate: 200 Hz is no chattering, the period
    and not a law deciding each broadcast (the guard tripped at 100 Hz and failed the run)."""
    run = simulate(load_scenario("periodic", overrides={
        "coordination.period": str(period), "output.compare_continuous": "false"}))
    assert run.status == "completed", run.message
    for start, events in zip(run.scenario.team.start_times, run.broadcasts):
        expected = start + period * np.arange(len(events))
        np.testing.assert_allclose(events[:, 0], expected, atol=1e-9)
        assert len(events) == round((30.0 - start) / period)


def test_as_printed_law_stops_on_chattering_with_a_clear_message():
    run = simulate(load_scenario("as_printed"))
    assert run.status == "stopped"
    assert "UAV" in run.message and "t =" in run.message and "per second" in run.message
    assert run.t_end < 30.0
    # the guard fired because the threshold had collapsed: broadcasts within 1 ms of each other
    gaps = np.diff(run.broadcasts[0][:, 0])
    assert gaps[-50:].mean() < 0.01


def test_as_printed_with_dwell_goes_on_and_records_it():
    scenario = load_scenario("as_printed_dwell", overrides={"duration": "10.0"})
    run = simulate(scenario)
    assert run.status == "completed" and run.t_end == 10.0
    dwell = scenario.coordination.chattering.dwell
    for events, since in zip(run.broadcasts, run.dwell_imposed):
        if since is None:
            continue
        later = events[events[:, 0] > since, 0]
        assert np.diff(later).min() >= dwell - 1e-9
    assert any(since is not None for since in run.dwell_imposed)


def test_lyapunov_decreases_to_the_neighbourhood_of_remark_2(paper_run):
    s = paper_run.series
    v = lyapunov(s["gamma"])
    assert v[s["t"] > 20].max() < 0.01 * v.max()


def test_a_fresh_run_is_the_same_run(paper_run):
    again = simulate(paper_run.scenario)
    for a, b in zip(paper_run.broadcasts, again.broadcasts):
        np.testing.assert_array_equal(a, b)


def test_dynamic_law_reaches_consensus_and_reports_its_zeno_condition():
    from stcpf_drake.analysis import summary
    run = simulate(load_scenario("paper_simulation", data="coordination: {trigger: !Dynamic {}}"))
    assert run.status == "completed"
    assert np.ptp(run.final_gamma) < 1e-3
    s = summary(run)
    assert s["zeno"]["holds"] is True and "Yi" in s["zeno"]["condition"]
    bad = load_scenario("paper_simulation", data=(
        "coordination: {trigger: !Dynamic {theta: 0.1, delta: 0.0, beta: 2.0}}"))
    assert bad.coordination.zeno(1.0)["holds"] is False


def test_dwell_law_keeps_every_interval_above_the_dwell():
    run = simulate(load_scenario("paper_simulation", data=(
        "duration: 12.0\ncoordination: {trigger: !AsPrinted {}, dwell: 0.05}")))
    assert run.status == "completed"
    for events in run.broadcasts:
        assert np.diff(events[:, 0]).min() >= 0.05 - 1e-9


def test_active_witnesses_give_the_same_events_with_fewer_evaluations(monkeypatch):
    """The schedule keeps a UAV's trigger watched only around its own turn: the events
    are those of triggers watched all the time, for a fraction of the trigger evaluations,
    and the exact ones, hints or not (without hints events fire up to an isolation window
    late, each packet dated where its trigger crossed and each mu_i changed from there)."""
    from stcpf_drake.coordination import TriggeredBroadcaster, broadcaster
    scenario = load_scenario("paper_simulation", data=(
        "duration: 12.0\nteam: {generate: {size: 8, graph: random_geometric, radius: 0.7, "
        "seed: 4, start_spread: 3.0}, layout: per_uav}\noutput: {compare_continuous: false}"))
    calls = {"n": 0}
    witness = TriggeredBroadcaster._witness

    def counted(self, context):
        calls["n"] += 1
        return witness(self, context)
    monkeypatch.setattr(TriggeredBroadcaster, "_witness", counted)
    gated = simulate(scenario)
    gated_calls, calls["n"] = calls["n"], 0
    plain = simulate(scenario, hints=False)
    monkeypatch.setattr(broadcaster, "ACTIVE_MARGIN", np.inf)
    calls["n"] = 0
    always = simulate(scenario)
    assert gated_calls < calls["n"] / 3
    assert_events_match(always, [b.tolist() for b in gated.broadcasts], tol=1e-9)
    exact, _ = reference_of(scenario)
    assert_events_match(gated, exact, tol=1e-9)
    assert_events_match(plain, exact, tol=1e-9)


def test_a_foreseen_broadcast_that_never_fires_ends_the_run_with_a_message(monkeypatch):
    """A foresight stuck in the past (here forced to 2.5 s) ends the run as failed with a
    message instead of crawling on towards it."""
    from stcpf_drake.coordination.foresight import ForesightTable
    monkeypatch.setattr(ForesightTable, "earliest", lambda self: 2.5)
    run = simulate(load_scenario("paper_simulation"))
    assert run.status == "failed"
    assert "foreseen at t = 2.500000000 s has not happened" in run.message
    assert run.t_end < 3.0 and len(run.series["t"]) > 1


@pytest.mark.parametrize("scheme", ["runge_kutta2", "runge_kutta3", "runge_kutta5",
                                    "bogacki_shampine3", "radau3"])
def test_every_scheme_allowed_for_the_witnesses_gives_the_exact_events(scheme):
    run = simulate(load_scenario("paper_simulation",
                                 data=f"simulator: {{integration_scheme: {scheme}}}"))
    assert_events_match(run, reference_of(run.scenario)[0], tol=1e-9)


def test_continuous_protocol_before_the_second_start_is_one_uavs_decay():
    """Two UAVs, UAV 1 started at t = 0 and UAV 2 at 1.5 s: until 1.5 s gamma_1 solves
    gamma' = 1 - k gamma (its neighbour's gamma is 0), (1 - e^{-k t}) / k, and gamma_2 = 0."""
    from stcpf_drake.coordination.flows import continuous_protocol
    times = np.array([0.1, 0.4, 0.9, 1.5])
    gamma = continuous_protocol([[0, 1]], [0.0, 1.5], 0.8, times)
    np.testing.assert_allclose(gamma[0], -np.expm1(-0.8 * times) / 0.8, rtol=1e-13)
    np.testing.assert_array_equal(gamma[1], 0.0)


class AnchoredRows(LeafSystem):
    """Two rows of a flow held by `FlowAnchors`, whose anchoring anew at a date adds 10 + the
    date to the values: something besides mu_i moves them, as the packets held move the
    dynamic law's q_i."""

    def __init__(self, dated: bool):
        super().__init__()
        mu = self.DeclareVectorInputPort("mu", 4)               # [a_1, b_1, a_2, b_2]
        since = self.DeclareVectorInputPort("since", 2)
        self.anchors = FlowAnchors(self, 2, [[0.0, 0.0]], mu, since,
                                   lambda context, rows, at, old: old[3][:, rows] + 10.0 + at,
                                   dated_key=dated)


@pytest.mark.parametrize("dated", [True, False])
def test_a_dated_flow_is_anchored_anew_at_a_new_date_of_mu_alone(dated):
    """FlowAnchors: a row's change of mu_i is committed at the step after it, anchored at
    its date. With a dated key (the flow depends on more than mu_i) a new date alone, mu_i's
    coefficients as they were, anchors the row anew there; with a key of mu_i alone it
    moves nothing. A change of b_i alone anchors anew in both."""
    system = AnchoredRows(dated)
    simulator = Simulator(system)
    context = simulator.get_mutable_context()
    mu, since = system.get_input_port(0), system.get_input_port(1)
    mu.FixValue(context, [1.0, 0.0, 2.0, 0.0])
    since.FixValue(context, [0.0, 0.0])
    simulator.AdvanceTo(1.0)
    t0, a, b, values = system.anchors.get(context)
    np.testing.assert_array_equal(np.r_[t0, a, b, values[0]], [0, 0, 1, 2, 0, 0, 10, 10])
    since.FixValue(context, [0.5, 0.0])                  # a packet that leaves mu_1 as it was
    simulator.AdvanceTo(2.0)
    anchored = [0.5, 0.0, 20.5, 10.0] if dated else [0.0, 0.0, 10.0, 10.0]
    t0, a, b, values = system.anchors.get(context)
    np.testing.assert_array_equal(np.r_[t0, values[0]], anchored)
    held = context.get_discrete_state(system.anchors.index).value()
    np.testing.assert_array_equal(held, system.anchors.current(context))     # committed
    mu.FixValue(context, [1.0, 0.0, 2.0, 3.0])           # b_2 alone
    since.FixValue(context, [0.5, 1.5])
    t0, a, b, values = system.anchors.get(context)
    anchored[1], anchored[3] = 1.5, 21.5
    np.testing.assert_array_equal(np.r_[t0, b, values[0]], anchored[:2] + [0, 3] + anchored[2:])
