"""scenarios/README.md documents every table and key, as the dataclasses define them."""

from __future__ import annotations

import re
from dataclasses import dataclass

from rcr_sumo.scenario import TABLES, load_scenario
from rcr_sumo.scenario.reference import BEGIN, END, field_comments, with_reference
from tests.conftest import NETS_DIR, REPO_ROOT

README = REPO_ROOT / "scenarios" / "README.md"


def test_the_readme_reference_is_up_to_date():
    text = README.read_text(encoding="utf-8")
    assert with_reference(text) == text, "run: python tools/scenario_keys.py"


def test_the_readme_lists_every_table_and_key():
    block = README.read_text(encoding="utf-8").split(BEGIN)[1].split(END)[0]
    sections = re.split(r"^### ", block, flags=re.M)[1:]
    key = re.compile(r"^\| `(\w+)` \|", re.M)
    listed = {
        re.match(r"`\[(.+?)\]`", section).group(1): set(key.findall(section))
        for section in sections
    }
    assert listed == {spec.name: set(spec.keys) | set(spec.extra_keys) for spec in TABLES}


def test_the_readme_example_is_a_scenario(tmp_path):
    text = README.read_text(encoding="utf-8")
    example = re.search(r"A typical file sets a few:\n\n```toml\n(.+?)```", text, re.S).group(1)
    example = example.replace('"../nets/downtown"', f'"{NETS_DIR / "downtown"}"')
    path = tmp_path / "example.toml"
    path.write_text(example)
    scenario = load_scenario(path)
    assert scenario.sumo.extra_args == ("--fcd-output", "fcd.xml")
    assert scenario.sumo.outputs == ("tripinfo", "summary")
    assert scenario.navigator.crossing.min_gap_s == 2.0


@dataclass(frozen=True)
class _Commented:
    plain: int = 0
    trailing: int = 1  # on its line
    # above it,
    # on two lines
    above: int = 2  # and on its line
    opened: int = 3  # a parenthesis (left open
    # closes here)
    after: int = 4

    def method(self) -> int:  # not a field
        return self.plain


def test_a_fields_meaning_is_the_comment_on_its_line_and_above_it():
    assert field_comments(_Commented) == {
        "plain": "",
        "trailing": "on its line",
        "above": "above it, on two lines and on its line",
        "opened": "a parenthesis (left open closes here)",
        "after": "",
    }
