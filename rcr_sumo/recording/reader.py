"""Reading episode logs back, including logs a crash cut short.

Only mcap's public reader API is used. A closed log (footer and summary written) is read
through its summary: the metadata and the chunks at the offsets its indexes give, so the
per-chunk message indexes between them are never parsed (they were a third of the reading
time). A log without a usable summary (a crash mid-write) is streamed front to back with
``StreamReader`` up to the last whole chunk; where the bytes stop making sense the read
stops and the log is marked damaged. Inside a chunk, messages on unwanted topics (the
per-step scenes) are skipped by offset, undecoded. Not-MCAP files, MCAP files of other
programs (no ``rcr_sumo.episode`` metadata) and logs of a newer log format raise
:class:`RecordingError`; everything else is returned, complete or not, as an
:class:`EpisodeLog`.
"""

from __future__ import annotations

import json
import struct
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field, replace
from io import BytesIO
from pathlib import Path
from typing import IO, Any, NamedTuple

from mcap.data_stream import ReadDataStream
from mcap.exceptions import InvalidMagic
from mcap.opcode import Opcode
from mcap.reader import SeekingReader
from mcap.records import Channel, Chunk, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, get_chunk_data_stream
from mcap.summary import Summary

from rcr_sumo.errors import RecordingError
from rcr_sumo.recording import schemas as S
from rcr_sumo.recording.crash_note import crashed_because, read_crash_note
from rcr_sumo.recording.mcap_log import PARTIAL_SUFFIX

# The topics an analysis needs; the Foxglove display topics are skipped unless asked for,
# because decoding a scene per step is most of the reading time.
ANALYSIS_TOPICS = frozenset(
    spec.topic for spec in (S.STEP, S.RELAXATION, S.TASK, S.PLAN, S.RESULT, S.LOG)
)
_MAGIC = b"\x89MCAP0\r\n"


@dataclass(frozen=True)
class DecodedMessage:
    topic: str
    schema_name: str
    log_time_ns: int
    data: dict


@dataclass(frozen=True)
class EpisodeLog:
    """One episode log as far as it could be read."""

    file: Path
    episode: dict[str, str]  # the rcr_sumo.episode metadata (ids, versions)
    scenario: dict | None  # the scenario as recorded; None if its record was unreadable
    steps: list[dict] = field(default_factory=list)
    relaxations: list[dict] = field(default_factory=list)
    tasks: list[dict] = field(default_factory=list)
    plans: list[dict] = field(default_factory=list)
    logs: list[dict] = field(default_factory=list)
    result: dict | None = None
    closed: bool = False  # the footer was read: the writer finished the file
    damage: str | None = None  # where and why reading stopped early, if it did
    other: list[DecodedMessage] = field(default_factory=list)  # extra topics asked for
    # why its worker died, from the crash note beside an incomplete log (crash_note.py)
    crash: str | None = None

    @property
    def is_partial_file(self) -> bool:
        return self.file.name.endswith(PARTIAL_SUFFIX)

    @property
    def complete(self) -> bool:
        """Closed properly, under its final name, undamaged, with an episode result."""
        return (
            self.closed
            and self.damage is None
            and self.result is not None
            and not self.is_partial_file
        )

    @property
    def incomplete_reason(self) -> str:
        """Why the log is incomplete ("" if it is complete)."""
        reasons = [crashed_because(self.crash)] if self.crash else []
        if self.damage is not None:
            reasons.append(self.damage)
        elif not self.closed:
            guess = "" if self.crash else " (the writer did not finish: a crash?)"
            reasons.append(f"file ends without footer{guess}")
        elif self.is_partial_file:
            reasons.append("file still has its .partial name")
        if self.result is None:
            reasons.append("no episode result (the episode ended early)")
        return "; ".join(reasons)

    @property
    def episode_id(self) -> str:
        return self.episode.get("episode_id", "")


class RawMessage(NamedTuple):
    channel_id: int
    log_time: int
    data: bytes


_RECORD_HEAD = struct.Struct("<BQ")  # opcode, length
_CHANNEL_ID = struct.Struct("<H")
_LOG_TIME_AT = 6  # a message body: channel id u16, sequence u32, log time u64, ...
_MESSAGE_DATA_AT = 22


def _chunk_contents(chunk: Chunk, wanted: set[int], keep_topic: Callable[[str], bool]) -> list:
    """Schemas, channels and the wanted messages of a chunk.

    The chunk is walked by offsets instead of mcap's ``breakup_chunk``, so messages on
    unwanted topics (the per-step scenes) are skipped without building an object each:
    that was most of the reading time.
    """
    stream, size = get_chunk_data_stream(chunk, validate_crc=True)
    data = stream.read(size) if size else b""
    out: list = []
    offset = 0
    while offset < size:
        opcode, length = _RECORD_HEAD.unpack_from(data, offset)
        body, end = offset + _RECORD_HEAD.size, offset + _RECORD_HEAD.size + length
        if end > size:
            raise ValueError(f"a record overruns its chunk ({end} > {size} bytes)")
        if opcode == Opcode.MESSAGE:
            (channel_id,) = _CHANNEL_ID.unpack_from(data, body)
            if channel_id in wanted:
                (log_time,) = struct.unpack_from("<Q", data, body + _LOG_TIME_AT)
                out.append(RawMessage(channel_id, log_time, data[body + _MESSAGE_DATA_AT : end]))
        elif opcode in (Opcode.SCHEMA, Opcode.CHANNEL):
            sub = ReadDataStream(BytesIO(data[body:end]))
            record = Schema.read(sub) if opcode == Opcode.SCHEMA else Channel.read(sub)
            _note_channel(record, wanted, keep_topic)
            out.append(record)
        offset = end
    return out


_RECORD_SIZE_LIMIT = 1 << 30  # a longer record in a log is damage, not a record to load


def _note_channel(record: Any, wanted: set[int], keep_topic: Callable[[str], bool]) -> None:
    if isinstance(record, Channel) and keep_topic(record.topic):
        wanted.add(record.id)


@dataclass
class _ReadState:
    """What a read found out besides its records (one per read, never shared)."""

    damage: str | None = None
    closed: bool = False  # the footer was reached


def _summary(stream: IO[bytes]) -> Summary | None:
    """The log's summary if it has one that indexes its chunks and metadata; None for a
    log cut before its footer (or with a summary that cannot be read: stream it then)."""
    try:
        stream.seek(0)
        summary = SeekingReader(stream, record_size_limit=_RECORD_SIZE_LIMIT).get_summary()
    except Exception:  # noqa: BLE001 - any unreadable summary means: read the file in order
        return None
    if summary is None or not summary.chunk_indexes or not summary.metadata_indexes:
        return None
    return summary


def _record_at(stream: IO[bytes], offset: int) -> Any:
    """The one record at ``offset`` (a chunk stays whole), as mcap's SeekingReader reads one."""
    stream.seek(offset)
    reader = StreamReader(
        stream, skip_magic=True, emit_chunks=True, record_size_limit=_RECORD_SIZE_LIMIT
    )
    return next(reader.records)


def _indexed(stream: IO[bytes], summary: Summary, state: _ReadState) -> Iterator[Any]:
    """A closed log's records through its summary: metadata, schemas and channels, then
    the chunks in file order; the message indexes between the chunks are never read."""
    for index in sorted(summary.metadata_indexes, key=lambda i: i.offset):
        yield _record_at(stream, index.offset)
    yield from summary.schemas.values()
    yield from summary.channels.values()
    for index in sorted(summary.chunk_indexes, key=lambda i: i.chunk_start_offset):
        chunk = _record_at(stream, index.chunk_start_offset)
        if not isinstance(chunk, Chunk):
            raise ValueError(f"the chunk index points at a {type(chunk).__name__}")
        yield chunk
    state.closed = True


def _streamed(stream: IO[bytes], state: _ReadState) -> Iterator[Any]:
    """A log's records front to back (index records are parsed and passed over)."""
    stream.seek(0)
    reader = StreamReader(stream, emit_chunks=True, record_size_limit=_RECORD_SIZE_LIMIT)
    for record in reader.records:
        if isinstance(record, Footer):
            state.closed = True
        yield record


def _records(
    stream: IO[bytes], keep_topic: Callable[[str], bool], *, use_summary: bool = True
) -> tuple[Iterator[Any], _ReadState]:
    """Records of a stream (messages only on kept topics, as :class:`RawMessage`), stopping
    quietly at damage; the state tells the damage, if any, and whether the footer came."""
    state = _ReadState()
    wanted: set[int] = set()
    summary = _summary(stream) if use_summary else None
    source = _indexed(stream, summary, state) if summary else _streamed(stream, state)

    def decode(record: Any) -> list:
        if isinstance(record, Chunk):
            return _chunk_contents(record, wanted, keep_topic)
        if isinstance(record, Message):
            if record.channel_id not in wanted:
                return []
            return [RawMessage(record.channel_id, record.log_time, record.data)]
        _note_channel(record, wanted, keep_topic)
        return [record]

    def generate() -> Iterator[Any]:
        # Chunks are checked against their CRC in _chunk_contents (a chunk a crash or a disk
        # damaged must not decode into wrong messages); the whole-stream CRC is not kept,
        # because the recorder writes no data-section CRC to compare it with.
        count = 0
        while True:
            try:
                items = decode(next(source))
            except StopIteration:
                return
            except InvalidMagic:
                if count == 0:
                    raise
                state.damage = "file is cut after its footer"
                return
            except Exception as error:  # noqa: BLE001 - any garbage in a crashed file ends the read
                offset = _tell(stream)
                what = f"{type(error).__name__}: {error}" if str(error) else type(error).__name__
                state.damage = f"log is cut or damaged near byte {offset} ({what})"
                return
            count += 1
            yield from items

    return generate(), state


def _tell(stream: IO[bytes]) -> int | str:
    try:
        return stream.tell()
    except (OSError, ValueError):
        return "?"


def _check_magic(path: Path, stream: IO[bytes]) -> None:
    head = stream.read(len(_MAGIC))
    stream.seek(0)
    if head != _MAGIC:
        if len(head) < len(_MAGIC) and _MAGIC.startswith(head):
            raise RecordingError(f"{path}: empty log (cut before anything was written)")
        raise RecordingError(f"{path} is not an MCAP file (not an rcr-sumo episode log)")


def _episode_metadata(
    path: Path, metadata: dict[str, dict[str, str]], damage: str | None
) -> dict[str, str]:
    episode = metadata.get(S.META_EPISODE)
    if episode is None and damage is not None:
        raise RecordingError(f"{path}: {damage}, before its episode metadata: nothing to read")
    if episode is None:
        raise RecordingError(
            f"{path} is an MCAP file but not an rcr-sumo episode log (no {S.META_EPISODE} metadata)"
        )
    version = episode.get("log_format_version", "")
    if not version.isdigit() or int(version) > S.LOG_FORMAT_VERSION:
        raise RecordingError(
            f"{path} has log format {version or '?'}; this rcr-sumo reads up to "
            f"{S.LOG_FORMAT_VERSION} (update rcr-sumo to read it)"
        )
    return dict(episode)


def _scenario(metadata: dict[str, dict[str, str]]) -> dict | None:
    try:
        return json.loads(metadata[S.META_SCENARIO]["json"])
    except (KeyError, json.JSONDecodeError):
        return None


def read_episode_log(path: str | Path, *, extra_topics: Iterable[str] = ()) -> EpisodeLog:
    """Read one episode log: the analysis topics, plus ``extra_topics`` (e.g. ``/agent/pose``)
    into ``EpisodeLog.other``; messages on other topics are skipped undecoded.

    Raises RecordingError if the file is unreadable, not MCAP, not an rcr-sumo log or of a
    newer log format. A damaged or unfinished log is returned with ``complete`` False.
    """
    path = Path(path)
    wanted = ANALYSIS_TOPICS | frozenset(extra_topics)
    try:
        stream = open(path, "rb")  # noqa: SIM115 - closed below
    except OSError as error:
        raise RecordingError(f"cannot read {path}: {error}") from None
    with stream:
        _check_magic(path, stream)
        log = _read(path, stream, wanted)
    if not log.complete:
        log = replace(log, crash=read_crash_note(path))
    return log


def _read(path: Path, stream: IO[bytes], wanted: frozenset[str]) -> EpisodeLog:
    records, state = _records(stream, wanted.__contains__)
    metadata: dict[str, dict[str, str]] = {}
    schemas: dict[int, str] = {}
    channels: dict[int, tuple[str, str]] = {}  # id -> (topic, schema name)
    by_topic: dict[str, list[dict]] = {}
    other: list[DecodedMessage] = []
    undecodable = 0
    try:
        for record in records:
            kind = type(record)
            if kind is RawMessage:
                topic, schema_name = channels[record.channel_id]
                try:
                    data = json.loads(record.data)
                except (ValueError, UnicodeDecodeError):
                    undecodable += 1
                    continue
                if topic in ANALYSIS_TOPICS:
                    by_topic.setdefault(topic, []).append(data)
                else:
                    other.append(DecodedMessage(topic, schema_name, record.log_time, data))
            elif kind is Channel:
                channels[record.id] = (record.topic, schemas.get(record.schema_id, ""))
            elif kind is Schema:
                schemas[record.id] = record.name
            elif kind is Metadata:
                metadata[record.name] = dict(record.metadata)
    except InvalidMagic:
        raise RecordingError(f"{path} is not an MCAP file (not an rcr-sumo episode log)") from None
    problem = state.damage
    episode = _episode_metadata(path, metadata, problem)
    if undecodable:
        note = f"{undecodable} messages were not valid JSON"
        problem = note if problem is None else f"{problem}; {note}"
    results = by_topic.get(S.RESULT.topic, [])
    return EpisodeLog(
        file=path,
        episode=episode,
        scenario=_scenario(metadata),
        steps=by_topic.get(S.STEP.topic, []),
        relaxations=by_topic.get(S.RELAXATION.topic, []),
        tasks=by_topic.get(S.TASK.topic, []),
        plans=by_topic.get(S.PLAN.topic, []),
        logs=by_topic.get(S.LOG.topic, []),
        result=results[-1] if results else None,
        closed=state.closed,
        damage=problem,
        other=other,
    )


def iter_messages(
    path: str | Path, topics: Iterable[str] | None = None
) -> Iterator[DecodedMessage]:
    """Every decodable message of any MCAP file with JSON messages, in file order.

    For tools and tests: no rcr-sumo metadata is required, and reading stops quietly at
    damage. ``topics`` None means all topics.
    """
    path = Path(path)
    wanted = None if topics is None else frozenset(topics)
    with open(path, "rb") as stream:
        _check_magic(path, stream)
        records, _ = _records(stream, lambda topic: wanted is None or topic in wanted)
        schemas: dict[int, str] = {}
        channels: dict[int, tuple[str, str]] = {}
        for record in records:
            if isinstance(record, Schema):
                schemas[record.id] = record.name
            elif isinstance(record, Channel):
                channels[record.id] = (record.topic, schemas.get(record.schema_id, ""))
            elif isinstance(record, RawMessage):
                topic, schema_name = channels[record.channel_id]
                data = json.loads(record.data)
                yield DecodedMessage(topic, schema_name, record.log_time, data)


def read_metadata(path: str | Path) -> dict[str, dict[str, str]]:
    """The metadata records of an MCAP file (name -> string map), read from the front."""
    path = Path(path)
    with open(path, "rb") as stream:
        _check_magic(path, stream)
        records, _ = _records(stream, lambda topic: False, use_summary=False)
        metadata = {}
        for record in records:
            if isinstance(record, Metadata):
                metadata[record.name] = dict(record.metadata)
            elif isinstance(record, (Chunk, Schema, Channel)):
                break  # the recorder writes metadata before any schema or message
        return metadata
