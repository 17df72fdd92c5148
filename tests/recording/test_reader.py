"""Reading logs back: cut and damaged files, foreign files, newer formats."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import MessageIndex
from mcap.writer import Writer

from rcr_sumo.errors import RecordingError
from rcr_sumo.recording.crash_note import write_crash_note
from rcr_sumo.recording.mcap_log import EpisodeRecorder
from rcr_sumo.recording.reader import read_episode_log, read_metadata
from tests.recording import logmaker


@pytest.fixture
def long_log(tmp_path):
    # Small chunks, so a cut file still holds several whole chunks.
    return logmaker.write_full_log(tmp_path / "long", n_steps=300, chunk_size_bytes=8 * 1024)


@pytest.mark.parametrize("keep", [0.05, 0.3, 0.6, 0.97, 0.9995])
def test_a_cut_log_reads_as_incomplete_with_the_steps_before_the_cut(tmp_path, long_log, keep):
    data = long_log.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * keep)])
    log = read_episode_log(cut)
    assert not log.complete and not log.closed
    assert "cut or damaged" in log.damage or "footer" in log.damage
    assert log.episode["episode_id"] == "e0"  # the metadata is at the front
    steps = [s["step"] for s in log.steps]
    assert steps == list(range(len(steps)))  # a prefix of what was written
    if keep >= 0.3:
        assert 0 < len(steps)
    if keep > 0.999:  # cut in the summary: every message survived
        assert len(steps) == 300 and log.result is not None


def test_chopping_bytes_off_the_end_never_raises(tmp_path, long_log):
    data = long_log.read_bytes()
    cut = tmp_path / "cut.mcap"
    previous = -1
    for size in range(len(data) - 1, 8, -max(1, len(data) // 37)):
        cut.write_bytes(data[:size])
        try:
            log = read_episode_log(cut)
        except RecordingError as error:  # only a cut within the first records
            assert "before its episode metadata" in str(error) and size < 2000
            continue
        assert not log.complete
        assert previous == -1 or len(log.steps) <= previous  # less file, no more steps
        previous = len(log.steps)


def test_garbage_in_the_middle_stops_the_read_there(tmp_path, long_log):
    with open(long_log, "rb") as stream:
        chunks = make_reader(stream).get_summary().chunk_indexes
    chunk = chunks[len(chunks) // 2]
    data = bytearray(long_log.read_bytes())
    middle = chunk.chunk_start_offset + chunk.chunk_length // 2
    data[middle : middle + 16] = bytes(16)
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    log = read_episode_log(bad)
    assert not log.complete and log.damage
    assert 0 < len(log.steps) < 300


def _without_summary(data: bytes) -> bytes:
    """The same log with its footer saying "no summary" (summary start 0): a valid MCAP
    file that a reader can only stream front to back."""
    footer = len(data) - 8 - 29  # the footer record (opcode, length, three fields), then magic
    assert data[footer] == Opcode.FOOTER
    summary_start = footer + 9
    return data[:summary_start] + bytes(8) + data[summary_start + 8 :]


def test_a_closed_log_reads_the_same_through_its_summary_or_front_to_back(tmp_path, long_log):
    streamed = tmp_path / "streamed.mcap"
    streamed.write_bytes(_without_summary(long_log.read_bytes()))
    with open(streamed, "rb") as stream:
        assert make_reader(stream).get_summary() is None
    for extra in ((), ("/agent/pose",)):
        indexed_log = read_episode_log(long_log, extra_topics=extra)
        streamed_log = read_episode_log(streamed, extra_topics=extra)
        assert indexed_log.complete and streamed_log.complete
        assert replace(streamed_log, file=long_log) == indexed_log
    assert len(indexed_log.steps) == 300 and indexed_log.other


def test_a_closed_log_is_read_without_parsing_its_message_indexes(long_log, monkeypatch):
    # Parsing them entry by entry was a third of the reading time.
    def refuse(stream):
        raise AssertionError("a message index was parsed")

    monkeypatch.setattr(MessageIndex, "read", staticmethod(refuse))
    log = read_episode_log(long_log)
    assert log.complete and len(log.steps) == 300


def test_a_crashed_writer_leaves_a_partial_file_that_reads_as_incomplete(tmp_path):
    rec = EpisodeRecorder(
        tmp_path / "crash",
        logmaker.SCENARIO,
        logmaker.episode_info(),
        chunk_size_bytes=4096,
        flush_interval_s=1.0,
    )
    logmaker.write_steps(rec, 100)
    # The process "dies" here: the file stays as it is on disk, under its .partial name.
    log = read_episode_log(rec.partial_path)
    assert log.is_partial_file and not log.complete
    assert "no episode result" in log.incomplete_reason
    assert len(log.steps) > 20
    rec.close()


def test_a_file_that_is_not_mcap_is_refused_clearly(tmp_path):
    other = tmp_path / "run.mcap"
    other.write_text("2026-12-12 12:00:00 INFO another program's log\n")
    with pytest.raises(RecordingError, match=r"run\.mcap is not an MCAP file"):
        read_episode_log(other)
    empty = tmp_path / "empty.mcap.partial"
    empty.write_bytes(b"")
    with pytest.raises(RecordingError, match="empty log"):
        read_episode_log(empty)
    with pytest.raises(RecordingError, match="cannot read"):
        read_episode_log(tmp_path / "missing.mcap")


def write_foreign_mcap(path, metadata=None):
    with open(path, "wb") as stream:
        writer = Writer(stream)
        writer.start(profile="", library="someone else")
        if metadata:
            writer.add_metadata("rcr_sumo.episode", metadata)
        schema = writer.register_schema("pose", "jsonschema", b"{}")
        channel = writer.register_channel("/pose", "json", schema)
        writer.add_message(channel, log_time=1, data=b'{"x": 1}', publish_time=1)
        writer.finish()
    return path


def test_an_mcap_of_another_program_is_refused_clearly(tmp_path):
    path = write_foreign_mcap(tmp_path / "foreign.mcap")
    with pytest.raises(RecordingError, match="not an rcr-sumo episode log"):
        read_episode_log(path)
    assert read_metadata(path) == {}


def test_a_newer_log_format_is_refused(tmp_path):
    path = write_foreign_mcap(
        tmp_path / "future.mcap", {"episode_id": "x", "log_format_version": "99"}
    )
    with pytest.raises(RecordingError, match="log format 99"):
        read_episode_log(path)


def test_read_metadata_reads_only_the_front(tmp_path):
    path = logmaker.write_full_log(tmp_path / "m")
    metadata = read_metadata(path)
    assert set(metadata) == {"rcr_sumo.episode", "rcr_sumo.scenario"}
    assert metadata["rcr_sumo.episode"]["episode_id"] == "e0"


def test_extra_topics_are_decoded_on_request(tmp_path):
    path = logmaker.write_full_log(tmp_path / "x")
    assert read_episode_log(path).other == []
    log = read_episode_log(path, extra_topics=["/agent/pose"])
    assert len(log.other) == 20 and log.other[0].schema_name == "foxglove.PoseInFrame"
    assert len(log.steps) == 20


def test_a_crash_note_beside_a_partial_log_says_why_it_is_incomplete(tmp_path):
    rec = EpisodeRecorder(
        tmp_path / "ep", logmaker.SCENARIO, logmaker.episode_info(), chunk_size_bytes=4096
    )
    logmaker.write_steps(rec, 100)
    # The worker was killed here; the process that waited for it leaves the note.
    note = write_crash_note(rec.partial_path, "killed by SIGKILL", exit_code=-9)
    assert note == tmp_path / "ep.crash.json"
    assert json.loads(note.read_text())["exit_code"] == -9
    log = read_episode_log(rec.partial_path)
    assert log.crash == "killed by SIGKILL"
    assert log.incomplete_reason.startswith("crashed: killed by SIGKILL; ")
    # The next attempt of the episode starts a new log: the old note goes with the old log.
    rec.close()
    again = EpisodeRecorder(tmp_path / "ep", logmaker.SCENARIO, logmaker.episode_info())
    assert not note.exists()
    again.close()
    assert read_episode_log(again.path).crash is None
