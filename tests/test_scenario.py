import numpy as np
import pytest

from stcpf_drake.scenario import ScenarioError, bundled_scenarios, load_scenario

BASE = "paper_simulation"


def test_bundled_scenarios_load():
    names = bundled_scenarios()
    assert {"paper_simulation", "as_printed", "seyboth", "periodic", "continuous"} <= set(names)
    for name in names:
        load_scenario(name)


def test_paper_simulation_values():
    s = load_scenario(BASE)
    assert s.team.start_times == [2.0, 4.0, 7.0]
    assert s.team.edges == [[1, 2], [2, 3]]
    assert (s.coordination.k, s.coordination.trigger.alpha, s.coordination.trigger.beta) == \
        (0.5, 0.5, 2.0)


def test_override_and_path(tmp_path):
    s = load_scenario(BASE, overrides={"coordination.trigger": "!Seyboth",
                                       "team.start_times": "[0.0, 1.0, 2.0]"})
    assert s.coordination.trigger.name == "seyboth" and s.team.start_times == [0.0, 1.0, 2.0]
    path = tmp_path / "mine.yaml"
    path.write_text(s.to_yaml())
    assert load_scenario(path).to_yaml() == s.to_yaml()


@pytest.mark.parametrize("yaml, key", [
    ("team: {edges: [[1, 2]]}", "not connected"),
    ("team: {edges: [[1, 2], [2, 1], [2, 3]]}", "given twice"),
    ("team: {edges: [[1, 1], [1, 2], [2, 3]]}", "self edge"),
    ("team: {edges: [[1, 2], [2, 5]]}", "UAV 5 does not exist"),
    ("team: {start_times: [2.0, 4.0]}", "UAV 3 does not exist"),
    ("team: {start_times: [2.0, -1.0, 7.0]}", r"team.start_times\[1\]"),
    ("team: {start_times: [2.0]}", "team.start_times"),
    ("team: {start_times: [2.0, 4.0, 40.0]}", "after the run ends"),
    ("coordination: {k: 0.0}", "coordination.k"),
    ("coordination: {k: -1.0}", "coordination.k"),
    ("coordination: {k: .nan}", "coordination.k"),
    ("coordination: {trigger: {alpha: 0.0}}", "coordination.trigger.alpha"),
    ("coordination: {trigger: {beta: -2.0}}", "coordination.trigger.beta"),
    ("coordination: {trigger: !Seyboth {rate: 0.0}}", "coordination.trigger.rate"),
    ("coordination: {trigger: !Seyboth {c0: 0.0, c1: 0.0}}", "c0 \\+ c1"),
    ("coordination: !Gossip {}", "coordination = !Gossip: no such variant.*!Periodic"),
    ("coordination: {trigger: !Magic {}}", "coordination.trigger = !Magic.*!Seyboth"),
    ("coordination: !Periodic {period: 0.0}", "coordination.period"),
    ("coordination: {protocol: periodic}", "coordination.protocol: no longer a key"),
    ("coordination: {trigger: {law: seyboth}}", "coordination.trigger.law: no longer a key"),
    ("coordination: {trigger: {c0: 0.3}}", "c0 is a key of the seyboth law.*this scenario's law"),
    ("coordination: !Periodic {trigger: !Seyboth {}}", "trigger is a key of the self_triggered"),
    ("network: {delay: 0.1}", "delay is a key of the lossy network.*is ideal"),
    ("network: {model: lossy}", "network.model: no longer a key"),
    ("coordination: {chattering: {action: ignore}}", "coordination.chattering.action"),
    ("coordination: {trigger: {alpah: 0.5}}", "alpah"),
    ("duraton: 30.0", "duraton"),
    ("duration: 0.0", "duration"),
    ("duration: -5.0", "duration"),
    ("duration: .inf", "duration"),
    ("duration: fast", "fast"),
    ("simulator: {accuracy: 0.0}", "simulator.accuracy"),
    ("simulator: {integration_scheme: magic}", "simulator.integration_scheme"),
])
def test_bad_input_names_the_key(yaml, key):
    with pytest.raises(ScenarioError, match=key):
        load_scenario(BASE, data=yaml)


def test_any_integration_scheme_gives_the_same_events():
    """The coordination has no continuous state, so the integration scheme (here the
    first-order explicit Euler, which would not integrate an affine rate exactly) changes
    none of its events (but for round-off: a fixed-step scheme's isolation window is
    another)."""
    from stcpf_drake import simulate
    runs = [simulate(load_scenario("paper_simulation", overrides={
        "simulator.integration_scheme": scheme})) for scheme in ("runge_kutta3", "explicit_euler")]
    assert runs[1].statistics["derivative_evaluations"] == 0
    for a, b in zip(*(run.broadcasts for run in runs)):
        np.testing.assert_allclose(a, b, rtol=0.0, atol=1e-12)


@pytest.mark.parametrize("text", ["duration: 30.0}", "team: [1, 2", "coordination: {k: }}",
                                  "\tduration: 1", "duration: 30\n  k: 2"])
def test_malformed_yaml_is_a_scenario_error(text):
    with pytest.raises(ScenarioError):
        load_scenario(BASE, data=text)


def test_unknown_scenario_lists_the_bundled_ones():
    with pytest.raises(ScenarioError, match="paper_simulation"):
        load_scenario("no_such_scenario")


EMPTY_FILES = {"empty": "", "comments only": "# a scenario\n\n   # to be written\n",
               "an empty document": "---\n", "an empty mapping": "{}\n"}


@pytest.mark.parametrize("text", EMPTY_FILES.values(), ids=EMPTY_FILES.keys())
def test_a_file_with_no_key_is_refused_not_run_as_the_defaults(tmp_path, text):
    path = tmp_path / "empty.yaml"
    path.write_text(text)
    with pytest.raises(ScenarioError) as error:
        load_scenario(path)
    message = str(error.value)
    assert str(path) in message and "no key" in message
    assert "paper_simulation" in message and "at least one key" in message
    path.write_text(text.replace("{}", "") + "duration: 12.5\n")    # one key: it loads
    assert load_scenario(path).duration == 12.5


@pytest.mark.parametrize("key, variant", [
    ("coordination.trigger.sigma", "the dynamic law"),
    ("coordination.trigger.c0", "the seyboth law"),
    ("coordination.trigger.tick", "the control_tick check"),
    ("coordination.period", "the periodic protocol"),
    ("network.delay", "the lossy network"),
])
def test_a_key_of_another_variant_is_refused_on_the_command_line(capsys, key, variant):
    """Each is a key the run would not read: exit 2 before anything runs, naming the key,
    the variant that has it and the one the scenario has."""
    from stcpf_drake.cli import EXIT_BAD_INPUT, main
    assert main(["run", BASE, "--set", f"{key}=0.3", "--out", "unused"]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert f"{key}: {key.rsplit('.', 1)[1]} is a key of {variant}" in err
    assert "this scenario's" in err and "Traceback" not in err


def test_a_key_of_another_variant_is_refused_in_a_sweep_and_a_tune(tmp_path, capsys):
    from stcpf_drake.cli import EXIT_BAD_INPUT, main
    sweep = tmp_path / "sweep.yaml"
    sweep.write_text(f"base: {BASE}\ngrid:\n  coordination.trigger.sigma: [0.1, 0.2]\n")
    assert main(["sweep", str(sweep), "--out", str(tmp_path / "s")]) == EXIT_BAD_INPUT
    assert "sigma is a key of the dynamic law" in capsys.readouterr().err
    assert main(["tune", BASE, "--param", "coordination.trigger.c0=0.1:1", "--trials", "2",
                 "--out", str(tmp_path / "t")]) == EXIT_BAD_INPUT
    assert "c0 is a key of the seyboth law" in capsys.readouterr().err
    assert not (tmp_path / "s").exists() or not any((tmp_path / "s").iterdir())


def test_overrides_from_python_take_numbers_bools_and_lists_as_their_yaml():
    """`load_scenario(overrides=...)` reads a Python value as the YAML text it would be."""
    typed = load_scenario("paper_simulation", overrides={
        "team.generate.size": 12, "coordination.k": 0.8, "output.compare_continuous": False,
        "team.start_times": [1.0, 2.0, 3.0]})
    texts = load_scenario("paper_simulation", overrides={
        "team.generate.size": "12", "coordination.k": "0.8",
        "output.compare_continuous": "false", "team.start_times": "[1.0, 2.0, 3.0]"})
    assert typed.to_yaml() == texts.to_yaml()
    assert typed.n == 12 and typed.coordination.k == 0.8
