"""The hierarchical agent against nearest-frontier exploration, switch by switch.

Three policies on the same MiniGrid worlds, seeds and starts (``experiments.cell_episode.run_cell_episode``,
stopping at full coverage):

- ``frontier``: nearest-frontier exploration (Yamauchi 1997), replanned at every step;
- ``+ kept target``: the same choice of target, kept until it is no longer a frontier pose
  (``NearestViewExplorer(epistemic=False)``);
- ``+ EFE``: among the nearest frontier poses, the one whose view would reveal the most cells (the motion
  level of the hierarchical agent, alone: agent ``motion_places``);
- ``+ cognitive map``: the motion level explores the current place, the paper's model over places names the
  exit to take once it is explored (``HierarchicalAgent`` with neither switch below);
- ``+ exit costs``: the cognitive map is told the motion level's cost of each exit, and of the nearest
  unvisited places it prefers takes one behind the cheapest exit;
- ``+ dead ends by sight (hierarchical)``: a dead end seen whole from outside is taken in by the cognitive map
  without being walked into (agent ``hierarchical``; `experiments.hierarchical` describes both switches).

For each world: mean primitive steps to full coverage, the paired ratio to ``frontier``, the share of seeds
where the variant took fewer / more steps, and the median CPU ms per step. Writes
``benchmarks/results/cell_switches.json`` and ``.md`` and prints the table with the machine's load.

    python benchmarks/cell_switches.py [--seeds 20] [--envs MiniGrid-MultiRoom-N6-v0,grid_3x3@5,...]
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

from aifgraph.envs.minigrid_cells import make_task
from aifgraph.experiments.cell_episode import Explorer, run_cell_episode
from aifgraph.experiments.hierarchical import HierarchicalAgent
from aifgraph.experiments.summary import PAPER_WORLDS
from aifgraph.planners.cell_efe import NearestViewExplorer

RESULTS = Path(__file__).resolve().parent / "results"
ENVS = ("MiniGrid-MultiRoom-N6-v0", "MiniGrid-FourRooms-v0", *(f"{w}@5" for w in PAPER_WORLDS))
VARIANTS = {
    "frontier": ("frontier", None),
    "+ kept target": ("motion_places",
                      lambda obs, seed: Explorer("motion_places", obs, seed, NearestViewExplorer(epistemic=False))),
    "+ EFE": ("motion_places", None),
    "+ cognitive map": ("hierarchical",
                        lambda obs, seed: HierarchicalAgent(obs, seed, exit_costs=False, dead_ends_by_sight=False)),
    "+ exit costs": ("hierarchical", lambda obs, seed: HierarchicalAgent(obs, seed, dead_ends_by_sight=False)),
    "+ dead ends by sight (hierarchical)": ("hierarchical", None),
}
"""Each variant: the agent it is (a name of ``CELL_AGENTS``) and how it is built (None: as that agent)."""


def measure(envs, seeds: int) -> list[dict]:
    records = []
    for env in envs:
        task = make_task(env)
        for seed in range(seeds):
            for variant, (agent, build) in VARIANTS.items():
                summary = run_cell_episode(task, agent, seed, build=build).summary
                records.append({"env": env, "variant": variant, "seed": seed,
                                "steps_coverage": summary["steps_coverage"],
                                "map_correct": summary["map_correct"],
                                "cpu_ms_per_step_median": summary["cpu_ms_per_step_median"]})
        print(f"{env}: done", flush=True)
    return records


def markdown(records: list[dict], load: tuple[float, float, float], seeds: int) -> str:
    lines = ["# The hierarchical agent against nearest-frontier exploration, switch by switch", "",
             f"`python benchmarks/cell_switches.py --seeds {seeds}`; load average before the run "
             f"{load[0]:.2f}, {load[1]:.2f}, {load[2]:.2f} (2 cores). Steps: primitive MiniGrid actions until "
             "every reachable cell was seen; ratio: mean steps over frontier's mean on the same seeds; "
             "fewer / more: seeds where the variant took fewer / more steps than frontier.", "",
             "| env | variant | full coverage | mean steps | × frontier | fewer / more | ms CPU / step (median) |",
             "|---|---|---|---|---|---|---|"]
    envs = list(dict.fromkeys(r["env"] for r in records))
    for env in envs:
        base = {r["seed"]: r["steps_coverage"] for r in records if r["env"] == env and r["variant"] == "frontier"}
        for variant in VARIANTS:
            rows = [r for r in records if r["env"] == env and r["variant"] == variant]
            full = [r for r in rows if r["steps_coverage"] is not None]
            paired = [(r["steps_coverage"], base[r["seed"]]) for r in full if base.get(r["seed"]) is not None]
            ratio = np.mean([a for a, _ in paired]) / np.mean([b for _, b in paired]) if paired else float("nan")
            fewer = sum(a < b for a, b in paired)
            more = sum(a > b for a, b in paired)
            steps = np.mean([r["steps_coverage"] for r in full]) if full else float("nan")
            cpu = np.median([r["cpu_ms_per_step_median"] for r in rows])
            lines.append(f"| {env} | {variant} | {len(full)}/{len(rows)} | {steps:.1f} | {ratio:.3f} | "
                         f"{fewer} / {more} | {cpu:.2f} |")
    everything = {v: [r for r in records if r["variant"] == v] for v in VARIANTS}
    total = {v: sum(r["steps_coverage"] or 0 for r in rows) for v, rows in everything.items()}
    lines += ["", "All worlds together, total steps: " + ", ".join(
        f"{v} {t} ({t / total['frontier']:.3f} × frontier)" for v, t in total.items()) + "."]
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--envs", default=",".join(ENVS))
    args = parser.parse_args()
    load = os.getloadavg()
    began = time.time()
    records = measure(args.envs.split(","), args.seeds)
    RESULTS.mkdir(exist_ok=True)
    text = markdown(records, load, args.seeds)
    (RESULTS / "cell_switches.json").write_text(json.dumps(
        {"load_average": load, "seconds": time.time() - began, "seeds": args.seeds, "records": records}, indent=1))
    (RESULTS / "cell_switches.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
