"""The MCAP file under an episode log: opened, written in simulation time, closed safely.

Crash safety (the choice, and why): the file is written as ``NAME.mcap.partial`` and
renamed to ``NAME.mcap`` when it is closed, so a file under the final name always has its
summary and footer. A hard crash (a segfault, a kill) leaves a truncated ``.partial``,
which the reader reads as far as it goes.

What a crash can lose: messages are grouped in compressed chunks (``chunk_size_bytes``,
default 256 KiB, about ten simulated seconds of the typical mix), and a chunk reaches the
file only when it is full; the file is flushed every ``flush_interval_s`` of simulation
time. The metadata records are written and flushed before any message, so even an early
crash leaves a log that names its episode.

Every message is JSON, encoded with one pre-built encoder; MCAP ``log_time`` =
``publish_time`` = simulation time in ns.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from mcap.writer import CompressionType, Writer

from rcr_sumo import __version__
from rcr_sumo.errors import RecordingError
from rcr_sumo.recording import schemas as S
from rcr_sumo.recording.crash_note import remove_crash_note

PARTIAL_SUFFIX = ".partial"
_COMPRESSION = {
    "zstd": CompressionType.ZSTD,
    "lz4": CompressionType.LZ4,
    "none": CompressionType.NONE,
}


def json_default(value: Any) -> Any:
    # numpy scalars and arrays reach the recorder from the planners; JSON has no such type.
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (tuple, set, frozenset)):
        return list(value)
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"cannot record a {type(value).__name__} as JSON")


# --- metadata ---------------------------------------------------------------------------------
def metadata_records(scenario: Mapping, episode: Mapping) -> dict[str, dict[str, str]]:
    """The log's metadata records (name -> string map), built before the file is opened,
    so that bad input leaves no file. A further record is one more entry here."""
    episode_record = {
        **metadata_strings(episode),
        "rcr_sumo_version": __version__,
        "log_format_version": str(S.LOG_FORMAT_VERSION),
        "scenario_schema_version": str(scenario_format(scenario)),
    }
    return {S.META_EPISODE: episode_record, S.META_SCENARIO: {"json": _json_text(scenario)}}


def _json_text(scenario: Mapping) -> str:
    try:
        return json.dumps(dict(scenario), default=json_default, sort_keys=True)
    except (TypeError, ValueError) as error:
        raise RecordingError(f"the scenario cannot be stored as JSON: {error}") from None


def metadata_strings(values: Mapping) -> dict[str, str]:
    """MCAP metadata is string -> string; non-strings go in as JSON text."""
    out = {}
    for key, value in values.items():
        text = value if isinstance(value, str) else json.dumps(value, default=json_default)
        out[str(key)] = text
    return out


def scenario_format(scenario: Mapping) -> str:
    """The scenario file's format version: ``[scenario] format`` in rcr-sumo's TOML layout
    (a top-level ``format`` or ``schema_version`` is accepted); "" if it has none."""
    head = scenario.get("scenario")
    if isinstance(head, Mapping) and "format" in head:
        return str(head["format"])
    return str(scenario.get("format", scenario.get("schema_version", "")))


def _compression(name: str) -> CompressionType:
    try:
        return _COMPRESSION[name]
    except KeyError:
        raise RecordingError(f"unknown compression {name!r}; use zstd, lz4 or none") from None


# --- the file ---------------------------------------------------------------------------------
class LogFile:
    """One MCAP file with every channel of :data:`rcr_sumo.recording.schemas.CHANNELS`
    registered, written as ``path`` + ``.partial`` until :meth:`close` (see module doc)."""

    def __init__(
        self,
        path: Path,
        metadata: Mapping[str, Mapping[str, str]],
        *,
        chunk_size_bytes: int = 256 * 1024,
        compression: str = "zstd",
        flush_interval_s: float = 5.0,
    ) -> None:
        self.path = path
        self.partial_path = path.with_name(path.name + PARTIAL_SUFFIX)
        self._encode = json.JSONEncoder(
            separators=(",", ":"), default=json_default, allow_nan=False
        ).encode
        self._flush_interval_ns = round(flush_interval_s * 1e9)
        self._last_flush_ns = 0
        self.last_ns = 0  # the newest message's time
        self.closed = False
        compression_type = _compression(compression)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            remove_crash_note(path)  # an earlier attempt's: this log replaces its log
            self._stream = open(self.partial_path, "wb")  # noqa: SIM115 - closed in close()
        except OSError as error:
            raise RecordingError(f"cannot write log {self.partial_path}: {error}") from None
        self._writer = Writer(
            self._stream, chunk_size=chunk_size_bytes, compression=compression_type
        )
        self._writer.start(profile="", library=f"rcr-sumo {__version__}")
        for name, values in metadata.items():
            self._writer.add_metadata(name, dict(values))
        self._channels = {spec.topic: self._register(spec) for spec in S.CHANNELS}
        self._stream.flush()  # the episode's identity is on disk before the first message

    def _register(self, spec: S.ChannelSpec) -> int:
        schema_id = self._writer.register_schema(
            spec.schema_name, S.SCHEMA_ENCODING, spec.schema_json.encode()
        )
        return self._writer.register_channel(spec.topic, S.MESSAGE_ENCODING, schema_id)

    def write(self, spec: S.ChannelSpec, ns: int, message: dict) -> None:
        """One message on ``spec``'s channel at simulation time ``ns``."""
        if self.closed:
            raise RecordingError(f"log {self.path} is closed; cannot write {spec.topic}")
        try:
            data = self._encode(message).encode()
        except (TypeError, ValueError) as error:
            raise RecordingError(f"cannot record {spec.topic} message: {error}") from None
        self._writer.add_message(
            self._channels[spec.topic], log_time=ns, data=data, publish_time=ns
        )
        self.last_ns = ns
        if ns - self._last_flush_ns >= self._flush_interval_ns:
            self._stream.flush()  # completed chunks reach the OS: a crash loses at most one
            self._last_flush_ns = ns

    def close(self) -> Path:
        """Write the summary and footer, rename to the final name; the final path."""
        if not self.closed:
            self.closed = True
            self._writer.finish()
            self._stream.close()
            os.replace(self.partial_path, self.path)
        return self.path
