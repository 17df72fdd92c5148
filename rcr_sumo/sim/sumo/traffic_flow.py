"""Whether a net carries its traffic: SUMO alone, no agent, read window by window.

Random traffic inserts a vehicle every ``period_s`` wherever randomTrips puts it; a net
carries that demand when the vehicles leave it about as fast as they come, and it does not
when they pile up until nothing moves (SUMO then teleports vehicles stuck for 300 s). The
shipped scenarios' demand is chosen with this (``tools/traffic_state.py``).
"""

from __future__ import annotations

import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from rcr_sumo.errors import SimulationError
from rcr_sumo.sumo_tools import run_program


@dataclass(frozen=True)
class FlowWindow:
    """One window of the run: vehicles inserted and arrived in it; the running vehicles,
    the share of them halting (SUMO: slower than 0.1 m/s) and their mean speed, averaged
    over its steps; the vehicles still waiting to be inserted and the teleports so far at
    its end."""

    from_s: float
    to_s: float
    inserted: int
    arrived: int
    running: float
    halting_share: float
    mean_speed_mps: float
    waiting_to_insert: int
    teleports: int

    @property
    def carried(self) -> bool:
        """Whether the net kept up with the demand in this window: at least 80% as many
        vehicles arrived as were inserted, and none was stuck long enough to teleport."""
        return self.arrived >= 0.8 * self.inserted and self.teleports == 0


def flow_windows(summary_xml: str | Path, window_s: float) -> list[FlowWindow]:
    """SUMO's summary output (``--summary-output``) read in windows of ``window_s``."""
    windows: dict[int, list[ET.Element]] = {}
    for step in ET.parse(summary_xml).getroot().iter("step"):
        windows.setdefault(int(float(step.get("time")) // window_s), []).append(step)
    rows, inserted, arrived = [], 0, 0
    for index in sorted(windows):
        steps = windows[index]
        last = steps[-1]
        running = sum(int(x.get("running")) for x in steps)
        halting = sum(int(x.get("halting")) for x in steps)
        rows.append(
            FlowWindow(
                from_s=index * window_s,
                to_s=(index + 1) * window_s,
                inserted=int(last.get("inserted")) - inserted,
                arrived=int(last.get("arrived")) - arrived,
                running=running / len(steps),
                halting_share=halting / running if running else 0.0,
                mean_speed_mps=sum(float(x.get("meanSpeed")) for x in steps) / len(steps),
                waiting_to_insert=int(last.get("waiting")),
                teleports=int(last.get("teleports")),
            )
        )
        inserted, arrived = int(last.get("inserted")), int(last.get("arrived"))
    return rows


def traffic_flow(
    net_path: str | Path,
    route_paths: tuple[str | Path, ...],
    duration_s: float,
    step_length_s: float,
    window_s: float = 150.0,
) -> list[FlowWindow]:
    """Step the routes on the net with the ``sumo`` binary alone for ``duration_s`` and
    read its summary in windows of ``window_s``."""
    with tempfile.TemporaryDirectory(prefix="rcr-flow-") as tmp:
        summary = Path(tmp) / "summary.xml"
        args = [
            "sumo",
            "-n", net_path,
            "-r", ",".join(str(p) for p in route_paths),
            "--end", f"{duration_s:g}",
            "--step-length", f"{step_length_s:g}",
            "--no-step-log", "true",
            "--no-warnings", "true",
            "--summary-output", summary,
        ]  # fmt: skip
        run_program(args, error_type=SimulationError, what=f"stepping the traffic of {net_path}")
        return flow_windows(summary, window_s)
