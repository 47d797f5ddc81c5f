"""A wrong type anywhere in a scenario names the key path, the value and what is allowed,
from a file, from YAML text and from an override; an unknown key lists its level's keys."""
import dataclasses
import typing

import pytest
from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.analysis import SimulatorConfig

from stcpf_drake.cli import EXIT_BAD_INPUT, main
from stcpf_drake.scenario import Scenario, ScenarioError, load_scenario

# key, value (YAML), the path the message names, the value as shown, what is allowed
TABLE = [
    ("duration", "long", "duration", "'long'", "a number"),
    ("description", "[1]", "description", "[1]", "a string"),
    ("team.start_times", "2.0", "team.start_times", "2.0", "a list of numbers"),
    ("team.start_times", "[2.0, x, 7.0]", "team.start_times[1]", "'x'", "a number"),
    ("team.edges", "[[1, b], [2, 3]]", "team.edges[0][1]", "'b'", "a whole number"),
    ("team.edges", "[1, 2]", "team.edges[0]", "1", "a list of whole numbers"),
    ("team.generate", "5", "team.generate", "5", "a mapping of the keys {size, graph,"),
    ("team.generate.size", "2.5", "team.generate.size", "2.5", "a whole number"),
    ("team.generate.graph", "[ring]", "team.generate.graph", "['ring']",
     "one of path, ring, complete, random_geometric"),
    ("coordination.trigger", "restarting_clock", "coordination.trigger", "'restarting_clock'",
     "did you mean `coordination.trigger: !RestartingClock {}`?"),
    ("coordination.k", "big", "coordination.k", "'big'", "a number"),
    ("coordination", "periodic", "coordination", "'periodic'",
     "did you mean `coordination: !Periodic {}`?"),
    ("coordination.trigger", "[seyboth]", "coordination.trigger", "['seyboth']",
     "expected one of the variants !RestartingClock {alpha, beta}, !AsPrinted"),
    ("coordination.check", "!ControlTick {tick: soon}", "coordination.check.tick", "'soon'",
     "a number"),
    ("coordination", "!Periodic {period: often}", "coordination.period", "'often'", "a number"),
    ("coordination.chattering.action", "1", "coordination.chattering.action", "1",
     "one of stop, dwell"),
    ("coordination.chattering.window", "wide", "coordination.chattering.window", "'wide'",
     "a number"),
    ("simulator.accuracy", "tight", "simulator.accuracy", "'tight'", "a number"),
    ("simulator.use_error_control", "maybe", "simulator.use_error_control", "'maybe'",
     "true or false"),
    ("simulator.integration_scheme", "2", "simulator.integration_scheme", "2",
     "one of bogacki_shampine3,"),
    ("output.figures", "3", "output.figures", "3", "true or false"),
    ("output.log_period", "often", "output.log_period", "'often'", "a number"),
    ("network", "[lossy]", "network", "['lossy']",
     "expected one of the variants !Ideal {}, !Lossy {delay,"),
    ("network", "!Lossy {delay: slow}", "network.delay", "'slow'", "a number"),
    ("network", "!Lossy {burst: 3}", "network.burst", "3",
     "null or a mapping of the keys {p_good_to_bad, p_bad_to_good, loss_good, loss_bad}"),
    ("network", "!Lossy {burst: {loss_bad: high}}", "network.burst.loss_bad", "'high'",
     "a number"),
    ("network", "!Lossy {seed: 1.5}", "network.seed", "1.5", "a whole number"),
    ("faults.radio_failures", "{uav: 1}", "faults.radio_failures", "{'uav': 1}",
     "a list of mappings {uav, at}"),
    ("faults.radio_failures", "[{uav: x}]", "faults.radio_failures[0].uav", "'x'",
     "a whole number"),
    ("faults.cable_breaks", "[{cable: 1, at: late}]", "faults.cable_breaks[0].at", "'late'",
     "a number"),
    ("faults.on_cable_break", "1", "faults.on_cable_break", "1", "one of continue, stop"),
    ("transport.formation", "[1, 2, 3]", "transport.formation[0]", "1", "a list of numbers"),
    ("transport.formation", "[[0, x, 0]]", "transport.formation[0][1]", "'x'", "a number"),
    ("transport.cable.length", "long", "transport.cable.length", "'long'", "a number"),
    ("transport.quadrotor.mass", "heavy", "transport.quadrotor.mass", "'heavy'", "a number"),
    ("transport.payload.point_mass", "2", "transport.payload.point_mass", "2", "true or false"),
    ("transport.payload.start", "1", "transport.payload.start", "1", "one of ground, hanging"),
    ("transport.plant.time_step", "x", "transport.plant.time_step", "'x'", "a number"),
    ("transport.plant.contact_model", "3", "transport.plant.contact_model", "3",
     "one of point, hydroelastic"),
    ("transport.path.ramp", "1", "transport.path.ramp", "1", "one of printed, raised_cosine"),
    ("transport.control.period", "x", "transport.control.period", "'x'", "a number"),
    ("transport.wind.mean", "2.0", "transport.wind.mean", "2.0", "a list of numbers"),
    ("transport.wind.seed", "x", "transport.wind.seed", "'x'", "a whole number"),
    ("transport.meshcat", "3", "transport.meshcat", "3", "true or false"),
    ("transport.min_altitude", "low", "transport.min_altitude", "'low'", "a number"),
]


def nested(key: str, value: str) -> str:
    """`a.b`, `v` -> `{a: {b: v}}` (written out here, not with the package's helper)."""
    text = value
    for part in reversed(key.split(".")):
        text = f"{{{part}: {text}}}"
    return text


def base_for(key: str) -> str:
    return "paper_experiment" if key.startswith("transport") else "paper_simulation"


def check_message(message: str, path: str, shown: str, allowed: str):
    assert f"{path} = {shown}" in message, message
    assert allowed in message, message


def test_the_table_covers_every_section_of_a_scenario():
    sections = {key.split(".")[0] for key, *_ in TABLE}
    assert sections == {f.name for f in dataclasses.fields(Scenario)}


@pytest.mark.parametrize("key, value, path, shown, allowed", TABLE)
def test_a_wrong_type_in_yaml_text_names_key_value_and_type(key, value, path, shown, allowed):
    with pytest.raises(ScenarioError) as error:
        load_scenario(None, data=nested(key, value))
    check_message(str(error.value), path, shown, allowed)


@pytest.mark.parametrize("key, value, path, shown, allowed", TABLE)
def test_a_wrong_type_in_a_file_names_key_value_and_type(tmp_path, key, value, path, shown,
                                                         allowed):
    file = tmp_path / "mine.yaml"
    file.write_text(nested(key, value)[1:-1] + "\n")
    with pytest.raises(ScenarioError) as error:
        load_scenario(file)
    assert str(file) in str(error.value)
    check_message(str(error.value), path, shown, allowed)


@pytest.mark.parametrize("key, value, path, shown, allowed", TABLE)
def test_a_wrong_type_in_an_override_names_key_value_and_type(key, value, path, shown, allowed):
    with pytest.raises(ScenarioError) as error:
        load_scenario(base_for(key), overrides={key: value})
    check_message(str(error.value), path, shown, allowed)


@pytest.mark.parametrize("row", [TABLE[0], TABLE[4], TABLE[9], TABLE[-4]], ids=lambda r: r[0])
def test_the_command_line_prints_the_message_and_runs_nothing(tmp_path, capsys, row):
    key, value, path, shown, allowed = row
    out = tmp_path / "never"
    assert main(["run", base_for(key), "--out", str(out), "--set", f"{key}={value}"]) == \
        EXIT_BAD_INPUT
    err = capsys.readouterr().err
    check_message(err, path, shown, allowed)
    assert "Traceback" not in err and not out.exists()


def fields_of(schema) -> dict:
    if dataclasses.is_dataclass(schema):
        return {f.name: f.type for f in dataclasses.fields(schema)}
    return {f.name: f.type for f in schema.__fields__}


NUMBER, WHOLE = ("a number",), ("a whole number",)


def variants_of(kind) -> list:
    """The dataclass alternatives of a Union of variants (each named by its YAML tag)."""
    args = typing.get_args(kind) if typing.get_origin(kind) is typing.Union else ()
    return [a for a in args if dataclasses.is_dataclass(a)] if type(None) not in args else []


def leaves(schema, prefix=""):
    """(path, yaml of a wrong value, the path the message names, the value as shown, what
    is allowed) for every scalar field of the schema, through optionals, lists and every
    variant of a Union (given with its tag)."""
    for name, kind in fields_of(schema).items():
        path = f"{prefix}{name}"
        if variants_of(kind):
            for variant in variants_of(kind):
                for sub, value, where, shown, allowed in leaves(variant):
                    yield path, f"!{variant.__name__} {nested(sub, value)}", f"{path}.{where}", \
                        shown, allowed
            continue
        optional = typing.get_origin(kind) is typing.Union and \
            typing.get_args(kind)[-1] is type(None)
        if typing.get_origin(kind) is typing.Union:
            kind = typing.get_args(kind)[0]
        if optional and kind in (float, int):
            yield path, "abc", path, "'abc'", ("null or a number" if kind is float
                                               else "null or a whole number",)
            continue
        if typing.get_origin(kind) is list:
            (item,) = typing.get_args(kind)
            if typing.get_origin(item) is list:            # a list of lists of numbers
                yield path, "[[abc]]", f"{path}[0][0]", "'abc'", \
                    NUMBER if typing.get_args(item)[0] is float else WHOLE
            elif item in (float, int):
                yield path, "[abc]", f"{path}[0]", "'abc'", NUMBER if item is float else WHOLE
            elif item is str:
                yield path, "[[abc]]", f"{path}[0]", "['abc']", ("a string",)
            else:                                          # a list of mappings
                for sub, value, where, shown, allowed in leaves(item):
                    yield path, f"[{nested(sub, value)}]", f"{path}[0].{where}", shown, allowed
        elif typing.get_origin(kind) is dict:              # a mapping of names to numbers
            yield path, "{c0: abc}", f"{path}.c0", "'abc'", NUMBER
            yield path, "abc", path, "'abc'", ("a mapping of names to numbers",)
        elif kind in (SimulatorConfig, MultibodyPlantConfig) or dataclasses.is_dataclass(kind):
            yield from leaves(kind, path + ".")
        elif kind is bool:
            yield path, "3", path, "3", ("true or false",)
        elif kind is str:
            yield path, "[abc]", path, "['abc']", ("a string", "one of ")
        else:
            yield path, "abc", path, "'abc'", NUMBER if kind is float else WHOLE


LEAVES = list(leaves(Scenario))


def test_every_scalar_of_the_schema_is_walked():
    assert len(LEAVES) > 90
    assert {"team.edges", "transport.formation", "faults.radio_failures",
            "transport.plant.time_step", "simulator.accuracy",
            "network"} <= {key for key, *_ in LEAVES}
    assert {"network.burst.loss_bad", "coordination.trigger.c0", "coordination.check.tick",
            "coordination.period", "transport.cable.model.segments"} <= \
        {where for _, _, where, *_ in LEAVES}


@pytest.mark.parametrize("key, value, path, shown, allowed", LEAVES,
                         ids=[row[2] for row in LEAVES])
def test_every_key_of_the_schema_names_itself_on_a_wrong_type(key, value, path, shown, allowed):
    with pytest.raises(ScenarioError) as error:
        load_scenario(None, data=nested(key, value))
    message = str(error.value)
    assert f"{path} = {shown}: expected " in message, message
    assert any("expected " + word in message for word in allowed), message


def levels(schema, prefix="", wrap=lambda inner: inner):
    """Every mapping of the schema that has keys: its path, its keys, and how to write a
    mapping there (`wrap` of the mapping's YAML: the tags of the variants on the way)."""
    keys = fields_of(schema)
    if keys:
        yield prefix.rstrip("."), list(keys), wrap
    for name, kind in keys.items():
        path = f"{prefix}{name}"
        for variant in variants_of(kind) or [kind]:
            if typing.get_origin(variant) is typing.Union:
                variant = typing.get_args(variant)[0]
            if variant in (SimulatorConfig, MultibodyPlantConfig) or \
                    dataclasses.is_dataclass(variant):
                tag = f"!{variant.__name__} " if variants_of(kind) else ""
                yield from levels(variant, f"{path}.", lambda inner, wrap=wrap, name=name,
                                  tag=tag: wrap(f"{{{name}: {tag}{inner}}}"))


@pytest.mark.parametrize("path, keys, wrap", list(levels(Scenario)),
                         ids=lambda v: str(v)[:30] if not callable(v) else "")
def test_an_unknown_key_lists_the_allowed_keys_and_the_closest(path, keys, wrap):
    misspelt = keys[0][:-1] + keys[0][-1] * 2            # one letter doubled
    with pytest.raises(ScenarioError) as error:
        load_scenario(None, data=wrap(f"{{{misspelt}: 1}}"))
    message = str(error.value)
    assert f"{path + '.' if path else ''}{misspelt}: unknown key" in message, message
    assert f"did you mean {keys[0]!r}" in message
    assert ", ".join(keys) in message


def test_an_unknown_key_in_a_list_of_mappings_is_named_with_its_index():
    with pytest.raises(ScenarioError, match=r"faults.radio_failures\[1\].uva: unknown key; "
                                            r"did you mean 'uav'\? The keys of "
                                            r"faults.radio_failures\[1\] are: uav, at"):
        load_scenario(None, data="faults: {radio_failures: [{uav: 1}, {uva: 2}]}")


def test_a_transport_key_on_a_coordination_only_scenario_is_refused(tmp_path, capsys):
    with pytest.raises(ScenarioError, match="paper_experiment"):
        load_scenario("paper_simulation", overrides={"transport.meshcat": "true"})
    with pytest.raises(ScenarioError, match="no `transport` section"):
        load_scenario("seyboth", overrides={"transport.cable.length": "10.0"})
    out = tmp_path / "never"
    assert main(["run", "paper_simulation", "--out", str(out), "--set",
                 "transport.meshcat=true"]) == EXIT_BAD_INPUT
    assert "paper_experiment" in capsys.readouterr().err and not out.exists()
    # on a transport scenario the same key is a plain override
    assert load_scenario("paper_experiment",
                         overrides={"transport.meshcat": "true"}).transport.meshcat


def test_a_tag_in_quotes_is_named_a_string_and_written_unquoted():
    """A variant's tag written in quotes (a sweep's `'!Dynamic {}'`) is a string to YAML:
    the message says so and shows the key with the tag unquoted."""
    with pytest.raises(ScenarioError, match=r"coordination\.trigger = '!Dynamic \{\}': "
                       r"expected one of the variants .*; a quoted '!Dynamic \{\}' is a "
                       r"string: write the tag unquoted, `coordination\.trigger: !Dynamic "
                       r"\{\}`$"):
        load_scenario(data="coordination: {trigger: '!Dynamic {}'}")
