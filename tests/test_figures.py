"""The figures: the library leaves matplotlib's backend to its user, the command line draws
into files."""
import os
import subprocess
import sys

import matplotlib

from stcpf_drake.cli import main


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
