"""The network block: ideal, delayed and lossy links."""
import numpy as np
import pytest

from exact_reference import solve, threshold_function
from stcpf_drake import load_scenario, simulate
from stcpf_drake.analysis.metrics import max_disagreement
from stcpf_drake.analysis.network import packet_log, packet_summary
from stcpf_drake.coordination.config import Continuous, Ideal


def test_lossless_network_with_no_delay_reproduces_the_ideal_events_exactly():
    ideal = simulate(load_scenario("paper_simulation"))
    lossy = simulate(load_scenario("paper_simulation", data="network: !Lossy {}"))
    # the same events to round-off, which the late, ill-conditioned events amplify
    for a, b in zip(ideal.broadcasts, lossy.broadcasts):
        assert a.shape == b.shape
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-9)


@pytest.mark.parametrize("delay", [0.1, 0.3])
def test_fixed_delay_matches_an_independent_delayed_consensus_solution(delay):
    run = simulate(load_scenario("paper_simulation",
                                 data=f"network: !Lossy {{delay: {delay}}}"))
    exact, gamma = solve([2.0, 4.0, 7.0], [(1, 2), (2, 3)], 0.5, 30.0,
                         threshold_function("restarting_clock"), delay=delay)
    for got, want in zip(run.broadcasts, exact):
        assert len(got) == len(want)
        np.testing.assert_allclose(got, np.array(want), atol=1e-9)
    np.testing.assert_allclose(run.final_gamma, gamma, atol=1e-9)


@pytest.mark.parametrize("loss", [0.2, 0.5])
def test_loss_rate_is_binomial_and_consensus_holds(loss):
    scenario = load_scenario("paper_simulation", data=(
        f"duration: 60.0\nnetwork: !Lossy {{loss: {loss}, seed: 11}}"))
    run = simulate(scenario)
    log = packet_log(run)
    n, lost = len(log), log[:, 4].sum()
    sigma = np.sqrt(n * loss * (1 - loss))
    assert abs(lost - n * loss) < 4 * sigma, (n, lost)
    # consensus still holds: the team ends within the restarting clock's neighbourhood
    assert max_disagreement(run) < 0.25
    summary = packet_summary(run)
    assert summary["sent"] == n and summary["lost"] == lost


@pytest.mark.parametrize("network", [
    "!Lossy {loss: 0.3, delay: 0.05, jitter: 0.2, seed: 3}",
    "!Lossy {delay: 0.02, seed: 5, burst: {p_good_to_bad: 0.1, p_bad_to_good: 0.3, "
    "loss_good: 0.05, loss_bad: 0.8}}"])
def test_a_lossy_run_is_the_consensus_of_the_packets_its_network_delivered(network):
    """The events of a run on a lossy network are those of the independent event-driven
    solution given each packet's fate (lost, or its delay) as packet_log gives them: what
    the network delivered, late and out of order, and nothing it lost. A network that
    lost nothing, or delivered on another delay, gives other events; the fates' rates are
    held to the configuration by the tests below."""
    run = simulate(load_scenario("paper_simulation", data=f"network: {network}"))
    log = packet_log(run)
    assert log[:, 4].sum() > 5 and log[:, 7].sum() + log[:, 4].sum() < len(log)
    fates = {(int(r[0]), int(r[1]), int(r[2])): (bool(r[4]), r[5]) for r in log}
    exact, gamma = solve([2.0, 4.0, 7.0], [(1, 2), (2, 3)], 0.5, 30.0,
                         threshold_function("restarting_clock"),
                         fates=lambda j, i, count: fates[(j, i, count)])
    for got, want in zip(run.broadcasts, exact):
        assert len(got) == len(want)
        np.testing.assert_allclose(got, np.array(want), atol=1e-9)
    np.testing.assert_allclose(run.final_gamma, gamma, atol=1e-9)
    lossless, _ = solve([2.0, 4.0, 7.0], [(1, 2), (2, 3)], 0.5, 30.0,
                        threshold_function("restarting_clock"),
                        fates=lambda j, i, count: (False, fates[(j, i, count)][1]))
    assert [len(e) for e in lossless] != [len(e) for e in exact] or not np.allclose(
        np.concatenate(lossless), np.concatenate(exact), atol=1e-6)


def test_jitter_reorders_and_older_packets_are_discarded():
    run = simulate(load_scenario("periodic", data=(
        "duration: 10.0\nnetwork: !Lossy {delay: 0.05, jitter: 0.3, seed: 2}")))
    log = packet_log(run)
    assert log[:, 7].sum() > 0                        # some arrived after a newer one
    assert np.all((log[:, 5] >= 0.05) & (log[:, 5] < 0.35))


def test_bursty_loss_clusters():
    run = simulate(load_scenario("periodic", data=(
        "duration: 30.0\nnetwork: !Lossy {seed: 5, burst: {p_good_to_bad: 0.05, "
        "p_bad_to_good: 0.2, loss_good: 0.0, loss_bad: 0.9}}")))
    log = packet_log(run)
    link = log[(log[:, 0] == 1) & (log[:, 1] == 2)][:, 4]
    assert 0 < link.mean() < 1
    runs = np.diff(np.flatnonzero(np.diff(np.concatenate([[0], link, [0]]))))[::2]
    assert runs.max() >= 3                            # losses come in bursts


def test_same_seed_same_packets():
    s = load_scenario("paper_simulation", data="network: !Lossy {loss: 0.3, seed: 4}")
    np.testing.assert_array_equal(packet_log(simulate(s)), packet_log(simulate(s)))


def test_a_lossy_run_is_compared_with_the_continuous_protocol_on_the_ideal_network(tmp_path):
    from stcpf_drake import run_scenario
    scenario = load_scenario("paper_simulation", overrides={
        "network": "!Lossy {delay: 0.1}", "duration": "12.0"})
    outcome = run_scenario(scenario, tmp_path)
    assert outcome.run.status == "completed"
    assert isinstance(outcome.reference.scenario.network, Ideal)
    assert isinstance(outcome.reference.scenario.coordination, Continuous)
    assert "continuous_reference" in outcome.summary
    assert (tmp_path / "fig4_gamma.png").exists()


@pytest.mark.parametrize("protocol, in_flight", [("periodic", 1), ("periodic", 10),
                                                 ("periodic", 50), ("self_triggered", 1),
                                                 ("self_triggered", 10),
                                                 ("self_triggered", 50)])
def test_any_number_of_packets_in_flight_matches_an_independent_delayed_solution(
        protocol, in_flight):
    """A fixed delay of `in_flight` periods (periodic, 0.02 s) or of `in_flight` times the
    mean interval between one UAV's broadcasts (self-triggered, a small alpha so that they
    come often): every packet on every link arrives, however many are on their way, and the
    events and the final gamma are those of an exact delayed solution."""
    if protocol == "periodic":
        extra, thr, period = "coordination: !Periodic {period: 0.02}", None, 0.02
        delay = in_flight * 0.02
    else:
        extra, period = "coordination: {trigger: !RestartingClock {alpha: 0.02, beta: 0.5}}", None
        thr = threshold_function("restarting_clock", alpha=0.02, beta=0.5)
        delay = in_flight * 0.055           # the mean interval of this team's broadcasts
    scenario = load_scenario("paper_simulation", data=(
        f"duration: 12.0\n{extra}\noutput: {{compare_continuous: false}}\n"
        f"network: !Lossy {{delay: {delay}}}"))
    run = simulate(scenario)
    assert run.status == "completed", run.message
    exact, gamma = solve([2.0, 4.0, 7.0], [(1, 2), (2, 3)], 0.5, 12.0, thr, delay=delay,
                         period=period)
    for got, want in zip(run.broadcasts, exact):
        want = np.array(want)
        want = want[want[:, 0] < 12.0 - 1e-12]
        assert len(got) == len(want)
        np.testing.assert_allclose(got, want, atol=1e-9)
    np.testing.assert_allclose(run.final_gamma, gamma, atol=1e-9)
    log = packet_log(run)
    deliveries = np.sort(log[:, 6])
    sent = np.sort(log[:, 3])
    most = max(np.searchsorted(sent, t, side="right") - np.searchsorted(deliveries, t,
                                                                           side="right")
               for t in sent)
    links = len(scenario.graph().edges) * 2
    assert most / links >= 0.8 * in_flight        # that many were on their way at once
