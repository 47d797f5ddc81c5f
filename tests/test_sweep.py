"""Parameter sweeps: one row per point, resumable, local processes or Dask."""
import csv
import subprocess
import sys
import time

import pytest

from stcpf_drake.scenario import ScenarioError
from stcpf_drake.sweep import load_sweep, points, run_sweep

GRID = """
base: paper_simulation
overrides: {duration: 12.0, output.compare_continuous: false}
grid:
  coordination.trigger.alpha: [0.3, 0.5, 0.8]
  coordination.k: [0.5, 1.0]
workers: 1
"""


def rows(table):
    with open(table) as f:
        return list(csv.DictReader(f))


def test_a_sweep_has_one_row_per_point(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(GRID)
    table = run_sweep(path, tmp_path / "out", workers=2)
    got = rows(table)
    assert len(got) == 6 and len({r["run_id"] for r in got}) == 6
    assert {(r["coordination.trigger.alpha"], r["coordination.k"]) for r in got} == {
        (a, k) for a in ("0.3", "0.5", "0.8") for k in ("0.5", "1.0")}
    assert all(r["status"] == "completed" and int(r["broadcasts_total"]) > 0 for r in got)


def test_a_killed_sweep_resumes_without_repeating_a_run(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(GRID.replace("duration: 12.0", "duration: 150.0"))
    out = tmp_path / "out"
    process = subprocess.Popen([sys.executable, "-m", "stcpf_drake.cli", "sweep", str(path),
                                "--out", str(out), "--workers", "1"],
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    table = out / "sweep.csv"
    deadline = time.time() + 120
    while time.time() < deadline and (not table.exists() or len(rows(table)) < 2):
        time.sleep(0.2)
    process.kill()
    process.wait()
    before = len(rows(table))
    assert 2 <= before < 6
    run_sweep(path, out, workers=1)
    got = rows(table)
    assert len(got) == 6 and len({r["run_id"] for r in got}) == 6


def test_the_dask_engine_on_a_local_cluster(tmp_path):
    pytest.importorskip("dask.distributed")
    path = tmp_path / "s.yaml"
    path.write_text(GRID.replace("workers: 1", "workers: 2\nengine: dask"))
    table = run_sweep(path, tmp_path / "out")
    assert len(rows(table)) == 6


def test_random_sweeps_are_seeded(tmp_path):
    path = tmp_path / "r.yaml"
    path.write_text("base: paper_simulation\nrandom: {samples: 4, seed: 2, keys: "
                    "{coordination.k: [0.2, 2.0]}}\n")
    first, second = points(load_sweep(path)), points(load_sweep(path))
    assert first == second and len(first) == 4
    assert all(0.2 <= p["coordination.k"] <= 2.0 for p in first)


@pytest.mark.parametrize("text, words", [
    ("base: paper_simulation\n", "exactly one of"),
    ("grid: {duration: [1.0]}\n", "base"),
    ("base: paper_simulation\ngrid: {duration: [1.0]}\nengin: dask\n", "unknown keys"),
    ("base: paper_simulation\ngrid: {coordination.k: [-1.0]}\n", "coordination.k"),
    ("base: paper_simulation\ngrid: {coordination.k: []}\n", "non-empty"),
])
def test_bad_sweeps_are_refused_before_anything_runs(tmp_path, text, words):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ScenarioError, match=words):
        run_sweep(path, tmp_path / "out")
    assert not (tmp_path / "out" / "sweep.csv").exists()


@pytest.mark.parametrize("study", ["delay_loss", "scaling"])
def test_every_point_of_a_bundled_study_is_a_valid_scenario(study):
    from stcpf_drake.sweep import _scenario_text
    sweep = load_sweep(study)
    for overlay in points(sweep):
        _scenario_text(sweep, overlay)      # raises ScenarioError on a bad point
