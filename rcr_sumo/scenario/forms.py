"""One mapping between configuration dataclasses and the tables of a scenario file.

A :class:`TableSpec` names a TOML table and the dataclass it builds. Every field of the
dataclass is a key of the table, spelt as the field (units are in the names), except the
fields another table sets (``derived``: the DWA's time step is the scenario's step
length). A field's TOML form follows from its type: a number (``float``; an integer is
read as one), an integer, true or false, a string, a list of strings, an ``[x, y]`` point;
``X | None`` may be left out.

Reading a table checks its keys (an unknown one is an error, naming the nearest known one)
and their forms (a string where a number belongs, ``2.5`` for an integer, ``true`` for a
number), then builds the dataclass, whose own checks (``__post_init__``) judge the values.
Every mistake is one :class:`~rcr_sumo.errors.ScenarioError` line naming the file,
``table.key``, the value and what is allowed. Writing is the reverse: a dataclass's
settable fields as the table's keys.
"""

from __future__ import annotations

import dataclasses
import difflib
import types
import typing
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

from rcr_sumo.errors import ConfigError, RcrError, ScenarioError
from rcr_sumo.scenario.toml_text import toml_value


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _same(value: Any) -> Any:
    return value


@dataclass(frozen=True)
class Form:
    """How a setting is written in TOML: which values it accepts, and the conversions from
    the TOML value to the field's and back."""

    what: str  # for messages: "a number"
    accepts: Callable[[Any], bool]
    read: Callable[[Any], Any] = _same
    write: Callable[[Any], Any] = _same


NUMBER = Form("a number", _is_number, float)
INTEGER = Form("an integer", lambda v: isinstance(v, int) and not isinstance(v, bool))
BOOLEAN = Form("true or false", lambda v: isinstance(v, bool))
STRING = Form("a string", lambda v: isinstance(v, str))
STRINGS = Form(
    "a list of strings",
    lambda v: isinstance(v, list) and all(isinstance(item, str) for item in v),
    tuple,
    list,
)
POINT = Form(
    "[x, y], two numbers in metres",
    lambda v: isinstance(v, list) and len(v) == 2 and all(map(_is_number, v)),
    lambda v: (float(v[0]), float(v[1])),
    list,
)
FORM_OF_TYPE: dict[Any, Form] = {
    float: NUMBER,
    int: INTEGER,
    bool: BOOLEAN,
    str: STRING,
    tuple[str, ...]: STRINGS,
    tuple[float, float]: POINT,
}


@dataclass(frozen=True)
class TableSpec:
    """A scenario table and the configuration dataclass it builds."""

    name: str  # "crossing"; a sub-table: "agent.sample"
    config: type
    summary: str  # what the table sets, for scenarios/README.md
    derived: Mapping[str, str] = field(default_factory=dict)  # field -> what sets it
    # the scenario's defaults where they are not the dataclass's
    defaults: Mapping[str, Any] = field(default_factory=dict)
    # defaults that follow from other keys, as scenarios/README.md states them
    default_notes: Mapping[str, str] = field(default_factory=dict)
    forms: Mapping[str, Form] = field(default_factory=dict)  # a form the type does not give
    extra_keys: Mapping[str, str] = field(default_factory=dict)  # keys that are no field
    required: tuple[str, ...] = ()

    @cached_property
    def keys(self) -> tuple[str, ...]:
        """The table's keys that set a field, in the dataclass's order."""
        return tuple(f.name for f in dataclasses.fields(self.config) if f.name not in self.derived)

    @cached_property
    def _hints(self) -> dict[str, Any]:
        return typing.get_type_hints(self.config)

    def form(self, key: str) -> Form:
        if key in self.forms:
            return self.forms[key]
        kind = self._hints[key]
        if self.optional(key):
            (kind,) = (arg for arg in typing.get_args(kind) if arg is not type(None))
        try:
            return FORM_OF_TYPE[kind]
        except KeyError:
            raise TypeError(f"{self.config.__name__}.{key}: no TOML form for {kind}") from None

    def optional(self, key: str) -> bool:
        """Whether the field may be None (left out of the table)."""
        kind = self._hints[key]
        return isinstance(kind, types.UnionType) and type(None) in typing.get_args(kind)

    def default(self, key: str) -> Any:
        """The value a key left out gets (before any default that depends on other keys)."""
        if key in self.defaults:
            return self.defaults[key]
        spec = {f.name: f for f in dataclasses.fields(self.config)}[key]
        if spec.default_factory is not dataclasses.MISSING:
            return spec.default_factory()
        return spec.default


@dataclass(frozen=True)
class Site:
    """Where in which file a table is: the start of every message about it."""

    path: Path
    table: str  # "" for the file's top level

    def key(self, key: str) -> str:
        return f"{self.table}.{key}" if self.table else key

    def error(self, key: str, message: str) -> ScenarioError:
        return ScenarioError(f"{self.path}: {self.key(key)}{message}")

    def bad_value(self, key: str, value: Any, allowed: str) -> ScenarioError:
        return self.error(key, f" = {_shown(value)}: must be {allowed}")

    def child(self, name: str) -> Site:
        return Site(self.path, self.key(name))


def _shown(value: Any) -> str:
    try:
        return toml_value(value)
    except TypeError:
        return repr(value)


def subtable(site: Site, data: Mapping[str, Any], name: str) -> Mapping[str, Any]:
    """``data[name]`` as a table ({} if absent); anything else there is an error."""
    value = data.get(name, {})
    if not isinstance(value, Mapping):
        raise site.bad_value(name, value, "a table")
    return value


def check_keys(site: Site, data: Mapping[str, Any], known: tuple[str, ...]) -> None:
    """Every key of ``data`` must be known; the error names the nearest known one."""
    for key in data:
        if key in known:
            continue
        what = "table" if not site.table else "key"
        close = difflib.get_close_matches(key, known, n=1)
        hint = f"did you mean {close[0]}?" if close else f"known: {', '.join(known) or 'none'}"
        raise site.error(key, f": unknown {what}; {hint}")


def read_value(site: Site, key: str, value: Any, form: Form) -> Any:
    if not form.accepts(value):
        raise site.bad_value(key, value, form.what)
    return form.read(value)


def read_table(
    site: Site,
    data: Mapping[str, Any],
    spec: TableSpec,
    *,
    derived: Mapping[str, Any] | None = None,
    defaults: Mapping[str, Any] | None = None,
    given: Mapping[str, Any] | None = None,
    also: tuple[str, ...] = (),
) -> Any:
    """The dataclass ``spec`` names, from its table ``data``.

    ``derived``: the values of the fields other tables set; ``defaults``: defaults that
    depend on other keys; ``given``: values of keys the caller has read itself (a file's
    contents); ``also``: further keys (of ``spec.extra_keys``) or sub-tables ``data`` may
    hold, which the caller reads.
    """
    check_keys(site, data, (*spec.keys, *also))
    values = {**spec.defaults, **(defaults or {}), **(given or {})}
    for key in spec.keys:
        if given and key in given:
            continue
        if key in data:
            values[key] = read_value(site, key, data[key], spec.form(key))
        elif key in spec.required:
            raise site.error(key, " is missing")
    return build(site, spec, data, {**values, **(derived or {})})


def build(site: Site, spec: TableSpec, data: Mapping[str, Any], values: Mapping[str, Any]):
    """``spec.config(**values)``; its objection is a message about the key it names."""
    try:
        return spec.config(**values)
    except ConfigError as error:
        if error.field in spec.keys:
            value = data.get(error.field, error.value)
            raise site.bad_value(error.field, value, error.allowed) from None
        raise ScenarioError(f"{site.path}: {site.table}: {error}") from None  # a derived field
    except RcrError as error:
        raise ScenarioError(f"{site.path}: {site.table}: {error}") from None


def table_values(spec: TableSpec, config: Any) -> dict[str, Any]:
    """The table of ``config``: every key's TOML value (a None field is left out)."""
    values = {}
    for key in spec.keys:
        value = getattr(config, key)
        if value is not None:
            values[key] = spec.form(key).write(value)
    return values
