"""The recorder: every message type round-trips, validates and uses Foxglove's names."""

from __future__ import annotations

import base64
import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from jsonschema import Draft202012Validator
from mcap.reader import make_reader

from rcr_sumo import __version__
from rcr_sumo.errors import RecordingError
from rcr_sumo.maps.semantic_map import Label
from rcr_sumo.recording import schemas as S
from rcr_sumo.recording.foxglove import cell_runs
from rcr_sumo.recording.mcap_log import EpisodeRecorder
from rcr_sumo.recording.reader import iter_messages, read_episode_log
from rcr_sumo.recording.records import STEP_FIELDS, Outcome, StepRecord
from tests.recording import logcheck, logmaker

EXPECTED_CHANNELS = {
    "/agent/pose": "foxglove.PoseInFrame",
    "/tf": "foxglove.FrameTransform",
    "/plan/path": "foxglove.SceneUpdate",
    "/scene/vehicles": "foxglove.SceneUpdate",
    "/scene/relaxed": "foxglove.SceneUpdate",
    "/map/semantic": "foxglove.Grid",
    "/log": "foxglove.Log",
    "/agent/step": "rcr_sumo.Step",
    "/relaxation/decision": "rcr_sumo.RelaxationDecision",
    "/task": "rcr_sumo.Task",
    "/plan/regions": "rcr_sumo.PlanChange",
    "/episode/result": "rcr_sumo.EpisodeResult",
}


@pytest.fixture
def full_log(tmp_path):
    return logmaker.write_full_log(tmp_path / "episode")


def _summary_reader(path):
    stream = open(path, "rb")  # noqa: SIM115 - closed by the caller
    return stream, make_reader(stream)


def test_the_file_is_a_finished_mcap_with_the_expected_channels(full_log):
    assert full_log.name == "episode.mcap"
    assert not full_log.with_name("episode.mcap.partial").exists()
    stream, reader = _summary_reader(full_log)
    with stream:
        summary = reader.get_summary()  # needs the footer and summary section
        schemas = summary.schemas
        channels = {c.topic: schemas[c.schema_id] for c in summary.channels.values()}
    assert {topic: schema.name for topic, schema in channels.items()} == EXPECTED_CHANNELS
    for schema in channels.values():
        assert schema.encoding == "jsonschema"
        assert json.loads(schema.data)["title"] == schema.name
    assert {c.message_encoding for c in summary.channels.values()} == {"json"}
    assert summary.statistics.message_count > 0


def test_every_message_validates_against_its_schema_in_the_file(full_log):
    # a real episode's log is checked the same way in tests/test_api.py
    assert logcheck.assert_messages_match_their_schemas(full_log) == set(EXPECTED_CHANNELS)


def test_foxglove_schemas_require_what_foxglove_requires():
    def required(spec, *path):
        schema = S.schema_of(spec)
        for key in path:
            schema = schema["properties"][key] if key != "[]" else schema["items"]
        return set(schema["required"])

    assert required(S.POSE) == {"timestamp", "frame_id", "pose"}
    assert required(S.POSE, "pose") == {"position", "orientation"}
    assert required(S.TF) == {
        "timestamp",
        "parent_frame_id",
        "child_frame_id",
        "translation",
        "rotation",
    }
    assert required(S.LOG) == {"timestamp", "level", "message", "name", "file", "line"}
    assert required(S.VEHICLES) == {"deletions", "entities"}
    assert required(S.VEHICLES, "entities", "[]") == {
        "timestamp",
        "frame_id",
        "id",
        "lifetime",
        "frame_locked",
        "metadata",
        "arrows",
        "cubes",
        "spheres",
        "cylinders",
        "lines",
        "triangles",
        "texts",
        "models",
    }
    assert required(S.VEHICLES, "entities", "[]", "lines", "[]") == {
        "type",
        "pose",
        "thickness",
        "scale_invariant",
        "points",
        "color",
        "colors",
        "indices",
    }
    assert set(S.schema_of(S.SEMANTIC_MAP)["properties"]) == {
        "timestamp",
        "frame_id",
        "pose",
        "column_count",
        "cell_size",
        "row_stride",
        "cell_stride",
        "fields",
        "data",
    }
    levels = S.schema_of(S.LOG)["properties"]["level"]["oneOf"]
    assert {item["title"]: item["const"] for item in levels} == {
        "UNKNOWN": 0,
        "DEBUG": 1,
        "INFO": 2,
        "WARNING": 3,
        "ERROR": 4,
        "FATAL": 5,
    }


def test_the_step_schema_is_the_step_record():
    schema = S.schema_of(S.STEP)
    assert tuple(schema["properties"]) == STEP_FIELDS
    optional = set(StepRecord._field_defaults)
    # absent from older logs
    assert optional == {"nearest_vehicle_m", "waiting", "escape", "to_goal_m"}
    assert schema["required"] == [name for name in STEP_FIELDS if name not in optional]
    assert schema["properties"]["step"] == {"type": "integer", "minimum": 0}
    assert schema["properties"]["x_m"] == {"type": "number"}
    assert schema["properties"]["nearest_vehicle_m"] == {"type": ["number", "null"]}
    assert schema["properties"]["label"] == schema["properties"]["waiting"] == {"type": "string"}
    assert schema["properties"]["escape"] == {"type": "string"}
    assert schema["properties"]["to_goal_m"] == {"type": ["number", "null"]}


def test_the_result_schema_names_every_outcome():
    outcome = S.schema_of(S.RESULT)["properties"]["outcome"]
    assert outcome["type"] == "string"
    assert {o["title"]: o["const"] for o in outcome["oneOf"]} == {o.name: o.value for o in Outcome}
    validator = Draft202012Validator(outcome)
    for value in ("goal reached", "crashed"):
        assert validator.is_valid(value)
    assert not validator.is_valid("arrived")


def test_timestamps_are_simulation_time(full_log):
    stream, reader = _summary_reader(full_log)
    with stream:
        for _, channel, message in reader.iter_messages():
            assert message.log_time == message.publish_time
            body = json.loads(message.data)
            stamp = body.get("timestamp")
            if stamp is not None:
                assert stamp["sec"] * 10**9 + stamp["nsec"] == message.log_time, channel.topic
            if "t_s" in body:
                assert round(body["t_s"] * 1e9) == message.log_time, channel.topic
    steps = [m for m in iter_messages(full_log, ["/agent/step"])]
    assert [m.log_time_ns for m in steps] == [round(i * 0.1 * 1e9) for i in range(20)]


def test_metadata_holds_the_scenario_and_versions(full_log):
    stream, reader = _summary_reader(full_log)
    with stream:
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    assert json.loads(metadata["rcr_sumo.scenario"]["json"]) == logmaker.SCENARIO
    episode = metadata["rcr_sumo.episode"]
    assert episode["rcr_sumo_version"] == __version__
    assert episode["log_format_version"] == str(S.LOG_FORMAT_VERSION)
    assert episode["scenario_schema_version"] == "1"
    assert (episode["episode_id"], episode["map"], episode["method"], episode["seed"]) == (
        "e0",
        "grid",
        "reactive",
        "0",
    )


def test_round_trip_of_the_project_messages(full_log):
    log = read_episode_log(full_log)
    assert log.complete and log.incomplete_reason == ""
    assert len(log.steps) == 20
    assert log.steps[3] == {
        "step": 3,
        "t_s": pytest.approx(0.3),
        "x_m": pytest.approx(10.3),
        "y_m": -3.0,
        "yaw_rad": pytest.approx(0.15),
        "speed_mps": 1.0,
        "v_mps": 1.2,
        "omega_radps": 0.05,
        "label": "sidewalk",
        "nearest_vehicle_m": None,
        "waiting": "red signal",
        "escape": "",
        "to_goal_m": pytest.approx(19.7),
    }
    assert log.steps[4]["label"] == "road" and log.steps[4]["waiting"] == ""
    (decision,) = log.relaxations
    assert decision["chosen_region"] == "road_3" and decision["d_robot_m"] is None
    assert decision["candidates"][0] == {
        "region": "road_3",
        "label": "road",
        "centre_xy_m": [12.0, -2.5],
        "s_d": pytest.approx(0.9),
        "s_c": 0.2,
        "s_s": 3.7,
        "chosen": True,
    }
    assert [t["reason"] for t in log.tasks] == ["start", "relaxed road_3"]
    assert [p["cost_m"] for p in log.plans] == [25.0, None]
    assert log.plans[1]["regions"] == ["sidewalk_0", "road_3", "goal_1"]
    assert log.result["distance_m"]["crosswalk"] == 2.0 and log.result["near_misses"] == 2
    assert log.result["outcome"] == "goal reached"  # the Outcome's value
    assert log.result["constrained_classes"] == ["road", "crosswalk", "grass"]
    assert any("relaxation" in line["message"] for line in log.logs)


def test_display_messages_carry_the_geometry(full_log):
    by_topic = {}
    for message in iter_messages(full_log):
        by_topic.setdefault(message.topic, []).append(message.data)
    pose = by_topic["/agent/pose"][5]["pose"]
    assert pose["position"] == {"x": pytest.approx(10.5), "y": -3.0, "z": 0.0}
    assert pose["orientation"]["z"] == pytest.approx(np.sin(0.125))
    assert by_topic["/tf"][5]["child_frame_id"] == "agent"
    vehicles = by_topic["/scene/vehicles"][0]
    assert vehicles["deletions"][0]["type"] == 1  # replace the previous set
    assert [e["id"] for e in vehicles["entities"]] == [
        "vehicle/veh0",
        "vehicle/veh1",
        "vehicle/veh2",
    ]
    assert vehicles["entities"][0]["cubes"][0]["size"] == {"x": 4.5, "y": 1.8, "z": 1.5}
    first_path, second_path = by_topic["/plan/path"]
    assert first_path["entities"][0]["lines"][0]["type"] == 0  # LINE_STRIP
    assert len(first_path["entities"][0]["lines"][0]["points"]) == 2
    assert second_path["entities"] == []  # no path: the old one is deleted
    road, crosswalk = by_topic["/scene/relaxed"][0]["entities"]
    assert len(road["cubes"]) == 1 and road["cubes"][0]["size"]["x"] == pytest.approx(1.0)
    assert crosswalk["lines"][0]["type"] == 1 and len(crosswalk["lines"][0]["points"]) == 3
    assert by_topic["/log"][0]["level"] == 2


def test_the_grid_decodes_to_the_semantic_map(full_log):
    (grid,) = [m.data for m in iter_messages(full_log, ["/map/semantic"])]
    semantic_map = logmaker.small_map()
    rows, cols = semantic_map.shape
    assert grid["column_count"] == cols and grid["cell_size"] == {"x": 0.5, "y": 0.5}
    assert grid["pose"]["position"] == {"x": 10.0, "y": -4.0, "z": 0.0}
    assert [f["name"] for f in grid["fields"]] == ["label", "red", "green", "blue", "alpha"]
    assert all(f["type"] == 1 for f in grid["fields"])
    raw = np.frombuffer(base64.b64decode(grid["data"]), dtype=np.uint8)
    cells = raw.reshape(rows, grid["row_stride"] // grid["cell_stride"], grid["cell_stride"])
    # row 0 of the grid data is the southern edge, as in SemanticMap
    np.testing.assert_array_equal(cells[..., 0], semantic_map.labels)
    assert cells[0, 0, 4] == 0 and cells[1, 0, 4] == 255  # unknown cells are transparent


def test_the_map_is_throttled_and_the_last_change_is_kept(tmp_path):
    base = logmaker.small_map()
    changed = base.with_labels(np.where(base.labels == Label.GRASS, Label.SIDEWALK, base.labels))
    with EpisodeRecorder(
        tmp_path / "m", {}, logmaker.episode_info(), map_min_interval_s=5.0
    ) as rec:
        assert rec.semantic_map(0.0, base)
        assert not rec.semantic_map(1.0, base)  # unchanged
        assert not rec.semantic_map(2.0, changed)  # changed, but too soon: held back
        assert rec.semantic_map(2.5, changed, force=True)
        assert not rec.semantic_map(3.0, base)  # held back again ...
    grids = list(iter_messages(rec.path, ["/map/semantic"]))
    assert [g.log_time_ns for g in grids] == [0, 2_500_000_000, 3_000_000_000]  # ... till close


def test_an_exception_closes_the_log_without_result(tmp_path):
    with pytest.raises(ZeroDivisionError):
        with EpisodeRecorder(tmp_path / "crash", {}, logmaker.episode_info()) as rec:
            logmaker.write_steps(rec, 5)
            _ = 1 / 0
    log = read_episode_log(tmp_path / "crash.mcap")
    assert log.closed and log.result is None and not log.complete
    assert "no episode result" in log.incomplete_reason
    assert len(log.steps) == 5
    assert log.logs[-1]["level"] == 5 and "ZeroDivisionError" in log.logs[-1]["message"]


def test_bad_calls_raise_recording_errors(tmp_path):
    with pytest.raises(RecordingError, match="episode_id"):
        EpisodeRecorder(tmp_path / "x", {}, {"map": "grid", "method": "zero", "seed": 1})
    with EpisodeRecorder(tmp_path / "bad", {}, logmaker.episode_info()) as rec:
        with pytest.raises(RecordingError, match="time"):
            rec.pose(-1.0, 0.0, 0.0, 0.0)
        with pytest.raises(RecordingError, match="collisions"):
            rec.result(1.0, {k: v for k, v in logmaker.result_dict().items() if k != "collisions"})
        with pytest.raises(RecordingError, match="outcome"):
            rec.result(1.0, {k: v for k, v in logmaker.result_dict().items() if k != "outcome"})
        with pytest.raises(RecordingError, match="'arrived' is none of 'goal reached'"):
            rec.result(1.0, logmaker.result_dict(outcome="arrived"))
        with pytest.raises(RecordingError, match="log level"):
            rec.log(1.0, "loud", "x")
        with pytest.raises(RecordingError, match="s_c"):
            rec.relaxation(
                1.0,
                {
                    "method": "reactive",
                    "chosen_region": None,
                    "candidates": [{"region": "r", "label": "road"}],
                },
            )
        with pytest.raises(RecordingError, match="not JSON|cannot record"):
            rec.log(1.0, "info", object())
        rec.result(1.0, logmaker.result_dict())
        with pytest.raises(RecordingError, match="already"):
            rec.result(2.0, logmaker.result_dict())
    with pytest.raises(RecordingError, match="closed"):
        rec.task(3.0, "F goal", "late")


def test_while_writing_only_the_partial_file_exists(tmp_path):
    rec = EpisodeRecorder(tmp_path / "w.mcap", {}, logmaker.episode_info())
    logmaker.write_steps(rec, 3)
    assert (tmp_path / "w.mcap.partial").exists() and not (tmp_path / "w.mcap").exists()
    assert rec.close() == tmp_path / "w.mcap"
    assert rec.close() == tmp_path / "w.mcap"  # idempotent
    assert sorted(p.name for p in tmp_path.iterdir()) == ["w.mcap"]


@settings(max_examples=60, deadline=None)
@given(st.sets(st.tuples(st.integers(-20, 20), st.integers(-5, 5)), min_size=1, max_size=80))
def test_cell_runs_cover_exactly_the_cells(cells):
    size_m = 0.5
    centres = [((c + 0.5) * size_m, (r + 0.5) * size_m) for c, r in cells]
    covered = set()
    for x_m, y_m, length_m in cell_runs(centres, size_m):
        n = round(length_m / size_m)
        first = round((x_m - length_m / 2) / size_m)  # west edge, in cells
        row = round(y_m / size_m - 0.5)
        run = {(first + k, row) for k in range(n)}
        assert not run & covered
        covered |= run
    assert covered == set(cells)


def test_a_partial_map_is_cropped_to_its_known_cells(monkeypatch):
    from rcr_sumo.recording import foxglove

    labels = np.zeros((10, 12), dtype=np.uint8)
    labels[3:5, 6:9] = Label.ROAD
    partial = logmaker.small_map().with_labels(labels)
    grid = foxglove.grid_message(0, partial)
    assert grid["column_count"] == 3 and grid["cell_stride"] == 5
    assert grid["pose"]["position"] == {"x": 10.0 + 6 * 0.5, "y": -4.0 + 3 * 0.5, "z": 0.0}
    monkeypatch.setattr(foxglove, "RGBA_MAX_CELLS", 4)  # a "big" grid: label byte only
    grid = foxglove.grid_message(0, partial)
    assert [f["name"] for f in grid["fields"]] == ["label"] and grid["row_stride"] == 3
    raw = np.frombuffer(base64.b64decode(grid["data"]), dtype=np.uint8).reshape(2, 3)
    np.testing.assert_array_equal(raw, labels[3:5, 6:9])


def test_bad_setup_leaves_no_file(tmp_path):
    with pytest.raises(RecordingError, match="scenario cannot be stored"):
        EpisodeRecorder(tmp_path / "s", {"x": object()}, logmaker.episode_info())
    with pytest.raises(RecordingError, match="compression"):
        EpisodeRecorder(tmp_path / "c", {}, logmaker.episode_info(), compression="gzip")
    assert list(tmp_path.iterdir()) == []


def test_lz4_and_uncompressed_logs_read_back(tmp_path):
    for compression in ("lz4", "none"):
        path = logmaker.write_full_log(tmp_path / compression, compression=compression)
        log = read_episode_log(path)
        assert log.complete and len(log.steps) == 20


def test_vehicles_may_be_the_simulators_moving_obstacles(tmp_path):
    from rcr_sumo.sim.interface import MovingObstacle

    movers = [
        MovingObstacle("car", 5.0, 6.0, 1.0, 0.0, heading_rad=0.5, length_m=4.0, width_m=2.0),
        MovingObstacle("ped", 1.0, 2.0, 0.0, 0.0, radius_m=0.3),
    ]
    with EpisodeRecorder(tmp_path / "v", {}, logmaker.episode_info()) as rec:
        rec.vehicles(0.5, movers)
    (scene,) = [m.data for m in iter_messages(rec.path, ["/scene/vehicles"])]
    car, ped = scene["entities"]
    assert car["id"] == "vehicle/car" and car["cubes"][0]["size"]["x"] == 4.0
    assert car["cubes"][0]["pose"]["orientation"]["z"] == pytest.approx(np.sin(0.25), abs=1e-6)
    assert ped["cubes"][0]["size"]["x"] == pytest.approx(0.6)
