"""Every triggering law's events against an independent solution, on random teams and in
both layouts: the exact event-driven solution of exact_reference.solve for the threshold
laws and periodic broadcasting, and a solve_ivp one for the dynamic law."""
import math
import re

import numpy as np
import pytest

from exact_reference import (random_connected_edges, random_law, solve, solve_dynamic,
                             threshold_of)
from stcpf_drake.coordination.config import Periodic
from stcpf_drake import load_scenario, simulate


def random_team(seed, law, duration=12.0):
    """A random team under `law` (a threshold law's name, `dynamic` or `periodic`)."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 9))
    starts = np.round(np.sort(rng.uniform(0.0, 5.0, n)), 3).tolist()
    edges = random_connected_edges(rng, n)
    k, period = rng.uniform(0.2, 1.5), rng.uniform(0.05, 0.3)
    if law == "periodic":
        coordination = f"!Periodic {{k: {k:.3f}, period: {period:.3f}}}"
    elif law == "dynamic":
        rng.uniform(0.2, 1.0)
        coordination = f"{{k: {k:.3f}, trigger: !Dynamic {{beta: {rng.uniform(0.5, 3.0):.3f}}}}}"
    else:
        coordination = f"{{k: {k:.3f}, trigger: {random_law(rng, law)}}}"
    return load_scenario(None, data=(
        f"duration: {duration}\nteam: {{start_times: {starts}, edges: {edges}}}\n"
        f"coordination: {coordination}\noutput: {{compare_continuous: false}}\n"))


def reference(scenario):
    c = scenario.coordination
    if isinstance(c, Periodic):
        return solve(scenario.team.start_times, scenario.team.edges, c.k, scenario.duration,
                     None, period=c.period)
    return solve(scenario.team.start_times, scenario.team.edges, c.k, scenario.duration,
                 threshold_of(c.trigger), dwell=c.dwell)


def late(t):
    """The tolerance of an event at t, s: the flows are exact, so two exact solutions
    differ by round-off, which the team's later events amplify (about tenfold a second
    late in a 12-s run of 7 UAVs: 1e-16 at first, 2e-12 by 8 s, 2e-9 by 12 s)."""
    return np.where(np.asarray(t) < 10.0, 1e-9, 1e-8)


def assert_same_events(run, events, gamma):
    """Broadcasts and final gamma alike; a broadcast due exactly at the end of the run is
    not part of it (Drake leaves an event due at the boundary pending)."""
    for i, (got, want) in enumerate(zip(run.broadcasts, events), start=1):
        want = np.array(want).reshape(-1, 2)
        want = want[want[:, 0] < run.scenario.duration - 1e-12]
        assert len(got) == len(want), f"UAV {i}: {len(got)} broadcasts, reference {len(want)}"
        assert np.all(np.abs(got - want) <= late(want[:, :1])), f"UAV {i}: {got - want}"
    np.testing.assert_allclose(run.final_gamma, gamma, atol=late(run.scenario.duration))


# Every law's events within 1e-9 s of the exact solution (1e-8 after 10 s, see `late`):
# the clocks, errors and thresholds are closed-form flows and each mu_i changes at its
# packet's own time stamp, as in the reference, whatever the isolation window.
CASES = [("restarting_clock", {}), ("seyboth", {}),
         ("as_printed", {"coordination.dwell": "0.05"}),
         ("restarting_clock", {"coordination.dwell": "0.3"}),
         ("periodic", {})]


@pytest.mark.parametrize("layout", ["per_uav", "team"])
@pytest.mark.parametrize("case", range(len(CASES)))
def test_each_law_matches_the_exact_solution_on_random_teams(case, layout):
    law, extra = CASES[case]
    for seed in (case, case + 10):
        scenario = load_scenario(None, data=random_team(seed, law).to_yaml(),
                                 overrides={**extra, "team.layout": layout})
        assert scenario.n == random_team(seed, law).n
        run = simulate(scenario)
        assert run.status == "completed", run.message
        assert_same_events(run, *reference(scenario))


def dynamic_reference(scenario):
    c = scenario.coordination
    tr = c.trigger
    return solve_dynamic(scenario.team.start_times, scenario.team.edges, c.k,
                         scenario.duration, sigma=tr.sigma, theta=tr.theta, delta=tr.delta,
                         beta=tr.beta, eta0=tr.eta0, dwell=c.dwell)


@pytest.mark.parametrize("layout", ["per_uav", "team"])
def test_dynamic_law_matches_an_independent_solution_and_fires_with_its_neighbour(layout):
    """Yi et al. 2019 on the paper's team: 35 / 21 / 29 broadcasts, as a solve_ivp solution
    of the same law gives; at 8.341 s UAV 2's packet makes UAV 3's condition hold at once,
    and UAV 3 broadcasts at that same instant."""
    scenario = load_scenario("paper_simulation", data=(
        "coordination: {trigger: !Dynamic {}}\noutput: {compare_continuous: false}\n"),
        overrides={"team.layout": layout})
    events, _ = dynamic_reference(scenario)
    assert [len(e) for e in events] == [35, 21, 29]
    scenario.duration = 12.0       # the reference's counts above are for the whole 30 s
    run = simulate(scenario)
    uav2, uav3 = run.broadcasts[1][:, 0], run.broadcasts[2][:, 0]
    together = [t for t in uav2 if 8.3 < t < 8.4]
    assert len(together) == 1 and np.any(uav3 == together[0])
    want = [t for t, _ in events[2] if 8.3 < t < 8.4]
    assert abs(together[0] - want[0]) < 1e-9
    for got, ref in zip(run.broadcasts, events):
        ref = np.array(ref)[:, 0]
        ref = ref[ref < 12.0]
        assert len(got) == len(ref)
        np.testing.assert_allclose(got[:, 0], ref, atol=1e-9)


def test_dynamic_law_under_a_dwell_matches_an_independent_solution():
    """A dwell of 0.8 s binds the paper's team (UAV 1 at 4.29, 5.09, 5.89 and 6.69 s, UAV 3
    at 7.8 s, its first packet's 7.0 + 0.8: a multiple of the 0.1-s step bound, where a
    witness reaching zero at the dwell's very end could not be isolated)."""
    scenario = load_scenario("paper_simulation", data=(
        "duration: 12.0\ncoordination: {trigger: !Dynamic {}, dwell: 0.8}\n"
        "output: {compare_continuous: false}\n"))
    run = simulate(scenario)
    assert run.status == "completed", run.message
    events, gamma = dynamic_reference(scenario)
    assert [len(b) for b in run.broadcasts] == [len(e) for e in events]
    for got, want in zip(run.broadcasts, events):
        np.testing.assert_allclose(got[:, 0], np.array(want)[:, 0], atol=1e-9)
        assert np.diff(got[:, 0]).min() >= 0.8 - 1e-9
    assert np.any(np.abs(run.broadcasts[2][:, 0] - 7.8) < 1e-9)
    np.testing.assert_allclose(run.final_gamma, gamma, atol=1e-9)


@pytest.mark.parametrize("seed", range(2))
def test_dynamic_law_matches_an_independent_solution_on_random_teams(seed):
    base = random_team(seed, "dynamic", duration=8.0)
    scenario = load_scenario(None, data=base.to_yaml(), overrides={"team.layout": "team"})
    assert scenario.n == base.n
    run = simulate(scenario)
    events, gamma = dynamic_reference(scenario)
    assert [len(b) for b in run.broadcasts] == [len(e) for e in events]
    for got, want in zip(run.broadcasts, events):
        np.testing.assert_allclose(got[:, 0], np.array(want)[:, 0], atol=1e-9)
    np.testing.assert_allclose(run.final_gamma, gamma, atol=1e-9)


def test_a_team_large_enough_to_compile_matches_the_exact_solution():
    """A ring of 24 UAVs (48 links: the team layout's consensus and foresight run
    compiled, `kernels.for_links`) against the exact solution."""
    from stcpf_drake.coordination import kernels
    n = 24
    scenario = load_scenario(None, data=(
        f"duration: 8.0\nteam: {{layout: team, generate: {{size: {n}, graph: ring, "
        "start_spread: 3.0, seed: 2}}\noutput: {compare_continuous: false}"))
    assert 2 * len(scenario.team.edges) >= kernels.COMPILE_FROM_LINKS
    run = simulate(scenario)
    assert kernels.compiled() and run.status == "completed", run.message
    assert_same_events(run, *reference(scenario))


def test_compiled_kernels_give_what_their_python_gives():
    """Each compiled kernel against the plain Python it was compiled from, on random
    rows."""
    from stcpf_drake.coordination import kernels
    compiled = kernels.compiled_kernels()
    assert not hasattr(kernels.march, "py_func")       # the module's own stay plain
    rng = np.random.default_rng(7)
    n, links = 9, 30
    own = np.column_stack([rng.uniform(0, 5, n), rng.uniform(0, 3, n),
                           rng.integers(0, 3, n)]).astype(float)
    inbox = np.column_stack([rng.uniform(0, 5, links), rng.uniform(0, 3, links),
                             rng.integers(0, 3, links), rng.uniform(3, 4, links),
                             rng.uniform(-9, 9, links)]).astype(float)
    row = np.sort(rng.integers(0, n, links)).astype(np.int64)
    degree = np.bincount(row, minlength=n).astype(float)
    np.testing.assert_allclose(compiled.consensus_affine(own, inbox, row, degree, 0.7),
                               kernels.consensus_affine(own, inbox, row, degree, 0.7),
                               rtol=1e-14, atol=1e-14)
    since = rng.uniform(4, 5, n)
    areas = rng.uniform(-9, 9, n)
    np.testing.assert_allclose(
        compiled.consensus_area(own, areas, inbox, row, degree, 0.7, since),
        kernels.consensus_area(own, areas, inbox, row, degree, 0.7, since),
        rtol=1e-13, atol=1e-13)
    form = [rng.uniform(0, 0.1, n), rng.uniform(0.1, 1, n), rng.uniform(0.1, 2, n),
            rng.uniform(0, 3, n)]
    e, a, b = rng.uniform(-0.1, 0.1, n), rng.uniform(-1, 1, n), rng.uniform(-0.1, 0.1, n)
    table = own.copy()
    table[:, 1] = rng.uniform(0, 2.5, n)
    silent, dwells = (rng.uniform(size=n) < 0.2).astype(float), np.where(
        rng.uniform(size=n) < 0.2, 1.0, 0.0)
    error_flow = np.array([table[:, 1], rng.uniform(-0.1, 0.1, n), a, b])
    rows = np.array([0, 2, 3, 5, 6, 8], dtype=np.int64)
    results = []
    for foresee, refine in ((compiled.foresee_plain, compiled.refine),
                            (kernels.foresee_plain, kernels.refine)):
        arrays = (np.full(n, np.inf), np.full(n, np.nan), np.ones(n, dtype=bool),
                  np.zeros((4, n)), np.zeros((4, n)))
        left = foresee(rows, 3.0, table, silent, dwells, error_flow,
                       *(f[rows] for f in form), 60.0, *arrays)
        time, _, exact, marched, flow = arrays
        soonest = refine(time, exact, marched, flow, 60.0, 200, 1e-3)
        results.append((left, soonest, *arrays))
    got, want = results
    assert len(want[0]) and len(want[0]) < len(rows)     # some rows marched, some not
    np.testing.assert_array_equal(got[0], want[0])
    assert got[1] == pytest.approx(want[1], rel=1e-14)
    for mine, theirs in zip(got[2:], want[2:]):
        np.testing.assert_allclose(mine, theirs, rtol=1e-14)
    mu, sampled = np.ravel([a, b], order="F"), rng.uniform(-9, 9, n)
    starts, initial = rng.uniform(0, 4, n), rng.uniform(0, 1, n)
    flows = [np.zeros((4, n)), np.zeros((4, n))]
    compiled.error_flow(own, since, areas, sampled, mu, flows[0])
    kernels.error_flow(own, since, areas, sampled, mu, flows[1])
    np.testing.assert_array_equal(*flows)
    np.testing.assert_allclose(compiled.errors_at(5.5, flows[0], rows),
                               kernels.errors_at(5.5, flows[0], rows), rtol=1e-14)
    for t in (2.0, 5.5):
        np.testing.assert_allclose(
            compiled.gamma_rows(t, own, starts, initial, sampled, mu, since, areas),
            kernels.gamma_rows(t, own, starts, initial, sampled, mu, since, areas),
            rtol=1e-14)
    for changed in (compiled.changed_rows, kernels.changed_rows):
        key = np.full((6, n), np.nan)
        mu = np.ravel([a, b], order="F")
        assert changed(key, table, dwells, silent, mu, np.zeros(0)).tolist() == list(range(n))
        table[4, 1] += 1.0
        assert changed(key, table, dwells, silent, mu, np.zeros(0)).tolist() == [4]
        table[4, 1] -= 1.0
    for m in range(n):
        row = (form[0][m], form[1][m], form[2][m], form[3][m])
        one = kernels.march(row, 3.0, 3.0, e[m], a[m], b[m], 60.0, 200)
        assert compiled.march(row, 3.0, 3.0, e[m], a[m], b[m], 60.0, 200) == \
            pytest.approx(one, rel=1e-13)


@pytest.mark.parametrize("z", [0.0, -0.3, -0.999, -1.0, -2.5, -40.0])
def test_the_phi_functions_are_their_integrals(z):
    """phi_k(z) = 1/(k-1)! int_0^1 e^{(1-s) z} s^(k-1) ds, k = 1..5, on both sides of
    |z| = 1 where `_phi` changes from the series to the recurrence."""
    from scipy.integrate import quad
    from stcpf_drake.coordination.flows import _phi
    got = _phi(5, np.array([z]))
    for k in range(1, 6):
        want = quad(lambda s: np.exp((1 - s) * z) * s ** (k - 1), 0.0, 1.0,
                    epsabs=1e-15, epsrel=1e-13)[0] / math.factorial(k - 1)
        assert got[k - 1][0] == pytest.approx(want, rel=1e-12, abs=1e-16)


@pytest.mark.parametrize("beta, span", [(0.7, 0.9), (2.0, 6.0)])
def test_the_dynamic_laws_internal_variable_is_its_ode(beta, span):
    """eta_at against d eta/dt = -beta eta + delta (sigma q - e^2) integrated from t0, with
    e(t0 + u) = e0 - mu(t0) u - b u^2 / 2 (mu = a + b t) and q = q0 + q1 u + q2 u^2."""
    from scipy.integrate import solve_ivp
    from stcpf_drake.coordination.flows import eta_at
    t0, eta0, e0, a, b, q = 1.5, 0.3, 0.2, -0.4, 0.25, (0.6, -0.2, 0.05)
    delta, sigma = 0.8, 0.9
    m = a + b * t0

    def rate(t, eta):
        u = t - t0
        e = e0 - m * u - 0.5 * b * u * u
        return -beta * eta + delta * (sigma * (q[0] + q[1] * u + q[2] * u * u) - e * e)
    times = t0 + np.linspace(0.0, span, 7)
    ode = solve_ivp(rate, (t0, times[-1]), [eta0], t_eval=times, rtol=1e-12, atol=1e-14)
    got = eta_at(times, t0, eta0, e0, a, b, np.array(q), beta=beta, delta=delta, sigma=sigma)
    np.testing.assert_allclose(got, ode.y[0], rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("layout", ["per_uav", "team"])
def test_the_dynamic_laws_eta_output_keeps_above_its_decay_bound(layout):
    """Yi et al.'s bound on the `eta` output along a run: while w_i >= 0, theta (sigma q_i
    - e_i^2) >= -eta_i, so d eta_i/dt >= -(beta + delta / theta) eta_i and eta_i(t2) >=
    eta_i(t1) e^{-(beta + delta / theta)(t2 - t1)} (13 % of margin on this run, sampled
    every 0.25 s); eta_i stays at eta0 until UAV i's first packet."""
    from stcpf_drake.builder import build
    from stcpf_drake.simulation import advance, make_simulator
    scenario = load_scenario("paper_simulation", data=(
        "duration: 12.0\ncoordination: {trigger: !Dynamic {}}\n"
        "output: {compare_continuous: false}\n"), overrides={"team.layout": layout})
    built = build(scenario)
    simulator = make_simulator(built)
    simulator.Initialize()
    context = simulator.get_context()
    ports = []

    def find(diagram):
        for system in diagram.GetSystems():
            if hasattr(system, "GetSystems"):
                find(system)
            elif system.HasOutputPort("eta"):
                ports.append((system.GetOutputPort("eta"), system.GetMyContextFromRoot(context)))
    find(built.diagram)

    def eta():
        return np.concatenate([port.Eval(own) for port, own in ports])
    tr = scenario.coordination.trigger
    decay = math.exp(-(tr.beta + tr.delta / tr.theta) * 0.25)
    before = eta()
    assert np.all(before == tr.eta0)
    for t in np.arange(0.25, scenario.duration + 1e-9, 0.25):
        advance(simulator, built, t)
        now = eta()
        assert np.all(now >= before * decay), f"t = {t}: {now} after {before}"
        assert np.all(now[np.array(scenario.team.start_times) > t] == tr.eta0)
        before = now
    assert np.all(now < 0.1 * tr.eta0)


@pytest.mark.parametrize("layout", ["per_uav", "team"])
def test_the_chattering_guard_holds_the_dynamic_law_too(layout):
    """The dynamic law decides its broadcasts, so `coordination.chattering` applies to it:
    a rate bound it passes (more than 0.5 a second over 10 s) stops the run naming the UAV
    (its message has no threshold to give: the law has none); with action `dwell` the run
    goes on, each UAV given the dwell from the broadcast that passed the bound, and no two
    of its later broadcasts closer than it."""
    base = {"coordination.trigger": "!Dynamic {}", "team.layout": layout,
            "coordination.chattering.max_rate": "0.5", "coordination.chattering.window": "10.0"}
    stopped = simulate(load_scenario("paper_simulation", overrides=base))
    assert stopped.status == "stopped" and stopped.t_end < 30.0
    assert re.match(r"UAV \d is chattering: 6 broadcasts within [\d.]+ s up to t = [\d.]+ s "
                    r"\(\d+ per second, above coordination\.chattering\.max_rate = 0\.5\)\. ",
                    stopped.message), stopped.message
    dwelt = simulate(load_scenario("paper_simulation", overrides={
        **base, "coordination.chattering.action": "dwell",
        "coordination.chattering.dwell": "2.0"}))
    assert dwelt.status == "completed"
    assert any(since is not None for since in dwelt.dwell_imposed)
    for events, since in zip(dwelt.broadcasts, dwelt.dwell_imposed):
        if since is not None:
            assert np.diff(events[events[:, 0] > since, 0]).min() >= 2.0 - 1e-9
