"""Batches of episodes: validation, resuming, the same start/goal pairs, local vs Dask."""

from __future__ import annotations

import contextlib
import io
import json
import sys

import pytest

from rcr_sumo.analysis.load import load_logs
from rcr_sumo.cli import EXIT_USER_ERROR, main
from rcr_sumo.errors import InputError, RcrError
from rcr_sumo.evaluation.batch import (
    BatchProgress,
    _dask_outcome,
    batch_jobs,
    has_complete_log,
    parse_methods,
    rough_duration,
    rough_estimate,
    run_dask,
    run_local,
)
from rcr_sumo.evaluation.episode import EpisodeRequest, crashed_outcome, planned_log_path
from rcr_sumo.evaluation.outcome import EpisodeOutcome, episode_id
from rcr_sumo.recording.reader import read_episode_log, read_metadata
from rcr_sumo.recording.records import Outcome
from rcr_sumo.scenario import load_scenario
from tests.conftest import NETS_DIR
from tests.recording import logmaker

# Small enough for a test: endpoints 30-80 m apart, a minute of traffic every 3 s.
SCENARIO = """
[scenario]
name = "tiny"
net = "{net}"
seed = 1
time_limit_s = 60
output = "out"

[traffic]
kind = "random"
period_s = 3.0
end_s = 600

[agent.sample]
seed = 3
min_distance_m = 30
max_distance_m = 80

[sensor]
range_m = 40
"""
METHODS = "reactive,zero"
EPISODES = 2


def _write_scenario(folder):
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "tiny.toml"
    path.write_text(SCENARIO.format(net=NETS_DIR / "grid"))
    return path


# --- no SUMO --------------------------------------------------------------------------------
def test_methods_are_parsed_and_checked():
    assert parse_methods("reactive, full,zero") == ("reactive", "full", "zero")
    with pytest.raises(InputError, match="unknown method 'fancy'"):
        parse_methods("reactive,fancy")
    with pytest.raises(InputError, match="twice"):
        parse_methods("zero,zero")
    with pytest.raises(InputError):
        parse_methods(" , ")


def test_every_method_gets_the_same_episode_numbers(tmp_path):
    scenario = load_scenario(_write_scenario(tmp_path))
    jobs = batch_jobs(scenario, ("reactive", "zero"), 3, tmp_path / "out", first_episode=5)
    pairs = [(job.request.method, job.request.episode) for job in jobs]
    assert pairs == [(m, e) for e in (5, 6, 7) for m in ("reactive", "zero")]
    assert jobs[0].episode_id == "tiny-reactive-0005"
    assert jobs[0].log_path == (tmp_path / "out" / "tiny-reactive-0005.mcap").resolve()
    assert all(not job.request.picture and job.request.record for job in jobs)
    with pytest.raises(InputError):
        batch_jobs(scenario, ("zero",), 0, tmp_path)


def test_only_a_closed_log_with_a_result_counts_as_done(tmp_path):
    done = logmaker.write_full_log(tmp_path / "done")
    unfinished = logmaker.write_full_log(tmp_path / "unfinished", with_result=False)
    (tmp_path / "junk.mcap").write_text("junk")
    assert has_complete_log(done)
    assert not has_complete_log(unfinished)
    assert not has_complete_log(tmp_path / "junk.mcap")
    assert not has_complete_log(tmp_path / "missing.mcap")


def _outcome(ident, outcome):
    return EpisodeOutcome(ident, "s", "grid", "zero", 0, 1, outcome, "why")


def test_a_crashed_episode_is_named_as_its_log_is(tmp_path):
    path = _write_scenario(tmp_path).rename(tmp_path / "tiny-copy.toml")  # scenario "tiny"
    request = EpisodeRequest(str(path), episode=4, method="zero")
    crashed = crashed_outcome(request, "worker failed: killed by SIGKILL", wall_s=2.5)
    assert crashed.outcome is Outcome.CRASHED and crashed.crashed and not crashed.success
    assert crashed.episode_id == episode_id("tiny", "zero", 4) == "tiny-zero-0004"
    assert planned_log_path(request).name == f"{crashed.episode_id}.mcap"
    assert (crashed.scenario, crashed.map, crashed.seed, crashed.wall_s) == ("tiny", "grid", 1, 2.5)
    assert crashed.reason == "worker failed: killed by SIGKILL"
    path.write_text("[scenario\n")  # no longer loads: named by its file
    crashed = crashed_outcome(request, "worker failed: exit code 1")
    assert (crashed.episode_id, crashed.map, crashed.seed) == ("tiny-copy-zero-0004", "?", -1)


def test_a_task_a_cluster_lost_is_a_crashed_episode_of_its_job(tmp_path):
    class LostTask:
        def result(self):
            raise OSError("worker tcp://10.0.0.7:4000 lost")

    scenario = load_scenario(_write_scenario(tmp_path))
    (job,) = batch_jobs(scenario, ("zero",), 1, tmp_path / "logs")
    outcome = _dask_outcome(LostTask(), job)
    assert outcome.crashed and outcome.episode_id == job.episode_id
    assert outcome.reason == "Dask task failed: OSError: worker tcp://10.0.0.7:4000 lost"


def test_progress_writes_a_line_per_episode_when_not_a_terminal():
    stream = io.StringIO()
    now = iter([0.0, 10.0, 10.0, 10.0, 20.0, 20.0, 20.0])
    progress = BatchProgress(3, stream, clock=lambda: next(now))
    progress(_outcome("a", Outcome.GOAL_REACHED))
    progress(_outcome("b", Outcome.CRASHED))
    lines = stream.getvalue().splitlines()
    assert lines[0].startswith("[1/3] successes 1") and "ETA 0:00:20" in lines[0]
    assert "ok   a" in lines[0]
    assert lines[1].startswith("[2/3] successes 1, crashed 1") and "ETA 0:00:10" in lines[1]


@pytest.mark.parametrize(
    "arguments, message",
    [
        (["--methods", "reactive,teleport"], "unknown method 'teleport'"),
        (["--episodes", "0"], "--episodes must be 1 or more"),
        (["--workers", "0"], "--workers must be 1 or more"),
    ],
)
def test_bad_arguments_are_one_line_before_anything_starts(tmp_path, capsys, arguments, message):
    scenario = _write_scenario(tmp_path)
    out_dir = tmp_path / "logs"
    code = main(["eval", str(scenario), "--output", str(out_dir), *arguments])
    err = capsys.readouterr().err
    assert code == EXIT_USER_ERROR
    assert len(err.strip().splitlines()) == 1 and message in err
    assert not out_dir.exists()


def test_a_bad_scenario_is_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('[scenario]\nname = "bad"\nnet = "no-such-net"\n')
    assert main(["eval", str(bad), "--output", str(tmp_path / "logs")]) == EXIT_USER_ERROR
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and err.startswith("rcr-sumo eval: error:")
    assert not (tmp_path / "logs").exists()


def test_without_dask_the_scheduler_path_says_what_to_install(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "dask.distributed", None)  # import fails
    with pytest.raises(RcrError, match=r"pip install 'rcr-sumo\[batch\]'"):
        run_dask([], "tcp://127.0.0.1:1")


# --- real episodes --------------------------------------------------------------------------
@pytest.fixture(scope="module")
def batch(tmp_path_factory):
    """The eval command run once: 2 methods x 2 episodes with 2 workers."""
    folder = tmp_path_factory.mktemp("batch")
    scenario = _write_scenario(folder)
    out_dir = folder / "logs"
    argv = ["eval", str(scenario), "--methods", METHODS, "--episodes", str(EPISODES)]
    argv += ["--workers", "2", "--output", str(out_dir)]
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        code = main(argv)
    return {"scenario": scenario, "out": out_dir, "argv": argv, "code": code, "err": err.getvalue()}


def _logs(out_dir):
    return sorted(out_dir.glob("*.mcap"))


@pytest.mark.slow
@pytest.mark.sumo
def test_the_batch_writes_a_complete_log_per_method_and_episode(batch):
    assert batch["code"] == 0
    names = [path.name for path in _logs(batch["out"])]
    assert names == [
        f"tiny-{m}-{e:04d}.mcap" for m in sorted(METHODS.split(",")) for e in range(EPISODES)
    ]
    assert all(read_episode_log(path).complete for path in _logs(batch["out"]))
    assert not list(batch["out"].glob("*.png"))  # pictures are off in batches


@pytest.mark.sumo
def test_the_batch_says_how_many_episodes_and_roughly_how_long_before_starting(batch):
    lines = batch["err"].splitlines()
    assert lines[0] == (
        "eval tiny: 4 episodes (2 methods x 2), 0 already logged, 4 to run on 2 workers"
    )
    # 2 rounds of 2 episodes, each up to 3 s + 60 s x 0.055
    assert lines[1].startswith("eval tiny: 4 episodes, roughly 13 s on 2 workers (up to 6 s")
    assert lines[2].startswith("[1/4] ")  # then the progress


def test_the_estimate_counts_rounds_of_workers_and_the_time_limit():
    assert rough_estimate(400, 600, 2).startswith("400 episodes, roughly 2 h 00 min on 2 workers")
    assert "roughly 72 s on 2 workers" in rough_estimate(3, 600, 2)  # 2 rounds of 36 s
    assert "roughly 36 s per episode and worker" in rough_estimate(3, 600, None)
    assert [rough_duration(s) for s in (0.2, 40, 89, 90, 3500, 3599, 6400)] == [
        "1 s", "40 s", "89 s", "2 min", "58 min", "1 h 00 min", "1 h 47 min"
    ]


@pytest.mark.sumo
def test_running_the_batch_again_skips_every_logged_episode(batch, capsys):
    before = {path: path.stat().st_mtime_ns for path in _logs(batch["out"])}
    capsys.readouterr()
    assert main(batch["argv"]) == 0
    out, err = capsys.readouterr()
    assert "4 already logged, 0 to run" in err
    assert {path: path.stat().st_mtime_ns for path in _logs(batch["out"])} == before
    assert "| grid | reactive | 2 |" in out and "| grid | zero | 2 |" in out  # the table


@pytest.mark.sumo
def test_every_method_walks_between_the_same_start_and_goal(batch):
    endpoints = {}
    for path in _logs(batch["out"]):
        meta = read_metadata(path)["rcr_sumo.episode"]
        pair = (tuple(json.loads(meta["start_xy_m"])), tuple(json.loads(meta["goal_xy_m"])))
        endpoints.setdefault(int(meta["episode"]), {})[meta["method"]] = pair
    assert sorted(endpoints) == list(range(EPISODES))
    for by_method in endpoints.values():
        assert set(by_method) == set(METHODS.split(","))
        assert len(set(by_method.values())) == 1
    assert endpoints[0]["zero"] != endpoints[1]["zero"]  # episodes differ from each other
    # the analysis's episodes table carries the same pairs
    episodes = load_logs([batch["out"]]).episodes
    for row in episodes.itertuples():
        start, goal = endpoints[int(row.episode)][row.method]
        assert (row.start_x_m, row.start_y_m, row.goal_x_m, row.goal_y_m) == (*start, *goal)


def _result(path):
    result = read_episode_log(path).result
    return {key: result[key] for key in ("success", "reason", "time_s", "path_length_m")}


@pytest.mark.slow
@pytest.mark.sumo
def test_dask_runs_the_same_requests_to_the_same_outcomes(batch, tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    scenario = load_scenario(batch["scenario"])
    jobs = batch_jobs(scenario, METHODS.split(","), EPISODES, tmp_path)
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None
    ) as cluster:
        seen = []
        outcomes = run_dask(jobs, cluster, on_outcome=seen.append)
    assert len(seen) == len(jobs)
    assert [o.episode_id for o in outcomes] == [job.episode_id for job in jobs]
    assert not any(o.crashed for o in outcomes), [o.reason for o in outcomes]
    for job, outcome in zip(jobs, outcomes, strict=True):
        local = _result(batch["out"] / job.log_path.name)
        assert local == _result(job.log_path)
        assert local["success"] == outcome.success and local["reason"] == outcome.reason


@pytest.mark.slow
@pytest.mark.sumo
def test_the_eval_command_runs_on_a_dask_scheduler(batch, capsys):
    distributed = pytest.importorskip("dask.distributed")
    out_dir = batch["out"].parent / "on-dask"
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None
    ) as cluster:
        argv = ["eval", str(batch["scenario"]), "--methods", "zero", "--episodes", "1"]
        argv += ["--first-episode", "1", "--output", str(out_dir)]
        code = main([*argv, "--scheduler", cluster.scheduler_address])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert "on Dask scheduler inproc://" in err and "[1/1]" in err
    assert [p.name for p in _logs(out_dir)] == ["tiny-zero-0001.mcap"]
    assert _result(out_dir / "tiny-zero-0001.mcap") == _result(batch["out"] / "tiny-zero-0001.mcap")
    assert "| grid | zero | 1 |" in out


@pytest.mark.sumo
def test_a_crashed_episode_is_a_failed_outcome_not_a_dead_batch(tmp_path):
    scenario = load_scenario(_write_scenario(tmp_path))
    jobs = batch_jobs(scenario, ("zero",), 1, tmp_path / "logs")
    outcomes = run_local(jobs, 1, timeout_s=0.5)  # far too short: the worker is killed
    assert outcomes[0].crashed and "timeout" in outcomes[0].reason
    assert outcomes[0].episode_id == jobs[0].episode_id
    assert not has_complete_log(jobs[0].log_path)


def test_a_cluster_whose_workers_cannot_start_processes_is_refused(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    import dask

    scenario = load_scenario(_write_scenario(tmp_path))
    jobs = batch_jobs(scenario, ("zero",), 1, tmp_path / "logs")
    with dask.config.set({"distributed.worker.daemon": True}):  # the nanny's default
        with distributed.LocalCluster(
            n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster:
            with pytest.raises(RcrError, match="DASK_DISTRIBUTED__WORKER__DAEMON=False"):
                run_dask(jobs, cluster)
    assert not (tmp_path / "logs").exists()
