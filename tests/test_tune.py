"""Tuning: the Pareto front of broadcasts against consensus error, a resumable study."""
import contextlib
import csv
import json
import re
import shutil
import signal
import subprocess
import sys

import pytest

from stcpf_drake.cli import EXIT_BAD_INPUT, EXIT_INTERRUPTED, main
from stcpf_drake.scenario import ScenarioError, load_scenario
from stcpf_drake.sweep import run_yaml
from stcpf_drake.tune import TRANSPORT_OBJECTIVES, load_tune, run_tune

PARAMS = ["coordination.k=0.2:2", "coordination.trigger.alpha=0.1:1:log"]
OBJECTIVES = ["broadcasts_total", "max_disagreement"]
DURATION = 20.0
STARTS = (2.0, 4.0, 7.0)              # paper_simulation's team


def rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def non_dominated(trials):
    """The numbers of the feasible completed trials that no other such trial dominates,
    by comparing every pair."""
    points = {r["number"]: [float(r[o]) for o in OBJECTIVES] for r in trials
              if r["state"] == "COMPLETE" and r["feasible"] == "true"}
    return {n for n, p in points.items()
            if not any(all(a <= b for a, b in zip(q, p)) and any(a < b for a, b in zip(q, p))
                       for m, q in points.items() if m != n)}


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("tune")
    tune = load_tune("paper_simulation", params=PARAMS, sets={"duration": str(DURATION)},
                     trials=20, workers=2)
    return tune, run_tune(tune, out), out


def with_references(study, folder):
    """A folder holding the study's reference runs (the same scenario's: not run again)."""
    folder.mkdir(parents=True, exist_ok=True)
    shutil.copy(study[2] / "references.json", folder)
    return folder


def test_the_front_is_the_set_no_trial_dominates(study):
    tune, result, out = study
    trials = rows(out / "trials.csv")
    assert sorted(int(r["number"]) for r in trials) == list(range(20))
    assert list(trials[0])[:6] == ["number", "state", "coordination.k",
                                   "coordination.trigger.alpha"] + OBJECTIVES
    front = rows(out / "pareto.csv")
    assert front and {r["number"] for r in front} == non_dominated(trials)
    assert (out / "pareto.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_each_pareto_point_is_a_scenario_that_runs_to_its_point(study, tmp_path):
    tune, result, out = study
    front = rows(out / "pareto.csv")
    for row in front:
        scenario = load_scenario(out / row["scenario"])
        assert scenario.coordination.k == float(row["coordination.k"])
        assert scenario.coordination.trigger.alpha == float(row["coordination.trigger.alpha"])
        assert scenario.duration == DURATION
    assert sorted(p.name for p in (out / "pareto").iterdir()) == sorted(
        f"trial_{int(r['number']):04d}" for r in front)
    # `stcpf-drake run` on one of them writes the summary its trial was read from.
    row = front[len(front) // 2]
    assert main(["run", str(out / row["scenario"]), "--out", str(tmp_path / "run"),
                 "--no-figures"]) == 0
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert sum(summary["broadcasts"]) == float(row["broadcasts_total"])
    assert summary["max_disagreement"] == float(row["max_disagreement"])


def test_the_references_are_the_scenario_periodic_and_continuous(study):
    tune, result, out = study
    periodic = result.references["periodic"]
    # Broadcasting every 0.1 s from each start to the end of the run.
    assert sum(periodic["broadcasts"]) == round(sum((DURATION - s) / 0.1 for s in STARTS))
    assert result.references["continuous"]["broadcasts"] == [None] * 3
    own = result.references["own"]         # the scenario as given, run on its own
    alone = run_yaml(load_scenario("paper_simulation",
                                   overrides={"duration": str(DURATION)}).to_yaml())
    assert own["broadcasts"] == alone["broadcasts"]
    assert own["max_disagreement"] == alone["max_disagreement"]


def test_a_rerun_with_more_trials_runs_only_the_missing_ones(study, tmp_path, capsys):
    tune, _, out = study
    again = tmp_path / "again"
    shutil.copytree(out, again)
    before = rows(again / "trials.csv")
    result = run_tune(load_tune("paper_simulation", params=PARAMS,
                                sets={"duration": str(DURATION)}, trials=23, workers=2), again)
    err = capsys.readouterr().err
    assert "20 done, 3 to run" in err and "  reference" not in err    # references kept
    assert err.count("] trial ") == 3
    assert len(re.findall(r"\] trial .* \(\d+\.\d s into the study\)$", err, flags=re.M)) == 3
    after = rows(again / "trials.csv")
    assert after[:20] == before
    assert len(after) == 23 and len({(r["coordination.k"], r["coordination.trigger.alpha"])
                                     for r in after}) == 23
    assert {r["number"] for r in result.pareto} == non_dominated(after)
    assert sorted(p.name for p in (again / "pareto").iterdir()) == sorted(   # the old ones gone
        f"trial_{int(r['number']):04d}" for r in result.pareto)


def test_a_study_of_other_parameters_is_refused_in_the_same_folder(study, capsys):
    tune, _, out = study
    code = main(["tune", "paper_simulation", "--param", "coordination.k=0.1:3",
                 "--set", f"duration={DURATION}", "--trials", "20", "--out", str(out)])
    assert code == EXIT_BAD_INPUT
    assert "holds a study of another params" in capsys.readouterr().err


def test_sigterm_keeps_the_finished_trials_and_a_rerun_counts_each_once(study, tmp_path):
    out = with_references(study, tmp_path / "out")
    command = [sys.executable, "-m", "stcpf_drake.cli", "tune", "paper_simulation",
               "--param", PARAMS[0], "--param", PARAMS[1], "--set", f"duration={DURATION}",
               "--trials", "14", "--workers", "1", "--out", str(out)]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True)
    finished = []
    for line in process.stderr:
        match = re.search(r"\] trial (\d+): coordination\.k=(\S+), "
                          r"coordination\.trigger\.alpha=(\S+):", line)
        if match:
            finished.append(match.groups())
        if len(finished) == 3:
            process.send_signal(signal.SIGTERM)
            break
    _, err = process.communicate(timeout=60)
    assert process.returncode == EXIT_INTERRUPTED, err
    assert "Traceback" not in err and "run the same command again" in err
    first = rows(out / "trials.csv")
    assert 3 <= len(first) < 14
    assert main(command[3:] + ["--workers", "2"]) == 0
    trials = rows(out / "trials.csv")
    assert sorted(int(r["number"]) for r in trials) == list(range(14))
    assert all(r["state"] in ("COMPLETE", "FAIL") for r in trials)
    assert len({(r["coordination.k"], r["coordination.trigger.alpha"]) for r in trials}) == 14
    by_number = {r["number"]: r for r in trials}
    for number, k, alpha in finished:     # what was done before the signal, kept as it was
        assert f"{float(by_number[number]['coordination.k']):.4g}" == k
        assert f"{float(by_number[number]['coordination.trigger.alpha']):.4g}" == alpha
    for row in first:                     # and a trial cut short, run again with its values
        again = by_number[row["number"]]
        assert (again["coordination.k"], again["coordination.trigger.alpha"]) == (
            row["coordination.k"], row["coordination.trigger.alpha"])


def fails_at_large_alpha(text):
    """run_yaml, but a trial of alpha > 0.7 raises (a function of this module: the workers
    import it by name)."""
    if load_scenario(None, data=text).coordination.trigger.alpha > 0.7:
        raise RuntimeError("a run that raises")
    return run_yaml(text)


def test_a_refused_or_failing_trial_is_failed_and_the_study_goes_on(study, tmp_path,
                                                                   monkeypatch):
    from stcpf_drake.tune import runner
    monkeypatch.setattr(runner, "run_yaml", fails_at_large_alpha)
    tune = load_tune("paper_simulation", params=["coordination.k=-0.5:1.5",
                                                 "coordination.trigger.alpha=0.05:0.95"],
                     sets={"duration": str(DURATION)}, trials=12, workers=2, sampler="random")
    result = run_tune(tune, with_references(study, tmp_path))
    trials = rows(tmp_path / "trials.csv")
    assert len(trials) == 12
    for r in trials:
        k, alpha = float(r["coordination.k"]), float(r["coordination.trigger.alpha"])
        if k <= 0:
            assert r["state"] == "FAIL" and "coordination.k" in r["reason"] \
                and "must be a finite number > 0" in r["reason"]
        elif alpha > 0.7:
            assert r["state"] == "FAIL" and r["reason"] == "RuntimeError: a run that raises"
        else:
            assert r["state"] == "COMPLETE" and r["status"] == "completed"
    states = {r["state"] for r in trials}
    assert states == {"COMPLETE", "FAIL"}
    assert result.pareto and all(trials[int(r["number"])]["state"] == "COMPLETE"
                                 for r in result.pareto)


@pytest.mark.parametrize("text", ["coordination.k", "coordination.k=1", "coordination.k=a:b",
                                  "coordination.k=2:1", "coordination.trigger.alpha=0:1:log",
                                  "coordination.k=0.1:2:lin", "=0.1:2",
                                  "coordination.kk=0.1:2", "coordination.k=-2:-1"])
def test_bad_param_text_exits_2_naming_it(tmp_path, capsys, text):
    out = tmp_path / "out"
    assert main(["tune", "paper_simulation", "--param", text, "--trials", "3",
                 "--out", str(out)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert f"--param {text}" in err.replace(repr(text), text) and "Traceback" not in err
    assert not out.exists()


def test_an_objective_not_in_the_summary_is_refused_naming_it(tmp_path, capsys):
    assert main(["tune", "paper_simulation", "--param", PARAMS[0], "--trials", "3",
                 "--set", "duration=8", "--objective", "max_disagreement",
                 "--objective", "broadcast_total", "--out", str(tmp_path)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "'broadcast_total'" in err and "broadcasts_total" in err
    assert not (tmp_path / "study.db").exists()


def test_a_transport_is_tuned_for_broadcasts_and_formation_error():
    tune = load_tune("paper_experiment", params=["coordination.k=0.2:1"], trials=1)
    assert tune.objectives == list(TRANSPORT_OBJECTIVES)
    from stcpf_drake.tune import objective
    summary = {"transport": {"formation_error_m": {"max": [0.5, 2.5, 1.0],
                                                   "rms": [0.2, 0.4, 0.3]}}}
    assert objective(summary, TRANSPORT_OBJECTIVES[1]) == 0.4        # its worst UAV


def test_the_dask_engine_on_a_local_cluster(study, tmp_path):
    pytest.importorskip("dask.distributed")
    tune = load_tune("paper_simulation", params=PARAMS, sets={"duration": str(DURATION)},
                     trials=4, workers=2, engine="dask")
    result = run_tune(tune, with_references(study, tmp_path))
    assert len(result.trials) == 4 and {r["state"] for r in result.trials} == {"COMPLETE"}


def test_a_tune_file_is_read_like_a_sweep_file(tmp_path):
    (tmp_path / "mine.yaml").write_text("team: {start_times: [0.0, 1.0], edges: [[1, 2]]}\n")
    path = tmp_path / "study.yaml"
    path.write_text("base: mine.yaml\noverrides: {duration: 9.0}\n"
                    "params:\n  coordination.k: [0.1, 2.0]\n"
                    "  coordination.trigger.alpha: [0.01, 1.0, log]\n"
                    "trials: 7\nsampler: nsga2\n")
    tune = load_tune(str(path), params=["coordination.k=0.5:1"])
    assert [p.text() for p in tune.params] == ["coordination.k=0.5:1",
                                               "coordination.trigger.alpha=0.01:1:log"]
    assert (tune.trials, tune.sampler, tune.objectives) == (7, "nsga2", OBJECTIVES)
    scenario = load_scenario(None, data=tune.scenario_text({"coordination.k": 0.7}))
    assert (scenario.n, scenario.duration, scenario.coordination.k) == (2, 9.0, 0.7)
    path.write_text(path.read_text() + "sampeler: tpe\n")
    with pytest.raises(ScenarioError, match="unknown keys"):
        load_tune(str(path))


def test_a_trial_breaking_the_zeno_condition_is_kept_off_the_front(tmp_path, capsys):
    # Seyboth's threshold with c0 = 0 is Zeno-free for rate < rho2(L); the path graph
    # 1-2-3 has Laplacian eigenvalues 0, 1, 3, so rho2 = 1.
    tune = load_tune("seyboth", params=["coordination.trigger.rate=0.2:2"], trials=8,
                     sets={"coordination.trigger.c0": "0", "duration": "15"}, workers=2,
                     sampler="random", seed=1)
    result = run_tune(tune, tmp_path)
    err = capsys.readouterr().err     # the references and the trials on the study's clock
    assert len(re.findall(r"^  reference .* \((\d+\.\d) s into the study\)$", err,
                          flags=re.M)) == 3
    trials = [r for r in result.trials if r["state"] == "COMPLETE"]
    assert {float(r["coordination.trigger.rate"]) < 1 for r in trials} == {True, False}
    for r in trials:
        assert ("zeno" in r["violates"].split()) == (float(r["coordination.trigger.rate"]) > 1)
        assert (r["feasible"] == "true") == (r["violates"] == "")
    feasible = {r["number"] for r in trials if r["feasible"] == "true"}
    assert result.pareto and {r["number"] for r in result.pareto} <= feasible


@pytest.mark.parametrize("ends", ["done", "error", "interrupt"])
def test_the_study_lock_is_removed_however_the_study_ends(study, tmp_path, monkeypatch, ends):
    """A study holds FOLDER/.study.lock while it runs (another one there is refused) and
    leaves no lock file behind, whether it ends, raises or is interrupted."""
    from stcpf_drake.results import FolderError
    from stcpf_drake.tune import runner
    tune, _, out = study
    folder = tmp_path / "again"
    shutil.copytree(out, folder)          # its 20 trials done: a rerun runs none
    with runner._locked(folder):
        assert (folder / ".study.lock").exists()
        with pytest.raises(FolderError, match="another `stcpf-drake tune` is running"):
            run_tune(tune, folder)
    assert not (folder / ".study.lock").exists()
    stop = {"error": RuntimeError("a fault while writing"), "interrupt": KeyboardInterrupt()}

    def fails(*args):
        raise stop[ends]

    if ends != "done":
        monkeypatch.setattr(runner, "write_outputs", fails)
    with pytest.raises(type(stop[ends])) if ends != "done" else contextlib.nullcontext():
        run_tune(tune, folder)
    assert not (folder / ".study.lock").exists()
    assert sorted(p.name for p in folder.iterdir() if p.name.startswith(".")) == []
