"""Whether a scenario's random traffic flows or jams: SUMO alone, no agent, per demand.

    python tools/traffic_state.py --scenario scenarios/village.toml --periods 1 2 3 4
    python tools/traffic_state.py --scenario scenarios/downtown.toml --periods 1 3 --duration 900

For each period (one vehicle every ``period_s`` on average, randomTrips ``-p``; the rest of
the scenario's ``[traffic]`` as it is) the traffic is generated as an episode would generate
it and stepped by the ``sumo`` binary alone with its summary output. Printed per period and
window of the run: the vehicles inserted and arrived in it, the vehicles running, the
share of them halting (SUMO: slower than 0.1 m/s) and their mean speed (averaged over the
window's steps), the vehicles still waiting to be inserted, and the teleports so far
(SUMO removes a vehicle stuck for 300 s and puts it back further on). A demand the net can
carry keeps the halting share level and inserts every vehicle on time; one it cannot keeps
filling the net until nothing moves.
"""

from __future__ import annotations

import argparse
import dataclasses
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO_ROOT))

from rcr_sumo.errors import RcrError  # noqa: E402
from rcr_sumo.scenario.load import load_scenario  # noqa: E402
from rcr_sumo.sim.sumo.traffic import random_traffic  # noqa: E402
from rcr_sumo.sumo_tools import binary  # noqa: E402

WINDOW_S = 150.0  # the summary is averaged over windows this long


def window_rows(summary_xml: Path, window_s: float = WINDOW_S) -> list[dict[str, float]]:
    """Per window of the run: the vehicles inserted and arrived in it, and the running
    vehicles, their halting share and their mean speed averaged over its steps."""
    windows: dict[int, list[ET.Element]] = {}
    for step in ET.parse(summary_xml).getroot().iter("step"):
        windows.setdefault(int(float(step.get("time")) // window_s), []).append(step)
    rows, inserted, arrived = [], 0, 0
    for index in sorted(windows):
        steps = windows[index]
        running = [int(x.get("running")) for x in steps]
        halting = [int(x.get("halting")) for x in steps]
        rows.append({
            "from_s": index * window_s,
            "to_s": (index + 1) * window_s,
            "inserted": int(steps[-1].get("inserted")) - inserted,
            "arrived": int(steps[-1].get("arrived")) - arrived,
            "running": sum(running) / len(steps),
            "halting_share": sum(halting) / max(sum(running), 1),
            "mean_speed_mps": sum(float(x.get("meanSpeed")) for x in steps) / len(steps),
            "waiting_to_insert": int(steps[-1].get("waiting")),
            "teleports": int(steps[-1].get("teleports")),
        })
        inserted, arrived = int(steps[-1].get("inserted")), int(steps[-1].get("arrived"))
    return rows


def run_alone(net: Path, routes: Path, duration_s: float, step_s: float, out: Path) -> Path:
    summary = out / f"{routes.stem}.summary.xml"
    args = [
        str(binary("sumo")), "-n", str(net), "-r", str(routes),
        "--end", f"{duration_s:g}", "--step-length", f"{step_s:g}",
        "--no-step-log", "true", "--no-warnings", "true",
        "--summary-output", str(summary),
    ]
    subprocess.run(args, check=True, capture_output=True)
    return summary


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", required=True, help="a scenario with [traffic] kind = random")
    parser.add_argument("--periods", type=float, nargs="+", required=True,
                        help="seconds between vehicles (randomTrips -p), one run each")
    parser.add_argument("--duration", type=float, default=600.0, help="simulated seconds")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    try:
        scenario = load_scenario(args.scenario)
        if scenario.traffic.random is None:
            raise RcrError(f"{args.scenario}: its traffic is not random")
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp)
            base = scenario.traffic.random
            configs = [dataclasses.replace(base, period_s=p) for p in args.periods]
            net = scenario.net.net_path
            routes = [random_traffic(net, out, c).route_paths[0] for c in configs]
            step_s = scenario.step_length_s
            with ThreadPoolExecutor(args.workers) as pool:
                summaries = list(pool.map(
                    lambda r: run_alone(net, r, args.duration, step_s, out),
                    routes,
                ))
            print(f"{scenario.name}: SUMO alone, {args.duration:g} s, {WINDOW_S:g} s windows")
            print("| period [s] | window [s] | inserted | arrived | running | halting "
                  "| mean speed [m/s] | waiting to insert | teleports |")
            print("|---:|---|---:|---:|---:|---:|---:|---:|---:|")
            for period, summary in zip(args.periods, summaries, strict=True):
                for row in window_rows(summary):
                    print(f"| {period:g} | {row['from_s']:g}-{row['to_s']:g} "
                          f"| {row['inserted']} | {row['arrived']} | {row['running']:.0f} "
                          f"| {100 * row['halting_share']:.0f}% | {row['mean_speed_mps']:.2f} "
                          f"| {row['waiting_to_insert']} | {row['teleports']} |")
    except (RcrError, subprocess.CalledProcessError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
