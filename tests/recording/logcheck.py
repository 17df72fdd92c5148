"""Checks a written episode log against the JSON schemas it embeds (for any test's log)."""

from __future__ import annotations

import json
from pathlib import Path

from jsonschema import Draft202012Validator
from mcap.reader import make_reader


def assert_messages_match_their_schemas(path: str | Path) -> set[str]:
    """Every message of the log at ``path`` validates against the schema its channel
    names in the file (and each schema is a valid JSON schema); returns the topics seen."""
    seen, validators = set(), {}
    with open(path, "rb") as stream:
        for schema, channel, message in make_reader(stream).iter_messages():
            if schema.id not in validators:
                schema_dict = json.loads(schema.data)
                Draft202012Validator.check_schema(schema_dict)  # the schema itself is valid
                validators[schema.id] = Draft202012Validator(schema_dict)
            body = json.loads(message.data)
            problems = [error.message for error in validators[schema.id].iter_errors(body)]
            assert not problems, f"{path}: {channel.topic}: {problems[:3]}"
            seen.add(channel.topic)
    return seen
