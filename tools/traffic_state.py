"""Whether a scenario's random traffic flows or jams: SUMO alone, no agent, per demand.

    python tools/traffic_state.py --scenario scenarios/village.toml --periods 1 2 3 4
    python tools/traffic_state.py --scenario scenarios/downtown.toml --periods 1 4 --duration 900

For each period (one vehicle every ``period_s`` on average, randomTrips ``-p``; the rest of
the scenario's ``[traffic]`` as it is) the traffic is generated as an episode would generate
it and stepped by the ``sumo`` binary alone (``rcr_sumo.sim.sumo.traffic_flow``). Printed
per period and window of the run: the vehicles inserted and arrived in it, the vehicles
running, the share of them halting (SUMO: slower than 0.1 m/s) and their mean speed
(averaged over the window's steps), the vehicles still waiting to be inserted, the
teleports so far (SUMO removes a vehicle stuck for 300 s and puts it back further on), and
whether the net carried the window's demand (``FlowWindow.carried``). A demand the net can
carry keeps the running vehicles level; one it cannot fills the net until nothing moves.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO_ROOT))

from rcr_sumo.errors import RcrError  # noqa: E402
from rcr_sumo.scenario.load import load_scenario  # noqa: E402
from rcr_sumo.sim.sumo.traffic import random_traffic  # noqa: E402
from rcr_sumo.sim.sumo.traffic_flow import traffic_flow  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", required=True, help="a scenario with [traffic] kind = random")
    parser.add_argument("--periods", type=float, nargs="+", required=True,
                        help="seconds between vehicles (randomTrips -p), one run each")
    parser.add_argument("--duration", type=float, default=600.0, help="simulated seconds")
    parser.add_argument("--window", type=float, default=150.0, help="seconds per window")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    try:
        scenario = load_scenario(args.scenario)
        if scenario.traffic.random is None:
            raise RcrError(f"{args.scenario}: its traffic is not random")
        net = scenario.net.net_path
        with tempfile.TemporaryDirectory() as tmp:
            configs = [dataclasses.replace(scenario.traffic.random, period_s=p)
                       for p in args.periods]
            routes = [random_traffic(net, tmp, c).route_paths for c in configs]
            with ThreadPoolExecutor(args.workers) as pool:
                runs = list(pool.map(
                    lambda r: traffic_flow(net, r, args.duration, scenario.step_length_s,
                                           args.window),
                    routes,
                ))
    except RcrError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(f"{scenario.name}: SUMO alone, {args.duration:g} s, {args.window:g} s windows")
    print("| period [s] | window [s] | inserted | arrived | running | halting "
          "| mean speed [m/s] | waiting to insert | teleports | carried |")
    print("|---:|---|---:|---:|---:|---:|---:|---:|---:|---|")
    for period, windows in zip(args.periods, runs, strict=True):
        for w in windows:
            print(f"| {period:g} | {w.from_s:g}-{w.to_s:g} | {w.inserted} | {w.arrived} "
                  f"| {w.running:.0f} | {100 * w.halting_share:.0f}% | {w.mean_speed_mps:.2f} "
                  f"| {w.waiting_to_insert} | {w.teleports} | {'yes' if w.carried else 'no'} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
