"""Benchmark one relaxation: decision + rebuild + replan (issue 5; not a timed test).

    python tools/bench_relaxation.py --net downtown --resolution 0.5 --pairs 30 \
        --relaxations 50 --seed 0 --profile --episodes 5 --max-steps 4000

On one town at full map knowledge, for random sidewalk start/goal pairs whose
sidewalks-only task (``F goal & G(!road & !crosswalk & !grass)``) has no plan or a plan
failing Eq. 2 (so relaxation triggers), a :class:`RelaxationPolicy` relaxes as the navigator
would: up to ``--relaxations`` times per pair, while the trigger keeps firing. Each
relaxation is timed as

- (a) the *decision*: ``RelaxationPolicy.revise`` (trigger, candidate collection over every
  constrained region of the map, Eqs. 3-5 scoring and sort, the rewrite); and its parts:
  collection, scoring, rewrite, timed on their own just before;
- (b) the *rebuild*: ``to_buchi`` of the relaxed task as the navigator calls it (a cache miss
  for a new formula), next to the uncached ``translate`` and a cached ``to_buchi`` hit;
- (c) the *replan*, as ``Navigator._replan`` does it with regions cached: transition system
  (goal) + product search (``plan_task``) + ``corridor_regions`` + ``plan_global_path``;
- (d) the *whole*: (a) + (b) + (c) as run.

References in the same run: one plain full-grid scipy Dijkstra (as tools/bench_planning.py)
from the same starts, and the sidewalks-only replan of the same pairs.

``--profile`` reruns the relaxation chains under cProfile; ``--episodes`` runs whole
navigator episodes (reactive policy, kinematic world, full sensing).
"""

from __future__ import annotations

import argparse
import cProfile
import io
import math
import pstats
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np
from scipy.sparse.csgraph import dijkstra

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_planning import full_grid_graph, sidewalk_pairs  # noqa: E402

from rcr_sumo.errors import PlanningError  # noqa: E402
from rcr_sumo.ltl import FALSE, parse, to_buchi, to_nnf, translate  # noqa: E402  # noqa: E402
from rcr_sumo.ltl import buchi as buchi_module  # noqa: E402
from rcr_sumo.ltl.syntax import conj, disj, neg, prop  # noqa: E402
from rcr_sumo.maps.nets import resolve_net  # noqa: E402
from rcr_sumo.maps.rasterise import cached_semantic_map  # noqa: E402
from rcr_sumo.maps.semantic_map import Label  # noqa: E402
from rcr_sumo.navigator import Navigator, NavigatorConfig, PlanContext  # noqa: E402
from rcr_sumo.planning.global_path import CostMapConfig, plan_global_path  # noqa: E402
from rcr_sumo.planning.task_plan import corridor_regions, plan_task  # noqa: E402
from rcr_sumo.regions.growing import RegionGrower, split_instances  # noqa: E402
from rcr_sumo.regions.transition_system import build_transition_system  # noqa: E402
from rcr_sumo.relaxation.config import RelaxationConfig  # noqa: E402
from rcr_sumo.relaxation.policies import (  # noqa: E402
    CANDIDATES_KEPT_IN_LOG,
    RelaxationPolicy,
    planned_distance_m,
)
from rcr_sumo.relaxation.rewrite import (  # noqa: E402
    _has_mixed_polarity,
    _rewrite_negative,
    fold_constants,
    negative_occurrences,
    relax_region,
)
from rcr_sumo.relaxation.scores import Candidate, ScoredCandidate, Scoring  # noqa: E402
from rcr_sumo.sim.interface import Pose  # noqa: E402
from rcr_sumo.sim.kinematic import KinematicWorld  # noqa: E402
from rcr_sumo.sim.perception import SensorConfig  # noqa: E402

SIDEWALKS_ONLY = "F goal & G(!road & !crosswalk & !grass)"


class VectorisedPolicy(RelaxationPolicy):
    """The proposed fix (same choice): candidates cached per region map, numpy scoring.

    Only the best ``CANDIDATES_KEPT_IN_LOG`` get a :class:`ScoredCandidate` (the log keeps no
    more); ties are broken by region name as in ``score_candidates``.
    """

    def _table(self, region_map):
        table = getattr(self, "_cached_table", None)
        if table is None or table[0] is not region_map:
            regions = region_map.regions
            rows = [i for i, r in enumerate(regions) if r.class_name in self._classes]
            cands = [
                Candidate(regions[i].name, regions[i].class_name, regions[i].centre_xy_m)
                for i in rows
            ]
            names = np.array([c.region for c in cands])
            centres = np.array([c.centre_xy_m for c in cands], float).reshape(-1, 2)
            s_c = np.array([self.config.commonsense.score(c.label) for c in cands], float)
            table = (region_map, cands, names, centres, s_c)
            self._cached_table = table
        return table

    def _candidates(self, ts):
        _, cands, names, _, _ = self._table(ts.region_map)
        keep = ~np.isin(names, self.relaxed) if self.relaxed else np.ones(len(cands), bool)
        self._keep = keep
        return [c for c, k in zip(cands, keep, strict=True) if k]

    def _choose(self, candidates, goal_xy_m):
        if self.config.method == "random":
            return super()._choose(candidates, goal_xy_m)
        _, cands, names, centres, s_c = self._cached_table
        keep = self._keep
        names, centres, s_c = names[keep], centres[keep], s_c[keep]
        d_m = np.abs(centres[:, 0] - goal_xy_m[0]) + np.abs(centres[:, 1] - goal_xy_m[1])
        s_d = 1.0 - d_m / (2.0 * self.map_size_m)
        s_s = self._weight * s_d + s_c
        rank = {Scoring.COMBINED: s_s, Scoring.DISTANCE_ONLY: s_d, Scoring.COMMONSENSE_ONLY: s_c}[
            self.config.scoring
        ]
        k = min(CANDIDATES_KEPT_IN_LOG, len(rank))
        top = np.argpartition(-rank, k - 1)[:k] if k < len(rank) else np.arange(len(rank))
        # exact order among the top k (and ties at the k-th score) by (-rank, name)
        cutoff = rank[top].min()
        top = np.flatnonzero(rank >= cutoff)
        top = top[np.lexsort((names[top], -rank[top]))][:k]
        scored = [
            ScoredCandidate(
                candidates[i],
                float(d_m[i]),
                float(s_d[i]),
                float(s_c[i]),
                float(s_s[i]),
                float(rank[i]),
            )
            for i in top
        ]
        return scored[0].candidate, scored


class FrontierPolicy(VectorisedPolicy):
    """An alternative (not the paper's): candidates only on the frontier of what the agent
    can reach under the current task (constrained regions touching the regions reachable from
    the agent's region through allowed or relaxed regions), scored by Eqs. 3-5 as usual."""

    def revise(self, context):
        self._start = context.start_region
        return super().revise(context)

    def _candidates(self, ts):
        _, cands, names, _, _ = self._table(ts.region_map)
        region_map = ts.region_map
        regions = region_map.regions
        relaxed = set(self.relaxed)
        index = region_map.index_of_name
        start = index[self._start]
        seen = {start}
        stack = [start]
        frontier = set()
        while stack:
            i = stack.pop()
            neighbours, _ = ts.successor_indices(i)
            for j in neighbours:
                if j in seen:
                    continue
                region = regions[j]
                if region.class_name in self._classes and region.name not in relaxed:
                    frontier.add(region.name)
                    continue
                seen.add(j)
                stack.append(j)
        keep = np.isin(names, list(frontier))
        self._keep = keep
        return [c for c, k in zip(cands, keep, strict=True) if k]


TEMPORAL_OPS = frozenset({"X", "F", "G", "U", "R", "W"})


def _is_state_formula(node) -> bool:
    stack = [node]
    while stack:
        n = stack.pop()
        if n.op in TEMPORAL_OPS:
            return False
        stack.extend(n.args)
    return True


def relax_regions_linear(task, relaxed):
    """Prototype of the proposed rewrite: ``task`` with all regions ``relaxed``
    ({label: names}) allowed at once, guards linear in their number.

    Each state sub-formula psi at positive polarity in which a relaxed class occurs
    negatively becomes ``psi | OR_c ((r1 | r2 ..) & psi[negative c := false])`` instead of
    ``psi[negative c := c & !r1 & !r2 ..]`` (whose DNF multiplies across classes). Both
    agree on every letter a transition system produces (one class and one region name per
    region; a region's name implies its class). Negative-polarity state sub-formulas (left
    of ``->``) keep the per-region rewrite.
    """
    names = {n: FALSE for ns in relaxed.values() for n in ns}
    task = _rewrite_negative(task, names) if names else task  # a task that forbade the region
    labels = {c: tuple(ns) for c, ns in relaxed.items() if ns}
    if _has_mixed_polarity(task, labels):
        task = to_nnf(task)

    def nested(node):
        out = neg(node)
        for c, ns in labels.items():
            for n in ns:
                out = relax_region(out, n, c)
        return out.args[0] if out.op == "!" else fold_constants(neg(out))

    def rewrite(node, positive):
        if _is_state_formula(node):
            if not positive:
                return nested(node)
            negative = negative_occurrences(node)
            hit = [c for c in labels if c in negative]
            if not hit:
                return node
            extra = [
                conj(disj(*map(prop, labels[c])), _rewrite_negative(node, {c: FALSE})) for c in hit
            ]
            return disj(node, *extra)
        if node.op == "!":
            args = (rewrite(node.args[0], not positive),)
        elif node.op == "->":
            args = (rewrite(node.args[0], not positive), rewrite(node.args[1], positive))
        else:
            args = tuple(rewrite(a, positive) for a in node.args)
        return node if args == node.args else type(node)(node.op, args)

    return fold_constants(rewrite(task, True))


class LinearPolicy(VectorisedPolicy):
    """Vectorised choice (same regions as the paper's policy) + the linear rewrite,
    rebuilt from the original task each time."""

    def revise(self, context):
        out = super().revise(context)
        if out is None:
            return None
        by_label: dict[str, list[str]] = {}
        for decision in self.decisions:
            by_label.setdefault(decision.chosen.label, []).append(decision.chosen.region)
        return relax_regions_linear(self.original_task, by_label)


VARIANTS = {
    "paper": RelaxationPolicy,
    "vectorised": VectorisedPolicy,
    "linear": LinearPolicy,
    "frontier": FrontierPolicy,
}
COST_MAP = CostMapConfig()
TARGET_MS = 100.0


def parse_args(argv=None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--net", default="downtown")
    parser.add_argument("--resolution", type=float, default=0.5, help="cell size [m]")
    parser.add_argument("--pairs", type=int, default=30, help="pairs that trigger relaxation")
    parser.add_argument("--relaxations", type=int, default=50, help="at most, per pair")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--min-distance", type=float, default=150.0, help="start-goal [m]")
    parser.add_argument("--profile", action="store_true", help="cProfile the chains")
    parser.add_argument("--episodes", type=int, default=0, help="navigator episodes to run")
    parser.add_argument("--max-steps", type=int, default=4000)
    parser.add_argument(
        "--variants",
        default="paper,vectorised,linear,frontier",
        help="policies to time: paper (RelaxationPolicy), vectorised, linear, frontier",
    )
    parser.add_argument("--episode-variants", default="paper")
    parser.add_argument(
        "--episode-max-distance",
        type=float,
        default=300.0,
        help="start-goal at most [m], so 4000 steps can reach it",
    )
    return parser.parse_args(argv)


def pct(samples_s) -> str:
    """'p50 | p95' in ms."""
    if len(samples_s) == 0:
        return "- | -"
    values = np.asarray(samples_s) * 1e3
    return f"{np.percentile(values, 50):.1f} | {np.percentile(values, 95):.1f}"


def timed(fn, *args, **kwargs):
    t0 = time.perf_counter()
    out = fn(*args, **kwargs)
    return out, time.perf_counter() - t0


def replan(region_map, buchi, start_xy, goal_xy):
    """The navigator's task replan with regions cached: TS, search, corridor, grid path."""
    ts = build_transition_system(region_map, goal_xy)
    start = ts.region_at(*start_xy, COST_MAP.start_snap_m)
    t1 = time.perf_counter()
    plan = plan_task(ts, buchi, start)
    t2 = time.perf_counter()
    path = None
    if plan.found:
        corridor = corridor_regions(ts, buchi, plan)
        goal = goal_xy if plan.regions and plan.regions[-1] == ts.goal_region else None
        path = plan_global_path(ts, plan.waypoints, corridor, start_xy, goal, COST_MAP)
    t3 = time.perf_counter()
    return ts, start, plan, path, (t2 - t1, t3 - t2)


def context_of(task, ts, start, plan, path, start_xy, goal_xy):
    return PlanContext(task, plan, ts, start, path if plan.found else None, start_xy, goal_xy, 0.0)


def relaxation_chains(
    region_map, pairs_iter, wanted, max_relaxations, map_size_m, stats, policy_class
):
    """Relax along each triggering pair; fill ``stats`` with per-relaxation samples."""
    base = parse(SIDEWALKS_ONLY)
    base_buchi = to_buchi(base)
    chains = []
    tried = 0
    for start_xy, goal_xy in pairs_iter:
        if len(chains) >= wanted:
            break
        tried += 1
        try:
            t0 = time.perf_counter()
            ts, start, plan, path, _ = replan(region_map, base_buchi, start_xy, goal_xy)
            stats["sidewalk replan"].append(time.perf_counter() - t0)
        except PlanningError:
            continue
        policy = policy_class(
            RelaxationConfig(max_relaxations=max(50, max_relaxations)), base, map_size_m
        )
        task = base
        context = context_of(task, ts, start, plan, path, start_xy, goal_xy)
        if not policy.triggered(planned_d(context), manhattan(start_xy, goal_xy)):
            stats["no trigger"].append(1)
            continue
        chain = []
        for k in range(1, max_relaxations + 1):
            # the decision's parts on their own (the policy's state is untouched)
            policy._start = context.start_region  # FrontierPolicy reads it in _candidates
            if hasattr(policy, "_candidate_rows"):  # the proposed patch: rows of a table
                candidates, t_collect = timed(policy._candidate_rows, ts.region_map)
            else:
                candidates, t_collect = timed(lambda p=policy, t=ts: list(p._candidates(t)))
            (chosen, _), t_score = timed(policy._choose, candidates, goal_xy)
            _, t_rewrite = timed(relax_region, task, chosen.region, chosen.label)
            # the real thing, as the navigator runs it
            t0 = time.perf_counter()
            relaxed = policy.revise(context)
            t1 = time.perf_counter()
            if relaxed is None:
                break
            buchi = to_buchi(relaxed)
            t2 = time.perf_counter()
            ts, start, plan, path, (t_search, t_path) = replan(region_map, buchi, start_xy, goal_xy)
            t3 = time.perf_counter()
            _, t_hit = timed(to_buchi, relaxed)
            fresh, t_translate = timed(translate, relaxed)
            decision = policy.decisions[-1]
            trials = decision.chosen != chosen  # a plan existed: the first that shortens it
            chosen = decision.chosen
            task = relaxed
            context = context_of(task, ts, start, plan, path, start_xy, goal_xy)
            sample = {
                "k": k,
                "candidates": len(candidates),
                "collect": t_collect,
                "score": t_score,
                "rewrite": t_rewrite,
                "decision": t1 - t0,
                "to_buchi": t2 - t1,
                "to_buchi hit": t_hit,
                "translate": t_translate,
                "replan": t3 - t2,
                "search": t_search,
                "path": t_path,
                "whole": t3 - t0,
                "states": len(fresh.states),
                "edges": len(fresh.edges),
                "guard cubes": max(len(e.guard.cubes) for e in fresh.edges),
                "expanded": plan.expanded_states,
                "label": chosen.label,
                "chosen": chosen.region,
                "trials": trials,
                "found": plan.found and path is not None and path.found,
                "task chars": len(str(relaxed)),
            }
            chain.append(sample)
        chains.append((start_xy, goal_xy, chain, context))
    return chains, tried


def clear_buchi_caches():
    for name in ("_translate_formula", "_translate_normal_form"):
        cached = getattr(buchi_module, name, None)
        if hasattr(cached, "cache_clear"):
            cached.cache_clear()


def planned_d(context):
    return planned_distance_m(context)


def manhattan(a, b):
    return abs(a[0] - b[0]) + abs(a[1] - b[1])


def endless_pairs(smap, rng, min_distance):
    while True:
        yield from sidewalk_pairs(smap, rng, 50, min_distance)


def episode_distances(world):
    """Distance walked per label of the cell under the agent at the end of each step."""
    xy = np.array([(p.x_m, p.y_m) for p in world.trace])
    steps = np.hypot(*np.diff(xy, axis=0).T)
    by_label = Counter()
    for length, label in zip(steps, world.visited_labels[1:], strict=True):
        by_label[Label(label).name.lower()] += float(length)
    return by_label


def episode_pairs(smap, rng, count, min_distance, max_distance):
    pairs = []
    for start_xy, goal_xy in endless_pairs(smap, rng, min_distance):
        if math.dist(start_xy, goal_xy) <= max_distance:
            pairs.append((start_xy, goal_xy))
            if len(pairs) == count:
                return pairs


def run_episodes(
    smap, instances, rng, count, max_steps, min_distance, max_distance, policy_class, name
):
    print(
        f"\n### Navigator episodes (policy `{name}`, kinematic world, full sensing, "
        f"at most {max_steps} steps)\n"
    )
    print(
        "| # | straight / Manhattan [m] | status | steps | relaxations (labels) | walked [m] | "
        "sidewalk / crosswalk / road / grass [m] | wall per step p50 / max [ms] | "
        "episode wall [s] |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    config = NavigatorConfig(sensor=SensorConfig(full=True))
    pairs = episode_pairs(smap, rng, count, min_distance, max_distance)
    for index, (start_xy, goal_xy) in enumerate(pairs):
        base = parse(SIDEWALKS_ONLY)
        policy = policy_class(RelaxationConfig(), base, max(smap.size_m))
        world = KinematicWorld(smap, Pose(start_xy[0], start_xy[1], 0.0))
        navigator = Navigator(
            world, policy.initial_task(), goal_xy, config, policy=policy, ground_instances=instances
        )
        step_times = []
        status = None
        t_start = time.perf_counter()
        for _ in range(max_steps):
            t0 = time.perf_counter()
            report = navigator.step()
            step_times.append(time.perf_counter() - t0)
            if report.status.value != "running":
                status = report.status.value
                break
        wall = time.perf_counter() - t_start
        status = status or "timeout"
        dist = episode_distances(world)
        labels = Counter(d.chosen.label for d in policy.decisions)
        relaxed = ", ".join(f"{n} {lab}" for lab, n in sorted(labels.items())) or "none"
        counts = [d.candidate_count for d in policy.decisions]
        times = np.asarray(step_times) * 1e3
        straight = math.dist(start_xy, goal_xy)
        print(
            f"| {index} | {straight:.0f} / {manhattan(start_xy, goal_xy):.0f} | {status} | "
            f"{len(step_times)} | {len(policy.decisions)}: {relaxed} | {sum(dist.values()):.0f} | "
            f"{dist['sidewalk']:.0f} / {dist['crosswalk']:.0f} / {dist['road']:.0f} / "
            f"{dist['grass']:.0f} | {np.percentile(times, 50):.2f} / {times.max():.0f} | "
            f"{wall:.1f} |"
        )
        if policy.decisions:
            d_last = policy.decisions[-1]
            other = {
                k: round(v, 1)
                for k, v in dist.items()
                if k not in ("sidewalk", "crosswalk", "road", "grass") and v > 0
            }
            found = navigator.task_plan is not None and navigator.task_plan.found
            reason = (navigator.global_path and navigator.global_path.reason) or report.reason
            print(
                f"|   | candidates {counts[0]}..{counts[-1]}; final plan "
                f"{'found' if found else 'none'}; reason: {reason}; "
                f"last d_robot {d_last.d_robot_m:.0f} vs d_min {d_last.d_min_m:.0f}; "
                f"other labels {other} | | | | | | | |"
            )


def report(name, chains, tried, stats, reference, n_walkable, max_relaxations):
    samples = [s for _, _, chain, _ in chains for s in chain]
    print(
        f"\n### policy `{name}`: {tried} pairs tried, {len(chains)} triggered relaxation "
        f"({len(stats['no trigger'])} did not); {len(samples)} relaxations timed "
        f"(at most {max_relaxations} per pair)"
    )

    def col(key, subset=samples):
        return [s[key] for s in subset]

    n_cand = col("candidates")
    print("\n| what | p50 [ms] | p95 [ms] | notes |\n|---|---|---|---|")
    print(
        f"| plain full-grid scipy Dijkstra (reference) | {pct(reference)} | "
        f"{n_walkable / 1e6:.2f} M walkable cells, one source |"
    )
    print(
        f"| sidewalks-only replan (reference) | {pct(stats['sidewalk replan'])} | "
        "TS + search (+ path if any), the pairs tried |"
    )
    print(
        f"| (a) decision: `revise` | {pct(col('decision'))} | "
        f"{min(n_cand)}..{max(n_cand)} candidates (median {np.median(n_cand):.0f}) |"
    )
    print(f"| (a1) candidate collection | {pct(col('collect'))} | `_candidates` |")
    print(f"| (a2) scoring + sort (Eqs. 3-5) | {pct(col('score'))} | `_choose` |")
    print(f"| (a3) rewrite (`relax_region`) | {pct(col('rewrite'))} | |")
    print(f"| (b) rebuild: `to_buchi` as run (miss) | {pct(col('to_buchi'))} | new formula |")
    print(f"| (b') uncached `translate` | {pct(col('translate'))} | |")
    print(f"| (b'') `to_buchi` cache hit | {pct(col('to_buchi hit'))} | |")
    print(f"| (c) replan | {pct(col('replan'))} | TS + search + corridor + grid path |")
    print(f"| (c1) product search `plan_task` | {pct(col('search'))} | |")
    print(f"| (c2) corridor + grid path | {pct(col('path'))} | when a plan is found |")
    print(
        f"| **(d) whole: decision + rebuild + replan** | {pct(col('whole'))} | target p95 < 100 |"
    )

    print(
        "\n| relaxation # | n | whole p50 [ms] | whole p95 [ms] | decision p95 | translate p95 | "
        "search p95 | path p95 | BA states max | guard cubes max | expanded p50 | plans found |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    buckets = [(1, 1), (2, 5), (6, 10), (11, 20), (21, 30), (31, 50), (51, 10**6)]
    for lo, hi in buckets:
        sub = [s for s in samples if lo <= s["k"] <= hi]
        if not sub:
            continue
        k = str(lo) if lo == hi else f"{lo}-{min(hi, max_relaxations)}"

        def p95(key, sub=sub):
            return f"{np.percentile(np.asarray(col(key, sub)) * 1e3, 95):.1f}"

        w = pct(col("whole", sub))
        print(
            f"| {k} | {len(sub)} | {w} | {p95('decision')} | {p95('translate')} | "
            f"{p95('search')} | {p95('path')} | {max(col('states', sub))} | "
            f"{max(col('guard cubes', sub))} | {np.median(col('expanded', sub)):.0f} | "
            f"{sum(col('found', sub))}/{len(sub)} |"
        )
    lengths = Counter(len(chain) for _, _, chain, _ in chains)
    labels = Counter(s["label"] for s in samples)
    met = sum(
        1
        for _, _, chain, ctx in chains
        if len(chain) < max_relaxations and ctx.path is not None and ctx.path.found
    )
    first = [next((s["k"] for s in chain if s["found"]), None) for _, _, chain, _ in chains]
    first_found = sorted(k for k in first if k is not None)
    print(
        f"\nchain lengths {dict(sorted(lengths.items()))}; relaxed labels {dict(labels)}; "
        f"{met}/{len(chains)} chains stopped on a plan meeting Eq. 2 before the cap; "
        f"first plan after relaxation # {first_found} ({first.count(None)} chains: none)"
    )
    whole95 = float(np.percentile(np.asarray(col("whole")) * 1e3, 95))
    print(f"whole p95 {whole95:.1f} ms: target {'met' if whole95 < TARGET_MS else 'MISSED'}")
    return [[s["chosen"] for s in chain] for _, _, chain, _ in chains]


def main(argv=None) -> int:
    args = parse_args(argv)
    t0 = time.perf_counter()
    smap = cached_semantic_map(resolve_net(f"nets/{args.net}"), args.resolution)
    t_load = time.perf_counter() - t0
    instances, t_split = timed(split_instances, smap)
    region_map, t_grow = timed(RegionGrower().grow, instances)
    classes = Counter(r.class_name for r in region_map.regions)
    constrained = sum(classes[c] for c in ("road", "crosswalk", "grass"))
    rows, cols = smap.shape
    map_size = max(smap.size_m)
    print(
        f"# {args.net} at {args.resolution} m: {rows} x {cols} cells, "
        f"{len(region_map.regions)} regions ({constrained} constrained: "
        f"{classes['road']} road, {classes['crosswalk']} crosswalk, {classes['grass']} grass), "
        f"l = {map_size:.0f} m"
    )
    print(f"load {t_load:.2f} s, split instances {t_split:.2f} s, grow regions {t_grow:.2f} s")
    graph, grid = full_grid_graph(smap)

    chosen_by_variant = {}
    for variant in [v for v in args.variants.split(",") if v]:
        clear_buchi_caches()  # each variant's first to_buchi of a formula is a miss
        stats = {"sidewalk replan": [], "no trigger": []}
        chains, tried = relaxation_chains(
            region_map,
            endless_pairs(smap, np.random.default_rng(args.seed), args.min_distance),
            args.pairs,
            args.relaxations,
            map_size,
            stats,
            VARIANTS[variant],
        )
        reference = []
        for start_xy, _, _, _ in chains:
            r, c = smap.cell_of(*start_xy)
            _, t = timed(dijkstra, graph, directed=False, indices=int(grid[r, c]))
            reference.append(t)
        chosen_by_variant[variant] = report(
            variant, chains, tried, stats, reference, graph.shape[0], args.relaxations
        )
    for other in ("vectorised", "linear"):
        if "paper" in chosen_by_variant and other in chosen_by_variant:
            same = chosen_by_variant["paper"] == chosen_by_variant[other]
            print(f"\n`{other}` chose exactly the regions `paper` chose: {same}")

    if args.profile and args.variants:
        profiler = cProfile.Profile()
        profiler.enable()
        relaxation_chains(
            region_map,
            endless_pairs(smap, np.random.default_rng(args.seed), args.min_distance),
            min(args.pairs, 2),
            args.relaxations,
            map_size,
            {"sidewalk replan": [], "no trigger": []},
            VARIANTS[args.variants.split(",")[0]],
        )
        profiler.disable()
        for key in ("tottime", "cumulative"):
            out = io.StringIO()
            pstats.Stats(profiler, stream=out).sort_stats(key).print_stats(25)
            print(f"\n### cProfile of 2 chains (incl. the side timings), by {key}\n")
            print("```")
            print("\n".join(out.getvalue().splitlines()[:45]))
            print("```")

    if args.episodes:
        for variant in args.episode_variants.split(","):
            run_episodes(
                smap,
                instances,
                np.random.default_rng(args.seed + 1),
                args.episodes,
                args.max_steps,
                args.min_distance,
                args.episode_max_distance,
                VARIANTS[variant],
                variant,
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
