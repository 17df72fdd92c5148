"""The key reference of scenarios/README.md, generated from :data:`TABLES`.

Each table's keys are its dataclass's fields, their defaults the scenario's, their
meaning the comment the field carries in its source (on its line, or on the lines just
above it): the reference cannot miss a field, nor drift from its default. ``python
tools/scenario_keys.py`` writes it into the README; a test checks that it is up to date.
"""

from __future__ import annotations

import inspect
import re

from rcr_sumo.scenario.forms import TableSpec
from rcr_sumo.scenario.tables import TABLES
from rcr_sumo.scenario.toml_text import toml_value

BEGIN = "<!-- keys: written by tools/scenario_keys.py from the dataclasses; do not edit -->"
END = "<!-- end of keys -->"
_FIELD = re.compile(r"\s+(\w+)\s*:[^=#]*(?:=[^#]*)?(?:#(.*))?$")


def reference_markdown() -> str:
    """Every table and key, with its default and meaning, as Markdown."""
    return "\n\n".join(_table(spec) for spec in TABLES) + "\n"


def with_reference(readme: str) -> str:
    """``readme`` with its generated block replaced by the current reference."""
    if BEGIN not in readme or END not in readme:
        raise ValueError(f"the README lacks the markers {BEGIN} ... {END}")
    head, rest = readme.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    return f"{head}{BEGIN}\n\n{reference_markdown()}\n{END}{tail}"


def field_comments(config: type) -> dict[str, str]:
    """Each field's comment in the dataclass's source: the comment lines right above it
    and the one on its line (a parenthesis left open continues onto the next lines)."""
    comments: dict[str, str] = {}
    above: list[str] = []
    open_field = None  # the field whose comment has a parenthesis still open
    for line in inspect.getsource(config).splitlines()[1:]:
        stripped = line.strip()
        if stripped.startswith("#"):
            text = stripped.lstrip("#").strip()
            if open_field is not None:
                comments[open_field] += " " + text
                open_field = None if _balanced(comments[open_field]) else open_field
            else:
                above.append(text)
            continue
        match = _FIELD.match(line)
        if match is None or stripped.startswith(("def ", "@", "return")):
            above, open_field = [], None
            continue
        name, trailing = match.group(1), (match.group(2) or "").strip()
        comments[name] = " ".join([*above, trailing]).strip()
        above = []
        open_field = None if _balanced(comments[name]) else name
    return comments


def _balanced(text: str) -> bool:
    return text.count("(") <= text.count(")")


def _table(spec: TableSpec) -> str:
    config = spec.config
    lines = [
        f"### `[{spec.name}]`: {spec.summary}",
        "",
        f"`{config.__module__}.{config.__name__}`" + _derived(spec),
        "",
        "| key | default | meaning |",
        "|---|---|---|",
    ]
    comments = field_comments(config)
    for key in spec.keys:
        lines.append(f"| `{key}` | {_default(spec, key)} | {_cell(comments.get(key, ''))} |")
    for key, meaning in spec.extra_keys.items():
        lines.append(f"| `{key}` | | {_cell(meaning)} |")
    return "\n".join(lines)


def _derived(spec: TableSpec) -> str:
    if not spec.derived:
        return ""
    sets = ", ".join(f"`{name}` from {source}" for name, source in spec.derived.items())
    return f"; set by other tables: {sets}"


def _default(spec: TableSpec, key: str) -> str:
    if key in spec.default_notes:
        return _cell(spec.default_notes[key])
    if key in spec.required:
        return "(required)"
    value = spec.default(key)
    if value is None:
        return "none"
    return f"`{_cell(toml_value(spec.form(key).write(value)))}`"


def _cell(text: str) -> str:
    return text.replace("|", "\\|")
