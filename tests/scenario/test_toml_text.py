"""The TOML writer: what it writes, tomllib reads back equal."""

from __future__ import annotations

import math

import pytest
import tomllib
from hypothesis import given, settings
from hypothesis import strategies as st

from rcr_sumo.scenario.toml_text import dumps, toml_value

_NAN = object()  # nan != nan: compared through this stand-in


def _comparable(value):
    if isinstance(value, float) and math.isnan(value):
        return _NAN
    if isinstance(value, (list, tuple)):
        return [_comparable(item) for item in value]
    if isinstance(value, dict):
        return {key: _comparable(item) for key, item in value.items()}
    return value


text = st.text(st.characters(blacklist_categories=("Cs",)), max_size=12)  # no lone surrogates
scalars = st.one_of(st.booleans(), st.integers(-(2**63), 2**63 - 1), st.floats(), text)
values = st.recursive(
    scalars,
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(text, inner, max_size=3),
    max_leaves=12,
)
tables = st.recursive(
    st.dictionaries(text, values, max_size=5),
    lambda inner: st.dictionaries(text, values | inner, max_size=4),
    max_leaves=20,
)


@settings(deadline=None)  # correctness, not speed: under load an example may pass 200 ms
@given(tables)
def test_any_document_reads_back_equal(document):
    assert _comparable(tomllib.loads(dumps(document))) == _comparable(document)


def test_a_configuration_reads_as_written():
    document = {
        "scenario": {"name": "grid", "seed": 7, "step_length_s": 0.1, "ratio": 1e-05},
        "agent": {"sample": {"min_distance_m": 150.0}},  # a table of tables: no [agent] header
        "sumo": {"extra_args": ["--fcd-output", "fcd.xml"], "on": True, "far": math.inf},
        "empty": {},
    }
    text = dumps(document, comment="first line\nsecond")
    assert text.startswith("# first line\n# second\n\n[scenario]\nname = \"grid\"\n")
    assert "[agent]" not in text and "[agent.sample]\nmin_distance_m = 150.0\n" in text
    assert 'extra_args = ["--fcd-output", "fcd.xml"]' in text and "far = inf" in text
    assert "[empty]\n" in text
    assert tomllib.loads(text) == document


@pytest.mark.parametrize(
    ("value", "written"),
    [
        (True, "true"),
        (3, "3"),
        (0.1, "0.1"),
        (1e16, "1e+16"),
        (-math.inf, "-inf"),
        (math.nan, "nan"),
        ('say "hi"\n', '"say \\"hi\\"\\n"'),
        ("\x00\x7f", '"\\u0000\\u007f"'),  # control characters TOML forbids raw
        ([1, [2.5, "x"]], '[1, [2.5, "x"]]'),
        ({"a b": 1}, '{"a b" = 1}'),
    ],
)
def test_values_are_written_as_toml_writes_them(value, written):
    assert toml_value(value) == written
    assert _comparable(tomllib.loads(f"v = {written}")["v"]) == _comparable(value)


@pytest.mark.parametrize("value", [None, b"bytes", object()])
def test_a_value_toml_has_no_form_for_is_refused(value):
    with pytest.raises(TypeError, match="TOML has no form"):
        dumps({"t": {"v": value}})
