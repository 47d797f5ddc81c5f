"""Where plain YAML data does not fit a schema of dataclasses (or Drake's bound structs).

`yaml_load_typed` loads a scenario; `schema_error` walks the same schema against the
plain data (`pydrake.common.yaml.yaml_load`) with the same conversion rules, and names
the first key that does not fit: its path, its value and what is allowed there, with a
"did you mean" for a misspelt key, whose key it is where another variant or section
holds it, or what replaced a key a dataclass lists in its `RETIRED_KEYS` (a ClassVar:
key -> what to give instead). A variant of a Union of dataclasses is named by its YAML
tag (`!Seyboth {...}`); `current_tags` writes the tag of the variant a scenario already
holds wherever a layer on top of it (a file, an override) leaves it out.
"""
from __future__ import annotations

import dataclasses
import difflib
import types
import typing

import yaml

# The plain-data rules of yaml_load_typed: an int is a float, a float without a fraction
# is an int, a string is parsed as a number where a number is asked for, and a bool is
# only true or false.
_NAMES = {float: ("a number", "numbers"), int: ("a whole number", "whole numbers"),
          bool: ("true or false", "booleans"), str: ("a string", "strings")}


def fields_of(schema) -> dict[str, object] | None:
    """name -> type of a dataclass or of a Drake struct bound with its `__fields__`."""
    if dataclasses.is_dataclass(schema):
        return {f.name: f.type for f in dataclasses.fields(schema)}
    fields = getattr(schema, "__fields__", None)
    return None if fields is None else {f.name: f.type for f in fields}


def _optional(schema):
    args = typing.get_args(schema)
    if _is_union(schema) and len(args) == 2 and args[1] is type(None):
        return args[0]
    return None


def _is_union(schema) -> bool:
    return typing.get_origin(schema) in (typing.Union, types.UnionType)


def _variants(schema):
    """The alternatives of a Union that is not just Optional, or None."""
    if _is_union(schema) and _optional(schema) is None:
        return typing.get_args(schema)
    return None


def _tag(schema) -> str:
    """How YAML names a dataclass alternative of a Union: `!Name {...}`."""
    return f"!{schema.__name__}"


def describe(schema, choices=None, plural: bool = False) -> str:
    """What a value of `schema` is, in words: 'a list of numbers', 'a mapping of the keys
    uav, at', 'one of ideal, lossy'."""
    if choices:
        return ("names among " if plural else "one of ") + ", ".join(choices)
    inner = _optional(schema)
    if inner is not None:
        return f"null or {describe(inner, plural=plural)}"
    variants = _variants(schema)
    if variants is not None:
        words = [f"{_tag(v)} {{{', '.join(fields_of(v))}}}" if fields_of(v) is not None
                 else describe(v, plural=plural)
                 for v in variants if v is not int or float not in variants]
        tagged = all(fields_of(v) is not None for v in variants)
        return "one of the variants " + ", ".join(words) if tagged else " or ".join(words)
    if typing.get_origin(schema) is list:
        (item,) = typing.get_args(schema)
        return ("lists of " if plural else "a list of ") + describe(item, plural=True)
    if typing.get_origin(schema) is dict:
        item = typing.get_args(schema)[1]
        return ("mappings" if plural else "a mapping") + " of names to " + describe(
            item, plural=True)
    if schema in _NAMES:
        return _NAMES[schema][plural]
    fields = fields_of(schema)
    keys = "{" + ", ".join(fields) + "}"
    return f"mappings {keys}" if plural else f"a mapping of the keys {keys}"


def _shown(value) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _fits_primitive(value, schema) -> bool:
    if type(value) is schema or (type(value) is int and schema is float):
        return True
    if type(value) is float and schema is int:
        return value.is_integer()
    if type(value) is str and schema in (float, int):
        try:
            schema(value)
            return True
        except ValueError:
            return False
    return type(value) is str and schema is bool and value in ("true", "false")


def _variant_name(variant) -> str:
    """How messages name a variant: `the seyboth law`."""
    name, kind = getattr(variant, "name", None), getattr(variant, "kind", None)
    return f"the {name} {kind}" if name and kind else f"{_tag(variant)}"


def _plain(value):
    """A dataclass value as plain YAML data (its variants tagged, as yaml_load gives)."""
    from pydrake.common.yaml import yaml_dump_typed, yaml_load
    return yaml_load(data=yaml_dump_typed(value))


def current_tags(schema, data, current):
    """`data` (plain YAML data of `schema`, laid on top of the value `current`) with the
    tag of `current`'s variant written wherever a Union of dataclasses is given untagged,
    so that a layer changes the variant only where it names another one; where it does,
    the keys the new variant shares with the old are carried over unless given (switching
    protocol keeps k). Drake's `yaml_load_typed` reads an untagged mapping as the first
    alternative, whatever the value it lays it on holds."""
    inner = _optional(schema)
    if inner is not None:
        return data if data is None else current_tags(inner, data, current)
    variants = _variants(schema)
    if variants is not None:
        if not isinstance(data, dict):
            return data
        tagged = {_tag(v): v for v in variants if fields_of(v) is not None}
        now = type(current) if type(current) in tagged.values() else None
        tag = data.get("_tag", _tag(now) if now is not None else None)
        chosen = tagged.get(tag)
        if chosen is None:
            return data
        data = {**data, "_tag": tag}
        if now is not None and chosen is not now:
            shared = (set(fields_of(chosen)) & set(fields_of(now))) - set(data)
            old = _plain(current)
            data = {**{k: old[k] for k in shared if k in old}, **data}
            current = chosen()
        return current_tags(chosen, data, current)
    fields = fields_of(schema)
    if fields is None or not isinstance(data, dict):
        return data
    if current is None and dataclasses.is_dataclass(schema):
        current = schema()
    return {key: current_tags(fields[key], value, getattr(current, key, None))
            if key in fields else value for key, value in data.items()}


class _TaggedDumper(yaml.SafeDumper):
    """Writes plain YAML data with its variants' tags (`_tag`), keys in their order."""


def _represent_mapping(dumper, data):
    tag = data.get("_tag")
    items = {k: v for k, v in data.items() if k != "_tag"}
    if tag is None:
        return dumper.represent_dict(items)
    return dumper.represent_mapping(tag, items)


_TaggedDumper.add_representer(dict, _represent_mapping)


def tagged_yaml(data) -> str:
    """Plain YAML data (tags as `_tag`, as yaml_load reads them) as YAML text."""
    return yaml.dump(data, Dumper=_TaggedDumper, sort_keys=False, default_flow_style=None,
                     width=92)


def _homes(schema, path: str = "", out=None, seen=()) -> dict[str, list[tuple[str, object]]]:
    """Every key of a schema by name: where it lives (its path) and in which dataclass,
    through Optionals, lists and the variants of Unions."""
    out = {} if out is None else out
    inner = _optional(schema)
    if inner is not None:
        return _homes(inner, path, out, seen)
    for variant in _variants(schema) or ():
        _homes(variant, path, out, seen)
    if typing.get_origin(schema) is list:
        return _homes(typing.get_args(schema)[0], f"{path}[i]", out, seen)
    fields = fields_of(schema)
    if fields is None or schema in seen:
        return out
    for name, field_type in fields.items():
        at = f"{path}.{name}" if path else name
        out.setdefault(name, []).append((at, schema))
        _homes(field_type, at, out, (*seen, schema))
    return out


def _elsewhere(key: str, at: str, index, siblings=()) -> str:
    """Whose key `key` (given at `at`) is, where another variant or section holds it."""
    parent = at.rsplit(".", 1)[0] if "." in at else ""
    for sibling in siblings:
        if key in (fields_of(sibling) or ()):
            return (f"{key} is a key of {_variant_name(sibling)} (`{parent}: "
                    f"{_tag(sibling)} {{{key}: ...}}`)")
    homes = [(where, owner) for where, owner in index.get(key, ()) if where != at]
    if not homes:
        return ""
    shown = []
    for where, owner in homes[:3]:
        holder = where.rsplit(".", 1)[0] if "." in where else ""
        if getattr(owner, "kind", None):
            shown.append(f"{_variant_name(owner)} (`{holder}: {_tag(owner)} {{{key}: ...}}`)"
                         if holder else _variant_name(owner))
        else:
            shown.append(f"`{where}`")
    return f"{key} is a key of {' and of '.join(shown)}"


def schema_error(schema, data, path: str = "", choices=None, *, _index=None,
                 _siblings=()) -> str | None:
    """The first mismatch of plain `data` against `schema`, as `key = value: what is
    allowed`, or None if it fits. `choices(schema, field)` gives the names a string field
    allows (or None), for the message."""
    choices = choices or (lambda schema, name: None)
    if _index is None:
        _index = _homes(schema)
    where = path or "the scenario"
    inner = _optional(schema)
    if inner is not None:
        error = None if data is None else schema_error(inner, data, path, choices,
                                                       _index=_index)
        head = f"{where} = {_shown(data)}: expected "
        if error is not None and error.startswith(head):       # this value, not one inside
            error = head + "null or " + error[len(head):]
        return error
    variants = _variants(schema)
    if variants is not None:
        tagged = [v for v in variants if fields_of(v) is not None]
        if tagged and isinstance(data, dict):
            tag = data.get("_tag", _tag(tagged[0]))    # untagged: the first, as Drake reads
            for variant in tagged:
                if tag == _tag(variant):
                    return schema_error(variant, data, path, choices, _index=_index,
                                        _siblings=[v for v in tagged if v is not variant])
            return (f"{where} = {tag}: no such variant; allowed: "
                    + ", ".join(_tag(v) for v in tagged))
        for variant in variants:
            if fields_of(variant) is None and \
                    schema_error(variant, data, path, choices, _index=_index) is None:
                return None
        lists = [v for v in variants if typing.get_origin(v) is list]
        if isinstance(data, list) and len(lists) == 1:       # the list it meant to be
            return schema_error(lists[0], data, path, choices, _index=_index)
        named = [v for v in tagged if isinstance(data, str) and data == getattr(v, "name", 0)]
        hint = f"; did you mean `{path}: {_tag(named[0])} {{}}`?" if named else ""
        if isinstance(data, str) and data.startswith("!") and tagged:   # a tag in quotes
            hint = f"; a quoted {data!r} is a string: write the tag unquoted, `{path}: {data}`"
        return f"{where} = {_shown(data)}: expected {describe(schema)}{hint}"
    fields = fields_of(schema)
    if fields is not None:
        if not isinstance(data, dict):
            hint = "".join(f"; did you mean {path}.{name}: {data}?" for name in fields
                           if isinstance(data, str) and data in (choices(schema, name) or ()))
            return f"{where} = {_shown(data)}: expected {describe(schema)}{hint}"
        for key, value in data.items():
            at = f"{path}.{key}" if path else str(key)
            if key == "_tag":               # a variant's YAML tag, checked by its Union
                continue
            if key not in fields:
                retired = getattr(schema, "RETIRED_KEYS", {}).get(key)
                if retired is not None:
                    return f"{at}: no longer a key; {retired}"
                keys = ", ".join(fields) or "none"
                elsewhere = _elsewhere(str(key), at, _index, _siblings)
                if elsewhere and getattr(schema, "kind", None):
                    own = f"whose keys are: {keys}" if fields else "which has no keys"
                    return (f"{at}: {elsewhere}; this scenario's {schema.kind} ({where}) is "
                            f"{schema.name}, {own}")
                close = difflib.get_close_matches(str(key), fields, n=1)
                hint = f"did you mean {close[0]!r}? " if close else ""
                if elsewhere and not close:
                    hint = f"{elsewhere}. "
                listed = f"{'T' if hint else 't'}he keys of {where} are: {keys}"
                return f"{at}: unknown key; {hint}{listed}"
            error = schema_error(fields[key], value, at, choices, _index=_index)
            if error is not None:
                allowed = choices(schema, key)
                if allowed:
                    error = f"{at} = {_shown(value)}: expected {describe(str, allowed)}"
                return error
        return None
    if typing.get_origin(schema) is dict:
        if not isinstance(data, dict):
            return f"{where} = {_shown(data)}: expected {describe(schema)}"
        item = typing.get_args(schema)[1]
        for key, value in data.items():
            error = schema_error(item, value, f"{path}.{key}" if path else str(key), choices,
                                 _index=_index)
            if error is not None:
                return error
        return None
    if typing.get_origin(schema) is list:
        if not isinstance(data, list):
            return f"{where} = {_shown(data)}: expected {describe(schema)}"
        (item,) = typing.get_args(schema)
        for i, value in enumerate(data):
            error = schema_error(item, value, f"{path}[{i}]", choices, _index=_index)
            if error is not None:
                return error
        return None
    if isinstance(data, (list, dict)) or not _fits_primitive(data, schema):
        return f"{where} = {_shown(data)}: expected {describe(schema)}"
    return None
