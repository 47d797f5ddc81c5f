"""The network block: ideal, delayed and lossy links."""
import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from exact_reference import solve, threshold_function
from stcpf_drake import load_scenario, simulate
from stcpf_drake.analysis.metrics import max_disagreement
from stcpf_drake.analysis.network import packet_log, packet_summary
from stcpf_drake.coordination import IdealNetwork, LossyNetwork, make_groups
from stcpf_drake.coordination.config import Continuous, Ideal, Lossy
from stcpf_drake.coordination.foresight import OFFSET
from stcpf_drake.coordination.network import InFlight
from stcpf_drake.graph import CommunicationGraph

ACCURACY = 1e-4                         # a witness window of 0.01 * accuracy = 1e-6 s
WATCHED = OFFSET * 0.01 * ACCURACY      # how far past an arrival it is watched (builder's)
PAIR = CommunicationGraph.from_edges(2, [[1, 2]])       # links 2 -> 1 and 1 -> 2


class Pair:
    """A lossy network between UAVs 1 and 2 in a Simulator of its own, each UAV's packet
    (gamma_k, t_k, k) fixed on its input (none sent at first), advanced by plain AdvanceTo
    calls: no run loop's step hints."""

    def __init__(self, **network):
        self.network = LossyNetwork(PAIR, make_groups(PAIR, np.zeros(2), "per_uav"),
                                    offset=WATCHED, **network)
        self.simulator = Simulator(self.network)
        self.context = self.simulator.get_mutable_context()
        self.context.SetAccuracy(ACCURACY)
        for uav in (1, 2):
            self.send(uav, [0.0, 0.0, 0.0])
        self.simulator.Initialize()

    def send(self, uav, packet):
        self.network.GetInputPort(f"uav{uav}_packets").FixValue(self.context,
                                                                np.asarray(packet, float))

    def inbox(self, uav):
        return self.network.GetOutputPort(f"uav{uav}_inbox").Eval(self.context)

    def next_delivery(self):
        return self.network.GetOutputPort("next_delivery").Eval(self.context)[0]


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


@pytest.mark.parametrize("at_arrival", [False, True])
def test_a_delayed_packet_is_foreseen_and_delivered_at_its_arrival(at_arrival):
    """UAV 1's first packet, sent at 0.5 s on a 0.3-s delay: foreseen at once (its arrival
    plus the watch's offset, the run loop's step hint) though the network has not yet
    recorded it, not in the inbox before it arrives, and in it from then on, stamped
    0.8 s, its area the integral of -s up to then (nothing heard before): after a plain
    AdvanceTo past it (the witness ends a step there), or a step that starts at the
    arrival itself (a timed event there), which delivers it at once."""
    pair = Pair(delay=0.3)
    assert pair.next_delivery() == np.inf                     # nothing on its way
    pair.simulator.AdvanceTo(0.5)
    pair.send(1, [0.5, 0.5, 1.0])
    arrival = 0.5 + 0.3
    assert pair.next_delivery() == arrival + WATCHED
    np.testing.assert_array_equal(pair.inbox(2), np.zeros(5))
    for t in (arrival, arrival + WATCHED / 2) if at_arrival else (1.0,):
        pair.simulator.AdvanceTo(t)
    np.testing.assert_allclose(pair.inbox(2), [0.5, 0.5, 1.0, arrival, -0.32], rtol=0,
                               atol=1e-15)
    np.testing.assert_array_equal(pair.inbox(1), np.zeros(5))   # UAV 2 sent nothing
    assert pair.next_delivery() == np.inf


def test_a_lost_packet_is_neither_foreseen_nor_delivered():
    """On a network that loses every packet (loss 1), a packet sent is never foreseen nor
    delivered, however long the run waits."""
    pair = Pair(delay=0.3, loss=1.0)
    pair.simulator.AdvanceTo(0.5)
    pair.send(1, [0.5, 0.5, 1.0])
    assert pair.next_delivery() == np.inf
    pair.simulator.AdvanceTo(2.0)
    np.testing.assert_array_equal(pair.inbox(2), np.zeros(5))
    assert pair.next_delivery() == np.inf


@pytest.mark.parametrize("loss", [0.0, 1.0])
def test_an_undelayed_network_shows_a_packet_at_once_unless_it_is_lost(loss):
    """With neither delay nor jitter (the constructor's defaults) a packet is in the
    inbox the instant it is sent, as on the ideal network, before any step records it,
    stamped with its t_k; nothing is ever foreseen to arrive. One the link loses (loss
    1) never shows, before or after the network records it."""
    pair = Pair(loss=loss)
    pair.simulator.AdvanceTo(0.5)
    pair.send(1, [0.5, 0.5, 1.0])
    want = np.zeros(5) if loss else [0.5, 0.5, 1.0, 0.5, -0.125]
    np.testing.assert_allclose(pair.inbox(2), want, rtol=0, atol=1e-15)
    assert pair.next_delivery() == np.inf
    pair.simulator.AdvanceTo(1.0)
    np.testing.assert_allclose(pair.inbox(2), want, rtol=0, atol=1e-15)
    assert pair.next_delivery() == np.inf


@pytest.mark.parametrize("given", [{}, {"loss": 0.5, "jitter": 0.1}])
def test_a_lossy_networks_defaults_are_a_scenarios(given):
    """A LossyNetwork made without delay, jitter, loss or seed draws the fates that the
    scenario's `network: !Lossy` of the same keys draws (delay, jitter and loss 0, seed 0),
    so that the broadcast log replays them (`packet_log`)."""
    graph = CommunicationGraph.from_edges(3, [[1, 2], [2, 3]])
    network = LossyNetwork(graph, make_groups(graph, np.zeros(3), "per_uav"), offset=0.0,
                           **given)
    scenario = Lossy(**given).fate(0)
    for count in range(1, 21):
        assert network.fate(2, 3, count, 0) == scenario(2, 3, count, 0)
    if not given:
        assert network.fate(2, 3, 1, 0) == (False, 0.0, 0)


def test_a_broadcast_the_network_did_not_record_is_an_error():
    """A UAV whose count moves on by two between two Simulator steps (a broadcast the
    network never recorded, so that the log's replay would not be the run) stops the run
    with an error, rather than the network's losing the packet silently."""
    pair = Pair(delay=0.3)
    pair.send(1, [0.0, 0.0, 1.0])
    pair.simulator.AdvanceTo(0.5)
    pair.send(1, [0.5, 0.5, 3.0])
    with pytest.raises(RuntimeError, match="missed a packet"):
        pair.next_delivery()


def test_only_the_ideal_network_takes_the_senders_areas():
    """The ideal network takes each sender's own estimate's area (the receiver's is the
    same), but not under continuous communication (none is held); the lossy one takes
    the packets only (a receiver's area is its own history of what arrived)."""
    groups = make_groups(PAIR, np.zeros(2), "per_uav")
    packets = {"uav1_packets", "uav2_packets"}
    for network, inputs in [
            (IdealNetwork(groups), packets | {"uav1_estimate_area", "uav2_estimate_area"}),
            (IdealNetwork(groups, areas=False), packets),
            (LossyNetwork(PAIR, groups, offset=0.0), packets)]:
        names = {network.get_input_port(k).get_name()
                 for k in range(network.num_input_ports())}
        assert names == inputs
        assert (network.get_estimate_area_input_port("uav1") is None) == (inputs == packets)


@pytest.mark.parametrize("edges, senders", [
    ([[1, 2]], {1: [2], 2: [1]}),
    ([[1, 2], [2, 3]], {1: [2], 2: [1, 3], 3: [2]})])
@pytest.mark.parametrize("layout", ["per_uav", "team"])
def test_each_ideal_inbox_depends_on_its_senders_packets_only(edges, senders, layout):
    """Each group's inbox on the ideal network is computed from its senders' packets and
    areas alone (the other inputs left unset) and depends on nothing else in Drake's eyes
    (no direct feedthrough), so that Drake recomputes it only when a sender's packet
    changes."""
    n = len(senders)
    graph = CommunicationGraph.from_edges(n, edges)
    groups = make_groups(graph, np.zeros(n), layout)
    network = IdealNetwork(groups)
    for g in groups:
        heard = [j for i in g.uavs for j in senders[i]]
        givers = [h for h in groups if set(h.uavs) & set(heard)]
        context = network.CreateDefaultContext()
        for h in givers:
            network.GetInputPort(f"{h.name}_packets").FixValue(
                context, np.concatenate([[10.0 * j, j, 1.0] for j in h.uavs]))
            network.GetInputPort(f"{h.name}_estimate_area").FixValue(context, -0.5 * h.uavs)
        inbox = network.GetOutputPort(f"{g.name}_inbox")
        np.testing.assert_array_equal(inbox.Eval(context).reshape(-1, 5),
                                      np.reshape([[10.0 * j, j, 1.0, j, -0.5 * j]
                                                  for j in heard], (-1, 5)))
        for k in range(network.num_input_ports()):
            port = network.get_input_port(k)
            feeds = any(port.get_name().startswith(f"{h.name}_") for h in givers)
            assert network.HasDirectFeedthrough(k, inbox.get_index()) == feeds, port


def test_packets_in_flight_come_out_once_each_in_order_of_arrival():
    """The packets in flight, sent in two batches out of order: each split at t gives
    those that arrived by t, t itself included, in order of arrival, each once; what is
    left arrives later. Nothing is in flight at first."""
    def rows(*arrivals):                    # (arrival, link, gamma_k, t_k, k)
        return np.array([[a, k, 0.0, 0.0, 1.0] for k, a in enumerate(arrivals)])

    empty = InFlight()
    assert empty.next_arrival() == np.inf and len(empty.split(10.0)[0]) == 0
    flight = empty.with_sent(rows(0.3, 0.1)).with_sent(rows(0.2, 0.4, 0.1))
    assert flight.next_arrival() == 0.1
    out = []
    for t in (0.05, 0.1, 0.25, 0.3, 0.35):
        arrived, flight = flight.split(t)
        assert np.all(arrived[:, 0] <= t)
        assert flight.next_arrival() > t
        out.append(arrived[:, 0].tolist())
    assert out == [[], [0.1, 0.1], [0.2], [0.3], []]
    assert flight.next_arrival() == 0.4
