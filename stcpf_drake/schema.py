"""Where plain YAML data does not fit a schema of dataclasses (or Drake's bound structs).

`yaml_load_typed` loads a scenario; `schema_error` walks the same schema against the
plain data (`pydrake.common.yaml.yaml_load`) with the same conversion rules, and names
the first key that does not fit: its path, its value and what is allowed there, with a
"did you mean" for a misspelt key, or what replaced a key a dataclass lists in its
`RETIRED_KEYS` (a ClassVar: key -> what to give instead).
"""
from __future__ import annotations

import dataclasses
import difflib
import types
import typing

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
        return " or ".join(f"{_tag(v)} {describe(v, plural=plural)}" if fields_of(v) else
                           describe(v, plural=plural) for v in variants if v is not int
                           or float not in variants)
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


def schema_error(schema, data, path: str = "", choices=None) -> str | None:
    """The first mismatch of plain `data` against `schema`, as `key = value: what is
    allowed`, or None if it fits. `choices(schema, field)` gives the names a string field
    allows (or None), for the message."""
    choices = choices or (lambda schema, name: None)
    where = path or "the scenario"
    inner = _optional(schema)
    if inner is not None:
        error = None if data is None else schema_error(inner, data, path, choices)
        head = f"{where} = {_shown(data)}: expected "
        if error is not None and error.startswith(head):       # this value, not one inside
            error = head + "null or " + error[len(head):]
        return error
    variants = _variants(schema)
    if variants is not None:
        for variant in variants:
            tagged = fields_of(variant) is not None
            if tagged and isinstance(data, dict) and data.get("_tag") == _tag(variant):
                return schema_error(variant, data, path, choices)   # the one it names
            if not tagged and schema_error(variant, data, path, choices) is None:
                return None
        lists = [v for v in variants if typing.get_origin(v) is list]
        if isinstance(data, list) and len(lists) == 1:       # the list it meant to be
            return schema_error(lists[0], data, path, choices)
        return f"{where} = {_shown(data)}: expected {describe(schema)}"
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
                close = difflib.get_close_matches(str(key), fields, n=1)
                hint = f"did you mean {close[0]!r}? " if close else ""
                return f"{at}: unknown key; {hint}The keys of {where} are: {', '.join(fields)}"
            error = schema_error(fields[key], value, at, choices)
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
            error = schema_error(item, value, f"{path}.{key}" if path else str(key), choices)
            if error is not None:
                return error
        return None
    if typing.get_origin(schema) is list:
        if not isinstance(data, list):
            return f"{where} = {_shown(data)}: expected {describe(schema)}"
        (item,) = typing.get_args(schema)
        for i, value in enumerate(data):
            error = schema_error(item, value, f"{path}[{i}]", choices)
            if error is not None:
                return error
        return None
    if isinstance(data, (list, dict)) or not _fits_primitive(data, schema):
        return f"{where} = {_shown(data)}: expected {describe(schema)}"
    return None
