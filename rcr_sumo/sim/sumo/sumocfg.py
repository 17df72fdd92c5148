"""An episode's town and traffic as a ``.sumocfg`` that plain ``sumo`` and ``sumo-gui`` open.

SUMO writes the file itself (``--save-configuration``) from the very command line an
episode starts it with (:func:`.config.sumo_command`), so the options are the episode's:
step length, seed, pedestrian model, outputs, extra arguments. The net is the scenario's
own (the episode runs on a copy with a far-away home edge for the agent, which would only
shrink the town in the GUI's view), with its polygons (grass, buildings) to be seen. The
files it names are copied beside it, so the folder is complete on its own (a user's own
traffic ``.sumocfg`` is copied too, but not the files that one names). The agent is not in
it: rcr-sumo drives the agent, a configuration file cannot.
"""

from __future__ import annotations

import shutil
from pathlib import Path

from rcr_sumo.errors import InputError
from rcr_sumo.files import atomic_write
from rcr_sumo.maps.nets import NetFiles
from rcr_sumo.sim.sumo.config import SumoConfig, sumo_command
from rcr_sumo.sim.sumo.traffic import TrafficFiles
from rcr_sumo.sumo_tools import run_program


def save_sumocfg(
    path: Path, net: NetFiles, traffic: TrafficFiles, config: SumoConfig
) -> list[Path]:
    """Write ``path`` (a .sumocfg) and copy the files it names into its folder; returns the
    copies. Each file appears only whole (written beside, then renamed)."""
    path = Path(path)
    folder = path.parent
    folder.mkdir(parents=True, exist_ok=True)
    sources = [net.net_path, *([net.poly_path] if net.poly_path else []), *traffic.route_paths]
    if traffic.sumocfg is not None:
        sources.append(traffic.sumocfg)
    copies = [_copy_into(folder.resolve(), Path(source)) for source in sources]
    net_copy, *rest = copies
    poly_copy = rest.pop(0) if net.poly_path else None
    routes = tuple(rest[: len(traffic.route_paths)])
    own = TrafficFiles(routes, rest[-1] if traffic.sumocfg is not None else None)
    outputs_prefix = folder / path.stem if config.outputs else None
    command = sumo_command(net_copy, own, config, outputs_prefix)
    if poly_copy is not None:
        command += ["--additional-files", str(poly_copy)]
    partial = folder.resolve() / f".{path.name}.partial"
    try:
        run_program(
            # the files it names are written relative to the .sumocfg: the folder can move
            [*command, "--save-configuration", str(partial),
             "--save-configuration.relative", "true"],
            what="writing the .sumocfg",
            cwd=folder, error_type=InputError,
        )
        with atomic_write(path, "w") as stream:
            stream.write(partial.read_text(encoding="utf-8"))
    finally:
        partial.unlink(missing_ok=True)
    return copies


def _copy_into(folder: Path, source: Path) -> Path:
    """``source`` copied into ``folder`` under its own name (itself if it is there already)."""
    target = folder / source.name
    if target.resolve() == source.resolve():
        return target
    with atomic_write(target, "wb") as stream, source.open("rb") as original:
        shutil.copyfileobj(original, stream)
    return target
