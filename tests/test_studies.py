"""The bundled studies at their full defaults, against the exact event-driven solution
(tests/exact_reference.py) and the statistics of the packet losses they draw."""
import math
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest

from exact_reference import solve, threshold_of
from stcpf_drake import load_scenario
from stcpf_drake.analysis.online import lost_by_lead
from stcpf_drake.sweep import _scenario_text, load_sweep, points, read_table, run_id, run_sweep


def exact(scenario_yaml: str, delay: float = 0.0):
    """Broadcasts per UAV and final gamma of the exact solution of a scenario."""
    scenario = load_scenario(None, data=scenario_yaml)
    c = scenario.coordination
    events, gamma = solve(scenario.team.start_times, scenario.team.edges, c.k,
                          scenario.duration, threshold_of(c.trigger), delay=delay)
    return [len(e) for e in events], gamma


def study(name, tmp_path, references):
    """(overlay, scenario, table row, exact solution or None) for each point of a bundled
    study run as shipped; `references(overlay)` gives the exact solution's delay, or None
    for no exact solution. The exact solutions are computed on another process while the
    study runs (its largest point leaves a core idle for minutes)."""
    sweep = load_sweep(name)
    texts = [(o, _scenario_text(sweep, o)) for o in points(sweep)]
    with ProcessPoolExecutor(max_workers=1) as pool:
        futures = [None if references(o) is None else pool.submit(exact, text, references(o))
                   for o, text in texts]
        rows = {r["run_id"]: r for r in read_table(run_sweep(name, tmp_path / name))}
        assert len(rows) == len(texts)
        return [(o, load_scenario(None, data=text), rows[run_id(o)],
                 None if f is None else f.result()) for (o, text), f in zip(texts, futures)]


def per_uav(row):
    return [int(b) for b in row["broadcasts"].split()]


@pytest.mark.slow
def test_the_delay_loss_study(tmp_path):
    # without loss, a delayed network is the exact solution with that delay
    points_ = study("delay_loss", tmp_path,
                    lambda o: o["network.delay"] if o["network.loss"] == 0.0 else None)
    assert len(points_) == 16
    for overlay, scenario, row, reference in points_:
        assert row["status"] == "completed", row
        counts = per_uav(row)
        if reference is not None:
            want, gamma = reference
            assert counts == want, overlay
            assert float(row["final_gamma_mean"]) == pytest.approx(gamma.mean(), abs=1e-6)
            assert float(row["max_disagreement"]) >= np.ptp(gamma) - 1e-6
            assert int(row["packets_lost"]) == 0
        else:
            # every packet is sent to each neighbour: b_i l_ii packets; each lost with p
            degrees = scenario.graph().degrees
            sent = sum(b * d for b, d in zip(counts, degrees))
            p = overlay["network.loss"]
            lost = int(row["packets_lost"])
            assert abs(lost / sent - p) < 4 * math.sqrt(p * (1 - p) / sent), (overlay, lost, sent)


@pytest.mark.slow
def test_the_scaling_study(tmp_path):
    # The exact solution takes minutes from about 10 000 broadcasts on (the 100-UAV random
    # geometric team) and longer with the team: above that the study's points are checked
    # for their status and counts, and every random geometric team (mean degree about 29,
    # rho2(L) far above the ring's) for coming closer to consensus than the ring of its size.
    def exact_up_to_100(o):
        n, graph = o["team.generate.size"], o["team.generate.graph"]
        return 0.0 if n < 100 or (n == 100 and graph == "ring") else None
    points_ = study("scaling", tmp_path, exact_up_to_100)
    assert sorted((o["team.generate.size"], o["team.generate.graph"]) for o, *_ in points_) \
        == sorted((n, g) for n in (3, 10, 30, 100, 300, 1000) for g in ("ring", "random_geometric"))
    for overlay, scenario, row, reference in points_:
        assert row["status"] == "completed", row
        counts = per_uav(row)
        assert len(counts) == overlay["team.generate.size"] and min(counts) >= 1
        if scenario.team.generate.graph == "random_geometric":
            degree = 2 * len(scenario.team.edges) / scenario.n
            assert scenario.n < 100 or 25 < degree < 35, (overlay, degree)   # about 29
        if reference is None:
            continue
        want, gamma = reference
        assert counts == want, overlay
        assert float(row["final_gamma_mean"]) == pytest.approx(gamma.mean(), abs=1e-6)
    spread = {(o["team.generate.size"], o["team.generate.graph"]): float(row["max_disagreement"])
              for o, _, row, _ in points_}
    for n in (10, 30, 100, 300, 1000):
        assert spread[n, "random_geometric"] < spread[n, "ring"], (n, spread)


@pytest.mark.slow
def test_the_online_path_study(tmp_path):
    """Waypoints sent 8 s ahead of need over a lossless network cost no time; sent later,
    they cost more the later they are (on a lossless network, where nothing but the lead
    differs). Without loss the copies sent are the relays' alone: each of the two
    waypoints from UAV 1, the station's, to UAV 2 and from it to UAV 3; with loss, more."""
    rows = read_table(run_sweep("online_path", tmp_path / "online_path"))
    assert len(rows) == 9 and all(r["status"] == "completed" for r in rows), rows
    for (delay, loss), series in lost_by_lead(rows).items():
        leads, lost = zip(*series)
        assert leads == (-8.0, 0.0, 8.0)
        assert lost[0] > 5.0, (delay, loss, lost)           # 8 s late: the team waits
        if loss == 0.0:
            assert lost[2] == 0.0 and lost[0] >= lost[1] >= lost[2], (delay, lost)
    for r in rows:
        sent = int(r["segments_sent_total"])
        assert sent == 4 if float(r["network.loss"]) == 0.0 else sent > 4, r


@pytest.mark.slow
def test_the_cable_stiffness_study(tmp_path):
    """The snatch at lift-off grows with the rope's stiffness as an elastic snatch does, the
    peak about v sqrt(k m) over the static share (within 35 % of the square root of the
    stiffnesses' ratio to the 2 GPa rope's: which cable tightens first, how the box tips
    and, on the softest rope, its sag scatter it; 21 % measured), and the payload lifts off
    within 0.2 s whatever the rope; the coordination does not move (the physics feeds
    nothing back)."""
    points_ = study("cable_stiffness", tmp_path, lambda o: None)
    assert len(points_) == 5
    points_.sort(key=lambda p: p[0]["transport.cable.youngs_modulus"])
    rows = [row for _, _, row, _ in points_]
    assert all(row["status"] == "completed" for row in rows), rows
    assert len({row["broadcasts"] for row in rows}) == 1
    peaks = np.array([float(row["tension_max_N"]) for row in rows])
    stiffness = np.array([o["transport.cable.youngs_modulus"] for o, *_ in points_])
    assert np.all(np.diff(peaks) > 0.0), peaks
    static = 6.37
    np.testing.assert_allclose((peaks - static) / (peaks[1] - static),
                               np.sqrt(stiffness / stiffness[1]), rtol=0.35)
    lift = [float(row["lift_off_time_s"]) for row in rows]
    assert max(lift) - min(lift) <= 0.2 + 1e-9, lift
