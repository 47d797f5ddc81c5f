"""help() on the public names: every scenario dataclass's docstring names its fields."""
import dataclasses
import inspect
import pydoc

import pytest

import stcpf_drake
import stcpf_drake.scenario as scenario_module

DATACLASSES = [c for _, c in inspect.getmembers(scenario_module, inspect.isclass)
               if dataclasses.is_dataclass(c) and c.__module__ == scenario_module.__name__]


def test_every_scenario_section_is_a_documented_dataclass():
    assert len(DATACLASSES) >= 19


@pytest.mark.parametrize("cls", DATACLASSES, ids=lambda c: c.__name__)
def test_a_scenario_dataclass_docstring_names_every_field(cls):
    doc = inspect.getdoc(cls)
    missing = [f.name for f in dataclasses.fields(cls) if f.name not in doc]
    assert not missing, f"{cls.__name__}'s docstring does not name {missing}"


@pytest.mark.parametrize("name", [n for n in stcpf_drake.__all__ if n != "__version__"])
def test_help_on_a_public_name_shows_its_doc_and_arguments(name):
    obj = getattr(stcpf_drake, name)
    assert inspect.getdoc(obj), f"{name} has no docstring"
    text = pydoc.render_doc(obj)
    if inspect.isfunction(obj) or dataclasses.is_dataclass(obj):
        for parameter in inspect.signature(obj).parameters:
            assert parameter in text
