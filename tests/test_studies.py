"""The bundled studies at their full defaults, against the exact event-driven solution
(tests/exact_reference.py) and the statistics of the packet losses they draw."""
import math

import numpy as np
import pytest

from exact_reference import solve, threshold_function
from stcpf_drake import load_scenario
from stcpf_drake.sweep import _scenario_text, load_sweep, points, read_table, run_id, run_sweep


def study(name, tmp_path):
    """Each point's overlay, scenario and table row, after running the study as shipped."""
    table = run_sweep(name, tmp_path / name)
    sweep = load_sweep(name)
    rows = {r["run_id"]: r for r in read_table(table)}
    overlays = points(sweep)
    assert len(rows) == len(overlays)
    return [(o, load_scenario(None, data=_scenario_text(sweep, o)), rows[run_id(o)])
            for o in overlays]


def exact(scenario, delay=0.0):
    c = scenario.coordination
    events, gamma = solve(scenario.team.start_times, scenario.team.edges, c.k,
                          scenario.duration, threshold_function(
                              c.trigger.law, alpha=c.trigger.alpha, beta=c.trigger.beta),
                          delay=delay)
    return [len(e) for e in events], gamma


def per_uav(row):
    return [int(b) for b in row["broadcasts"].split()]


@pytest.mark.slow
def test_the_delay_loss_study(tmp_path):
    points_ = study("delay_loss", tmp_path)
    assert len(points_) == 16
    for overlay, scenario, row in points_:
        assert row["status"] == "completed", row
        counts = per_uav(row)
        if overlay["network.loss"] == 0.0:
            # without loss, a delayed network is the exact solution with that delay
            want, gamma = exact(scenario, delay=overlay["network.delay"])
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
    points_ = study("scaling", tmp_path)
    assert {(o["team.generate.size"], o["team.generate.graph"]) for o, _, _ in points_} == {
        (n, g) for n in (3, 10, 30, 100) for g in ("ring", "random_geometric")}
    for overlay, scenario, row in points_:
        assert row["status"] == "completed", row
        counts = per_uav(row)
        assert len(counts) == overlay["team.generate.size"] and min(counts) >= 1
        if (overlay["team.generate.size"], overlay["team.generate.graph"]) == \
                (100, "random_geometric"):
            continue            # about 10 000 broadcasts: minutes for the exact solution
        want, gamma = exact(scenario)
        assert counts == want, overlay
        assert float(row["final_gamma_mean"]) == pytest.approx(gamma.mean(), abs=1e-6)
