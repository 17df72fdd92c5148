"""Every key of every scenario table, checked the same way: one line and exit 2 at the CLI.

The cases are drawn from rcr_sumo.scenario.tables.TABLES and the dataclasses' fields, so a
field added to a configuration dataclass is a key, and is tested here, without any change.
"""

from __future__ import annotations

import copy
import dataclasses
import math

import pytest
import tomllib

from rcr_sumo.cli import EXIT_USER_ERROR, main
from rcr_sumo.errors import ScenarioError
from rcr_sumo.scenario import TABLES, effective_config, load_scenario
from rcr_sumo.scenario.effective import table_configs
from rcr_sumo.scenario.forms import BOOLEAN, INTEGER, NUMBER, POINT, STRING, STRINGS
from rcr_sumo.scenario.tables import SAMPLE
from rcr_sumo.scenario.toml_text import dumps, toml_value
from tests.conftest import NETS_DIR, REPO_ROOT

GRID_CROSS = REPO_ROOT / "scenarios" / "grid-cross.toml"
FIELDS = [(spec, key) for spec in TABLES for key in spec.keys]
# Values of the wrong form: a string for a number, true for a number, 2.5 for an integer,
# a number for true/false, a list of a number for a list of strings...
WRONG = ("text", True, 2.5, [1])
# A value each form's fields refuse (true/false have none): the dataclasses' checks.
OUT_OF_RANGE = {
    NUMBER: math.nan,
    INTEGER: -1,
    STRING: "",
    STRINGS: [""],
    POINT: [math.nan, 0.0],
}


def _document(spec) -> dict:
    """grid-cross as a TOML document, its paths absolute, its agent sampled if ``spec``
    is the sampling table."""
    document = tomllib.loads(GRID_CROSS.read_text())
    document["scenario"].update(net=str(NETS_DIR / "grid"), output="out")
    if spec is SAMPLE:
        document["agent"] = {"sample": {}}
    return document


def _with(document: dict, table: str, key: str, value) -> dict:
    document = copy.deepcopy(document)
    node = document
    for part in table.split("."):
        node = node.setdefault(part, {})
    node[key] = value
    return document


def _cli_error(tmp_path, capsys, document: dict) -> str:
    path = tmp_path / "s.toml"
    path.write_text(dumps(document))
    capsys.readouterr()
    assert main(["run", str(path), "--print-config"]) == EXIT_USER_ERROR
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and not captured.out, captured.err
    assert lines[0].startswith(f"rcr-sumo run: error: {path.resolve()}: ")
    return lines[0]


def _wrong_cases():
    for spec, key in FIELDS:
        form = spec.form(key)
        for value in WRONG:
            if not form.accepts(value):
                yield pytest.param(spec, key, value, id=f"{spec.name}.{key}={value!r}")


def _range_cases():
    for spec, key in FIELDS:
        form = spec.form(key)
        if form is BOOLEAN:
            continue
        value = OUT_OF_RANGE.get(form, "")  # a form of its own (commonsense): a string
        yield pytest.param(spec, key, value, id=f"{spec.name}.{key}")


@pytest.mark.parametrize(("spec", "key", "value"), list(_wrong_cases()))
def test_a_value_of_the_wrong_form_is_one_line(tmp_path, capsys, spec, key, value):
    line = _cli_error(tmp_path, capsys, _with(_document(spec), spec.name, key, value))
    assert f": {spec.name}.{key} = {toml_value(value)}: must be {spec.form(key).what}" in line


@pytest.mark.parametrize(("spec", "key", "value"), list(_range_cases()))
def test_a_value_out_of_range_is_one_line(tmp_path, capsys, spec, key, value):
    line = _cli_error(tmp_path, capsys, _with(_document(spec), spec.name, key, value))
    assert f": {spec.name}.{key} = {toml_value(value)}: must be " in line


@pytest.mark.parametrize("spec", TABLES, ids=lambda spec: spec.name)
def test_an_unknown_key_is_one_line_naming_the_nearest(tmp_path, capsys, spec):
    line = _cli_error(tmp_path, capsys, _with(_document(spec), spec.name, "no_such_key", 1))
    assert f": {spec.name}.no_such_key: unknown key; " in line
    key = spec.keys[-1]
    line = _cli_error(tmp_path, capsys, _with(_document(spec), spec.name, key[:-1], 1))
    assert line.endswith(f": {spec.name}.{key[:-1]}: unknown key; did you mean {key}?")


def test_an_unknown_table_is_one_line_naming_the_nearest(tmp_path, capsys):
    document = _document(None)
    line = _cli_error(tmp_path, capsys, {**document, "crosing": {"enabled": False}})
    assert line.endswith(": crosing: unknown table; did you mean crossing?")
    line = _cli_error(tmp_path, capsys, {**document, "crossing": 3})
    assert line.endswith(": crossing = 3: must be a table")


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("kind", 1, 'traffic.kind = 1: must be a string'),
        ("kind", "rush-hour", 'traffic.kind = "rush-hour": must be one of random, routes'),
        ("route_files", ["x.rou.xml"], "traffic.route_files: unknown key; known: seed, "),
    ],
)
def test_the_traffic_kind_is_checked(tmp_path, capsys, key, value, message):
    assert message in _cli_error(tmp_path, capsys, _with(_document(None), "traffic", key, value))


def test_the_files_of_a_traffic_kind_are_checked(tmp_path, capsys):
    routes = {"kind": "routes"}
    document = {**_document(None), "traffic": routes}
    assert "traffic.route_files is missing" in _cli_error(tmp_path, capsys, document)
    document["traffic"] = {**routes, "route_files": ["none.rou.xml"]}
    assert 'route_files = "none.rou.xml": must be an existing file' in _cli_error(
        tmp_path, capsys, document
    )
    document["traffic"] = {**routes, "route_files": []}
    assert "route_files = []: must be a list of one or more" in _cli_error(
        tmp_path, capsys, document
    )
    document["traffic"] = {"kind": "none", "period_s": 2.0}
    assert "traffic.period_s: unknown key; known: kind" in _cli_error(tmp_path, capsys, document)


# --- every setting reaches the scenario ---------------------------------------------------


def _config_of(scenario, spec):
    """The dataclass ``spec``'s table built in ``scenario``."""
    return table_configs(scenario)[spec.name]


def _other_values(value) -> list:
    """Values other than a field's current one, one of which its checks allow."""
    if value is None:  # an optional number (grass_over_crosswalk_m)
        return [30.0]
    if isinstance(value, bool):
        return [not value]
    if isinstance(value, int):
        return [value + 1]
    return [value * 1.25 + 0.125, value * 0.8]  # the larger may pass a bound, the smaller not


@pytest.mark.parametrize(
    ("spec", "key"),
    [
        (spec, key)
        for spec, key in FIELDS
        if spec.form(key) in (NUMBER, INTEGER, BOOLEAN) and spec.name not in ("scenario", "task")
    ],
    ids=lambda x: getattr(x, "name", x),
)
def test_every_number_and_switch_reaches_its_dataclass(tmp_path, spec, key):
    document = _document(spec)
    before = load_scenario(_write(tmp_path, document))
    for value in _other_values(getattr(_config_of(before, spec), key)):
        changed = _with(document, spec.name, key, value)
        if key == "grass_over_crosswalk_m":
            changed["relaxation"].pop("weight")  # one or the other
        try:
            scenario = load_scenario(_write(tmp_path, changed))
        except ScenarioError:
            continue  # beyond a bound another key sets: the next value is within it
        assert getattr(_config_of(scenario, spec), key) == value
        table = spec.name.split(".")[0]
        assert effective_config(scenario)[table] != effective_config(before)[table]
        return
    pytest.fail(f"no value of {spec.name}.{key} other than its default was accepted")


def _write(tmp_path, document: dict):
    path = tmp_path / "s.toml"
    path.write_text(dumps(document))
    return path


def test_every_dataclass_field_is_a_key_or_set_by_another_table():
    for spec in TABLES:
        names = {f.name for f in dataclasses.fields(spec.config)}
        assert names == set(spec.keys) | set(spec.derived), spec.name
        for key in spec.keys:
            spec.form(key)  # every key has a TOML form
