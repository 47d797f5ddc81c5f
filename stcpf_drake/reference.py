"""The scenario reference (docs/scenarios.md), generated from the schema: one section per
dataclass of the scenario (`scenario.py`, the coordination's and the transport's configs,
Drake's bound configs inside them), one per variant of a Union, its docstring, and for
each key its type, its allowed names, its default and the docstring's line about it.
`stcpf-drake scenarios --reference` prints it."""
from __future__ import annotations

import inspect
import math
import re
import typing

from . import scenario as schema_module
from .coordination import config as coordination_config
from .physics import config as physics_config
from .scenario import Scenario, _choices
from .schema import _optional, _variants, describe, fields_of

DRAKE_DOCS = {
    "SimulatorConfig": "https://drake.mit.edu/doxygen_cxx/structdrake_1_1systems_1_1_simulator_config.html",
    "MultibodyPlantConfig": "https://drake.mit.edu/doxygen_cxx/structdrake_1_1multibody_1_1_multibody_plant_config.html",
}
# An entry of a docstring: `name: text` or `a, b: text`, at the start of a line or after "; ".
_ENTRY = re.compile(r"(?:^|;\s+)((?:[a-z_][a-z0-9_]*)(?:, [a-z_][a-z0-9_]*)*): ")

HEADER = """\
# Scenario reference

Generated from the docstrings of the scenario's dataclasses (`stcpf_drake/scenario.py`,
`stcpf_drake/coordination/config.py`, `stcpf_drake/physics/config.py`) by
`stcpf-drake scenarios --reference > docs/scenarios.md`; a test fails when this file
differs from what they give. A scenario is a YAML file read by Drake's `yaml_load_typed` into these
dataclasses: a misspelt key is an error, and every key can be overridden with
`--set key.path=value`. The defaults are the simulation of Section IV; a bundled scenario
(`stcpf-drake scenarios`) sets the keys it changes. What is checked before a run, and the
messages of a bad scenario: [the user guide](guide.md#scenarios).

A variant (the protocol, the threshold law, how the trigger is checked, the network, the
cable model) is written as a YAML tag, `coordination: !Periodic {period: 0.1}`, and has a
section of its own below: it holds only its own keys, and a key of another variant is
refused, naming whose it is. A layer on top of a scenario (a file, `--set`) that leaves the
tag out keeps the variant the scenario has; `--set 'coordination.trigger=!Seyboth {c0:
0.01}'` changes it (a bare `!Seyboth` takes its defaults), keeping the keys the two share.
"""

# The modules whose dataclasses' docstrings document the scenario.
_MODULES = {m.__name__ for m in (schema_module, coordination_config, physics_config)}


def _dataclass_in(schema):
    """The dataclass (or bound Drake struct) a field's type holds, directly, in an
    Optional, in a list or in a Union; else None."""
    inner = _optional(schema)
    if inner is not None:
        return _dataclass_in(inner)
    for variant in _variants(schema) or ():
        if fields_of(variant) is not None:
            return variant
    if typing.get_origin(schema) is list:
        return _dataclass_in(typing.get_args(schema)[0])
    return schema if fields_of(schema) is not None else None


def _doc(schema) -> str:
    return inspect.getdoc(schema) if schema.__module__ in _MODULES else ""


def _entries(doc: str) -> tuple[str, dict[str, tuple[list[str], str]]]:
    """A docstring's prose (its first paragraph) and its `name: text` entries by name,
    each as (the names of its entry, its text)."""
    paragraphs = doc.split("\n\n")
    prose, body = paragraphs[0], "\n\n".join(paragraphs[1:])
    entries: dict[str, str] = {}
    current: list[str] = []
    lines = []
    for line in body.splitlines():
        if line.startswith(" ") and lines:
            lines[-1] += " " + line.strip()
        else:
            lines.append(line.strip())
    for line in lines:
        parts = _ENTRY.split(line)
        for i in range(1, len(parts) - 1, 2):
            current = parts[i].split(", ")
            text = parts[i + 1].strip()
            for name in current:
                entries[name] = (current, text)
    return " ".join(prose.split()), entries


def _yaml(value) -> str:
    """A default as a scenario file writes it, on one line."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float) and math.isinf(value):
        return ".inf" if value > 0 else "-.inf"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return value or '""'
    if isinstance(value, list):
        return "[" + ", ".join(_yaml(v) for v in value) + "]"
    return str(value)


def _default(value) -> str:
    if fields_of(type(value)) is not None or \
            (isinstance(value, list) and value and fields_of(type(value[0])) is not None):
        return "(below)"       # a section of its own
    return f"`{_yaml(value)}`"


def _meaning(field: str, entries: dict[str, str], own_section: bool) -> str:
    """The docstring's line about a field; for a field the docstring names only inside
    another's line, a pointer to that one."""
    if field in entries:
        names, text = entries[field]
        return text if len(names) == 1 or not own_section else ""
    for names, text in entries.values():
        if re.search(rf"`{field}`|\b{field}\b", text):
            return f"see `{names[0]}`"
    return ""


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def _heading(key: str, schema, variant: bool = False) -> str:
    if variant:
        return f"`{key}: !{schema.__name__}`"
    return f"`{key}`: {schema.__name__}" if key else f"The top level: {schema.__name__}"


def _tagged_variants(schema):
    """The dataclass alternatives of a Union of variants, or []."""
    return [v for v in _variants(schema) or () if fields_of(v) is not None]


def _anchor(heading: str) -> str:
    """The anchor GitHub gives a heading."""
    return re.sub(r"[^\w\- ]", "", heading.lower()).replace(" ", "-")


def _section(key: str, schema, default, out: list[str], variant: bool = False):
    fields = fields_of(schema)
    name = schema.__name__
    prose, entries = _entries(_doc(schema))
    out.append(f"## {_heading(key, schema, variant)}\n")
    if prose:
        out.append(prose + "\n")
    if name in DRAKE_DOCS:
        out.append(f"Drake's [`{name}`]({DRAKE_DOCS[name]}); the scenario's default:\n")
    if not fields:
        out.append("No keys.\n")
        return
    out.append("| key | type | default | meaning |\n| --- | --- | --- | --- |")
    below = []
    for field, field_type in fields.items():
        value = getattr(default, field)
        child = f"{key}.{field}" if key else field
        variants = _tagged_variants(field_type)
        if variants:
            links = ", ".join(f"[!{v.__name__}](#{_anchor(_heading(child, v, True))})"
                              for v in variants)
            meaning = _meaning(field, entries, True)
            out.append(f"| `{field}` | one of {links} | `!{type(value).__name__}` | "
                       f"{_cell(meaning)} |")
            below += [(child, v, value if isinstance(value, v) and type(value) is v else v(),
                       True) for v in variants]
            continue
        allowed = _choices(schema, field)
        kind = describe(field_type, allowed) if allowed else describe(field_type)
        inner = _dataclass_in(field_type)
        shown = _default(value)
        if inner is not None:
            listed = typing.get_origin(_optional(field_type) or field_type) is list \
                and _variants(field_type) is None
            child = (f"{key}.{field}" if key else field) + ("[i]" if listed else "")
            link = f"[{inner.__name__}](#{_anchor(_heading(child, inner))})"
            kind = re.sub(r"(a mapping of the keys|mappings) \{[^}]*\}", link, kind)
            shown = "" if shown == "(below)" else shown
            if isinstance(value, list):
                value = value[0] if value else inner()
            elif value is None or not isinstance(value, inner):
                value = inner()
            below.append((child, inner, value, False))
        meaning = _meaning(field, entries, inner is not None)
        out.append(f"| `{field}` | {_cell(kind)} | {_cell(shown)} | {_cell(meaning)} |")
    out.append("")
    for child, inner, value, variant in below:
        _section(child, inner, value, out, variant)


def reference() -> str:
    """The scenario reference as Markdown."""
    out = [HEADER]
    _section("", Scenario, Scenario(), out)
    return "\n".join(out).rstrip() + "\n"
