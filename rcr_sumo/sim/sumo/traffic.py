"""Background traffic for a SUMO episode: random trips by seed, or the user's own files.

:func:`random_traffic` runs SUMO's ``tools/randomTrips.py`` (``--validate`` routes every trip
with duarouter and drops the unroutable ones). The same net, seed, period and end time give
the same vehicles, departures and routes (only the generator's timestamp comment differs),
so a scenario's traffic is reproducible from its seed alone.
"""

from __future__ import annotations

import hashlib
import os
import re
from dataclasses import dataclass
from pathlib import Path

from rcr_sumo.errors import (
    InputError,
    SimulationError,
    require,
    require_arguments,
    require_finite,
    require_integer,
    require_non_negative,
    require_positive,
)
from rcr_sumo.sumo_tools import run_program, tool_script


@dataclass(frozen=True)
class TrafficConfig:
    """randomTrips' knobs: one vehicle every ``period_s`` from ``begin_s`` to ``end_s``."""

    seed: int = 0  # randomTrips --seed: the same seed, the same vehicles
    period_s: float = 1.0  # one vehicle every period_s on average (randomTrips -p)
    begin_s: float = 0.0  # first departure
    end_s: float = 3600.0  # last departure
    vehicle_class: str = "passenger"  # the vehicles' SUMO class
    # prefer trips starting/ending at the net's fringe (randomTrips --fringe-factor)
    fringe_factor: float = 1.0
    # trips shorter than this are dropped (randomTrips --min-distance)
    min_distance_m: float = 0.0
    extra_args: tuple[str, ...] = ()  # more randomTrips options, after rcr-sumo's own

    def __post_init__(self) -> None:
        require_integer(self, "seed")
        require_positive(self, "period_s")
        require_non_negative(self, "begin_s", "min_distance_m")
        require_positive(self, "end_s")
        require(self, "end_s", self.end_s > self.begin_s, f"after begin_s ({self.begin_s})")
        require_finite(self, "fringe_factor")
        require(self, "fringe_factor", self.fringe_factor >= 1, "a number >= 1")
        vehicle_class = r"[a-z][a-z0-9_]*"
        ok = isinstance(self.vehicle_class, str) and re.fullmatch(vehicle_class, self.vehicle_class)
        require(self, "vehicle_class", bool(ok), "a SUMO vehicle class (passenger, bus, ...)")
        require_arguments(self, "extra_args")

    def file_stem(self) -> str:
        """A name that differs whenever the generated traffic would."""
        key = repr(
            (self.seed, self.period_s, self.begin_s, self.end_s, self.vehicle_class,
             self.fringe_factor, self.min_distance_m, self.extra_args)
        )
        digest = hashlib.sha256(key.encode()).hexdigest()[:8]
        return f"traffic-s{self.seed}-p{self.period_s:g}-{digest}"


@dataclass(frozen=True)
class TrafficFiles:
    """What SUMO loads for traffic: route files and/or a ``.sumocfg`` (its net is replaced)."""

    route_paths: tuple[Path, ...] = ()
    sumocfg: Path | None = None

    def __post_init__(self) -> None:
        for path in (*self.route_paths, *([self.sumocfg] if self.sumocfg else [])):
            if not Path(path).is_file():
                raise InputError(f"traffic file {path} does not exist")


def random_traffic(
    net_path: str | Path, out_dir: str | Path, config: TrafficConfig
) -> TrafficFiles:
    """Generate (or reuse) the random traffic of ``config`` for ``net_path`` in ``out_dir``.

    The file name holds the config's digest and the net's, so a file in ``out_dir`` is
    reused only for the same net and settings.
    """
    net_path = Path(net_path).resolve()  # randomTrips runs in out_dir
    if not net_path.is_file():
        raise InputError(f"net file {net_path} does not exist")
    out_dir = Path(out_dir).resolve()
    out_dir.mkdir(parents=True, exist_ok=True)
    net_digest = hashlib.sha256(net_path.read_bytes()).hexdigest()[:8]
    stem = f"{config.file_stem()}-net{net_digest}"
    routes = out_dir / f"{stem}.rou.xml"
    if not routes.is_file():
        _run_random_trips(net_path, out_dir, stem, config)
    return TrafficFiles(route_paths=(routes,))


def _run_random_trips(net_path: Path, out_dir: Path, stem: str, config: TrafficConfig) -> None:
    # write under a process-unique name, then rename: parallel workers may share out_dir
    partial = f"{stem}.{os.getpid()}"
    trips = out_dir / f"{partial}.trips.xml"
    routes = out_dir / f"{partial}.rou.xml"
    args = [
        tool_script("randomTrips.py"),
        "-n", net_path,
        "-o", trips,
        "-r", routes,
        "-b", f"{config.begin_s:g}",
        "-e", f"{config.end_s:g}",
        "-p", f"{config.period_s:g}",
        "--seed", str(config.seed),
        "--vehicle-class", config.vehicle_class,
        "--fringe-factor", f"{config.fringe_factor:g}",
        "--min-distance", f"{config.min_distance_m:g}",
        "--validate",
        *config.extra_args,
    ]
    try:
        run_program(args, error_type=SimulationError, what="generating random traffic", cwd=out_dir)
        if not routes.is_file():
            raise SimulationError(f"randomTrips wrote no routes for {net_path}")
        os.replace(routes, out_dir / f"{stem}.rou.xml")
    finally:
        for leftover in out_dir.glob(f"{partial}*"):
            leftover.unlink(missing_ok=True)


def user_traffic(path: str | Path) -> TrafficFiles:
    """The user's own traffic: a route file (``.rou.xml``, ``.xml``) or a ``.sumocfg``."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"traffic file {path} does not exist")
    if path.suffix == ".sumocfg":
        return TrafficFiles(sumocfg=path)
    if path.name.endswith((".xml", ".xml.gz")):
        return TrafficFiles(route_paths=(path,))
    raise InputError(f"{path}: give a SUMO route file (.rou.xml) or a .sumocfg")


def vehicle_count(routes_path: str | Path) -> int:
    """How many vehicles a route file defines (``<vehicle`` and ``<trip`` elements)."""
    text = Path(routes_path).read_text()
    return len(re.findall(r"<(?:vehicle|trip)\s", text))
