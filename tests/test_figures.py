"""The figures: the library leaves matplotlib's backend to its user, the command line draws
into files, and gamma_i is drawn on its closed form where the log is sparse."""
import os
import subprocess
import sys

import matplotlib
import matplotlib.pyplot
import numpy as np
import pytest

from stcpf_drake.analysis import plots
from stcpf_drake.analysis.metrics import gamma_between_samples
from stcpf_drake.cli import main
from stcpf_drake.scenario import load_scenario
from stcpf_drake.simulation import simulate


def test_importing_the_figures_keeps_the_users_backend():
    code = ("import matplotlib, stcpf_drake.results, stcpf_drake.analysis.plots, "
            "stcpf_drake.analysis.transport_plots; print(matplotlib.get_backend())")
    env = dict(os.environ, MPLBACKEND="svg")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                         text=True, check=True).stdout
    assert out.strip() == "svg"


def test_the_command_line_draws_its_figures_without_a_display(tmp_path):
    out = tmp_path / "run"
    assert main(["run", "paper_simulation", "--out", str(out)]) == 0
    assert matplotlib.get_backend().lower() == "agg"
    assert (out / "fig4_gamma.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("name", ["paper_simulation", "seyboth", "experiment_timing"])
def test_gamma_between_the_log_samples_is_the_flow_a_dense_log_records(name):
    """Between two samples of a log of every step gamma_i follows its closed form: a
    second run logged every 0.01 s (the same events: timed publishes move no event)
    samples it where the first has none, to round-off, off the instants a UAV starts
    (where the two logs may hold either side of t_start); interpolating the samples
    linearly misses by centimetres of mission time."""
    sparse = simulate(load_scenario(name, overrides={"output.compare_continuous": "false"}))
    dense = simulate(load_scenario(name, overrides={"output.log_period": "0.01"}))
    for a, b in zip(sparse.broadcasts, dense.broadcasts):
        np.testing.assert_array_equal(a, b)
    t = dense.series["t"]
    off_start = np.all(np.abs(t[:, None] - np.array(sparse.scenario.team.start_times)) > 1e-6,
                       axis=1)
    between = gamma_between_samples(sparse, t)
    err = np.abs(between - dense.series["gamma"])
    assert err[:, off_start].max() < 1e-11 and err.max() < 1e-8
    linear = np.array([np.interp(t, sparse.series["t"], g) for g in sparse.series["gamma"]])
    assert np.abs(linear - dense.series["gamma"]).max() > 1e-3
    assert gamma_between_samples(dense, t) is None     # a periodic log: events between


def test_fig4_draws_the_consensus_phase_where_the_simulator_took_one_step():
    """paper_simulation's log has no sample from 19.10 to 21.16 s: the right panel still
    has a line there, on the closed form."""
    run = simulate(load_scenario("paper_simulation"))
    t = run.series["t"]
    assert not np.any((t > 19.2) & (t < 21.1))
    fig = plots.figure_gamma(run, zoom=(20.0, 30.0))
    drawn = fig.axes[1].lines[0].get_xdata()
    assert np.sum((drawn > 20.0) & (drawn < 21.1)) > 100
    matplotlib.pyplot.close(fig)


@pytest.fixture(scope="module")
def ring30():
    return simulate(load_scenario("paper_simulation", overrides={
        "team.generate.size": "30", "team.generate.graph": "ring", "team.layout": "team",
        "output.compare_continuous": "false"}))


def test_a_large_teams_broadcasts_are_an_image_that_counts_every_one(ring30):
    """Past LEGIBLE_TEAM UAVs, Fig. 5 is an image of broadcasts per UAV and time bin: every
    broadcast in one bin of its UAV's row, the figure as high as for three UAVs."""
    counts, edges = plots.broadcast_image(ring30, 60)
    assert counts.shape == (30, 60) and edges[-1] == ring30.scenario.duration
    np.testing.assert_array_equal(counts.sum(axis=1), [len(b) for b in ring30.broadcasts])
    fig = plots.figure_broadcasts(ring30)
    assert fig.get_size_inches()[1] < 5 and fig.axes[0].get_images()
    matplotlib.pyplot.close(fig)


def test_a_large_teams_fig4_shows_its_spread_and_each_uav_about_the_mean(ring30):
    """Past LEGIBLE_TEAM UAVs, Fig. 4 gives the team's spread on a log scale and
    gamma_i - gamma-bar as an image, UAV by time, each of its columns of mean zero."""
    fig = plots.figure_gamma(ring30)
    spread, image = fig.axes[1], fig.axes[2]
    assert spread.get_yscale() == "log"
    data = image.get_images()[0].get_array()
    assert data.shape[0] == 30
    np.testing.assert_allclose(data.mean(axis=0), 0.0, atol=1e-12)
    gamma = ring30.series["gamma"]
    last = spread.lines[0].get_ydata()[-1]
    assert last == pytest.approx(np.ptp(gamma[:, -1]), rel=1e-9)
    matplotlib.pyplot.close(fig)
