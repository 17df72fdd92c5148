"""One cache root: never the net's folder; --cache-dir, then RCR_SUMO_CACHE_DIR, then the
user's cache folder; nets of one name in different folders kept apart."""

from __future__ import annotations

import gzip
import os
import shutil
from pathlib import Path

import pytest

from rcr_sumo.caches import CACHE_DIR_ENV, cache_root
from rcr_sumo.cli import main
from rcr_sumo.errors import InputError
from rcr_sumo.evaluation.episode import EpisodeRequest, run_episode
from rcr_sumo.maps.nets import resolve_net
from rcr_sumo.maps.rasterise import cached_semantic_map
from tests.conftest import NETS_DIR
from tests.evaluation.test_episode import SAME_SIDE, SCENARIO


def _listing(folder: Path) -> dict[str, int]:
    """Every file under ``folder`` with its modification time (what a write would change)."""
    return {str(p.relative_to(folder)): p.stat().st_mtime_ns for p in sorted(folder.rglob("*"))}


def _copy_net(source: str, folder: Path, name: str = "grid") -> Path:
    """nets/<source> copied to folder/<name>, its files renamed <name>.* (a net is found by
    its folder's name)."""
    target = folder / name
    target.mkdir(parents=True)
    for path in (NETS_DIR / source).glob(f"{source}.*.xml.gz"):
        shutil.copy(path, target / path.name.replace(source, name, 1))
    return target


def _read_only(folder: Path) -> None:
    for path in folder.rglob("*"):
        path.chmod(0o444)
    folder.chmod(0o555)


def _writable(folder: Path) -> None:
    folder.chmod(0o755)
    for path in folder.rglob("*"):
        path.chmod(0o644)


# --- where the root is ----------------------------------------------------------------------


def test_the_root_is_the_option_then_the_variable_then_the_users_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    both = {CACHE_DIR_ENV: str(tmp_path / "env"), "XDG_CACHE_HOME": str(tmp_path / "xdg")}
    assert cache_root(tmp_path / "option", both) == tmp_path / "option"
    assert cache_root(None, both) == tmp_path / "env"
    assert cache_root(None, {"XDG_CACHE_HOME": str(tmp_path / "xdg")}) == (
        tmp_path / "xdg" / "rcr-sumo"
    )
    # The XDG spec: an empty or relative XDG_CACHE_HOME is ignored.
    for xdg in ({}, {"XDG_CACHE_HOME": ""}, {"XDG_CACHE_HOME": "relative/cache"}):
        assert cache_root(None, xdg) == tmp_path / "home" / ".cache" / "rcr-sumo"
    assert all((tmp_path / f).is_dir() for f in ("option", "env", "xdg/rcr-sumo"))


def test_a_relative_root_is_made_absolute(tmp_path, monkeypatch):
    # Episode workers get the root in their request, and may start in another folder.
    monkeypatch.chdir(tmp_path)
    assert cache_root("here/cache", {}) == tmp_path / "here" / "cache"
    assert cache_root(None, {CACHE_DIR_ENV: "there"}) == tmp_path / "there"


def test_the_tests_never_write_into_the_users_cache(session_cache_root):
    assert os.environ[CACHE_DIR_ENV] == str(session_cache_root)
    assert cache_root() == session_cache_root


def test_a_root_that_cannot_be_made_is_one_clear_error(tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    with pytest.raises(InputError, match=r"cache folder .*a-file/cache \(from --cache-dir\) "):
        cache_root(blocker / "cache")
    with pytest.raises(InputError, match=rf"\(from {CACHE_DIR_ENV}\) cannot be created.*"):
        cache_root(None, {CACHE_DIR_ENV: str(blocker / "cache")})


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_a_read_only_root_is_one_clear_error(tmp_path):
    root = tmp_path / "cache"
    root.mkdir()
    root.chmod(0o555)
    try:
        with pytest.raises(InputError, match="is not writable; give --cache-dir"):
            cache_root(root)
    finally:
        root.chmod(0o755)


# --- what goes there ------------------------------------------------------------------------


def test_the_variable_is_where_the_maps_are_cached(tmp_path, monkeypatch):
    monkeypatch.setenv(CACHE_DIR_ENV, str(tmp_path / "from-env"))
    net_folder = _copy_net("grid", tmp_path / "nets")
    before = _listing(net_folder)
    cached_semantic_map(resolve_net(net_folder), 2.0)
    assert [p.name.endswith(".semantic-2m.npz") for p in (tmp_path / "from-env").iterdir()] == [
        True
    ]
    assert _listing(net_folder) == before


def test_nets_of_one_name_in_two_folders_have_their_own_cache_files(tmp_path):
    grid = resolve_net(_copy_net("grid", tmp_path / "a"))
    edited = resolve_net(_copy_net("grid", tmp_path / "b"))  # the same net, one byte more
    text = gzip.decompress(edited.net_path.read_bytes()) + b"<!-- edited -->\n"
    edited.net_path.write_bytes(gzip.compress(text))
    cache = tmp_path / "cache"
    first = cached_semantic_map(grid, 2.0, cache)
    second = cached_semantic_map(edited, 2.0, cache)
    assert first.metadata["source_digest"] != second.metadata["source_digest"]
    assert len(list(cache.iterdir())) == 2
    stamps = _listing(cache)
    for net, semantic in ((grid, first), (edited, second)):  # each from its own file
        again = cached_semantic_map(net, 2.0, cache)
        assert again.metadata["source_digest"] == semantic.metadata["source_digest"]
    assert _listing(cache) == stamps


def test_the_map_command_takes_cache_dir_and_a_bad_one_is_exit_2(tmp_path, capsys):
    net = str(NETS_DIR / "grid")
    picture = str(tmp_path / "grid.png")
    common = ["map", net, "-o", picture, "--resolution", "2"]
    assert main([*common, "--cache-dir", str(tmp_path / "mine")]) == 0
    assert [p.suffix for p in (tmp_path / "mine").iterdir()] == [".npz"]
    (tmp_path / "a-file").write_text("")
    capsys.readouterr()
    assert main([*common, "--cache-dir", str(tmp_path / "a-file" / "cache")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("rcr-sumo map: error: cache folder ")


@pytest.mark.parametrize("command", ["run", "eval"])
def test_run_and_eval_refuse_a_cache_they_cannot_write_before_any_episode(
    tmp_path, capsys, command
):
    (tmp_path / "a-file").write_text("")
    scenario = tmp_path / "s.toml"
    scenario.write_text(_scenario_text(NETS_DIR / "grid", 5))
    out = tmp_path / "out"
    bad = str(tmp_path / "a-file" / "cache")
    assert main([command, str(scenario), "--cache-dir", bad, "--output", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"rcr-sumo {command}: error: cache folder ")
    assert not list(out.glob("*.mcap*"))


def _scenario_text(net: Path, limit_s: float) -> str:
    # the episode tests' scenario: one sidewalk of the grid town, random traffic
    return SCENARIO.format(name="cached", net=net, seed=1, limit=limit_s, agent=SAME_SIDE)


@pytest.mark.sumo
@pytest.mark.slow
def test_an_episode_runs_on_a_read_only_net_folder(tmp_path):
    """Every cache an episode builds (semantic and instance maps, random traffic, the net
    with the home edge, street geometry) goes to the cache root; nothing into the net's
    folder, which may be read-only (an installed package)."""
    net_folder = _copy_net("grid", tmp_path / "nets")
    scenario = tmp_path / "readonly.toml"
    scenario.write_text(_scenario_text(net_folder, 3))
    cache = tmp_path / "cache"
    before = _listing(net_folder)
    _read_only(net_folder)
    try:
        outcome = run_episode(
            EpisodeRequest(
                str(scenario), output_dir=str(tmp_path / "out"), picture=False,
                cache_dir=str(cache),
            )
        )
    finally:
        _writable(net_folder)
    assert not outcome.crashed and outcome.steps > 0, outcome
    assert _listing(net_folder) == before
    made = sorted(p.name for p in cache.iterdir())
    for kind in (".semantic-0.5m.npz", ".instances-0.5m.npz", ".rou.xml", ".net.xml.gz", ".json"):
        assert sum(name.endswith(kind) for name in made) == 1, (kind, made)
