"""Cables with mass (chains of beads) and reeled cables, against the elastic catenary, the
wave speed sqrt(T / rho), the massless cable, the geometry of a reel and static balances."""
import math
import re

import numpy as np
import pytest

from catenary import elastic_catenary
from stcpf_drake import load_scenario, simulate
from stcpf_drake.physics import GRAVITY, BeadChains, Rope
from stcpf_drake.physics.cables import bounce, largest_stable_step, sub_stepped
from stcpf_drake.physics.plant import rope
from stcpf_drake.scenario import ScenarioError

# A 4 mm rope of E = 2 GPa, the former default, which the bead chain's tests below were
# measured on (their scenarios pin it).
EA = 2.0e9 * math.pi * 0.004 ** 2 / 4.0


def hanging_chain(beads, length=12.0, span=10.0, rise=2.0, density=0.5):
    """A chain of beads between fixed ends 10 m above the ground, at rest: its tensions at
    both ends and its lowest point (from the lower end's height)."""
    rope = Rope(EA, 50.0, density, 0.15)
    chains = BeadChains(1, beads, rope)
    ends = np.array([[[0.0, 0.0, 10.0], [span, 0.0, 10.0 + rise]]])
    L = np.array([length])
    x = chains.relax(ends, chains.straight(ends, L), L)
    nodes = np.concatenate([ends[:, :1], x, ends[:, 1:]], axis=1)
    _, _, top, bottom = chains.step(ends, np.zeros_like(ends), x, np.zeros_like(x), L, 0.01,
                                    np.array([True]))
    ends_tension = np.linalg.norm(np.concatenate([top, bottom]), axis=1)
    return chains, ends, x, ends_tension, nodes[0, :, 2].min() - 10.0


def test_a_bead_cable_between_two_points_settles_to_the_elastic_catenary():
    """Sag and both end tensions within 5 %, 0.5 % and 0.1 % for 4, 16 and 64 beads."""
    H, V, top, bottom, lowest = elastic_catenary(10.0, 2.0, 12.0, 0.5 * GRAVITY, EA)
    errors = []
    for beads, tolerance in ((4, 0.05), (16, 0.005), (64, 0.001)):
        _, _, _, tension, low = hanging_chain(beads)
        error = max(abs(tension[0] - top) / top, abs(tension[-1] - bottom) / bottom,
                    abs(low - lowest) / abs(lowest))
        assert error < tolerance, (beads, error)
        errors.append(error)
    assert errors[0] > errors[1] > errors[2]


def dense_linear_step(taut, u, d, d_dot, closing, rest, mass, stiffness, damping, h,
                      velocities, load):
    """The linear step of `chain_linear_step` as one dense (3n x 3n) system, the pieces'
    Jacobians K_s = alpha I + beta u u' and C_s = c u u' placed by the chain's incidence
    matrix D (a piece's end node less its start node) and solved by LAPACK:
    (M + D'(h C + h^2 K)D) dv = h (load - D' pull) - h^2 D' K D v. The beads' velocities
    after it and every piece's force over the step, pull + K r + C (the change of its
    relative velocity), r its relative displacement."""
    n = len(load)
    k, c = np.where(taut, stiffness / rest, 0.0), np.where(taut, damping / rest, 0.0)
    pull = np.maximum(0.0, k * (d - rest) + c * d_dot)[:, None] * u
    uu = u[:, :, None] * u[:, None, :]
    K = (k * (1.0 - rest / d))[:, None, None] * np.eye(3) + (k * rest / d)[:, None, None] * uu
    C = c[:, None, None] * uu
    D = np.zeros((n + 1, n + 2))                        # pieces by nodes
    D[np.arange(n + 1), np.arange(1, n + 2)], D[np.arange(n + 1), np.arange(n + 1)] = 1.0, -1.0
    inner = D[:, 1:-1]                                  # on the beads
    A = mass * np.eye(3 * n) + sum(np.kron(np.outer(inner[s], inner[s]), h * C[s] + h * h * K[s])
                                   for s in range(n + 1))
    drift = np.einsum("sab,sb->sa", K, D @ velocities)  # K (v_s+1 - v_s), the ends' too
    b = h * (load - inner.T @ pull) - h * h * inner.T @ drift
    dv = np.linalg.solve(A, b.ravel()).reshape(n, 3)
    v1 = velocities[1:-1] + dv
    r = h * (D @ np.concatenate([velocities[:1], v1, velocities[-1:]]))
    change = inner @ dv
    return v1, pull + np.einsum("sab,sb->sa", K, r) + np.einsum("sab,sb->sa", C, change)


@pytest.mark.parametrize("beads, tolerance", [(1, 1e-12), (8, 1e-12), (40, 1e-11)])
def test_the_chains_block_tridiagonal_solve_is_the_dense_one(beads, tolerance):
    """A chain's linear step (`chain_linear_step`, compiled and plain) against the dense
    system of `dense_linear_step`: a chain of the default rope (58.6 kN, 14 m) bent and
    moving at random, every other piece stretched up to 0.1 % and the others slack, two of
    the stretched ignored (slack for the step, as a pushing piece is): the same velocities
    and forces to round-off, 1e-12 of their largest up to 8 beads, 1e-11 at 40 (the
    system's condition grows as n^2: over 200 draws the largest differences were 3e-13 at
    8 beads and 4e-12 at 40, where both solves are some 1.5e-12 from a 40-digit one)."""
    from stcpf_drake.physics import cables
    rng = np.random.default_rng(beads)
    n, length, h = beads, 14.0, 0.01
    rest = length / (n + 1)
    u = rng.normal(size=(n + 1, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    stretched = np.arange(n + 1) % 2 == 0
    d = rest * np.where(stretched, 1.0 + rng.uniform(1e-4, 1e-3, n + 1),
                        rng.uniform(0.9, 0.999, n + 1))
    velocities = rng.normal(size=(n + 2, 3))
    closing = np.diff(velocities, axis=0)
    d_dot = (u * closing).sum(axis=1)
    taut = d > rest
    if n > 4:
        taut[[2, 4]] = False
    assert taut.any() and not taut.all()
    mass = 0.0089 * rest
    load = rng.normal(size=(n, 3))
    expected_v1, expected_force = dense_linear_step(taut, u, d, d_dot, closing, rest, mass,
                                                    58559.0, 136.3, h, velocities, load)
    for step in (cables.chain_linear_step, cables.compiled_cables().chain_linear_step):
        v1, force = np.empty((n, 3)), np.empty((n + 1, 3))
        step(taut, u, d, d_dot, closing, rest, mass, 58559.0, 136.3, h, velocities, load,
             v1, force)
        np.testing.assert_allclose(v1, expected_v1, rtol=0,
                                   atol=tolerance * np.abs(expected_v1).max())
        np.testing.assert_allclose(force, expected_force, rtol=0,
                                   atol=tolerance * np.abs(expected_force).max())


def step_one_chain(chains, nodes, velocities, L, h, t=0.0):
    """`chains.step` of one chain of `nodes` (n + 2, 3: its ends and its beads) moving at
    `velocities`, attached at both ends: its (x1, v1, top, bottom)."""
    return [out[0] for out in chains.step(
        nodes[None, [0, -1]], velocities[None, [0, -1]], nodes[None, 1:-1],
        velocities[None, 1:-1], np.array([L]), h, np.array([True]), t=t)]


def step_against_dense(nodes, velocities, rope, L, h, t=0.0, gusts=None, area=0.0):
    """`BeadChains.step` (`chain_step`, compiled and plain) of one chain of `nodes` (n + 2,
    3) moving at `velocities`, against the dense step (`dense_linear_step`) of its pieces
    written out here: each piece's length, unit vector and rate d' = u . (v_b - v_a) from
    its nodes, slack where shorter than its rest length, and its weight and drag
    (`cable_drag` of the air's velocity at its middle, `GustField.at`, less its nodes' mean
    velocity) half on each of its nodes, the end nodes' on the bodies. No taut piece may
    push (the step is then one linear solve). Returns the pieces' modes and the taut
    pieces' pulls."""
    from stcpf_drake.physics import GustField, cables
    from stcpf_drake.physics.aero import cable_drag
    gusts = gusts or GustField.calm()
    n = len(nodes) - 2
    rest, beads = L / (n + 1), np.arange(n + 2) % (n + 1) > 0
    chord = np.diff(nodes, axis=0)
    d = np.linalg.norm(chord, axis=1)
    u, closing = chord / d[:, None], np.diff(velocities, axis=0)
    taut, mass = d > rest, rope.density * rest
    at_nodes = np.zeros((n + 2, 3))
    at_nodes[:, 2] = -mass * GRAVITY * np.where(beads, 1.0, 0.5)
    for s in range(n + 1 if area > 0.0 else 0):
        air = gusts.at(0.5 * (nodes[s] + nodes[s + 1]), t) - 0.5 * (velocities[s]
                                                                     + velocities[s + 1])
        at_nodes[s:s + 2] += 0.5 * np.array(cable_drag(*air, *u[s], area * rest))
    v1, force = dense_linear_step(taut, u, d, (u * closing).sum(axis=1), closing, rest, mass,
                                  rope.axial_stiffness, rope.damping, h, velocities,
                                  at_nodes[1:-1])
    pulls = (u * force).sum(axis=1)[taut]
    assert np.all(pulls > 0.0)
    stepped = step_one_chain(BeadChains(1, n, rope, wind=gusts, cable_area=area), nodes,
                             velocities, L, h, t)
    plain = np.empty((n, 3)), np.empty((n, 3)), np.empty(3), np.empty(3)
    cables.chain_step(nodes, velocities, L, h, True, rope.axial_stiffness, rope.damping,
                      rope.density, GRAVITY, t, gusts.arrays(), area, *plain)
    scale = np.abs(force).max()
    for x1, got_v1, top, bottom in (stepped, plain):
        np.testing.assert_allclose(got_v1, v1, rtol=0, atol=1e-12 * np.abs(v1).max())
        np.testing.assert_allclose(x1, nodes[1:-1] + h * v1, rtol=0, atol=1e-12)
        np.testing.assert_allclose(top, force[0] + at_nodes[0], rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(bottom, at_nodes[-1] - force[-1], rtol=0,
                                   atol=1e-12 * scale)
    return taut, pulls


def test_a_chains_step_is_the_dense_step_of_its_pieces_in_a_gust_field():
    """A chain bent in 3-D, moving at random through a gust field at t = 2.7 s, one of its
    pieces slack: its step is that of `step_against_dense`."""
    from stcpf_drake.physics import GustField
    from stcpf_drake.physics.config import WindConfig
    rng = np.random.default_rng(5)
    n = 6
    gusts = GustField.of(WindConfig(mean=[6.0, 2.0, 0.0], gust_intensity=3.0, seed=11))
    nodes = [0.0, 0.0, 30.0] + np.linspace(0.0, 1.0, n + 2)[:, None] * [10.0, 6.0, -10.0]
    nodes[1:-1] += rng.normal(scale=0.1, size=(n, 3))
    taut, _ = step_against_dense(nodes, rng.normal(scale=0.2, size=(n + 2, 3)),
                                 Rope(EA, 50.0, 0.05, 0.15), 14.0, 0.01, t=2.7, gusts=gusts,
                                 area=10 * CABLE_AREA)
    assert 0 < taut.sum() < n + 1


@pytest.mark.parametrize("n", [1, 4])
def test_a_light_level_chains_step_is_the_dense_step_of_its_pieces(n):
    """A nearly level chain of a soft rope (500 N) 0.2 % stretched, its nodes moving up and
    down at random: every piece pulls, about 1 N, some less (the step slackens only a piece
    that would push, whatever the size of its pull or the signs of its components)."""
    rng = np.random.default_rng(6)
    nodes = [0.0, 0.0, 30.0] + np.linspace(0.0, 1.0, n + 2)[:, None] * [10.02, 0.0, 0.0]
    nodes[1:-1, 2] += rng.normal(scale=0.01, size=n)
    velocities = np.zeros((n + 2, 3))
    velocities[:, 2] = rng.normal(scale=2.0, size=n + 2)
    taut, pulls = step_against_dense(nodes, velocities, Rope(500.0, 0.5, 0.05, 1.0), 10.0,
                                     0.01)
    assert taut.all() and pulls.min() < 1.0


def test_a_chain_falling_onto_the_ground_stops_on_it():
    """A slack chain lying 1 mm above the ground, falling at 1 m/s and sliding at 2 m/s:
    after a step of 10 ms every bead is on the ground (z = 0), no longer falling, and
    slides on at the velocity of its free flight."""
    rope, n = Rope(EA, 50.0, 0.05, 0.15), 4
    nodes = np.linspace([0.0, 0.0, 0.001], [3.0, 0.0, 0.001], n + 2)
    velocities = np.broadcast_to([2.0, 0.0, -1.0], (n + 2, 3))
    x1, v1, _, _ = step_one_chain(BeadChains(1, n, rope), nodes, velocities, 10.0, 0.01)
    np.testing.assert_array_equal(x1[:, 2], 0.0)
    np.testing.assert_array_equal(v1[:, 2], 0.0)
    np.testing.assert_allclose(v1[:, :2], np.broadcast_to([2.0, 0.0], (n, 2)), atol=1e-12)
    np.testing.assert_allclose(x1[:, :2], nodes[1:-1, :2] + 0.01 * v1[:, :2], atol=1e-12)


def test_a_chain_relaxed_in_gusts_rests_in_the_field_at_0_s_and_one_without_air_feels_none():
    """`relax` balances a chain in the gusts at t = 0 (a step from rest then gives no bead
    more than 1e-9 m/s), which have changed by t = 5 s (a step then moves them); a chain
    given no wind and no cable area flying at 5 m/s through still air, gravity off, keeps
    its velocity: no air acts on it."""
    from stcpf_drake.physics import GustField
    from stcpf_drake.physics.config import WindConfig
    rope, n, L = Rope(EA, 50.0, 0.05, 0.15), 6, np.array([12.0])
    gusts = GustField.of(WindConfig(mean=[8.0, 0.0, 0.0], gust_intensity=3.0, seed=2))
    chains = BeadChains(1, n, rope, wind=gusts, cable_area=CABLE_AREA)
    ends, still = np.array([[[0.0, 0.0, 20.0], [0.0, 10.0, 21.0]]]), np.zeros((1, 2, 3))
    x = chains.relax(ends, chains.straight(ends, L), L)
    moved = [np.abs(chains.step(ends, still, x, np.zeros_like(x), L, 0.01, np.array([True]),
                                t=t)[1]).max() for t in (0.0, 5.0)]
    assert moved[0] < 1e-9 and moved[1] > 1e-3
    flying = np.array([0.0, 5.0, 0.0])
    ends = np.array([[[0.0, 0.0, 20.0], [10.0, 0.0, 20.0]]])
    x = chains.straight(ends, np.array([10.0]))
    _, v1, _, _ = BeadChains(1, n, rope, gravity=0.0).step(
        ends, np.broadcast_to(flying, ends.shape), x, np.broadcast_to(flying, x.shape),
        np.array([10.0]), 0.01, np.array([True]))
    np.testing.assert_allclose(v1, np.broadcast_to(flying, x.shape), rtol=0, atol=1e-12)


def test_a_bead_chain_cut_at_its_uav_pulls_nothing_there():
    """A chain stretched 20 % between a UAV and a payload, cut at the UAV (`attached` False:
    a broken cable flying on), gives the UAV no pull, and its top bead is pulled down by
    the rest of the chain; whole, it pulls the UAV down with EA times the strain and its
    top bead, balanced between two pieces, falls by its weight alone (g h)."""
    chains = BeadChains(1, 3, Rope(EA, 1.0, 0.5, 1.0))
    ends = np.array([[[0.0, 0.0, 12.0], [0.0, 0.0, 0.0]]])
    x, L, h = chains.straight(ends, np.array([10.0])), np.array([10.0]), 0.001
    for attached in (False, True):
        x1, v1, top, bottom = chains.step(ends, np.zeros_like(ends), x, np.zeros_like(x), L,
                                          h, np.array([attached]))
        if attached:
            assert top[0, 2] == pytest.approx(-0.2 * EA, rel=0.01)
            assert v1[0, 0, 2] == pytest.approx(-GRAVITY * h, rel=0.01)
        else:
            assert np.array_equal(top, np.zeros((1, 3))) and v1[0, 0, 2] < -1.0
        assert bottom[0, 2] == pytest.approx(0.2 * EA, rel=0.01)


def test_the_chain_at_rest_stays_at_rest_when_stepped():
    chains, ends, x, _, _ = hanging_chain(16)
    v = np.zeros_like(x)
    for _ in range(100):
        x1, v, _, _ = chains.step(ends, np.zeros_like(ends), x, v, np.array([12.0]), 0.01,
                                  np.array([True]))
    assert np.max(np.abs(x1 - x)) < 1e-6


def steady_wind(velocity):
    """A GustField of a uniform steady wind (no gusts)."""
    from stcpf_drake.physics import GustField
    from stcpf_drake.physics.config import WindConfig
    return GustField.of(WindConfig(mean=list(velocity), gust_intensity=0.0))


# rho Cd D / 2 of a 4 mm rope of Cd 1.2 (kg/m^2)
CABLE_AREA = 0.5 * 1.225 * 1.2 * 0.004


def test_a_bead_chain_at_rest_in_a_steady_wind_holds_its_weight_and_drag():
    """16 beads on 12 m of 0.05 kg/m rope between fixed points 10 m apart across a 15 m/s
    wind, at rest: blown downwind (its middle 2.25 m), and the pulls on its two ends add up
    to its weight and its drag, the drag of every piece across its own chord,
    rho Cd D l / 2 |w_n| w_n (w_n the wind across it), summed over the deflected chain
    (6.0 N downwind, 0.94 N up), within 1e-7 of the weight (the rest shape's tolerance
    leaves 2e-9)."""
    rope, n, L = Rope(EA, 50.0, 0.05, 0.15), 16, np.array([12.0])
    wind = np.array([15.0, 0.0, 0.0])
    chains = BeadChains(1, n, rope, wind=steady_wind(wind), cable_area=CABLE_AREA)
    ends = np.array([[[0.0, 0.0, 10.0], [0.0, 10.0, 11.0]]])
    x = chains.relax(ends, chains.straight(ends, L), L)
    _, _, top, bottom = chains.step(ends, np.zeros_like(ends), x, np.zeros_like(x), L, 0.01,
                                    np.array([True]))
    nodes = np.concatenate([ends[0, :1], x[0], ends[0, 1:]])
    chord = np.diff(nodes, axis=0)
    u = chord / np.linalg.norm(chord, axis=1, keepdims=True)
    across = wind - (u @ wind)[:, None] * u
    drag = (CABLE_AREA * L[0] / (n + 1) * np.linalg.norm(across, axis=1))[:, None] * across
    weight = np.array([0.0, 0.0, -0.05 * GRAVITY * L[0]])
    assert x[0, n // 2, 0] > 2.0                       # blown downwind
    assert drag.sum(axis=0)[0] > 0.5 * abs(weight[2])
    np.testing.assert_allclose(top[0] + bottom[0], weight + drag.sum(axis=0), rtol=0,
                               atol=1e-7 * abs(weight[2]))


def test_a_bead_chain_along_the_wind_feels_no_drag():
    """A taut straight chain (gravity off) along a 20 m/s wind steps as in still air, to
    round-off: the cross-flow drag has nothing across it. The same chain across the wind:
    in the step from rest each bead is pushed downwind by its pieces' drag, h area l w^2 / m
    (within 2 %: the chain barely holds it back in a step), and each end takes half an end
    piece's."""
    rope, n, L, h = Rope(EA, 50.0, 0.05, 0.15), 8, np.array([9.0]), 0.01
    along = np.array([1.0, 2.0, 2.0]) / 3.0
    ends = np.array([[[0.0, 0.0, 5.0], [0.0, 0.0, 5.0]]])
    ends[0, 1] += 9.0 * (1.0 + 1e-4) * along
    s = np.arange(1, n + 1) / (n + 1)
    x = ends[:, :1] + s[None, :, None] * (ends[:, 1:] - ends[:, :1])
    still = BeadChains(1, n, rope, gravity=0.0).step(
        ends, np.zeros_like(ends), x, np.zeros_like(x), L, h, np.array([True]))
    windy = BeadChains(1, n, rope, gravity=0.0, wind=steady_wind(20.0 * along),
                       cable_area=CABLE_AREA).step(ends, np.zeros_like(ends), x,
                                                   np.zeros_like(x), L, h, np.array([True]))
    for a, b in zip(still, windy):
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-12 * max(np.abs(a).max(), 1.0))
    across = np.array([2.0, 1.0, -2.0]) / 3.0               # at right angles to `along`
    _, v1, top, bottom = BeadChains(1, n, rope, gravity=0.0, wind=steady_wind(20.0 * across),
                                    cable_area=CABLE_AREA).step(
        ends, np.zeros_like(ends), x, np.zeros_like(x), L, h, np.array([True]))
    piece = CABLE_AREA * 1.0 * 20.0 ** 2                    # the drag of a 1 m piece
    np.testing.assert_allclose(v1[0] @ across, h * piece / (0.05 * 1.0), rtol=0.02)
    np.testing.assert_allclose(top[0] @ across, piece / 2, rtol=0.02)
    np.testing.assert_allclose(bottom[0] @ across, piece / 2, rtol=0.02)


def test_a_transverse_pulse_travels_a_taut_cable_at_sqrt_tension_over_density():
    rho, L, strain, beads, h = 0.01, 10.0, 1e-3, 100, 2e-4
    rope = Rope(EA, 0.0, rho, 0.15)
    chains = BeadChains(1, beads, rope, gravity=0.0)
    span = L * (1 + strain)
    ends = np.array([[[0.0, 0.0, 0.0], [span, 0.0, 0.0]]])
    s = np.arange(1, beads + 1) / (beads + 1) * span
    x = np.zeros((1, beads, 3))
    x[0, :, 0] = s
    x[0, :, 1] = 0.01 * np.exp(-((s - 2.0) / 0.3) ** 2)     # a 1 cm bump at 2 m
    v = np.zeros_like(x)
    at, probe = None, int(np.argmin(np.abs(s - 7.0)))
    peak = 0.0
    for k in range(1, 2000):
        x, v, _, _ = chains.step(ends, np.zeros_like(ends), x, v, np.array([L]), h,
                                 np.array([True]))
        if x[0, probe, 1] > peak:
            peak, at = x[0, probe, 1], k * h
    tension = EA * strain
    expected = math.sqrt(tension / (rho / (1 + strain)))      # per stretched metre
    assert peak > 0.003                                        # half the bump went right
    assert (7.0 - 2.0) / at == pytest.approx(expected, rel=0.05)


HOVER = """
duration: 6.0
team: {start_times: [5.0, 5.5], edges: [[1, 2]]}
output: {log_period: 0.02, compare_continuous: false}
transport:
  formation: [[0.0, 0.5, 0.0], [0.0, -0.5, 0.0]]
  payload: {start: hanging, point_mass: true}
  path: {start_altitude: 20.0}
  wind: {mean: [0.0, 0.0, 0.0], gust_intensity: 0.0}
"""


def test_a_bead_cable_holding_a_payload_matches_the_catenary_and_the_balances():
    """Two UAVs hold a hanging payload on 10 m of 0.1 kg/m rope (8 beads): each rope's end
    tensions are those of the elastic catenary between its ends (within 2 %), the ropes carry
    the payload's weight, and each UAV's thrust is its weight plus its rope's pull."""
    scenario = load_scenario("paper_experiment", data=HOVER + """
  cable: {model: !Beads {segments: 8}, density: 0.1, length: 10.0, youngs_modulus: 2.0e9}
""")
    run = simulate(scenario)
    p = run.physics
    keep = p["t"] > 4.0
    chain = p["chain"][..., keep].mean(axis=-1)             # (N, nodes, 3)
    w = 0.1 * GRAVITY
    for i in range(2):
        top, bottom = chain[i, 0], chain[i, -1]
        _, _, at_payload, at_uav, _ = elastic_catenary(     # from the payload up to the UAV
            math.hypot(*(top - bottom)[:2]), top[2] - bottom[2], 10.0, w, EA)
        assert p["tension_payload"][i, keep].mean() == pytest.approx(at_payload, rel=0.02)
        assert p["tension"][i, keep].mean() == pytest.approx(at_uav, rel=0.02)
    up = chain[:, -2] - chain[:, -1]                         # payload -> its nearest bead
    up /= np.linalg.norm(up, axis=1, keepdims=True)
    lift = (p["tension_payload"][:, keep].mean(axis=1) * up[:, 2]).sum()
    assert lift == pytest.approx(scenario.transport.payload.mass * GRAVITY, rel=0.01)
    down = chain[:, 1] - chain[:, 0]                         # UAV -> its nearest bead
    down /= np.linalg.norm(down, axis=1, keepdims=True)
    pull = p["tension"][:, keep].mean(axis=1)[:, None] * down
    weight = np.array([0.0, 0.0, scenario.transport.quadrotor.mass * GRAVITY])
    needed = np.linalg.norm(weight - pull, axis=1)
    thrust = p["rotor_thrusts"].sum(axis=1)
    assert thrust[:, p["t_uav"] > 4.0].mean(axis=1) == pytest.approx(needed, rel=0.01)


def test_a_light_bead_cable_flies_the_massless_cables_payload():
    """The first 25 s of paper_experiment with the starts moved to 1-3 s (the payload lifts
    off and is carried) on a rope of 1 g/m: 8 beads keep the payload within 15 cm of its
    path on massless cables (the bead chain's end pieces pull implicitly, which damps the
    snap at lift-off more; beads of 0.1 g/m on the default rope come apart in the snap at
    this step)."""
    short = ("duration: 25.0\nteam: {start_times: [1.0, 2.0, 3.0]}\n"
             "output: {figures: false, compare_continuous: false}\n"
             "transport: {cable: {density: 1.0e-3}}\n")
    massless = simulate(load_scenario("paper_experiment", data=short))
    light = simulate(load_scenario("paper_experiment", data=short, overrides={
        "transport.cable.model": "!Beads {segments: 8}"}))
    assert massless.status == light.status == "completed"
    lifted = massless.physics["payload_position"][2] > 0.3
    assert lifted.any()
    difference = np.abs(light.physics["payload_position"] - massless.physics["payload_position"])
    assert difference.max() < 0.15


def test_a_massless_cable_carries_its_weight_as_the_bead_chain_does():
    """Two UAVs 6 m apart hold a hanging payload on 10 m of 0.1 kg/m rope, its weight over
    the payload's share: the massless cable's steady tension at the UAV and at the payload
    are the 16-bead chain's within 2 % (measured 1.0 %: the small-sag catenary's error; the
    chain's ends are within 0.5 % of the elastic catenary, test above), and each UAV's
    thrust the same within 0.5 %; a weightless rope's is off by the rope's weight."""
    base = HOVER.replace("[[0.0, 0.5, 0.0], [0.0, -0.5, 0.0]]",
                         "[[0.0, 3.0, 0.0], [0.0, -3.0, 0.0]]")

    def steady(model, density=0.1):
        run = simulate(load_scenario("paper_experiment", data=base + f"""
  cable: {{model: {model}, density: {density}, length: 10.0, youngs_modulus: 2.0e9}}
"""))
        p = run.physics
        keep, flying = p["t"] > 4.0, p["t_uav"] > 4.0
        return (p["tension"][:, keep].mean(axis=1), p["tension_payload"][:, keep].mean(axis=1),
                p["rotor_thrusts"].sum(axis=1)[:, flying].mean(axis=1))
    beads, massless = steady("!Beads {segments: 16}"), steady("!Massless {}")
    for chain, weighted in zip(beads[:2], massless[:2]):
        np.testing.assert_allclose(weighted, chain, rtol=2e-2)
    np.testing.assert_allclose(massless[2], beads[2], rtol=5e-3)
    weightless = steady("!Massless {}", density=0.0)
    assert np.all(beads[0] - weightless[0] > 0.5 * 0.1 * GRAVITY * 10.0)


@pytest.mark.parametrize("model", ["!Massless {}", "!Beads {segments: 4}"])
def test_reeling_in_2_m_lifts_the_hanging_payload_by_2_m(model):
    """Reeled in from 10 to 8 m at 0.2 m/s, nearly vertical cables (UAVs 1 m apart) lift the
    payload by the geometry's 2.003 m within the cable's stretch; each cable then carries
    half the payload's weight, once the snap of the reel's stop at 12 s has rung out (the
    payload bounces on the 4-bead chains until 14.2 s)."""
    scenario = load_scenario("paper_experiment", data=HOVER.replace("duration: 6.0",
                                                                    "duration: 16.0")
                             .replace("[5.0, 5.5]", "[15.0, 15.5]") + f"""
  cable: {{model: {model}, length: !Reel {{start: 10.0, rate: -0.2, begin: 2.0,
           end: 12.0}}}}
""")
    run = simulate(scenario)
    p = run.physics
    below = p["uav_position"].mean(axis=0)[2] - scenario.transport.quadrotor.attachment \
        - p["payload_position"][2]
    before, after = below[p["t"] < 1.9].mean(), below[p["t"] > 14.0].mean()
    horizontal = 0.5
    lift = math.sqrt(10.0 ** 2 - horizontal ** 2) - math.sqrt(8.0 ** 2 - horizontal ** 2)
    weight = scenario.transport.payload.mass * GRAVITY
    stretch = weight / 2 * 10.0 / EA
    assert before - after == pytest.approx(lift, abs=stretch)
    np.testing.assert_allclose(p["rest_length"][:, -1], 8.0)
    cos = math.sqrt(8.0 ** 2 - horizontal ** 2) / 8.0
    assert p["tension_payload"][:, p["t"] > 15.0].mean(axis=1) == pytest.approx(
        weight / 2 / cos, rel=0.01)


@pytest.mark.parametrize("yaml, key", [
    ("transport: {cable: {length: [[0.0, 14.0], [20.0, -1.0]]}}", "longer than 0"),
    ("transport: {cable: {length: [[0.0, 14.0], [20.0, 16.0]]}}", "more than the rope's 14"),
    ("transport: {cable: {length: !Reel {start: 14.0, rate: -0.1}}}", "-2 m at t = 160"),
    ("transport: {cable: {length: [[5.0, 14.0], [1.0, 13.0]]}}", "increasing order"),
    ("transport: {cable: {length: [[5.0]]}}", r"transport.cable.length\[0\]"),
    ("transport: {cable: {length: [[0.0, 14.0], [20.0, 1.0]]}}", "plant step of at most 0.0043"),
    ("transport: {cable: {model: !Beads {segments: 0}}}", "transport.cable.model.segments"),
    ("transport: {cable: {model: !Beads {substeps: 0}}}", "transport.cable.model.substeps"),
    ("transport: {cable: {model: !Beads {}, damping_ratio: 0.0}}",
     "an undamped chain of beads is damped by every plant step"),
    ("transport: {cable: {model: !Beads {}, youngs_modulus: 1.0e14}}",
     r"needs \d+ sub-steps of this step \(more than 1000\)"),
    ("transport: {cable: {density: -1.0}}", "transport.cable.density"),
    ("transport: {cable: {model: !Beads {}, density: 0.0}}", "a chain of beads needs a rope"),
    ("transport: {cable: {model: !Beads {density: 0.1}}}",
     "no longer a key; .* transport.cable.density"),
    ("transport: {cable: {model: !Chain {}}}", "transport.cable.model = !Chain: no such variant"),
    ("transport: {cable: {model: beads}}", "did you mean `transport.cable.model: !Beads {}`"),
    ("transport: {cable: {model: !Massless {segments: 4}}}",
     "segments is a key of the beads cable model"),
    ("transport: {cable: {model: !Beads {}}, plant: {time_step: 0.0}}", "needs a discrete plant"),
    ("transport: {cable: {density: 2.0}}", "kg of rope"),
])
def test_a_bad_cable_is_refused_naming_the_key(yaml, key):
    with pytest.raises(ScenarioError, match=key):
        load_scenario("paper_experiment", data=yaml)


def test_a_longer_rope_lets_the_winch_pay_out():
    scenario = load_scenario("paper_experiment", data="transport: {cable: {length: "
                             "[[0.0, 14.0], [20.0, 16.0]], rope_length: 16.0}}")
    assert scenario.transport.cable.initial_length == 14.0


def test_a_users_winch_drives_the_rest_lengths():
    """A winch system of the user's (a discrete controller reeling in at 0.1 m/s while the
    ropes pull less than 50 N, reading the cables' tensions) drives the cables'
    `rest_lengths` through simulate(..., winch=...)."""
    from pydrake.systems.framework import LeafSystem

    class Winch(LeafSystem):
        def __init__(self):
            super().__init__()
            self.tensions = self.DeclareVectorInputPort("tensions", 4)
            self.length = self.DeclareDiscreteState([10.0, 10.0])
            self.DeclareStateOutputPort("lengths", self.length)
            self.DeclarePeriodicDiscreteUpdateEvent(0.01, 0.0, self.update)

        def update(self, context, values):
            if self.tensions.Eval(context).max() < 50.0:
                values.set_value(self.length,
                                 context.get_discrete_state(self.length).value() - 0.001)

    def winch(builder, plant, cables):
        system = builder.AddSystem(Winch())
        builder.Connect(cables.GetOutputPort("tensions"), system.tensions)
        return system.get_output_port()
    scenario = load_scenario("paper_experiment", data=HOVER.replace("duration: 6.0",
                                                                    "duration: 3.0")
                             .replace("[5.0, 5.5]", "[2.5, 2.8]") + """
  cable: {length: 10.0}
""")
    run = simulate(scenario, winch=winch)
    assert run.status == "completed"
    expected = np.tile(10.0 - 0.1 * run.physics["t"], (2, 1))
    np.testing.assert_allclose(run.physics["rest_length"], expected, atol=1.5e-3)


def test_the_replay_draws_every_piece_of_a_bead_cable(tmp_path):
    from stcpf_drake.results import run_scenario
    from stcpf_drake.visualization import CableVisuals, make_meshcat
    meshcat = make_meshcat()
    CableVisuals(meshcat, 3, pieces=4)
    assert all(meshcat.HasPath(f"/drake/cables/cable3/piece{k}/taut") for k in range(1, 5))
    scenario = load_scenario("paper_experiment", data="""
duration: 1.0
team: {start_times: [0.5, 0.6, 0.7]}
output: {compare_continuous: false, figures: false}
transport: {meshcat: true, cable: {model: !Beads {segments: 3}}}
""")
    outcome = run_scenario(scenario, tmp_path)
    assert outcome.summary["status"] == "completed"
    assert (tmp_path / "replay.html").stat().st_size > 100_000


def test_an_undamped_cable_is_stable_up_to_the_symplectic_step_limit():
    """Undamped, a massless cable and its share of the payload, stepped as the plant steps
    them (semi-implicit Euler, the pull from the step's start), oscillate without growth up
    to h = 2 / omega, omega = sqrt(EA / (L m)): the exact limit of that scheme. The radius
    is 1 there to round-off, which is stable: the default 10 ms step runs undamped, and the
    refusal past the limit names it."""
    scenario = load_scenario("paper_experiment",
                             overrides={"transport.cable.damping_ratio": "0"})
    transport = scenario.transport
    share, length = transport.payload.mass / scenario.n, 14.0
    omega = math.sqrt(rope(transport).axial_stiffness / (length * share))
    limit = largest_stable_step(rope(transport), length, 0, share)
    assert limit == pytest.approx(2.0 / omega, rel=1e-9)
    with pytest.raises(ScenarioError, match=f"at most {limit:.4g} s"):
        load_scenario("paper_experiment", overrides={
            "transport.cable.damping_ratio": "0",
            "transport.plant.time_step": f"{1.01 * limit:.5f}"})


@pytest.mark.parametrize("closing", [0.1, 1.0, 5.0, 50.0])
def test_a_bead_cable_closing_fast_never_pushes_and_keeps_its_momentum(closing):
    """Eight beads on a 14 m cable stretched 0.05 % (12.6 N), its UAV end diving at the
    payload's: the pull on each body points along the cable into it or is zero, however
    fast the ends close (the linear step of a taut piece pushed 10 N at 1 m/s and 1 kN at
    50 m/s, so those pieces are slack for the step), and the beads' momentum changes by
    the impulse the bodies feel, opposite (gravity off)."""
    rope = Rope(axial_stiffness=25132.7, damping=89.3, density=0.01, breaking_strain=0.15)
    beads, length, h = 8, 14.0, 0.01
    chain = BeadChains(1, beads, rope, gravity=0.0)
    ends = np.array([[[0.0, 0.0, 20.0], [0.0, 0.0, 20.0 - length * 1.0005]]])   # off the ground
    s = np.arange(1, beads + 1) / (beads + 1)
    x = ends[:, :1] + s[None, :, None] * (ends[:, 1:] - ends[:, :1])
    v = np.zeros_like(x)
    moving = np.array([[[0.0, 0.0, -closing], [0.0, 0.0, 0.0]]])
    x1, v1, top, bottom = chain.step(ends, moving, x, v, np.array([length]), h,
                                     np.array([True]))
    down = np.array([0.0, 0.0, -1.0])            # from the UAV toward the payload
    assert top[0] @ down >= 0.0 and bottom[0] @ -down >= 0.0
    np.testing.assert_allclose(np.cross(top[0], down), 0.0, atol=1e-9)
    bead_mass = rope.density * length / (beads + 1)
    np.testing.assert_allclose(bead_mass * (v1 - v).sum(axis=1)[0], -h * (top + bottom)[0],
                               atol=1e-9)
    if closing >= 1.0:
        assert np.all(top == 0.0) and np.all(bottom == 0.0)


@pytest.mark.parametrize("closing", [-50.0, -200.0])
def test_a_bead_chain_closing_fast_goes_slack_and_never_pushes(closing):
    """A stretched chain whose UAV end falls onto the payload faster than its stretch can
    hold (k (d - l) + c d' < 0 in every piece): a rope cannot push, so every piece is slack
    for the step, the beads fall freely (v + g h) and the bodies at the ends feel only their
    half bead of rope weight. (A linear step that kept the pieces taut would push the UAV
    up and brake the beads.)"""
    from stcpf_drake.physics.cables import BeadChains, Rope
    rope = Rope(axial_stiffness=25000.0, damping=50.0, density=0.01, breaking_strain=1.0)
    chains, L, h = BeadChains(1, 3, rope), np.array([4.0]), 0.01
    ends = np.array([[[0.0, 0.0, 4.04], [0.0, 0.0, 0.0]]])          # stretched by 1 %
    x = np.array([[[0.0, 0.0, 3.03], [0.0, 0.0, 2.02], [0.0, 0.0, 1.01]]])
    end_velocities = np.array([[[0.0, 0.0, closing], [0.0, 0.0, 0.0]]])
    v = np.zeros((1, 3, 3))
    v[..., 2] = closing * np.array([0.75, 0.5, 0.25])
    assert np.all(rope.axial_stiffness * 0.01 + rope.damping * closing / 4 < 0.0)
    x1, v1, top, bottom = chains.step(ends, end_velocities, x, v, L, h, np.array([True]))
    np.testing.assert_allclose(v1, v + np.array([0.0, 0.0, -GRAVITY]) * h, rtol=0, atol=1e-12)
    half = 0.5 * rope.density * L[0] / 4 * GRAVITY
    np.testing.assert_allclose(top[0], [0.0, 0.0, -half], atol=1e-12)
    np.testing.assert_allclose(bottom[0], [0.0, 0.0, -half], atol=1e-12)


def test_with_numbas_jit_off_the_compiled_functions_are_the_modules_own(monkeypatch):
    """NUMBA_DISABLE_JIT=1 runs the module's functions as they are (a debugger's breakpoint
    or a changed function is what runs), not copies compiled from their code."""
    import numba
    from stcpf_drake.compiled import compile_together
    from stcpf_drake.physics import cables
    monkeypatch.setattr(numba.config, "DISABLE_JIT", True)
    table = compile_together(vars(cables), ["fault_of", "massless_cables"])
    assert table.fault_of is cables.fault_of and table.massless_cables is cables.massless_cables


def test_a_plant_steps_fault_is_found_alike_compiled_and_plain():
    """`fault_of`, the faults a plant step ends a run on, in their order of precedence:
    a state not finite, a speed past EXPLODING_SPEED, a UAV below min_altitude, a whole
    cable past its breaking strain (a speed or a strain at its limit is none); the
    compiled function (inside the massless cables' step) finds the same."""
    from stcpf_drake.compiled import compile_together
    from stcpf_drake.physics import cables
    compiled = compile_together(vars(cables), ["fault_of"]).fault_of
    nq, heights = 4, np.array([1, 3])
    calm = np.array([0.0, 5.0, 0.0, 6.0, 1.0, -2.0])
    cases = [(calm, [0.001, 0.002], cables.NO_FAULT, -1),
             (np.where(np.arange(6) == 2, np.nan, calm), [0.0, 0.0], cables.NOT_FINITE, -1),
             (np.where(np.arange(6) == 5, -250.0, calm), [0.0, 0.0], cables.EXPLODING, -1),
             (np.where(np.arange(6) == 3, 0.5, calm), [0.0, 0.9], cables.TOO_LOW, 1),
             (calm, [0.0, 0.9], cables.STRAINED, 1)]
    for x, strains, kind, index in cases:
        strains, whole = np.array(strains), np.array([True, True])
        assert cables.fault_of(x, nq, heights, 1.0, strains, whole, 0.5) == (kind, index)
        assert compiled(x, nq, heights, 1.0, strains, whole, 0.5) == (kind, index)
    assert cables.fault_of(calm, nq, heights, 1.0, np.array([0.0, 0.9]),
                           np.array([True, False]), 0.5) == (cables.NO_FAULT, -1)   # broken
    at_limits = [np.where(np.arange(6) == 5, speed, calm)        # at a limit, not past it
                 for speed in (cables.EXPLODING_SPEED, -cables.EXPLODING_SPEED)]
    for x in at_limits + [np.where(np.arange(6) == 3, 1.0, calm)]:
        for find in (cables.fault_of, compiled):
            assert find(x, nq, heights, 1.0, np.array([0.0, 0.5]), np.array([True, True]),
                        0.5) == (cables.NO_FAULT, -1)


def two_bodies_on_a_rope(masses, L, ea, h, gravity=True):
    """A UAV and a payload, free bodies of a MultibodyPlant (discrete at step h, continuous
    for h = 0) of the given masses, on one weightless, undamped massless rope of length L
    between their origins (TensionOnlyCables stepped with the plant, or switched by witness
    with a continuous one): the Simulator, the plant, its two bodies, their
    FloatingBodyIndex and the cables."""
    from pydrake.multibody.plant import AddMultibodyPlant
    from pydrake.multibody.tree import SpatialInertia
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource
    from stcpf_drake.physics import Cable, Drag, FloatingBodyIndex, GustField, TensionOnlyCables
    from stcpf_drake.physics.cables import Faults, WitnessedTensionOnlyCables
    from stcpf_drake.physics.config import TransportConfig, WindConfig
    builder = DiagramBuilder()
    config = TransportConfig().plant
    config.time_step = h
    plant, _ = AddMultibodyPlant(config, builder)
    if not gravity:
        plant.mutable_gravity_field().set_gravity_vector(np.zeros(3))
    bodies = [plant.AddRigidBody(name, SpatialInertia.SolidSphereWithMass(m, 0.1))
              for name, m in zip(("uav", "payload"), masses)]
    plant.Finalize()
    nq, nv = plant.num_positions(), plant.num_velocities()
    ends = [FloatingBodyIndex(b.floating_positions_start(), b.floating_velocities_start_in_v())
            for b in bodies]
    common = dict(nq=nq, nv=nv, drag=Drag.of([], [], nq), wind=GustField.of(WindConfig()),
                  cable_area=0.0)
    rope_of = ([Cable(ends[0], ends[1], (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))],
               Rope(ea, 0.0, 0.0, 1.0), Faults((ends[0].q + 6,), -math.inf))
    cables = builder.AddSystem(TensionOnlyCables(*rope_of, period=h, **common) if h > 0.0
                               else WitnessedTensionOnlyCables(*rope_of, **common))
    builder.Connect(plant.get_state_output_port(), cables.GetInputPort("state"))
    builder.Connect(cables.GetOutputPort("generalized_forces"),
                    plant.get_applied_generalized_force_input_port())
    builder.Connect(builder.AddSystem(ConstantVectorSource([L])).get_output_port(),
                    cables.GetInputPort("rest_lengths"))
    return Simulator(builder.Build()), plant, bodies, ends, cables


def snatch_energy_error(h, gap, closing=1.0, L=14.0, masses=(4.6, 1.7 / 3)):
    """A UAV and its share of the payload falling freely on a weightless, undamped massless
    rope `gap` m slack, the payload moving away at `closing` m/s: the rope goes taut,
    throws them back and goes slack. The relative motion's kinetic energy after it against
    before, less 1 (gravity moves both alike, so the relative motion feels the rope alone),
    in the project's discrete plant at step h."""
    from pydrake.math import RigidTransform
    simulator, plant, bodies, (uav, payload), _ = two_bodies_on_a_rope(masses, L, EA, h)
    context = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    plant.SetFreeBodyPose(context, bodies[0], RigidTransform([0.0, 0.0, 100.0]))
    plant.SetFreeBodyPose(context, bodies[1], RigidTransform([0.0, 0.0, 100.0 - L + gap]))
    v = plant.GetVelocities(context).copy()
    v[payload.v + 5] = -closing
    plant.SetVelocities(context, v)
    simulator.AdvanceTo(0.5)
    v, x = plant.GetVelocities(context), plant.GetPositions(context)
    assert np.linalg.norm(x[payload.q + 4:payload.q + 7] - x[uav.q + 4:uav.q + 7]) < L
    relative = v[payload.v + 3:payload.v + 6] - v[uav.v + 3:uav.v + 6]
    return float(relative @ relative) / closing ** 2 - 1.0


def test_a_free_fall_snatch_keeps_its_energy_to_the_steps_own_error():
    """The snatch of `snatch_energy_error` at 8 places within a plant step where the rope
    goes taut: its energy error is the step's own, below (omega h)^2 / 3 at each, of either
    sign as the place changes (at 10 ms +5.9 % to -4.7 %), so that its mean is within 0.5 %
    (0.25 %); at 1 ms below 0.1 %. Its pull a step late gained energy at every place (+33 %
    on average at 10 ms, up to +74 %)."""
    mu = 4.6 * (1.7 / 3) / (4.6 + 1.7 / 3)
    omega = math.sqrt(EA / 14.0 / mu)
    for h, mean in ((0.01, 5e-3), (0.001, 1e-4)):
        errors = np.array([snatch_energy_error(h, 0.1 + f * h) for f in np.arange(8) / 8])
        assert np.all(np.abs(errors) < (omega * h) ** 2 / 3), (h, errors)
        assert abs(errors.mean()) < mean, (h, errors)
    assert errors.max() < 1e-3


def kicked_chain(h, beads=8, length=14.0, share=1.7 / 3, kick=0.05, duration=1.0,
                 sub_step=False):
    """A payload's share hanging on a bead chain (the default rope, 10 g/m, damped at 0.1 of
    critical for the share) from a fixed point, kicked down at `kick` m/s: stepped as
    BeadCables and the plant step them (the chain by `BeadChains.step`, the payload by
    semi-implicit Euler with the pull the step gives it). The damping ratio and frequency
    of its bounce, fitted to the payload's height; and those of the chain's continuous
    linear equations (the bounce's eigenvalue), what its parameters say. With `sub_step`,
    h is the scenario's plant step, which the chain and the payload take in the sub-steps
    and with the rope of `cables.sub_stepped`, as a run of the bead model does."""
    from scipy.optimize import curve_fit
    k = EA / length
    eta = 2.0 * 0.1 * math.sqrt(k * share) * length
    rope, n = Rope(EA, eta, 0.01, 1.0), beads
    stepped = rope
    if sub_step:
        substeps, stepped = sub_stepped(rope, length, n, share, h)
        h /= substeps
    piece, bead = length / (n + 1), 0.01 * length / (n + 1)
    # along the chain: each piece stretched by what hangs below it, the top fixed
    D = np.eye(n + 1) - np.eye(n + 1, k=-1)
    masses = np.array([bead] * n + [share + bead / 2])
    A = np.block([[np.zeros((n + 1, n + 1)), np.eye(n + 1)],
                  [-(EA / piece) * D.T @ D / masses[:, None],
                   -(eta / piece) * D.T @ D / masses[:, None]]])
    lam = np.linalg.eigvals(A)
    bounce = min(lam[lam.imag > 0], key=abs)
    below = share + bead / 2 + bead * np.arange(n, -1, -1)
    z = 30.0 - np.cumsum(piece * (1.0 + below * GRAVITY / EA))
    chains = BeadChains(1, n, stepped)
    x, v = np.zeros((1, n, 3)), np.zeros((1, n, 3))
    x[0, :, 2] = z[:-1]
    zp, vp = z[-1], -kick
    heights = []
    for _ in range(int(round(duration / h))):
        ends = np.array([[[0.0, 0.0, 30.0], [0.0, 0.0, zp]]])
        moving = np.array([[[0.0, 0.0, 0.0], [0.0, 0.0, vp]]])
        x, v, _, pull = chains.step(ends, moving, x, v, np.array([length]), h,
                                    np.array([True]))
        vp += h * (pull[0, 2] / share - GRAVITY)
        zp += h * vp
        heights.append(zp)
    t = h * np.arange(1, len(heights) + 1)

    def bouncing(t, a, zeta, omega, phase, rest):
        return a * np.exp(-zeta * omega * t) * np.cos(omega * math.sqrt(1 - zeta ** 2) * t
                                                      + phase) + rest
    (_, zeta, omega, _, _), _ = curve_fit(bouncing, t, heights, p0=[kick / 50, 0.1, 50.0, 0.0,
                                                                     heights[-1]])
    return zeta, omega, -bounce.real / abs(bounce), abs(bounce)


def test_a_kicked_bead_chains_damping_is_its_ropes_plus_the_steps():
    """The bounce of `kicked_chain`: its parameters give a damping ratio of 0.096 at
    54 rad/s. Stepped as the flight steps it, the bounce is damped by the step besides:
    backward Euler in the chain and the pull at the step's end on the body damp it by
    about omega h / 2 each. At 1 ms it is 0.12 (within 35 % of the rope's), at the default
    10 ms 0.40: what a scenario of beads and the default plant step flies with."""
    got, omega, nominal, natural = kicked_chain(0.001)
    assert nominal == pytest.approx(0.096, abs=1e-3) and natural == pytest.approx(54.1, abs=0.1)
    assert omega == pytest.approx(natural, rel=0.02)
    assert nominal < got < 1.35 * nominal
    coarse = kicked_chain(0.01)[0]
    assert got < coarse < 0.45


def test_a_kicked_bead_chain_sub_stepped_as_a_run_steps_it_damps_at_its_ropes_ratio():
    """`kicked_chain` as a run of the bead model flies it at the default 10 ms plant step
    (`cables.sub_stepped`: 6 sub-steps, the rope's damping less what they add): the fitted
    damping ratio of the bounce is the rope's own within 3 % (0.40 without the sub-steps),
    its frequency within 2 % (as the step map's, the payload here carrying half a bead
    more); a 2 ms plant step (2 sub-steps) the same."""
    for h in (0.01, 0.002):
        got, omega, nominal, natural = kicked_chain(h, sub_step=True)
        assert got == pytest.approx(nominal, rel=0.03), (h, got, nominal)
        assert omega == pytest.approx(natural, rel=0.02), h


def test_the_step_map_is_the_bead_step_linearised_along_a_hanging_cable():
    """`step_map` against the plant step it stands for, linearised here: a payload of 0.57 kg
    hanging at rest on 14 m of rope (8 beads) from a fixed point, each of the map's columns
    a deviation down the cable (a bead's or the payload's displacement or velocity) stepped
    by `BeadChains.step`, the payload by semi-implicit Euler with the rope's pull on it.
    Along a straight taut cable the step is linear in the deviations: the same to 1e-9 of
    the map's largest entry."""
    from stcpf_drake.physics.cables import step_map
    n, length, share, h, eps = 8, 14.0, 1.7 / 3, 0.005, 1e-4
    the_rope = Rope(EA, 2.0 * 0.1 * math.sqrt(EA / length * share) * length, 0.01, 1.0)
    rest, g = length / (n + 1), GRAVITY
    bead = the_rope.density * rest
    pulls = share * g + bead * g * (0.5 + n - np.arange(n + 1))      # each piece's, at rest
    z = 20.0 - np.concatenate([[0.0], np.cumsum(rest * (1.0 + pulls / EA))])
    chains = BeadChains(1, n, the_rope)

    def stepped(deviation):
        """One step of the deviations down the cable (beads', payload's; then velocities)."""
        x, v, xp, vp = deviation[:n], deviation[n:2 * n], deviation[2 * n], deviation[-1]
        nodes, velocities = np.zeros((n + 2, 3)), np.zeros((n + 2, 3))
        nodes[:, 2] = z - np.concatenate([[0.0], x, [xp]])
        velocities[:, 2] = -np.concatenate([[0.0], v, [vp]])
        x1, v1, _, bottom = step_one_chain(chains, nodes, velocities, length, h)
        vp1 = vp + h * (share * g - bottom[2]) / share
        return np.concatenate([z[1:-1] - x1[:, 2], -v1[:, 2], [xp + h * vp1, vp1]])

    T = step_map(the_rope, length, n, share, h)
    at_rest = stepped(np.zeros(2 * n + 2))
    np.testing.assert_allclose(at_rest, 0.0, atol=1e-9)
    linearised = np.column_stack([(stepped(eps * column) - at_rest) / eps
                                  for column in np.eye(2 * n + 2)])
    np.testing.assert_allclose(linearised, T, rtol=0, atol=1e-9 * np.abs(T).max())


def test_the_step_map_gives_the_kicked_chains_bounce():
    """The damping ratio and frequency of a plant step's linear map (`cables.bounce`, its
    eigenvalues), against the bounce `kicked_chain` flies and fits: the same within 2 % at
    1 and at 10 ms, and the rope's own (no step) that of the chain's continuous equations
    (within 2 %: the payload here carries no half bead)."""
    length, share = 14.0, 1.7 / 3
    eta = 2.0 * 0.1 * math.sqrt(EA / length * share) * length
    the_rope = Rope(EA, eta, 0.01, 1.0)
    for h in (0.001, 0.01):
        fitted, omega, nominal, natural = kicked_chain(h)
        zeta, frequency = bounce(the_rope, length, 8, share, h)
        assert zeta == pytest.approx(fitted, rel=0.02), h
        assert frequency == pytest.approx(omega, rel=0.02), h
    zeta, frequency = bounce(the_rope, length, 8, share)
    assert zeta == pytest.approx(nominal, rel=0.02)
    assert frequency == pytest.approx(natural, rel=0.02)


@pytest.mark.parametrize("model", ["!Massless {}", "!Beads {segments: 8}",
                                   "!Beads {segments: 8, substeps: 1}"])
def test_the_runs_bounce_is_the_ropes_as_the_plant_steps_it(model):
    """`physics.config.cable_bounce` of paper_experiment: a massless cable's pull from the
    step's start damps its bounce as the rope does at 10 ms (the step is faithful); a bead
    chain is stepped in the fewest sub-steps of the 10 ms whose own damping of the bounce
    is at most half the rope's (one fewer adds more), with the rope's damping less that, so
    that it damps at the rope's ratio; in one step (substeps: 1) backward Euler damps it
    more than three times over, with none of the rope's left."""
    from stcpf_drake.physics.config import cable_bounce
    scenario = load_scenario("paper_experiment", overrides={"transport.cable.model": model})
    t = scenario.transport
    got = cable_bounce(t, scenario.n, scenario.duration)
    beads = 8 if "Beads" in model else 0
    the_rope, share = rope(t), t.payload.mass / scenario.n
    zeta = bounce(the_rope, 14.0, beads, share)[0]
    assert got["rope_damping_ratio"] == pytest.approx(zeta)
    assert got["time_step_s"] * got["substeps"] == pytest.approx(t.plant.time_step)
    if not beads:
        assert got["substeps"] == 1 and got["rope_damping_in_step"] == 1.0
        assert got["step_damping_ratio"] == pytest.approx(zeta, rel=0.05)
        return
    if "substeps: 1" in model:
        assert got["substeps"] == 1 and got["rope_damping_in_step"] < 1e-9
        assert got["step_damping_ratio"] > 3.0 * zeta
        return
    assert got["step_damping_ratio"] == pytest.approx(zeta, rel=1e-6)
    assert 0.5 <= got["rope_damping_in_step"] < 1.0
    undamped = Rope(the_rope.axial_stiffness, 0.0, the_rope.density, 1.0)
    k = got["substeps"]
    assert bounce(undamped, 14.0, 8, share, 0.01 / k)[0] <= 0.5 * zeta
    assert bounce(undamped, 14.0, 8, share, 0.01 / (k - 1))[0] > 0.5 * zeta


def test_a_massless_cables_step_damps_its_bounce_as_its_rope_at_any_stable_step():
    """Where the bounce line of `stcpf-drake run` is never needed: a massless cable of 1 to
    14 m, damped at 0.1 to 1 of critical, with its share of the payload, damps its bounce
    within FAITHFUL_DAMPING of the rope's at every step up to its stability limit (at most
    15 % over it, near the limit of a short, heavily damped one)."""
    import dataclasses
    from stcpf_drake.physics.config import FAITHFUL_DAMPING, TransportConfig
    t = TransportConfig()
    the_rope, share = rope(t), t.payload.mass / 3
    for length in (1.0, 3.0, 14.0):
        for ratio in (0.1, 0.5, 1.0):
            damped = dataclasses.replace(the_rope, damping=the_rope.damping * ratio)
            zeta = bounce(damped, length, 0, share)[0]
            limit = largest_stable_step(damped, length, 0, share)
            for f in np.linspace(0.02, 0.999, 40):
                got = bounce(damped, length, 0, share, f * limit)[0]
                assert got <= (1.0 + FAITHFUL_DAMPING) * zeta, (length, ratio, f, got, zeta)


def two_uavs_on_cables(z_uavs, rest=10.0, breaking_strain=0.005, breaks=None, stop=False,
                       wind=None, area=0.0, continuous=False, beads=0, density=0.01,
                       cable_area=0.0, drag_rows=True):
    """Two free UAVs above a free payload at the origin, a massless cable from each (both
    attached at the bodies' origins), the plant stepped every 10 ms: a Simulator of the
    cables alone, the plant's state a fixed input. Each body has a row of drag of `area`
    (none with `drag_rows` False), each cable `cable_area` a metre."""
    from pydrake.systems.analysis import Simulator
    from stcpf_drake.physics import Cable, Drag, FloatingBodyIndex, GustField, TensionOnlyCables
    from stcpf_drake.physics.cables import BeadCables, Faults, WitnessedTensionOnlyCables
    from stcpf_drake.physics.config import WindConfig
    bodies = [FloatingBodyIndex(0, 0), FloatingBodyIndex(7, 6), FloatingBodyIndex(14, 12)]
    cables = [Cable(bodies[i], bodies[2], (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)) for i in (0, 1)]
    drag = Drag.of(bodies, [area] * 3, 21) if drag_rows else Drag.of([], [], 21)
    common = dict(nq=21, nv=18, drag=drag, wind=GustField.of(wind or WindConfig()),
                  cable_area=cable_area, breaks=breaks, stop_on_break=stop)
    the_rope, faults = Rope(EA, 0.0, density, breaking_strain), Faults((6, 13), 0.5)
    if beads:
        ends = np.array([[[1.0, 0.0, z_uavs[0]], [0.0, 0.0, 0.0]],
                         [[-1.0, 0.0, z_uavs[1]], [0.0, 0.0, 0.0]]])
        chains, L = BeadChains(2, beads, the_rope), np.full(2, rest)
        initial = chains.relax(ends, chains.straight(ends, L), L)
        system = BeadCables(cables, the_rope, faults, beads=beads, period=0.01,
                            initial=initial, **common)
    elif continuous:
        system = WitnessedTensionOnlyCables(cables, the_rope, faults, **common)
    else:
        system = TensionOnlyCables(cables, the_rope, faults, period=0.01, **common)
    simulator = Simulator(system)
    context = simulator.get_mutable_context()

    def place(z):
        x = np.zeros(39)
        x[[0, 7, 14]] = 1.0                              # unit quaternions
        x[4], x[6], x[11], x[13] = 1.0, z[0], -1.0, z[1]  # the UAVs at (+-1, 0, z)
        system.GetInputPort("state").FixValue(context, x)
    place(z_uavs)
    system.GetInputPort("rest_lengths").FixValue(context, np.full(2, rest))
    return system, simulator, place


def test_the_gusts_on_the_bodies_are_frozen_and_carried_by_the_mean_wind():
    """Taylor's frozen turbulence: the drag a body at rest feels at p + U t at time t is
    what it felt at p at t = 0, though the gust at p has changed by then (the massless
    cables' step samples the field at its time); and it is area |w| w, what the bodies'
    generalized forces gain over those of no drag area (the slack ropes' weight)."""
    from stcpf_drake.physics import GustField
    from stcpf_drake.physics.config import WindConfig
    mean = np.array([2.0, 1.0, 0.0])
    wind = WindConfig(mean=mean.tolist(), gust_intensity=0.8, seed=3)
    system, simulator, _ = two_uavs_on_cables((5.0, 5.0), rest=300.0, wind=wind, area=0.2)
    context = simulator.get_mutable_context()
    start = system.GetInputPort("state").Eval(context).copy()
    forces = []
    for t in (0.0, 7.3, 40.0):
        x = start.copy()
        for q in (4, 11, 18):                     # each body's position
            x[q:q + 3] += mean * t
        context.SetTime(t)
        system.GetInputPort("state").FixValue(context, x)
        tau = system.GetOutputPort("generalized_forces").Eval(context)
        forces.append(tau.reshape(3, 6)[:, 3:])
    gust = GustField.of(wind)
    assert np.linalg.norm(gust.at((1.0, 0.0, 5.0), 40.0) - gust.at((1.0, 0.0, 5.0), 0.0)) > 0.1
    for f in forces[1:]:
        np.testing.assert_allclose(f, forces[0], rtol=1e-9)
    still, simulator, _ = two_uavs_on_cables((5.0, 5.0), rest=300.0, wind=wind)
    weight = still.GetOutputPort("generalized_forces").Eval(simulator.get_context())
    w = gust.at((1.0, 0.0, 5.0), 0.0)
    np.testing.assert_allclose(forces[0][0] - weight[3:6], 0.2 * np.linalg.norm(w) * w,
                               rtol=1e-12)


@pytest.mark.parametrize("z, says", [
    ((5.0, 0.2), r"^UAV 2 is at z = 0\.200 m, below transport\.min_altitude = 0\.5 m, at t = "),
    ((5.0, math.sqrt(11.0 ** 2 - 1.0)),
     r"^cable 2 is strained 0\.1000 \(stretched 10\.0 %\), past its breaking strain 0\.005, "
     r"at t = "),
    ((np.nan, 5.0), r"^the plant state is not finite at t = "),
], ids=["too_low", "strained", "not_finite"])
@pytest.mark.parametrize("cables", ["discrete", "continuous", "beads"])
def test_a_fault_ends_the_run_naming_the_uav_or_cable_and_how_far(z, says, cables):
    """UAV 2 below the floor, cable 2 at 10 % strain (11 m between its ends, 10 m of rope)
    past a breaking strain of 0.5 %, or a state not finite: the step's check stops the run
    saying which and how far, UAV and cable numbered from 1, with a discrete plant's
    massless cables, a continuous one's (whose first step also records the tensions'
    extremes) and 3-bead chains."""
    system, simulator, _ = two_uavs_on_cables(z, continuous=cables == "continuous",
                                              beads=3 if cables == "beads" else 0)
    status = simulator.AdvanceTo(0.05)
    assert status.reason() == status.ReturnReason.kReachedTerminationCondition
    assert status.system() is system
    assert re.search(says + r"0\.000 s$", status.message()), status.message()


@pytest.mark.parametrize("continuous", [False, True])
def test_the_strain_a_fault_reports_is_a_heavy_ropes_elastic_stretch_over_its_length(continuous):
    """A heavy rope (2 kg/m, 196 N on 10 m) at 11 m between its ends, its breaking strain
    9.5 %: the strain that breaks it is its elastic stretch over L (the `stretch` output,
    1.00003 m), not how far it is taut past its own weight (0.93 m)."""
    system, simulator, _ = two_uavs_on_cables((5.0, math.sqrt(11.0 ** 2 - 1.0)), density=2.0,
                                              breaking_strain=0.095, continuous=continuous)
    stretch = system.GetOutputPort("stretch").Eval(simulator.get_context())[1]
    message = simulator.AdvanceTo(0.05).message()
    strain = float(re.search(r"^cable 2 is strained (\d\.\d{4}) ", message).group(1))
    assert strain == pytest.approx(stretch / 10.0, abs=5e-5) and stretch > 1.0, message


def test_a_cables_drag_is_its_middles_cross_flow_split_between_its_ends():
    """`add_ropes_drag` against the formula written out: per cable the air at its middle
    relative to it, r = the mean of its ends' winds less the mean of their velocities, its
    flow across the chord u, r_n = r - (r . u) u, and the drag A L |r_n| r_n, half on each
    end at its lever arm; none for a cable with an end of no drag row (-1). Random chords,
    velocities, lever arms and winds of three bodies, four cables, two of them without
    drag (before the others)."""
    from stcpf_drake.physics.cables import ROW, add_ropes_drag
    rng = np.random.default_rng(7)
    ends = np.array([[1, 2], [0, 2], [2, 1], [1, 0]])
    end_drag = np.array([[-1, 2], [0, 2], [2, -1], [1, 0]])
    rows = rng.normal(size=(4, ROW))
    rows[:, 2:5] /= np.linalg.norm(rows[:, 2:5], axis=1, keepdims=True)
    winds, lengths, area = rng.normal(size=(3, 3)), rng.uniform(5.0, 15.0, 4), 1.0
    body_v = np.array([0, 6, 12])
    tau = np.zeros(18)
    add_ropes_drag(rows, lengths, winds, end_drag, area, body_v, ends, tau)
    want = np.zeros(18)
    for c in (1, 3):
        i, j = end_drag[c]
        u = rows[c, 2:5]
        r = 0.5 * (winds[i] + winds[j] - rows[c, 8:11] - rows[c, 17:20])
        r_n = r - (r @ u) * u
        half = 0.5 * area * lengths[c] * np.linalg.norm(r_n) * r_n
        for body, arm in ((ends[c, 0], rows[c, 11:14]), (ends[c, 1], rows[c, 20:23])):
            want[body_v[body]:body_v[body] + 6] += np.r_[np.cross(arm, half), half]
    np.testing.assert_allclose(tau, want, rtol=1e-13, atol=1e-15)
    calm = np.zeros(18)
    add_ropes_drag(rows, lengths, winds, end_drag, 0.0, body_v, ends, calm)
    assert not calm.any()


def test_a_massless_cables_stretch_is_its_ropes_elastic_stretch():
    """The `stretch` output of two massless cables of 10 g/m and 10 m, one 9.05 m between
    its ends (sagging, so pulling a little) and one 10.25 m: each its compliance L / EA
    times the static tension of the small-sag catenary (`sagging_tension`) there, not
    how far the ends are past where it would pull its weight."""
    from stcpf_drake.physics.cables import sag_of, sagging_tension
    system, simulator, _ = two_uavs_on_cables((9.0, 10.2), rest=10.0)
    got = system.GetOutputPort("stretch").Eval(simulator.get_context())
    for c, z in enumerate((9.0, 10.2)):
        d = math.hypot(1.0, z)
        static = sagging_tension(d, 10.0, 10.0 / EA, sag_of(0.01 * GRAVITY, -z / d, d))[0]
        assert got[c] == pytest.approx(10.0 / EA * static, rel=1e-9)
    assert 0.0 < got[0] < 1e-4 < got[1]


def test_a_massless_cables_mode_follows_its_ends_at_every_plant_step():
    """Two cables of `two_uavs_on_cables`, slack, then the first UAV 10.2 m up (its cable
    taut), then back where it was: the `taut` output after each plant step is the mode the
    ends give (taut: pulling more than the rope weighs), though the last switch passes no
    tension's extreme (the slack tension is the one of the first step)."""
    system, simulator, place = two_uavs_on_cables((5.0, 5.0))
    modes = []
    for t, z in ((0.01, (5.0, 5.0)), (0.02, (10.2, 5.0)), (0.03, (5.0, 5.0))):
        place(z)
        simulator.AdvanceTo(t)
        modes.append(list(system.GetOutputPort("taut").Eval(simulator.get_context())))
    assert modes == [[0.0, 0.0], [1.0, 0.0], [0.0, 0.0]]


def test_a_bead_cables_piece_modes_are_its_pieces_after_every_plant_step():
    """3-bead chains of `two_uavs_on_cables`, slack, the first UAV pulled up to 10.6 m for
    0.2 s, then let back: after every plant step the `taut` output is, piece by piece,
    whether the chain (`chain`, the nodes the step left) is longer there than its rest
    length, taut pieces and slack ones both seen."""
    system, simulator, place = two_uavs_on_cables((5.0, 5.0), beads=3)
    seen, rest = set(), 10.0 / 4
    for k in range(1, 61):
        place((10.6, 5.0) if 10 <= k < 30 else (5.0, 5.0))
        simulator.AdvanceTo(0.01 * k)
        context = simulator.get_context()
        nodes = system.GetOutputPort("chain").Eval(context).reshape(2, 5, 3)
        pieces = np.linalg.norm(np.diff(nodes, axis=1), axis=2).ravel()
        taut = system.GetOutputPort("taut").Eval(context)
        np.testing.assert_array_equal(taut, pieces > rest, err_msg=f"step {k}")
        seen |= set(taut.tolist())
    assert seen == {0.0, 1.0}


def test_a_high_uav_on_a_slack_cable_is_no_fault():
    """Positions are no speeds: UAVs at 250 m (on cables of 300 m) fly on."""
    _, simulator, _ = two_uavs_on_cables((250.0, 250.0), rest=300.0)
    status = simulator.AdvanceTo(0.05)
    assert status.reason() == status.ReturnReason.kReachedBoundaryTime, status.message()


def test_a_cable_broken_by_the_scenario_stops_the_run_naming_it():
    """faults.cable_breaks with on_cable_break: stop ends the run at the break, naming the
    cable (numbered from 1) and the time."""
    system, simulator, _ = two_uavs_on_cables((5.0, 5.0), breaks={1: 0.02}, stop=True)
    status = simulator.AdvanceTo(0.05)
    assert status.message() == "cable 2 broke at t = 0.020 s (faults.on_cable_break: stop)"
    assert status.system() is system
    assert status.return_time() == 0.02
    broken = system.GetOutputPort("broken").Eval(simulator.get_context())
    assert np.isnan(broken[0]) and broken[1] == 0.02


def test_a_cable_broken_by_the_scenario_pulls_nothing_after_the_break_and_the_run_goes_on():
    """faults.cable_breaks with on_cable_break: continue: both (weightless) cables pull EA
    times their 5 % stretch until cable 2 breaks at 0.02 s, then cable 1 alone."""
    from pydrake.systems.analysis import SimulatorStatus
    high = math.sqrt(10.5 ** 2 - 1.0)
    system, simulator, _ = two_uavs_on_cables((high, high), breaking_strain=0.1,
                                              breaks={1: 0.02}, density=0.0)
    tensions = system.GetOutputPort("tensions")
    simulator.AdvanceTo(0.01)
    np.testing.assert_allclose(tensions.Eval(simulator.get_context()), EA * 0.05, rtol=1e-12)
    assert simulator.AdvanceTo(0.05).reason() == SimulatorStatus.ReturnReason.kReachedBoundaryTime
    np.testing.assert_allclose(tensions.Eval(simulator.get_context()),
                               [EA * 0.05, 0.0, EA * 0.05, 0.0], rtol=1e-12)


def test_the_cables_drag_is_taken_from_their_ends_drag_rows():
    """Two slack weightless cables across a steady 3 m/s wind along x, their bodies at rest
    and without drag area of their own: the cables' system adds each cable's cross-flow
    drag A L |w_n| w_n (w_n the wind across its chord, `cable_area` A a metre), half at each
    end; none where the bodies have no rows of drag, whose winds it would take."""
    from stcpf_drake.physics.config import WindConfig
    wind, area, rest = WindConfig(mean=[3.0, 0.0, 0.0], gust_intensity=0.0), 0.04, 12.0
    tau = {}
    for rows in (True, False):
        system, simulator, _ = two_uavs_on_cables((5.0, 8.0), rest=rest, wind=wind,
                                                  density=0.0, cable_area=area,
                                                  drag_rows=rows)
        tau[rows] = system.GetOutputPort("generalized_forces").Eval(simulator.get_context())
    np.testing.assert_array_equal(tau[False], np.zeros(18))
    forces = tau[True].reshape(3, 6)[:, 3:]
    for i, uav in enumerate(([1.0, 0.0, 5.0], [-1.0, 0.0, 8.0])):
        u = -np.array(uav) / np.linalg.norm(uav)
        w_n = np.array([3.0, 0.0, 0.0]) - 3.0 * u[0] * u
        np.testing.assert_allclose(forces[i], area * rest * np.linalg.norm(w_n) * w_n / 2,
                                   rtol=1e-12)
    np.testing.assert_allclose(forces[2], forces[0] + forces[1], rtol=1e-12)


def test_an_end_that_never_pulls_has_no_time_of_its_largest_tension():
    """The tensions' extremes after steps in which cable 1 is stretched more and more and
    cable 2 stays slack: cable 1's largest is its last step's, at that step's time; cable
    2's largest is 0, never reached (NaN), as a fresh run's."""
    high = math.sqrt(10.5 ** 2 - 1.0)
    system, simulator, place = two_uavs_on_cables((high, 5.0), breaking_strain=0.1,
                                                  density=0.0)
    for k, z in enumerate(np.linspace(high, high + 0.2, 4)):
        place((z, 5.0))
        simulator.AdvanceTo(0.01 * k + 0.005)
    extremes = system.GetOutputPort("tension_extremes").Eval(simulator.get_context())
    largest, when = extremes[:4], extremes[4:8]
    assert largest[0] > EA * 0.05 and largest[1] == 0.0 and largest[3] == 0.0
    assert when[0] == pytest.approx(0.03) and np.isnan(when[1]) and np.isnan(when[3])


@pytest.mark.parametrize("continuous", [True, False])
def test_a_weightless_rope_pulls_by_its_mode_with_a_continuous_plant(continuous):
    """A weightless rope taut (cable 1, 5 % stretched) pulls only in its taut mode with a
    continuous plant, so the integrator never steps across its kink at d = L, and by its
    length with a discrete one; the mode starts as the rope's length says (the
    initialization)."""
    high = math.sqrt(10.5 ** 2 - 1.0)
    system, simulator, _ = two_uavs_on_cables((high, 5.0), continuous=continuous, density=0.0)
    forces = system.GetOutputPort("generalized_forces")
    before = forces.Eval(simulator.get_context()).copy()      # the modes' defaults: slack
    simulator.Initialize()
    pull = forces.Eval(simulator.get_context())
    k = EA / 10.0
    np.testing.assert_allclose(np.linalg.norm(pull[3:6]), k * 0.5, rtol=1e-12)   # on UAV 1
    np.testing.assert_array_equal(pull[9:12], 0.0)                              # slack
    np.testing.assert_array_equal(before, 0.0 * pull if continuous else pull)


def test_the_switch_counts_are_the_modes_changes_after_the_start():
    """`transitions` counts taut -> slack and slack -> taut switches after t = 0 (the mode
    set at the start is none) and dates the last: cable 1 taut from the start, slack at
    0.5 s, taut again with cable 2 at 1.5 s."""
    system, simulator, place = two_uavs_on_cables((math.sqrt(10.05 ** 2 - 1.0), 5.0),
                                                  breaking_strain=0.1)
    counts = system.GetOutputPort("transitions")
    simulator.AdvanceTo(0.5)
    np.testing.assert_array_equal(counts.Eval(simulator.get_context())[:2], [0.0, 0.0])
    assert np.isnan(counts.Eval(simulator.get_context())[2])
    place((5.0, 5.0))
    simulator.AdvanceTo(1.5)
    np.testing.assert_allclose(counts.Eval(simulator.get_context()), [1.0, 0.0, 0.5])
    high = math.sqrt(10.05 ** 2 - 1.0)
    place((high, high))
    simulator.AdvanceTo(2.0)
    np.testing.assert_allclose(counts.Eval(simulator.get_context()), [1.0, 2.0, 1.5])


SHORT_HOVER = HOVER.replace("duration: 6.0", "duration: 1.0").replace("[5.0, 5.5]",
                                                                    "[0.9, 0.95]")


def hanging_on_beads(extra=""):
    """The payload hanging under two hovering UAVs on 3-bead cables, 1 s."""
    return simulate(load_scenario("paper_experiment", data=SHORT_HOVER
                                  + "  cable: {model: !Beads {segments: 3}}\n" + extra))


def test_a_bead_cables_stretch_is_its_pieces_lengths_less_its_rope():
    """`stretch` of a bead cable: the pieces' lengths (from the logged chain's nodes) added,
    less the rest length: a hanging payload stretches each cable by its share of the weight
    over EA / L, some mm."""
    run = hanging_on_beads()
    chain, p = run.physics["chain"], run.physics
    lengths = np.linalg.norm(np.diff(chain, axis=1), axis=2).sum(axis=1)
    np.testing.assert_allclose(p["stretch"], lengths - p["rest_length"], atol=2e-3)
    assert 1e-4 < p["stretch"][:, -1].min() < 1e-2
    assert np.abs(np.diff(chain[:, 1:-1], axis=-1)).max() > 1e-6     # the beads are stepped


@pytest.mark.parametrize("fault, says", [
    ("  cable: {model: !Beads {segments: 3}, breaking_strain: 1.0e-6}\n",
     "cable 1 is strained"),
    ("faults: {cable_breaks: [{cable: 2, at: 0.25}], on_cable_break: stop}\n",
     "cable 2 broke at t = 0.250 s"),
], ids=["strained", "broken"])
def test_a_bead_cables_fault_stops_the_run_naming_the_cable(fault, says):
    """A bead cable past its breaking strain, or broken by the scenario with
    on_cable_break: stop, ends the run there, naming the cable."""
    run = hanging_on_beads(fault) if "faults" in fault else simulate(load_scenario(
        "paper_experiment", data=SHORT_HOVER + fault))
    assert run.status in ("failed", "stopped") and says in run.message, run.message
    assert run.t_end < 0.3


def test_with_a_continuous_plant_the_tension_extremes_bound_the_logged_tensions():
    """The extremes kept over every Simulator step of a continuous plant (the payload
    hanging, its cables switched by witness) bound the tensions of the log, which samples
    some of those steps."""
    p = simulate(load_scenario("paper_experiment", data=SHORT_HOVER.replace(
        "transport:\n", "transport:\n  plant: {time_step: 0.0}\n") + (
        "simulator: {integration_scheme: runge_kutta3, use_error_control: true, "
        "accuracy: 1.0e-4}\n"))).physics
    logged = np.concatenate([p["tension"], p["tension_payload"]])
    assert logged.min() > 5.0                     # a share of the payload's weight
    assert np.all(p["tension_max"] >= logged.max(axis=1) * (1 - 1e-12))
    assert np.all(p["tension_min"] <= logged.min(axis=1) * (1 + 1e-12))


def test_a_continuous_plants_snatch_switches_the_cable_where_the_two_body_spring_says():
    """Two free bodies of a continuous MultibodyPlant without gravity on a weightless,
    undamped rope of length L, the UAV leaving the payload at rest at v0 from L - 0.5 m:
    the witness makes the cable taut at t1 = 0.5 / v0, and the two-body spring k = EA / L
    of reduced mass mu throws it slack again half its period later, t1 + pi sqrt(mu / k),
    the bodies parting at v0 (the collision is elastic) with momentum kept."""
    from pydrake.math import RigidTransform
    from pydrake.multibody.math import SpatialVelocity
    L, v0, masses, ea = 10.0, 1.0, (2.0, 1.0), 5.0e3
    simulator, plant, bodies, _, cables = two_bodies_on_a_rope(masses, L, ea, 0.0,
                                                               gravity=False)
    context = simulator.get_mutable_context()
    context.SetAccuracy(1e-6)
    plant_context = plant.GetMyContextFromRoot(context)
    plant.SetFreeBodyPose(plant_context, bodies[0], RigidTransform([0.0, 0.0, L - 0.5]))
    plant.SetFreeBodySpatialVelocity(plant_context, bodies[0],
                                     SpatialVelocity(np.zeros(3), [0.0, 0.0, v0]))

    def switches():
        return cables.GetOutputPort("transitions").Eval(cables.GetMyContextFromRoot(context))
    mu = masses[0] * masses[1] / sum(masses)
    t1 = 0.5 / v0
    t2 = t1 + math.pi * math.sqrt(mu * L / ea)
    simulator.AdvanceTo(0.5 * (t1 + t2))
    down, up, when = switches()
    assert (down, up) == (0, 1) and when == pytest.approx(t1, abs=1e-5)
    simulator.AdvanceTo(t2 + 0.5)
    down, up, when = switches()
    assert (down, up) == (1, 1) and when == pytest.approx(t2, abs=1e-5)
    v = [plant.EvalBodySpatialVelocityInWorld(plant_context, b).translational()[2]
         for b in bodies]
    assert v[1] - v[0] == pytest.approx(v0, rel=1e-3)              # elastic
    assert np.dot(masses, v) == pytest.approx(masses[0] * v0, rel=1e-9)


def test_a_quaternions_rotation_is_drakes():
    """quaternion_to_rotation against Drake's RotationMatrix of the same quaternion
    normalised, for random attitudes given off unit norm (as a discrete plant drifts)."""
    from pydrake.common.eigen_geometry import Quaternion
    from pydrake.math import RotationMatrix
    from stcpf_drake.physics import quaternion_to_rotation
    rng = np.random.default_rng(3)
    for q in rng.normal(size=(20, 4)):
        want = RotationMatrix(Quaternion(q / np.linalg.norm(q))).matrix()
        np.testing.assert_allclose(quaternion_to_rotation(q), want, atol=1e-14)


def test_the_sagging_tension_is_the_positive_root_of_the_small_sag_catenarys_cubic():
    """`sagging_tension` against the one positive root of a T^3 - (d - L) T^2 - b = 0
    (numpy's companion matrix) for ropes from slack (d - L = -3 m) through exactly as long
    as their chord to taut (+0.5 m), light to heavy (b = w^2 d^3 / 24 from 1e-6 to 1e4
    N^2 m), and dT/dd against the cubic's implicit derivative there (b growing as d^3); a
    weightless rope pulls max(0, (d - L) / a) with stiffness 1 / a taut, none slack."""
    from stcpf_drake.physics.cables import sagging_tension
    length, a = 14.0, 14.0 / 5.86e4

    def root(c, b):
        return max(r.real for r in np.roots([a, -c, 0.0, -b]) if abs(r.imag) <= 1e-6 * abs(r))
    for c in (-3.0, -0.3, -1e-3, 0.0, 1e-4, 0.01, 0.5):
        for b in (1e-6, 1e-2, 1.0, 1e2, 1e4):
            d, t = length + c, root(c, b)
            tension, stiffness = sagging_tension(d, length, a, b)
            assert tension == pytest.approx(t, rel=1e-9), (c, b)
            slope = (t * t + 3.0 * b / d) / (3.0 * a * t * t - 2.0 * c * t)
            assert stiffness == pytest.approx(slope, rel=1e-8), (c, b)
    assert sagging_tension(length - 1.0, length, a, 0.0) == (0.0, 0.0)
    assert sagging_tension(length + 0.5, length, a, 0.0) == (0.5 / a, 1.0 / a)


def test_a_rope_is_taut_from_where_it_pulls_its_own_weight():
    """`taut_excess` crosses zero where the static tension of `sagging_tension` (Newton on
    the small-sag catenary) equals the rope's weight W = w L, positive past it, negative
    short of it, for ropes of 0.05 to 2 kg/m (W below and above 1 N) on chords from vertical
    (no sag) to nearly level; a weightless rope's is d - L."""
    from stcpf_drake.physics.cables import sag_of, sagging_tension, taut_excess
    length, ea = 14.0, 5.86e4
    a = length / ea
    for w in (0.005, 0.09, 2.0):
        weight = w * GRAVITY * length
        for u_z in (-1.0, -0.6, -0.1):
            def tension(d):
                return sagging_tension(d, length, a, sag_of(w * GRAVITY, u_z, d))[0]
            lo, hi = 0.5 * length, 1.1 * length
            for _ in range(200):                      # d where T(d) = W, by bisection
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if tension(mid) < weight else (lo, mid)
            d = 0.5 * (lo + hi)

            def excess(x):
                return taut_excess(x, length, a, sag_of(w * GRAVITY, u_z, x), weight)
            assert abs(excess(d)) < 1e-9, (w, u_z, excess(d))
            assert excess(d + 1e-4) > 0.0 > excess(d - 1e-4), (w, u_z)
    for d in (13.0, 14.5):
        assert taut_excess(d, length, a, 0.0, 0.0) == d - length


def two_free_bodies(rng, origins):
    """A MultibodyPlant of two free bodies (a UAV and a payload) at `origins`, random
    attitudes and velocities from `rng`, and random points on them, two a body (per
    cable, at the UAV and at the payload): the plant, its bodies and context, the points,
    and `kinematics(c, end)`, Drake's world position of cable c's point on body `end` and
    the translational Jacobian (wrt v) there."""
    from pydrake.multibody.plant import MultibodyPlant
    from pydrake.multibody.tree import JacobianWrtVariable, SpatialInertia
    plant = MultibodyPlant(0.0)
    bodies = [plant.AddRigidBody(name, SpatialInertia.SolidSphereWithMass(1.0, 0.1))
              for name in ("uav", "payload")]
    plant.Finalize()
    context = plant.CreateDefaultContext()
    q = np.zeros(plant.num_positions())
    for body, origin in zip(bodies, origins):
        quaternion = rng.normal(size=4)
        q[body.floating_positions_start():][:7] = np.r_[quaternion / np.linalg.norm(quaternion),
                                                       origin]
    plant.SetPositions(context, q)
    plant.SetVelocities(context, rng.normal(size=plant.num_velocities()))
    points = rng.normal(scale=0.2, size=(2, 2, 3))         # per cable, at the UAV, payload
    world = plant.world_frame()

    def kinematics(c, end):
        frame = bodies[end].body_frame()
        p = plant.CalcPointsPositions(context, frame, points[c, end], world).ravel()
        J = plant.CalcJacobianTranslationalVelocity(context, JacobianWrtVariable.kV, frame,
                                                    points[c, end], world, world)
        return p, J
    return plant, bodies, context, points, kinematics


def massless_step_against_drake(taut, whole, by_mode, weight, stretch, extremes=None):
    """Two free bodies of a MultibodyPlant at random poses and velocities, two massless
    cables between random points of them (the second from the payload's other point): the
    rows, tensions, generalized forces and flags of `cables.massless_cables` against what
    Drake's kinematics give, the pull along each chord the rope's static tension
    (`sagging_tension`) damped on the chord's rate, less half the rope's weight at each
    end (none on a broken cable), the generalized force J^T f of each end's force."""
    from stcpf_drake.physics import GustField
    from stcpf_drake.physics.aero import Drag
    from stcpf_drake.physics.cables import (ROW, massless_cables, sag_of, sagging_tension,
                                            taut_excess)
    from stcpf_drake.physics.config import WindConfig
    plant, bodies, context, points, kinematics = two_free_bodies(
        np.random.default_rng(4), ([0.3, -0.2, 20.0], [1.0, 0.5, 20.0 - 10.0]))
    nq, nv = plant.num_positions(), plant.num_velocities()
    ends = np.array([[0, 1], [0, 1]])
    ea, damping = 5.0e4, 40.0
    rows, tensions, tau, flags = np.empty((2, ROW)), np.empty(4), np.zeros(nv), \
        np.zeros(4, dtype=np.int64)
    lengths = np.empty(2)
    for c in range(2):
        (a, _), (b, _) = kinematics(c, 0), kinematics(c, 1)
        lengths[c] = np.linalg.norm(b - a) - stretch[c]
    x = plant.GetPositionsAndVelocities(context)
    extremes = np.zeros(12) if extremes is None else extremes
    massless_cables(x, nq, np.array([b.floating_positions_start() for b in bodies]),
                    np.array([b.floating_velocities_start_in_v() for b in bodies]), ends,
                    points.reshape(2, 6), lengths, np.array(taut, dtype=float),
                    np.array(whole), by_mode, ea, damping, weight, 0.0,
                    GustField.of(WindConfig()).arrays(), *Drag.of([], [], nq).__dict__.values(),
                    np.empty((0, 3)), np.full((2, 2), -1), 0.0, np.array([6]), -math.inf, 1.0,
                    extremes, rows, tensions, tau, flags)
    want_tau = np.zeros(nv)
    v = plant.GetVelocities(context)
    for c in range(2):
        (a, Ja), (b, Jb) = kinematics(c, 0), kinematics(c, 1)
        d = np.linalg.norm(b - a)
        u = (b - a) / d
        d_dot = u @ (Jb @ v - Ja @ v)
        np.testing.assert_allclose(rows[c, :5], np.r_[d, d_dot, u], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(rows[c, 5:11], np.r_[a, Ja @ v], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(rows[c, 14:20], np.r_[b, Jb @ v], rtol=1e-12, atol=1e-12)
        a_c, sag = lengths[c] / ea, sag_of(weight, u[2], d)
        static, slope = sagging_tension(d, lengths[c], a_c, sag)
        assert rows[c, 23] == pytest.approx(a_c * static if static > 0.0 else d - lengths[c],
                                            rel=1e-12)
        assert rows[c, 24] == taut_excess(d, lengths[c], a_c, sag, weight * lengths[c])
        pulls = whole[c] and (taut[c] or not by_mode or weight > 0.0)
        pull = max(0.0, static + damping / ea * slope * d_dot) if pulls else 0.0
        half = 0.5 * weight * lengths[c] if whole[c] else 0.0
        f, g = pull * u - [0.0, 0.0, half], -pull * u - [0.0, 0.0, half]
        np.testing.assert_allclose(tensions[[c, 2 + c]], [np.linalg.norm(f), np.linalg.norm(g)],
                                   rtol=1e-12, atol=1e-12)
        want_tau += Ja.T @ f + Jb.T @ g
    np.testing.assert_allclose(tau, want_tau, rtol=1e-10, atol=1e-10)
    return tensions, rows, flags


@pytest.mark.parametrize("taut, whole, by_mode, weight, stretch", [
    ((1, 1), (True, True), False, 0.087, (0.05, 0.002)),        # weighted, taut, one lightly
    ((0, 1), (True, False), True, 0.087, (0.05, 0.05)),         # the second broken
    ((1, 0), (True, True), True, 0.0, (0.05, 0.05)),            # weightless, by mode
    ((0, 0), (True, True), False, 0.0, (-0.3, 2e-5)),           # slack, and under 1 N
    ((0, 0), (True, True), False, 0.087, (-0.3, -0.05)),        # sagging, under 1 N
], ids=["weighted", "broken", "by_mode", "slack", "sagging"])
def test_the_massless_step_is_drakes_kinematics_and_the_ropes_law(taut, whole, by_mode,
                                                                  weight, stretch):
    """`massless_step_against_drake` in each case: a taut weighted rope and a lightly
    stretched one, a broken cable (no pull, no weight), a weightless rope pulling by its
    mode in a continuous plant (its mode slack: none, though stretched), a slack one and
    one pulling under 1 N, and ropes shorter than their chords that pull as they sag
    (under 1 N). The step's flags: a mode that changed, a tension past the extremes so
    far (at any one end)."""
    tensions, rows, flags = massless_step_against_drake(taut, whole, by_mode, weight, stretch)
    modes = (rows[:, 24] > 0.0).astype(int)
    assert flags[0] == int(tuple(modes) != tuple(taut))
    assert flags[1] == int(np.any(tensions > 0.0))
    if by_mode and weight == 0.0:
        assert tensions[1] == 0.0 < tensions[0]                # stretched, its mode slack
    settled, _, _ = massless_step_against_drake(modes, whole, by_mode, weight, stretch)
    _, _, same = massless_step_against_drake(modes, whole, by_mode, weight, stretch,
                                             extremes=np.r_[settled, np.zeros(4), settled])
    assert same[0] == 0 and same[1] == 0
    for end in range(4):                            # one end alone past its largest, smallest
        for at in (end, 8 + end):
            extremes = np.r_[settled, np.zeros(4), settled]
            extremes[at] += -1.0 if at < 4 else 1.0
            _, _, flags = massless_step_against_drake(modes, whole, by_mode, weight, stretch,
                                                      extremes=extremes)
            assert flags[1] == 1, (end, at)


def test_the_bead_step_wires_drakes_kinematics_to_its_chains():
    """`cables.bead_cables` on two 3-bead cables between random points of two free bodies
    of a MultibodyPlant (300 m up, at random poses and velocities; the second cable broken):
    each chain stepped as `chain_step` steps it between the attachments Drake's kinematics
    give, its beads read from and written to their places, the generalized forces J^T f of
    its end pulls, its tensions, and of its pieces after the step (the ends moved on at
    their velocities) the modes, the stretch and the largest strain; the flags of a mode
    that changed and a tension past the extremes, and no fault."""
    from stcpf_drake.physics import GustField
    from stcpf_drake.physics.aero import Drag
    from stcpf_drake.physics.cables import NO_FAULT, bead_cables, chain_step
    from stcpf_drake.physics.config import WindConfig
    rng = np.random.default_rng(7)
    plant, bodies, context, points, kinematics = two_free_bodies(
        rng, ([0.3, -0.2, 300.0], [1.0, 0.5, 290.5]))
    nq, nv = plant.num_positions(), plant.num_velocities()
    v = plant.GetVelocities(context)
    N, n, h, the_rope = 2, 3, 0.002, Rope(5.0e4, 40.0, 0.05, 1.0)
    chord = np.linalg.norm(kinematics(0, 1)[0] - kinematics(0, 0)[0])
    lengths, whole = np.array([0.9 * chord, 10.2]), np.array([True, False])
    beads = np.empty(6 * N * n)
    for c in range(N):
        (a, _), (b, _) = kinematics(c, 0), kinematics(c, 1)
        along = a + np.outer(np.arange(1, n + 1) / (n + 1), b - a)
        beads[3 * c * n:3 * (c + 1) * n] = (along + rng.normal(scale=0.05, size=(n, 3))).ravel()
        beads[3 * N * n + 3 * c * n:3 * N * n + 3 * (c + 1) * n] = rng.normal(size=3 * n)
    wind, drag = GustField.of(WindConfig()).arrays(), Drag.of([], [], nq)

    def step(taut, extremes):
        """`bead_cables` of this state: chain, stepped, modes, tensions, stretch, strains,
        tau and flags."""
        out = (np.empty(3 * N * (n + 2)), np.empty(6 * N * n), np.empty(N * (n + 1)),
               np.empty(2 * N), np.empty(N), np.empty(N), np.zeros(nv),
               np.zeros(4, dtype=np.int64))
        bead_cables(plant.GetPositionsAndVelocities(context), nq,
                    np.array([b.floating_positions_start() for b in bodies]),
                    np.array([b.floating_velocities_start_in_v() for b in bodies]),
                    np.array([[0, 1], [0, 1]]), points.reshape(2, 6), lengths, beads, whole,
                    h, the_rope.axial_stiffness, the_rope.damping, the_rope.density, GRAVITY,
                    0.0, wind, drag.position, drag.velocity, drag.force, drag.area,
                    np.empty((0, 3)), 0.0, np.array([6]), -math.inf, 1.0, taut, extremes, *out)
        return out
    chain, stepped, modes, tensions, stretch, strains, tau, flags = step(
        np.ones(N * (n + 1)), np.full(6 * N, 1.0))
    want_tau = np.zeros(nv)
    for c in range(N):
        (a, Ja), (b, Jb) = kinematics(c, 0), kinematics(c, 1)
        mine = slice(3 * c * n, 3 * (c + 1) * n)
        nodes = np.vstack([a, beads[mine].reshape(n, 3), b])
        moving = np.vstack([Ja @ v, beads[3 * N * n:][mine].reshape(n, 3), Jb @ v])
        np.testing.assert_allclose(chain[3 * c * (n + 2):3 * (c + 1) * (n + 2)], nodes.ravel(),
                                   rtol=1e-12, atol=1e-12)
        x1, v1, top, bottom = np.empty((n, 3)), np.empty((n, 3)), np.empty(3), np.empty(3)
        chain_step(nodes, moving, lengths[c], h, whole[c], the_rope.axial_stiffness,
                   the_rope.damping, the_rope.density, GRAVITY, 0.0, wind, 0.0, x1, v1, top,
                   bottom)
        np.testing.assert_allclose(stepped[mine], x1.ravel(), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(stepped[3 * N * n:][mine], v1.ravel(), rtol=1e-12,
                                   atol=1e-12)
        np.testing.assert_allclose(tensions[[c, N + c]],
                                   [np.linalg.norm(top), np.linalg.norm(bottom)], rtol=1e-12)
        want_tau += Ja.T @ top + Jb.T @ bottom
        after = np.vstack([a + h * (Ja @ v), x1, b + h * (Jb @ v)])
        pieces = np.linalg.norm(np.diff(after, axis=0), axis=1)
        rest = lengths[c] / (n + 1)
        np.testing.assert_array_equal(modes[c * (n + 1):(c + 1) * (n + 1)], pieces > rest)
        assert stretch[c] == pytest.approx(pieces.sum() - lengths[c], rel=1e-12)
        assert strains[c] == pytest.approx((pieces / rest - 1.0).max(), rel=1e-12)
    np.testing.assert_allclose(tau, want_tau, rtol=1e-10, atol=1e-10)
    assert tensions[1] < 1e-9 < tensions[0]          # the broken one pulls no UAV
    assert 0.0 < modes.sum() < len(modes)                            # some pieces slack
    assert flags[0] == 1 and flags[1] == 1 and flags[2] == NO_FAULT
    within = np.r_[tensions, np.zeros(2 * N), tensions]
    assert list(step(modes.copy(), within)[-1][:2]) == [0, 0]
    below = within.copy()
    below[4 * N + N] += 1.0                          # cable 1's payload end: a new least
    assert list(step(modes.copy(), below)[-1][:2]) == [0, 1]


def test_the_ropes_own_bounce_is_its_chains_slowest_oscillation():
    """`cables.bounce` without a step against the chain's linear equations written out
    here: n beads of rho L / (n + 1) on n + 1 springs of EA (n + 1) / L and dampers of
    eta (n + 1) / L, the top fixed, the payload's share at the bottom; the slowest
    oscillating eigenvalue's damping ratio and frequency to 1e-9, for 1, 2 and 8 beads
    (and a massless rope's sqrt(k / m) and c / 2 sqrt(k m))."""
    length, share, the_rope = 14.0, 0.567, Rope(5.86e4, 136.0, 0.0089, 1.0)
    for n in (1, 2, 8):
        k = the_rope.axial_stiffness * (n + 1) / length
        c = the_rope.damping * (n + 1) / length
        masses = [the_rope.density * length / (n + 1)] * n + [share]
        K, C = np.zeros((n + 1, n + 1)), np.zeros((n + 1, n + 1))
        for piece in range(n + 1):        # between node piece - 1 (the top: fixed) and piece
            for i in (piece - 1, piece):
                for j in (piece - 1, piece):
                    if i >= 0 and j >= 0:
                        sign = 1.0 if i == j else -1.0
                        K[i, j] += sign * k
                        C[i, j] += sign * c
        M = np.diag(masses)
        A = np.block([[np.zeros((n + 1, n + 1)), np.eye(n + 1)],
                      [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
        s = np.linalg.eigvals(A)
        slowest = min(s[s.imag > 0.0], key=abs)
        zeta, omega = bounce(the_rope, length, n, share)
        assert zeta == pytest.approx(-slowest.real / abs(slowest), rel=1e-9), n
        assert omega == pytest.approx(abs(slowest), rel=1e-9), n
    k, c = the_rope.axial_stiffness / length, the_rope.damping / length
    zeta, omega = bounce(the_rope, length, 0, share)
    assert omega == pytest.approx(math.sqrt(k / share), rel=1e-12)
    assert zeta == pytest.approx(c / (2.0 * math.sqrt(k * share)), rel=1e-12)
