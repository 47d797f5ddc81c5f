"""The Drake systems one at a time."""
import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, Demultiplexer

from stcpf_drake import build_diagram, load_scenario
from stcpf_drake.coordination import (ConsensusLaw, ExponentialThreshold, IdealNetwork,
                                      SelfTriggeredBroadcaster, mission_clock)
from stcpf_drake.graph import CommunicationGraph


def add_clock(builder, rates, mu_affine, broadcaster):
    """A mission clock driven by the output port `rates`, wired with `mu_affine` into
    `broadcaster`; returns the clock and the splitter of its state."""
    clock = builder.AddSystem(mission_clock())
    state = builder.AddSystem(Demultiplexer(2))
    builder.Connect(rates, clock.get_input_port())
    builder.Connect(clock.get_output_port(), state.get_input_port())
    builder.Connect(mu_affine, broadcaster.GetInputPort("mu_affine"))
    for k, name in enumerate(("gamma", "drift")):
        builder.Connect(state.get_output_port(k), broadcaster.GetInputPort(name))
    return clock, state


def simulator_of(builder):
    simulator = Simulator(builder.Build())
    context = simulator.get_mutable_context()
    context.SetAccuracy(1e-6)
    return simulator, context


def clock_and_broadcaster(mu, threshold, gamma0=0.0):
    """A clock started at t = 0 and its broadcaster, under a constant mu."""
    builder = DiagramBuilder()
    rates = builder.AddSystem(ConstantVectorSource([1.0, mu, 0.0]))
    mu_affine = builder.AddSystem(ConstantVectorSource([mu, 0.0]))
    broadcaster = builder.AddSystem(SelfTriggeredBroadcaster(1, 0.0, threshold))
    clock, _ = add_clock(builder, rates.get_output_port(), mu_affine.get_output_port(),
                         broadcaster)
    simulator, context = simulator_of(builder)
    clock.GetMyMutableContextFromRoot(context).SetContinuousState([gamma0, 0.0])
    return simulator, broadcaster


def test_trigger_times_match_the_analytic_crossing():
    """Constant mu: e = -mu tau after each broadcast, so every interval solves
    |mu| tau = a exp(-beta tau / 2)."""
    mu, a, beta = -0.2, 0.5, 2.0
    threshold = ExponentialThreshold(alpha=a, beta=beta, l_ii=1.0, restarting=True)
    simulator, broadcaster = clock_and_broadcaster(mu, threshold)
    simulator.AdvanceTo(10.0)
    events = broadcaster.broadcasts(broadcaster.GetMyContextFromRoot(simulator.get_context()))
    lo, hi = 0.0, 10.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if abs(mu) * mid < a * math.exp(-beta * mid / 2) else (lo, mid)
    tau = 0.5 * (lo + hi)
    np.testing.assert_allclose(np.diff(events[:, 0]), tau, atol=1e-9)
    np.testing.assert_allclose(events[:, 1], (1 + mu) * events[:, 0], atol=1e-9)


def test_error_keeps_its_precision_when_gamma_is_large():
    """gamma = 1e9: gamma-hat - gamma would carry errors of ulp(1e9) ~ 1e-7;
    e_i formed from the drift D_i keeps full relative precision."""
    mu = 3e-9
    threshold = ExponentialThreshold(alpha=1.0, beta=1e-3, l_ii=1.0, restarting=True)
    simulator, broadcaster = clock_and_broadcaster(mu, threshold, gamma0=1e9)
    simulator.AdvanceTo(2.5)
    sub = broadcaster.GetMyContextFromRoot(simulator.get_context())
    error = broadcaster.GetOutputPort("error").Eval(sub)[0]
    assert error == pytest.approx(-mu * 2.5, rel=1e-12)


def test_clock_waits_for_its_start_and_starts_exactly():
    """A lone UAV (no neighbours, so mu = 0): gamma holds at 0 until t_start = 1.3, then
    runs at rate 1 from exactly there, and the first packet is (0, 1.3, 1)."""
    builder = DiagramBuilder()
    consensus = builder.AddSystem(ConsensusLaw(k=0.5, degree=0, t_start=1.3))
    broadcaster = builder.AddSystem(SelfTriggeredBroadcaster(
        1, 1.3, ExponentialThreshold(alpha=10.0, beta=0.1, l_ii=1.0, restarting=True)))
    _, state = add_clock(builder, consensus.GetOutputPort("rate_affine"),
                         consensus.GetOutputPort("mu_affine"), broadcaster)
    builder.Connect(broadcaster.GetOutputPort("packet"), consensus.GetInputPort("own_packet"))
    simulator, context = simulator_of(builder)
    consensus.GetInputPort("inbox").FixValue(consensus.GetMyMutableContextFromRoot(context),
                                             np.zeros(0))
    gamma = state.get_output_port(0)
    simulator.AdvanceTo(1.0)
    assert gamma.Eval(state.GetMyContextFromRoot(context))[0] == 0.0
    assert consensus.GetOutputPort("started").Eval(
        consensus.GetMyContextFromRoot(context))[0] == 0.0
    simulator.AdvanceTo(3.0)
    assert gamma.Eval(state.GetMyContextFromRoot(context))[0] == pytest.approx(1.7, abs=1e-12)
    packet = broadcaster.GetOutputPort("packet").Eval(broadcaster.GetMyContextFromRoot(context))
    np.testing.assert_allclose(packet, [0.0, 1.3, 1.0])


def test_ideal_network_delivers_the_neighbours_packets():
    graph = CommunicationGraph.from_edges(3, [[1, 2], [2, 3]])
    network = IdealNetwork(graph)
    context = network.CreateDefaultContext()
    for j in range(1, 4):
        network.GetInputPort(f"uav{j}_packet").FixValue(context, [10.0 * j, j, 1.0])
    np.testing.assert_array_equal(network.GetOutputPort("uav2_inbox").Eval(context),
                                  [10.0, 1.0, 1.0, 30.0, 3.0, 1.0])
    np.testing.assert_array_equal(network.GetOutputPort("uav3_inbox").Eval(context),
                                  [20.0, 2.0, 1.0])


def test_diagram_reads_like_the_paper():
    diagram = build_diagram(load_scenario("paper_simulation"))
    names = {s.get_name() for s in diagram.GetSystems()}
    assert {"uav1", "uav2", "uav3", "network"} <= names
    uav = diagram.GetSubsystemByName("uav2")
    assert {s.get_name() for s in uav.GetSystems()} >= {
        "mission_clock", "clock_state", "broadcaster", "consensus"}
    assert {"telemetry", "log"} <= names


@pytest.mark.parametrize("smooth", [True, False])
def test_foresight_lands_just_past_the_crossing(smooth):
    """The refinement of `next_trigger`'s bracket, with Newton's method (smooth witness)
    or regula falsi (a dwell's maximum), against scipy's root: never before it, and
    at most 2e-13 relative after."""
    from scipy.optimize import brentq
    from stcpf_drake.coordination.broadcaster import _just_past_root

    def w(s):
        return 0.5 * math.exp(-(s - 10.0)) - 0.2 * (s - 10.0) - 0.01 * (s - 10.0) ** 2

    def slope(s):
        return -0.5 * math.exp(-(s - 10.0)) - 0.2 - 0.02 * (s - 10.0)
    root = brentq(w, 10.0, 14.0, xtol=1e-15, rtol=8.9e-16)
    got = _just_past_root(w, root - 0.004, root + 0.006, slope if smooth else None)
    assert root <= got <= root + 2e-13 * root
    assert w(got) <= 0.0
