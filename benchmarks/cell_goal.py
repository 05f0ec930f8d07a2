"""Goal mode at cell level: explore with the hierarchical agent, then reach a goal; steps against the shortest.

For each world and seed (``experiments.cell_goal.run_cell_goal``): MiniGrid's own rooms worlds seek their
``goal`` square; the paper's worlds built tile by tile seek a room colour drawn from the seed among the
world's colours. Two variants of the hierarchical agent: the cognitive map plans goal routes with the
Viterbi planner (``viterbi``, the default) or with the paper's expected-free-energy policies (``policies``);
exploration is the same in both. Reports per world and variant the share of runs that reached the goal, the
share within 1.1x the shortest path from where exploration ended, the mean and worst ratio, and how many
routes the cognitive map chose. Writes ``benchmarks/results/cell_goal.json`` and ``.md``, with the machine's load.

    python benchmarks/cell_goal.py [--seeds 20]
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

from aifgraph.envs import named_world
from aifgraph.envs.minigrid_cells import make_task
from aifgraph.experiments.cell_goal import run_cell_goal
from aifgraph.experiments.hierarchical import HierarchicalAgent
from aifgraph.experiments.summary import PAPER_WORLDS

RESULTS = Path(__file__).resolve().parent / "results"
WITHIN = 1.1
PLANNERS = ("viterbi", "policies")


def goals(seeds: int):
    for env in ("MiniGrid-MultiRoom-N6-v0", "MiniGrid-FourRooms-v0"):
        for seed in range(seeds):
            yield env, "goal", seed
    for world in PAPER_WORLDS:
        colours = sorted(set(named_world(world).colours[named_world(world).colours >= 0].tolist()))
        for seed in range(seeds):
            yield f"{world}@5", int(np.random.default_rng([seed, 7]).choice(colours)), seed


def markdown(records: list[dict], load, seeds: int) -> str:
    lines = ["# Goal mode at cell level: steps against the shortest path", "",
             f"`python benchmarks/cell_goal.py --seeds {seeds}`; load average before the run {load[0]:.2f}, "
             f"{load[1]:.2f}, {load[2]:.2f} (2 cores). The hierarchical agent explores until it has nothing left "
             "to explore, then seeks the goal (MiniGrid's goal square, or a room colour drawn from the seed); "
             "ratio: its actions over the fewest that reach the goal from where exploration ended (turns, "
             "forward moves, a toggle before a closed door).", "",
             f"| env | goal planner | runs | reached | within {WITHIN}x | mean ratio | worst ratio | "
             "routes by the cognitive map |", "|---|---|---|---|---|---|---|---|"]
    for env in dict.fromkeys(r["env"] for r in records):
        for planner in PLANNERS:
            rows = [r for r in records if r["env"] == env and r["goal_planner"] == planner]
            done = [r["ratio"] for r in rows if r["ratio"] is not None]
            within = sum(x <= WITHIN + 1e-12 for x in done)
            lines.append(f"| {env} | {planner} | {len(rows)} | {sum(r['reached'] for r in rows)} | {within} | "
                         f"{np.mean(done):.3f} | {max(done):.3f} | {sum(r['by_cognitive_map'] for r in rows)} |")
    lines.append("")
    for planner in PLANNERS:
        rows = [r for r in records if r["goal_planner"] == planner]
        done = [r for r in rows if r["reached"]]
        within = sum(r["ratio"] <= WITHIN + 1e-12 for r in done)
        by_map = [r for r in done if r["by_cognitive_map"]]
        lines.append(f"- {planner}: {len(done)} of {len(rows)} reached the goal, {within} of {len(rows)} within "
                     f"{WITHIN}x the shortest path; the cognitive map chose {len(by_map)} routes, "
                     f"{sum(r['ratio'] <= WITHIN + 1e-12 for r in by_map)} of them within {WITHIN}x.")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=20)
    args = parser.parse_args()
    load, began = os.getloadavg(), time.time()
    records = []
    for env, goal, seed in goals(args.seeds):
        for planner in PLANNERS:
            def build(obs, agent_seed, planner=planner):
                return HierarchicalAgent(obs, agent_seed, goal_planner=planner)

            records.append({**run_cell_goal(make_task(env), goal, seed, build=build), "goal_planner": planner})
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "cell_goal.json").write_text(json.dumps(
        {"load_average": load, "seconds": time.time() - began, "seeds": args.seeds, "records": records}, indent=1))
    text = markdown(records, load, args.seeds)
    (RESULTS / "cell_goal.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
