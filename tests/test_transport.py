"""The tethered transport: physical balances, the mission reference, bad input, faults."""
import functools
import json

import numpy as np
import pytest

from catenary import catenary_pulls
from stcpf_drake import load_run, load_scenario, simulate
from stcpf_drake.analysis.transport import drift_on_the_ground, lift_off_time, transport_summary
from stcpf_drake.builder import build_diagram
from stcpf_drake.cli import EXIT_STOPPED, main
from stcpf_drake.mission import MissionPath, desired_path
from stcpf_drake.physics import (GRAVITY, axial_stiffness, cable_stiffness,
                                 quaternion_to_rotation, resting_height)
from stcpf_drake.results import coordination_alone
from stcpf_drake.scenario import ScenarioError

SHORT = """
duration: 8.0
team: {start_times: [7.0, 7.5, 7.9], edges: [[1, 2], [2, 3]]}
output: {log_period: 0.02, compare_continuous: false}
transport:
  plant: {time_step: 0.01}
  control: {inner_period: 0.01}
  wind: {mean: [0.0, 0.0, 0.0], gust_intensity: 0.0}
"""
HANGING = "transport: {payload: {start: hanging}, path: {start_altitude: 20.0}}"


def short(extra=""):
    scenario = load_scenario("paper_experiment", data=SHORT)
    return load_scenario(None, data=scenario.to_yaml() + "\n" + extra) if extra else scenario


@pytest.fixture(scope="module")
def hover_on_ground():
    return simulate(short())


@pytest.fixture(scope="module")
def hover_with_payload():
    return simulate(short(HANGING))


def settled(run, since=5.0):
    return run.physics["t"] >= since


def rope_pulls(run, keep):
    """Per cable, the elastic catenary's pull on its UAV and on the payload (`catenary_pulls`)
    between the mean of its logged ends over the samples `keep`: (N, 3) each."""
    cable = run.scenario.transport.cable
    ends = run.physics["chain"][..., keep].mean(axis=-1)            # (N, 2, 3)
    pulls = [catenary_pulls(top, bottom, cable.initial_length, cable.density * GRAVITY,
                            axial_stiffness(cable)) for top, bottom in ends]
    return np.array([on_uav for on_uav, _ in pulls]), np.array([on_payload for _, on_payload in
                                                                pulls])


def test_hover_alone_needs_thrust_equal_to_weight_and_its_hanging_rope(hover_on_ground):
    """Over the payload on the ground each UAV's thrust balances its weight and the pull of
    its slack rope, which hangs as the elastic catenary between its ends (its weight more
    than half on the UAV)."""
    run = hover_on_ground
    p, keep = run.physics, settled(hover_on_ground)
    weight = np.array([0.0, 0.0, run.scenario.transport.quadrotor.mass * GRAVITY])
    on_uav, _ = rope_pulls(run, keep)
    thrust = p["rotor_thrusts"].sum(axis=1)[:, keep]
    np.testing.assert_allclose(thrust.mean(axis=1), np.linalg.norm(weight - on_uav, axis=1),
                               rtol=5e-3)
    rope = run.scenario.transport.cable.density * GRAVITY * 14.0
    assert np.all(thrust.mean(axis=1) - weight[2] > 0.5 * rope)
    # it holds p_i^d(0), the ropes' weight taken up since t = 0
    error = np.linalg.norm(p["uav_position"] - p["desired_position"], axis=1)
    assert error[:, settled(run, since=7.0)].max() < 0.05


def test_ropes_shorter_than_their_reach_hang_slack_as_catenaries(hover_on_ground):
    """UAVs lower than the cables reach over the payload on the ground: no rope pulls more
    than it weighs (none goes taut), the pull of each at both ends is the elastic
    catenary's within 15 % (the small-sag catenary's error at 2 % slack: 9 % at the UAV,
    13 % at the payload), and the payload stays on the ground."""
    run = hover_on_ground
    p, keep = run.physics, settled(hover_on_ground)
    assert len(p["cable_events"]) == 0
    on_uav, on_payload = rope_pulls(run, keep)
    np.testing.assert_allclose(p["tension"][:, keep].mean(axis=1),
                               np.linalg.norm(on_uav, axis=1), rtol=0.15)
    np.testing.assert_allclose(p["tension_payload"][:, keep].mean(axis=1),
                               np.linalg.norm(on_payload, axis=1), rtol=0.15)
    assert np.all(p["tension"] < run.scenario.transport.cable.density * GRAVITY * 14.0 * 1.5)
    assert np.all(np.abs(p["payload_position"][2] - 0.15) < 0.01)


@pytest.mark.parametrize("model", ["massless", pytest.param("beads", marks=pytest.mark.slow)])
def test_the_payload_stays_where_it_was_put_while_no_cable_pulls(model):
    """paper_experiment up to 53 s, the wind (2.2 m/s and gusts) on the payload and the
    cables from t = 0 and the UAVs starting at 37.4-49.7 s: while every cable pulls the
    resting payload with less than its rope's weight (1.22 N; hanging slack a massless one
    pulls it with about 0.4 N, a chain of beads, whose pieces the wind blows aside, with
    0.2-0.7 N) it moves less than 1 cm (a sphere rolled 0.94 m with massless cables, 0.06
    m with beads), and it stands on its bottom face, its weight on the ground."""
    scenario = load_scenario("paper_experiment", overrides={
        "duration": "53.0", "output.figures": "false",
        "transport.cable.model": f"!{model.capitalize()}"})
    run = simulate(scenario)
    p, rest = run.physics, resting_height(scenario.transport)
    cable = scenario.transport.cable
    weight = cable.density * GRAVITY * cable.initial_length
    moved, samples = drift_on_the_ground(p, rest, slack=weight)
    assert samples > 100                         # over 5 s of it, at the 0.05 s log period
    assert moved < 0.01
    slack = (p["tension_payload"] < weight).all(axis=0)
    assert np.abs(p["payload_position"][2, slack] - rest).max() < 1e-3
    np.testing.assert_allclose(np.abs(p["payload_quaternion"][0, slack]), 1.0, atol=1e-6)


def test_the_clearance_is_the_lowest_corners_height():
    """Against the eight corners turned by quaternion_to_rotation, for random attitudes;
    upright, the bottom face's height; on an edge (45 degrees about x), z - (y + z) / 2^1.5."""
    import itertools
    from stcpf_drake.analysis.transport import clearance
    rng = np.random.default_rng(5)
    size = np.array([0.4, 0.3, 0.2])
    q = rng.normal(size=(4, 50))
    q[:, :2] = [[1.0, np.cos(np.pi / 8)], [0.0, np.sin(np.pi / 8)], [0.0, 0.0], [0.0, 0.0]]
    position = np.vstack([rng.normal(size=(2, 50)), rng.uniform(0.0, 2.0, 50)])
    got = clearance({"payload_quaternion": q, "payload_position": position}, size)
    corners = np.array(list(itertools.product((-0.5, 0.5), repeat=3))) * size
    expected = [position[2, k] + (corners @ quaternion_to_rotation(q[:, k]).T)[:, 2].min()
                for k in range(50)]
    np.testing.assert_allclose(got, expected, atol=1e-12)
    assert got[0] == pytest.approx(position[2, 0] - 0.1, abs=1e-12)
    assert got[1] == pytest.approx(position[2, 1] - 0.5 / 2 ** 1.5, abs=1e-12)


def test_lifted_payload_weight_is_carried_by_the_cables(hover_with_payload):
    """The ropes' pulls on the payload, the elastic catenary's between their logged ends,
    hold its weight; the tensions at both ends of each rope are the catenary's, and each
    UAV's thrust balances its weight and its rope's pull."""
    run, keep = hover_with_payload, settled(hover_with_payload)
    p, transport = run.physics, run.scenario.transport
    on_uav, on_payload = rope_pulls(run, keep)
    np.testing.assert_allclose(on_payload[:, 2].sum(), transport.payload.mass * GRAVITY,
                               rtol=1e-2)
    np.testing.assert_allclose(p["tension"][:, keep].mean(axis=1),
                               np.linalg.norm(on_uav, axis=1), rtol=1e-2)
    np.testing.assert_allclose(p["tension_payload"][:, keep].mean(axis=1),
                               np.linalg.norm(on_payload, axis=1), rtol=1e-2)
    weight = np.array([0.0, 0.0, transport.quadrotor.mass * GRAVITY])
    thrust = p["rotor_thrusts"].sum(axis=1)
    np.testing.assert_allclose(thrust[:, keep].mean(axis=1),
                               np.linalg.norm(weight - on_uav, axis=1), rtol=1e-2)


def test_the_payload_quaternion_written_has_unit_norm(tmp_path):
    """A hanging payload swinging in the wind for 4 s: the plant's quaternion drifts off
    unit norm (by 3e-7 here); physics.npz holds it of unit norm."""
    from stcpf_drake.results import run_scenario
    scenario = load_scenario(None, data=short(
        "duration: 4.0\nteam: {start_times: [1.0, 2.0, 3.0]}\n" + HANGING).to_yaml(),
        overrides={"output.figures": "false", "transport.wind.gust_intensity": "0.8",
                   "transport.wind.mean": "[2.0, 1.0, 0.0]"})
    run_scenario(scenario, tmp_path)
    with np.load(tmp_path / "physics.npz") as data:
        q = data["payload_quaternion"]
    assert q.shape[0] == 4 and q.shape[1] > 100
    np.testing.assert_allclose(np.linalg.norm(q, axis=0), 1.0, rtol=0, atol=1e-12)
    assert np.abs(q[1:]).max() > 1e-6           # it turned: there was a drift to undo


@pytest.mark.parametrize("model", ["hydroelastic", "hydroelastic_with_fallback"])
def test_hydroelastic_contact_rests_the_payload_on_its_face(model):
    """A compliant box on the rigid ground: its pressure rises linearly from 0 at its
    faces to E at half its shortest edge h, so resting on a face of area A it sinks
    d = m g h / (E A) (2.8 um; point contact at its corners sinks it 8.3 um)."""
    from stcpf_drake.physics.plant import PAYLOAD_MODULUS
    scenario = load_scenario(None, data=short(
        "duration: 3.0\nteam: {start_times: [1.0, 1.5, 1.9]}").to_yaml(),
        overrides={"transport.plant.contact_model": model})
    run = simulate(scenario)
    assert run.status == "completed", run.message
    p, payload = run.physics, scenario.transport.payload
    size = np.asarray(payload.size)
    sink = payload.mass * GRAVITY * size.min() / 2 / (PAYLOAD_MODULUS * size[0] * size[1])
    rest = p["payload_position"][2, p["t"] >= 1.0]
    np.testing.assert_allclose(rest, size[2] / 2 - sink, rtol=0, atol=0.02 * sink)
    np.testing.assert_allclose(p["payload_quaternion"][0], 1.0, rtol=0, atol=1e-9)


def test_physics_feeds_nothing_back_into_the_mission_times():
    scenario = short("team: {start_times: [1.0, 2.0, 3.0]}\n" + HANGING)
    coupled = simulate(scenario)
    reference = simulate(coordination_alone(scenario))
    for a, b in zip(coupled.broadcasts, reference.broadcasts):
        assert len(a) == len(b)
        np.testing.assert_allclose(a, b, atol=1e-6)


def cables_at(scenario, uav_shift, uav_velocity=(0, 0, 0), taut=(0.0, 0.0, 0.0), drop=0.0):
    diagram = build_diagram(scenario)
    context = diagram.CreateDefaultContext()
    plant = diagram.GetSubsystemByName("plant")
    cables = diagram.GetSubsystemByName("cables")
    plant_context = plant.GetMyMutableContextFromRoot(context)
    body = plant.GetBodyByName("body", plant.GetModelInstanceByName("uav1"))
    x = plant.GetPositionsAndVelocities(plant_context).copy()
    q, v = body.floating_positions_start(), body.floating_velocities_start_in_v()
    x[q + 4:q + 7] += uav_shift
    x[plant.num_positions() + v + 3:plant.num_positions() + v + 6] = uav_velocity
    x[plant.GetBodyByName("payload").floating_positions_start() + 6] -= drop
    plant.SetPositionsAndVelocities(plant_context, x)
    cable_context = cables.GetMyMutableContextFromRoot(context)
    cable_context.SetDiscreteState(0, np.array(taut))
    out = {name: cables.GetOutputPort(name).Eval(cable_context)
           for name in ("tensions", "stretch", "generalized_forces", "chain")}
    return out, body, plant


WEIGHTLESS = "transport: {cable: {density: 0.0}}"


def test_a_slack_cable_transmits_no_force():
    """A UAV climbing at 5 m/s on slack weightless cables: no tension, and the generalized
    forces of the cables' system are the climbing UAV's drag alone, area |w - v| (w - v)
    in still air (`short()` has no wind; the cables' own drag is left out here)."""
    scenario = short("transport: {cable: {density: 0.0}, wind: {cable_drag_coefficient: 0.0}}")
    assert np.all(np.asarray(scenario.transport.wind.mean) == 0.0)
    out, body, plant = cables_at(scenario, [0, 0, 0], uav_velocity=(0, 0, 5.0))
    assert np.all(out["stretch"] < 0) and np.all(out["tensions"] == 0)
    drag = np.zeros(plant.num_velocities())
    v = body.floating_velocities_start_in_v()
    drag[v + 5] = -scenario.transport.wind.uav_drag_area * 5.0 * 5.0
    np.testing.assert_array_equal(out["generalized_forces"], drag)


def test_a_steady_wind_drags_every_body_by_its_area():
    """Every body at rest on slack weightless cables in a steady 3 m/s wind along x: the
    cables' system gives each UAV area_uav 3^2 and the payload area_payload 3^2 along the
    wind, and nothing else."""
    from stcpf_drake.physics.assembly import uav_bodies
    scenario = short("transport: {wind: {mean: [3.0, 0.0, 0.0], gust_intensity: 0.0, "
                     "cable_drag_coefficient: 0.0}, cable: {density: 0.0}}")
    out, _, plant = cables_at(scenario, [0, 0, 0])
    assert np.all(out["tensions"] == 0)
    wind = scenario.transport.wind
    expected = np.zeros(plant.num_velocities())
    for body in uav_bodies(plant, scenario.n):
        expected[body.floating_velocities_start_in_v() + 3] = wind.uav_drag_area * 9.0
    expected[plant.GetBodyByName("payload").floating_velocities_start_in_v() + 3] = \
        wind.payload_drag_area * 9.0
    np.testing.assert_allclose(out["generalized_forces"], expected, rtol=1e-15, atol=0)


def test_a_cable_takes_the_cross_flow_drag_of_its_length_half_at_each_end():
    """A steady 3 m/s wind along x across three slack cables: what the cables' drag adds
    to the bodies' (Cd 0 against 1.2) is, per cable, rho Cd D L / 2 |w_n| w_n by hand (w_n
    the wind across the chord between its attachments), half at each end, and no force
    along the chord."""
    from stcpf_drake.physics.assembly import uav_bodies
    wind = "transport: {wind: {mean: [3.0, 0.0, 0.0], gust_intensity: 0.0, " \
        "cable_drag_coefficient: %s}}"
    with_drag, plain = (short(wind % cd) for cd in ("1.2", "0.0"))
    out, _, plant = cables_at(with_drag, [0, 0, 0])
    extra = out["generalized_forces"] - cables_at(plain, [0, 0, 0])[0]["generalized_forces"]
    chain = out["chain"].reshape(-1, 2, 3)
    cable = with_drag.transport.cable
    payload_v = plant.GetBodyByName("payload").floating_velocities_start_in_v()
    total = np.zeros(3)
    for i, body in enumerate(uav_bodies(plant, with_drag.n)):
        u = (chain[i, 1] - chain[i, 0]) / np.linalg.norm(chain[i, 1] - chain[i, 0])
        w_n = np.array([3.0, 0.0, 0.0]) - 3.0 * u[0] * u
        by_hand = 0.5 * 1.225 * 1.2 * cable.diameter * cable.initial_length \
            * np.linalg.norm(w_n) * w_n
        v = body.floating_velocities_start_in_v()
        np.testing.assert_allclose(extra[v + 3:v + 6], by_hand / 2, rtol=1e-12, atol=1e-15)
        assert abs(np.dot(extra[v + 3:v + 6], u)) < 1e-12
        total += by_hand / 2
    np.testing.assert_allclose(extra[payload_v + 3:payload_v + 6], total, rtol=1e-12)
    assert 0.3 < np.linalg.norm(total) < 1.2     # each at most 0.041 kg/m^2 x 14 m x 9 m^2/s^2


def test_a_taut_cable_pulls_with_k_times_stretch_and_never_pushes():
    """A weightless rope."""
    scenario = short(WEIGHTLESS)
    lift = 0.0
    for _ in range(8):                             # raise UAV 1 until 1 cm of stretch
        out, body, plant = cables_at(scenario, [0, 0, lift], taut=(1.0, 0.0, 0.0))
        lift += (0.01 - out["stretch"][0]) / 0.8
    k = cable_stiffness(scenario.transport.cable)
    assert out["stretch"][0] == pytest.approx(0.01, abs=1e-6)
    assert out["tensions"][0] == pytest.approx(k * out["stretch"][0], rel=1e-12)
    tau = out["generalized_forces"]
    v = body.floating_velocities_start_in_v()
    payload = plant.GetBodyByName("payload").floating_velocities_start_in_v()
    np.testing.assert_allclose(tau[v + 3:v + 6], -tau[payload + 3:payload + 6], atol=1e-9)
    assert np.linalg.norm(tau[v + 3:v + 6]) == pytest.approx(out["tensions"][0], rel=1e-12)
    assert tau[v + 5] < 0                          # it pulls the UAV down, toward the payload
    # closing fast while stretched: the damper would push, the rope does not
    out, _, _ = cables_at(scenario, [0, 0, lift], uav_velocity=(0, 0, -50.0), taut=(1, 0, 0))
    assert out["tensions"][0] == 0.0


@pytest.mark.parametrize("stretch", [0.002, 0.01])
def test_a_rope_with_weight_pulls_its_ends_as_the_elastic_catenary(stretch):
    """The payload lowered until every rope's chord is 2 mm or 1 cm longer than its rest
    length (the default 10 g/m rope): each rope's pulls on its UAV and on the payload are
    the elastic catenary's between its ends (within 0.1 % of its tension; at 2 mm the sag
    takes up about as much as the rope stretches), and all of them add up to the ropes'
    weight, down."""
    from stcpf_drake.physics.assembly import uav_bodies
    scenario = short()
    cable = scenario.transport.cable
    drop = 0.0
    for _ in range(8):
        out, _, plant = cables_at(scenario, [0, 0, 0], drop=drop)
        ends = out["chain"].reshape(-1, 2, 3)
        d = np.linalg.norm(ends[:, 0] - ends[:, 1], axis=1)
        drop += (cable.initial_length + stretch - d[0]) / 0.8
    np.testing.assert_allclose(d, cable.initial_length + stretch, rtol=0, atol=1e-5)
    pulls = [catenary_pulls(top, bottom, cable.initial_length, cable.density * GRAVITY,
                            axial_stiffness(cable)) for top, bottom in ends]
    tau = out["generalized_forces"]
    scale = np.linalg.norm(pulls[0][0])
    for body, (on_uav, _) in zip(uav_bodies(plant, scenario.n), pulls):
        v = body.floating_velocities_start_in_v()
        np.testing.assert_allclose(tau[v + 3:v + 6], on_uav, rtol=0, atol=1e-3 * scale)
    v = plant.GetBodyByName("payload").floating_velocities_start_in_v()
    np.testing.assert_allclose(tau[v + 3:v + 6], sum(on for _, on in pulls), rtol=0,
                               atol=3e-3 * scale)
    np.testing.assert_allclose(tau.reshape(-1, 6)[:, 3:].sum(axis=0),
                               [0.0, 0.0, -scenario.n * cable.density * GRAVITY * 14.0],
                               rtol=0, atol=1e-12)
    np.testing.assert_allclose(out["tensions"][:scenario.n], [np.linalg.norm(on) for on, _ in
                                                                pulls], rtol=1e-3)


def test_mission_reference_matches_the_printed_formulas():
    path = MissionPath()
    g = np.linspace(0.0, 120.0, 240001)
    d = path.derivative(g)
    v = np.hypot(d[0], d[1])

    def printed(x, up, down):
        return np.select([(x >= up) & (x < up + 5), (x >= up + 5) & (x < down),
                          (x >= down) & (x < down + 5)],
                         [1 - np.cos(2 * (x - up) / np.pi), 2.0,
                          1 + np.cos(2 * (x - down) / np.pi)], 0.0)
    np.testing.assert_allclose(v, printed(g, 15, 100), atol=1e-12)
    np.testing.assert_allclose(d[2], printed(g, 5, 17), atol=1e-12)
    heading = -np.concatenate([[0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(g))]) / 30
    moving = v > 0.1
    np.testing.assert_allclose(d[0][moving] / v[moving], np.cos(heading[moving]), atol=1e-6)
    np.testing.assert_allclose(d[1][moving] / v[moving], np.sin(heading[moving]), atol=1e-6)
    p = path.position(g)
    np.testing.assert_allclose(np.hypot(p[0], p[1] + 30.0)[g >= 20], 30.0, atol=1e-9)
    climb = np.sum(0.5 * (d[2, 1:] + d[2, :-1]) * np.diff(g))
    assert p[2, -1] - p[2, 0] == pytest.approx(climb, abs=1e-6)
    integral = p[:, :1] + np.concatenate(
        [np.zeros((3, 1)), np.cumsum(0.5 * (d[:, 1:] + d[:, :-1]) * np.diff(g), axis=1)], axis=1)
    np.testing.assert_allclose(p, integral, atol=1e-6)
    system = desired_path(path, [[1.0, -2.0, 0.5]])          # the C++ system, in closed form
    context = system.CreateDefaultContext()
    for gamma in (0.0, 7.3, 12.0, 18.2, 50.0, 101.5, 110.0):
        system.get_input_port().FixValue(context, [gamma])
        out = system.get_output_port().Eval(context)
        np.testing.assert_allclose(out[:3], path.position(np.array([gamma]))[:, 0]
                                   + [1.0, -2.0, 0.5], atol=1e-12)
        np.testing.assert_allclose(out[3:], path.derivative(np.array([gamma]))[:, 0],
                                   atol=1e-12)
    exact = MissionPath(ramp="raised_cosine")
    assert exact.horizontal.speed(19.999999) == pytest.approx(2.0, abs=1e-9)
    assert path.horizontal.speed(19.999999) == pytest.approx(1.9991, abs=1e-4)


@pytest.mark.parametrize("yaml, key", [
    ("transport: {cable: {length: 5.0}}", "transport.cable.length.*never leave"),
    ("transport: {payload: {mass: 40.0}}", "transport.payload.mass.*cannot lift"),
    ("transport: {formation: [[0.0, 0.0, 0.0]]}", "transport.formation"),
    ("transport: {payload: {mass: 0.0}}", "transport.payload.mass"),
    ("transport: {quadrotor: {mass: -4.6}}", "transport.quadrotor.mass"),
    ("transport: {cable: {length: -14.0}}", "transport.cable.length"),
    ("transport: {cable: {diameter: 0.0}}", "transport.cable.diameter"),
    ("transport: {path: {start_altitude: 20.0}}", "start stretched"),
    ("transport: {payload: {start: floating}}", "transport.payload.start"),
    ("transport: {payload: {radius: 0.15}}", r"payload.radius: no longer a key.*size: \[x, y"),
    ("transport: {payload: {size: [0.3, 0.3]}}", "transport.payload.size"),
    ("transport: {payload: {size: [0.3, 0.3, 0.0]}}", "transport.payload.size"),
    ("transport: {payload: {size: [0.3, 0.1, 0.3]}}", "attach_radius.*top face.*0.05"),
    ("transport: {wind: {mean: [1.0, 2.0]}}", "transport.wind.mean"),
    ("transport: {control: {inner_period: 0.5}}", "transport.control.inner_period"),
    ("transport: {plant: {contact_model: magic}}", "transport.plant.contact_model"),
    ("transport: {quadrotor: {max_takeoff_mass: 4.0}}", "max_takeoff_mass"),
    ("transport: {cabel: {length: 14.0}}", "cabel"),
    ("transport: {plant: {time_step: 0.0}}", "simulator.integration_scheme.*error-controlled"),
])
def test_bad_transport_input_names_the_key(yaml, key):
    with pytest.raises(ScenarioError, match=key):
        load_scenario("paper_experiment", data=yaml)


def test_a_broken_cable_stops_the_run_and_keeps_its_results(tmp_path, capsys):
    """A cable past its breaking strain fails the run at once; its results are kept and
    read back: its status and reason, and no broadcasts, none having started."""
    out = tmp_path / "broken"
    path = tmp_path / "brittle.yaml"
    path.write_text(short("transport: {payload: {start: hanging}, path: {start_altitude: 20.0}, "
                          "cable: {breaking_strain: 1.0e-4}}").to_yaml())
    assert main(["run", str(path), "--out", str(out), "--no-figures"]) == EXIT_STOPPED
    assert "breaking strain" in capsys.readouterr().err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed" and "cable" in summary["reason"]
    assert summary["sim_time_s"] < 1.0
    assert (out / "physics.npz").exists()
    run = load_run(out)
    assert (run.status, run.message) == ("failed", summary["reason"])
    assert summary["broadcasts"] == [0, 0, 0]
    assert [b.shape for b in run.broadcasts] == [(0, 2)] * 3


def test_the_command_line_names_the_replay_it_wrote(tmp_path, capsys):
    path, out = tmp_path / "replay.yaml", tmp_path / "out"
    path.write_text(short("duration: 1.0\nteam: {start_times: [0.5, 0.6, 0.7]}\n"
                          "transport: {meshcat: true}").to_yaml())
    assert main(["run", str(path), "--out", str(out), "--no-figures"]) == 0
    assert f"(the replay: {out}/replay.html)" in capsys.readouterr().out
    assert (out / "replay.html").exists()


def test_meshcat_replay_is_one_offline_html_file(tmp_path):
    from stcpf_drake.results import run_scenario
    scenario = short("duration: 2.0\nteam: {start_times: [1.0, 1.5, 1.9]}\n"
                     "transport: {meshcat: true}")
    outcome = run_scenario(scenario, tmp_path)
    html = (tmp_path / "replay.html").read_text()
    assert len(html) > 100_000
    assert "<script src=" not in html.replace(" ", "")      # everything inlined
    assert outcome.summary["status"] == "completed"


def test_the_meshcat_server_listens_on_localhost_only_and_draws_the_cables():
    from stcpf_drake.visualization import CableVisuals, make_meshcat
    meshcat = make_meshcat()
    assert meshcat.web_url().startswith("http://localhost:")
    CableVisuals(meshcat, 3)
    assert meshcat.HasPath("/drake/cables/cable3/taut")
    assert meshcat.HasPath("/drake/cables/cable3/slack")


def test_continuous_plant_switches_cables_by_witness_and_balances_the_payload():
    scenario = short("duration: 6.0\nteam: {start_times: [5.0, 5.5, 5.9]}\n"
                     "simulator: {accuracy: 1.0e-4}\n"
                     "transport: {plant: {time_step: 0.0}, payload: {start: hanging}, "
                     "path: {start_altitude: 20.0}}")
    diagram = build_diagram(scenario)
    cables = diagram.GetSubsystemByName("cables")
    context = diagram.CreateDefaultContext()
    assert len(cables.GetWitnessFunctions(cables.GetMyContextFromRoot(context))) == 3
    discrete = build_diagram(short()).GetSubsystemByName("cables")
    assert discrete.GetWitnessFunctions(discrete.CreateDefaultContext()) == []
    run = simulate(scenario)
    keep = run.physics["t"] > 4.0
    _, on_payload = rope_pulls(run, keep)
    np.testing.assert_allclose(on_payload[:, 2].sum(), scenario.transport.payload.mass * GRAVITY,
                               rtol=1e-2)


def test_two_durations_give_the_same_flight_over_the_shorter_one():
    """Gusts, starts during the run and the payload lifting: a 6 s run is the first 6 s
    of a 9 s run, sample for sample."""
    gusty = SHORT.replace("gust_intensity: 0.0", "gust_intensity: 0.8, seed: 3") \
        .replace("[7.0, 7.5, 7.9]", "[1.0, 2.0, 3.0]")
    runs = [simulate(load_scenario("paper_experiment", data=gusty + f"duration: {d}\n"))
            for d in (6.0, 9.0)]
    p, q = runs[0].physics, runs[1].physics
    keep = q["t"] <= p["t"][-1]
    np.testing.assert_array_equal(p["t"], q["t"][keep])
    for key in ("uav_position", "payload_position", "tension"):
        np.testing.assert_array_equal(p[key], q[key][..., keep], err_msg=key)
    for a, b in zip(runs[0].broadcasts, runs[1].broadcasts):
        np.testing.assert_array_equal(a, b[:len(a)])


def reference_tracker(model, x, command, integral, *, dt=0.01, kv=2.5, ki=0.6, tilt=30.0,
                      frequency=12.0, damping=0.9):
    """The inner loop written with numpy matrices, as a second implementation."""
    R = quaternion_to_rotation(x[0:4])
    omega = R.T @ x[7:10]
    error = x[10:13] - command
    integral = np.clip(integral + error * dt, -10.0, 10.0)
    a = -kv * error - ki * integral
    a[2] = max(a[2] + GRAVITY, 0.3 * GRAVITY)
    horizontal = np.hypot(a[0], a[1])
    limit = np.tan(np.radians(tilt)) * a[2]
    if horizontal > limit:
        a[:2] *= limit / horizontal
    force = model.mass * a
    b3 = force / np.linalg.norm(force)
    b2 = np.cross(b3, [1.0, 0.0, 0.0])
    b2 /= np.linalg.norm(b2)
    R_d = np.column_stack([np.cross(b2, b3), b2, b3])
    E = R_d.T @ R - R.T @ R_d
    e_R = 0.5 * np.array([E[2, 1], E[0, 2], E[1, 0]])
    J = model.inertia
    moment = J @ (-frequency ** 2 * e_R - 2 * damping * frequency * omega) \
        + np.cross(omega, J @ omega)
    wrench = np.concatenate([[force @ R[:, 2]], moment])
    rotors = np.clip(np.linalg.inv(model.allocation) @ wrench, 0.0, model.max_rotor_thrust)
    return rotors, integral


@pytest.mark.parametrize("n", [1, 3])
def test_the_velocity_tracker_on_floats_matches_the_numpy_law(n):
    """A group's tracker (one UAV, the per-UAV block; three, the team's) against the
    numpy law, UAV by UAV."""
    from stcpf_drake.control import VelocityTracker
    from stcpf_drake.physics import QuadrotorModel
    model = QuadrotorModel.from_config(load_scenario("paper_experiment").transport.quadrotor)
    tracker = VelocityTracker(model, n, period=0.01, velocity_gain=2.5, integral_gain=0.6,
                              max_tilt_deg=30.0, attitude_frequency=12.0, attitude_damping=0.9)
    context = tracker.CreateDefaultContext()
    values = tracker.CreateDefaultContext().get_mutable_discrete_state()
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = rng.normal(size=(n, 4))
        x = np.hstack([q / np.linalg.norm(q, axis=1, keepdims=True), rng.normal(size=(n, 3)),
                       rng.normal(size=(n, 3)), 3 * rng.normal(size=(n, 3))])
        command, integral = 3 * rng.normal(size=(n, 3)), rng.normal(size=(n, 3))
        tracker.GetInputPort("velocity_command").FixValue(context, command.ravel())
        tracker.GetInputPort("uav_state").FixValue(context, x.ravel())
        context.SetDiscreteState(np.concatenate([np.zeros(4 * n), integral.ravel()]))
        tracker._update(context, values)
        out = values.get_vector(0).value().ravel()
        for i in range(n):
            rotors, expected = reference_tracker(model, x[i], command[i], integral[i])
            np.testing.assert_allclose(out[4 * i:4 * i + 4], rotors, rtol=1e-12, atol=1e-9)
            np.testing.assert_allclose(out[4 * n + 3 * i:4 * n + 3 * i + 3], expected,
                                       rtol=1e-12, atol=1e-12)


def test_the_compiled_inner_loop_is_its_python_bit_for_bit():
    """`track_rows` compiled (what the trackers run) against its plain Python, on random
    states of three UAVs, tilt-limited ones among them."""
    from stcpf_drake.control.follower import (TrackerGains, compiled_track_rows, track_rows)
    from stcpf_drake.physics import QuadrotorModel
    model = QuadrotorModel.from_config(load_scenario("paper_experiment").transport.quadrotor)
    gains = TrackerGains(
        dt=0.01, kv=2.5, ki=0.6, tan_tilt=np.tan(np.radians(30.0)),
        J=tuple(tuple(row) for row in model.inertia.tolist()), kR=144.0, kW=21.6,
        mixer=tuple(tuple(row) for row in np.linalg.inv(model.allocation).tolist()),
        mass=model.mass, t_max=model.max_rotor_thrust)
    rng = np.random.default_rng(5)
    compiled = compiled_track_rows()
    for _ in range(200):
        q = rng.normal(size=(3, 4))
        x = np.hstack([q / np.linalg.norm(q, axis=1, keepdims=True), rng.normal(size=(3, 3)),
                       rng.normal(size=(3, 3)), 5 * rng.normal(size=(3, 3))]).ravel()
        command, integral = 5 * rng.normal(size=9), rng.normal(size=9)
        mine, theirs = np.empty(21), np.empty(21)
        compiled(gains, x, command, integral, mine)
        track_rows(gains, x.tolist(), command.tolist(), integral.tolist(), theirs)
        np.testing.assert_array_equal(mine, theirs)


def test_a_groups_desired_paths_are_each_uavs():
    """The desired paths of a group (the team's one system) give, UAV by UAV, what each
    UAV's own gives: positions first, then tangents."""
    path, offsets = MissionPath(), [[1.0, -2.0, 0.5], [0.0, 3.0, 0.0], [-4.0, 0.0, 1.0]]
    group = desired_path(path, offsets)
    own = [desired_path(path, [offset]) for offset in offsets]
    context = group.CreateDefaultContext()
    contexts = [system.CreateDefaultContext() for system in own]
    for gamma in ([0.0, 7.3, 12.0], [50.0, 101.5, 110.0]):
        group.get_input_port().FixValue(context, gamma)
        out = group.get_output_port().Eval(context)
        for i, (system, mine) in enumerate(zip(own, contexts)):
            system.get_input_port().FixValue(mine, [gamma[i]])
            alone = system.get_output_port().Eval(mine)
            np.testing.assert_array_equal(out[3 * i:3 * i + 3], alone[:3])
            np.testing.assert_array_equal(out[9 + 3 * i:9 + 3 * i + 3], alone[3:])


@functools.lru_cache(maxsize=None)
def through_lift_off(model: str, log_period: float, density: float = 0.01):
    """paper_experiment up to 56 s, through the cables' snap at lift-off (54.4-54.7 s)."""
    return simulate(load_scenario("paper_experiment", overrides={
        "duration": "56.0", "output.log_period": str(log_period),
        "transport.cable.model": model, "transport.cable.density": density,
        "output.compare_continuous": "false"}))


@pytest.mark.parametrize("model, periods", [
    ("!Massless", (0.05, 0.005)),
    pytest.param("!Beads {segments: 4}", (0.05,), marks=pytest.mark.slow)])
def test_the_tension_a_run_reports_is_every_plant_steps_not_the_logs(model, periods):
    """The cables keep the extremes of the tensions the plant steps with, and every switch
    between slack and taut: through paper_experiment's snap at lift-off, a log of every
    plant step (0.01 s; a ninth of it, the bead chain's sub-step) has the same largest and
    smallest tension to the last bit, and neither the scenario's 0.05 s log (which misses
    the peak) nor a 0.005 s one (massless cables) changes them, the switches, the lift-off
    (the first plant step the payload is clear) or the payload's largest swing after it:
    what the run's summary reports."""
    step = transport_summary(through_lift_off(model, 0.05))["cable_bounce"]["time_step_s"]
    assert step == (0.01 if model == "!Massless" else 0.01 / 9)
    run = through_lift_off(model, step)
    every = run.physics
    lift = lift_off_time(run)
    assert lift is not None and lift % 0.05 > 1e-6         # between the 0.05 s log's samples
    reported = ("lift_off_time_s", "cable_tension_min_N", "cable_tension_max_N",
                "cable_tension_max_at_s", "cable_tension_at_payload_min_N",
                "cable_tension_at_payload_max_N", "cable_events", "payload_swing_max_deg")
    summary = transport_summary(run)
    logged = np.concatenate([every["tension"], every["tension_payload"]])
    np.testing.assert_array_equal(every["tension_max"], logged.max(axis=1))
    np.testing.assert_array_equal(every["tension_min"], logged.min(axis=1))
    np.testing.assert_array_equal(every["tension_max_at"],
                                  every["t"][logged.argmax(axis=1)])
    assert len(every["cable_events"]) > 0
    for period in periods:
        other = through_lift_off(model, period).physics
        for key in ("tension_max", "tension_max_at", "tension_min", "cable_events",
                    "segment_switches"):
            np.testing.assert_array_equal(other[key], every[key])
        other_summary = transport_summary(through_lift_off(model, period))
        assert {key: other_summary[key] for key in reported} == \
            {key: summary[key] for key in reported}
        sampled = np.concatenate([other["tension"], other["tension_payload"]]).max(axis=1)
        assert np.all(sampled <= every["tension_max"])
    coarse = through_lift_off(model, 0.05).physics
    sampled = np.concatenate([coarse["tension"], coarse["tension_payload"]]).max()
    assert sampled <= every["tension_max"].max()
    if model == "!Massless":          # the bead chains' peak falls on a sample of that log
        assert sampled < every["tension_max"].max()


def test_a_massless_cable_pulls_from_the_plant_step_it_goes_taut():
    """Through paper_experiment's lift-off on weightless ropes, logged at every plant step:
    at each step a cable is longer than its rest length (stretch > 0) its pull is on, the
    first step of a taut spell included (it stretches then, so k (d - L) + c d' > 0), and
    no cable pulls while it is slack. With the mode of the step before, the first step
    pulled nothing: the snap gained energy a step's worth of stretch later."""
    p = through_lift_off("!Massless", 0.01, 0.0).physics
    taut, pulling = p["stretch"] > 0.0, p["tension"] > 0.0
    first = taut[:, 1:] & ~taut[:, :-1]
    assert first.sum() >= 3                          # every cable went taut at least once
    assert np.all(pulling[:, 1:][first])
    assert not np.any(pulling & ~taut)
