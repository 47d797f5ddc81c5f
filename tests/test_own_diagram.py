"""The coordination in a Drake user's own Diagram (`add_coordination`): the example of
docs/add_coordination.md, three of Drake's QuadrotorPlants under StabilizingLQRControllers
about set points moving along their desired paths, run as written; its events are those
of the coordination alone, and the quadrotors follow their paths as the linearised closed
loop says they should."""
import re
from pathlib import Path

import numpy as np
import pytest
from pydrake.examples import QuadrotorPlant, StabilizingLQRController
from pydrake.systems.primitives import Linearize
from scipy.linalg import expm

from stcpf_drake import Coordination, add_coordination, load_scenario, simulate
from stcpf_drake.builder import build

DOC = Path(__file__).resolve().parent.parent / "docs" / "add_coordination.md"
EXAMPLE = re.search(r"```python\n(.*?)```", DOC.read_text(), re.S).group(1)


@pytest.fixture(scope="module", params=["per_uav", "team"])
def example(request):
    """The example's namespace after it ran, in each layout."""
    code = EXAMPLE.replace('{"output.compare_continuous": "false"}',
                           '{"output.compare_continuous": "false", '
                           f'"team.layout": "{request.param}"}}')
    assert code != EXAMPLE
    namespace = {"__name__": "example"}
    exec(compile(code, str(DOC), "exec"), namespace)
    return namespace


def test_the_events_are_those_of_the_coordination_alone(example):
    scenario, context = example["scenario"], example["context"]
    coordination = example["coordination"]
    assert isinstance(coordination, Coordination)
    alone = simulate(load_scenario("paper_simulation", overrides={
        "output.compare_continuous": "false", "team.layout": scenario.team.layout}))
    got = example["broadcasts"]
    assert [len(b) for b in got] == [len(b) for b in alone.broadcasts] == [18, 19, 12]
    for mine, theirs in zip(got, alone.broadcasts):
        np.testing.assert_allclose(mine, theirs, rtol=0, atol=1e-9)
    np.testing.assert_allclose(coordination.final_gamma(context), alone.final_gamma, atol=1e-9)
    assert context.get_time() == scenario.duration


def closed_loop():
    """A + B D of the quadrotor linearised about hover under its LQR u = u0 + D x."""
    quadrotor = QuadrotorPlant()
    lqr = StabilizingLQRController(quadrotor, [0.0, 0.0, 0.0])
    context = quadrotor.CreateDefaultContext()
    context.SetContinuousState(np.zeros(12))
    quadrotor.get_input_port().FixValue(context, lqr.y0())
    linear = Linearize(quadrotor, context)
    return linear.A() + linear.B() @ lqr.D()


def linear_prediction(t, v_ref):
    """The position error x_p - p_d that the linearised closed loop gives under the set
    point's velocity v_ref (3, T): with x_d = [p_d, 0, v_d, 0] and dp_d/dt = v_d, the
    error x_e = x - x_d obeys x_e' = A_cl x_e - E dv_d/dt (E: the velocity rows), so
    w = x_e + E v_d obeys w' = A_cl w - A_cl E v_d, which takes v_d's jumps (the steps
    of dgamma/dt at the broadcasts) without differentiating them; v_d held over each log
    interval."""
    a_cl = closed_loop()
    e = np.zeros((12, 3))
    e[6:9] = np.eye(3)
    w = np.zeros(12)                      # at rest on p_d(0): x_e(0) = 0, v_d(0) = 0
    out = np.zeros((3, len(t)))
    big = np.zeros((15, 15))              # exact hold: [[A, -A E], [0, 0]]
    big[:12, :12], big[:12, 12:] = a_cl, -a_cl @ e
    steps = {}
    for k in range(1, len(t)):
        dt = round(t[k] - t[k - 1], 12)
        if dt not in steps:
            steps[dt] = expm(big * dt)
        w = steps[dt][:12] @ np.concatenate([w, v_ref[:, k - 1]])
        out[:, k] = w[:3]
    return out


def test_the_quadrotors_follow_their_paths(example):
    """|p_i - p_i^d(gamma_i)| is at most 0.2 m (0.18 m measured, at gamma ~ 19 where the
    climb's ramp down and the horizontal ramp up overlap). Why: the LQR lags a set point
    that accelerates, by the L1 norm of its closed loop's response to acceleration,
    0.26 s^2 along x and y and 0.12 s^2 along z, times the set point's acceleration (up to
    0.64 m/s^2 along each ramp), plus the response to the set point's velocity steps at
    the broadcasts; the error measured is that of the linearised closed loop driven by
    the same set point within 1 cm (the tilts stay under 0.1 rad), and the quadrotors
    travel their 28 m."""
    path, offsets, context = example["path"], example["OFFSETS"], example["context"]
    for i, log in enumerate(example["logs"]):
        record = log.FindLog(context)
        t, data = np.asarray(record.sample_times()), record.data()
        p_d, tangent, rate, x = data[0:3], data[3:6], data[6], data[7:19]
        tracking = x[0:3] - p_d
        assert np.linalg.norm(tracking, axis=0).max() < 0.2
        predicted = linear_prediction(t, tangent * rate)
        assert np.abs(tracking - predicted).max() < 0.01
        assert np.abs(x[3:5]).max() < 0.1                        # roll and pitch, rad
        gamma = example["coordination"].final_gamma(context)[i]
        np.testing.assert_allclose(p_d[:, -1], path.position(gamma) + np.array(offsets[i]),
                                   atol=1e-9)
        assert np.linalg.norm(x[0:3, -1] - x[0:3, 0]) > 27.0


def test_l1_gain_of_the_closed_loop_is_as_the_bound_says():
    """The figures the bound above quotes: the L1 norm of the position error's response
    to a unit acceleration of the set point, per axis."""
    a_cl = closed_loop()
    step = expm(a_cl * 1e-3)
    x = np.zeros((12, 3))
    x[6:9] = np.eye(3)
    l1 = np.zeros(3)
    for _ in range(20_000):                                      # 20 s: e^-2.2 t has decayed
        l1 += np.abs(x[:3]).sum(axis=1) * 1e-3
        x = step @ x
    np.testing.assert_allclose(l1, [0.262, 0.259, 0.124], atol=2e-3)
    dc = -np.linalg.solve(a_cl, np.eye(12)[:, 6:9])[:3]          # steady lag, constant accel
    assert np.all(np.diag(dc) <= l1 + 1e-9)


def test_build_is_add_coordination_with_a_log():
    """build() takes the coordination from add_coordination: the same readers, and each
    UAV's ports come from its group, the team layout's through a split made when they
    are first asked for (a coordination-only Diagram has none), before Build only."""
    from pydrake.systems.framework import DiagramBuilder
    built = build(load_scenario("paper_simulation"))
    c = built.coordination
    assert {p.get_system().get_name() for p in c.gamma} == {"uav1", "uav2", "uav3"}
    assert c.hint_port() is c.schedule.GetOutputPort("next_event")
    team = load_scenario("paper_simulation", overrides={"team.layout": "team"})
    built = build(team)
    assert not any(s.get_name().endswith("_split") for s in built.diagram.GetSystems())
    with pytest.raises(RuntimeError, match="before builder.Build"):
        built.coordination.gamma
    builder = DiagramBuilder()
    c = add_coordination(builder, team)
    assert len(c.gamma) == len(c.gamma_rate) == 3 and c.gamma is c.gamma
    assert {p.get_system().get_name() for p in c.gamma} == {"gamma_split"}
    assert {"gamma_split", "gamma_rate_split"} <= {
        s.get_name() for s in builder.Build().GetSystems()}


def test_a_prefix_keeps_the_names_of_the_users_systems_free():
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource
    builder = DiagramBuilder()
    builder.AddNamedSystem("uav1", ConstantVectorSource([0.0]))
    builder.AddNamedSystem("network", ConstantVectorSource([0.0]))
    coordination = add_coordination(builder, load_scenario("paper_simulation"),
                                    prefix="coordination_")
    diagram = builder.Build()
    assert diagram.HasSubsystemNamed("coordination_uav1")
    assert diagram.HasSubsystemNamed("coordination_network")
    assert coordination.members[0].get_name() == "coordination_uav1"


@pytest.mark.parametrize("layout", ["per_uav", "team"])
def test_a_second_coordination_needs_a_prefix_of_its_own(layout):
    """A clash of names is refused before anything is added, naming the systems and
    prefix=; Drake's Build would abort the process on it."""
    from pydrake.systems.framework import DiagramBuilder
    scenario = load_scenario("paper_simulation", overrides={"team.layout": layout})
    builder = DiagramBuilder()
    add_coordination(builder, scenario)
    count = len(builder.GetSystems())
    first = "network" if layout == "per_uav" else "team"      # the team's one system
    with pytest.raises(ValueError, match=rf"'{first}'.*prefix="):
        add_coordination(builder, scenario)
    assert len(builder.GetSystems()) == count
    second = add_coordination(builder, scenario, prefix="second_")
    with pytest.raises(ValueError, match=f"'second_{first}'.*prefix='coordination_second_'"):
        add_coordination(builder, scenario, prefix="second_")
    assert len(second.gamma) == 3
    diagram = builder.Build()
    assert diagram.HasSubsystemNamed(first) and diagram.HasSubsystemNamed(f"second_{first}")
