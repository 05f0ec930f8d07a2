"""The acceptance table: the pose-state-observation agent on the paper's seven worlds, 10 seeded starts each.

For each configuration (the paper's, and the ones beyond it) and world: mean and std of the steps until the
structure is learned and until every room is visited, failures, and the exact oracle over the same starts.
Prints markdown and writes ``benchmarks/results/agent_sweep.json``.

    python benchmarks/agent_sweep.py [--seeds 10] [--configs paper,explorer,...]
"""

from __future__ import annotations

import argparse
from dataclasses import asdict, replace

from aifgraph.envs import RoomsEnv, named_world, oracle
from aifgraph.experiments.episode import run_episode
from aifgraph.experiments.agents import start_room, step_limit
from aifgraph.experiments.summary import (PAPER_WORLDS, PUBLISHED_DISCOVERY, PUBLISHED_STRUCTURE, markdown_table,
                                          summarise)
from aifgraph.models.navigation.agent import NavigationAgent
from aifgraph.models.navigation.config import EXPLORER, IMPROVED, PAPER
from results_file import write_results

WORLDS = PAPER_WORLDS
PAPER_STRUCTURE = PUBLISHED_STRUCTURE["ours, fixed-point"]
"""The paper's fixed-point means (steps until the structure is learned)."""
PAPER_DISCOVERY = PUBLISHED_DISCOVERY["ours"]

CONFIGS = {
    "paper": PAPER,
    "paper-mmp": replace(PAPER, inference="mmp"),
    "improved": IMPROVED,
    "improved-mmp": replace(IMPROVED, inference="mmp"),
    "improved-self-loop-unlearnt": replace(IMPROVED, unlearnt_moves="self-loop"),
    "improved-trust-imagined": replace(IMPROVED, lr_imagined=20.0, lr_imagined_reverse=15.0),
    "explorer": EXPLORER,
    "explorer-tree": replace(EXPLORER, planner="tree"),
    "explorer-self-loop-unlearnt": replace(EXPLORER, unlearnt_moves="self-loop"),
    "explorer-trust-imagined": replace(EXPLORER, lr_imagined=20.0, lr_imagined_reverse=15.0),
}


def run(world_name: str, config_name: str, seed: int) -> dict:
    world = named_world(world_name)
    start = start_room(world, seed)
    max_steps = step_limit(world)
    agent = NavigationAgent(CONFIGS[config_name], seed=seed)
    trace = run_episode(RoomsEnv(world), agent, max_steps=max_steps, start=start)
    return {"world": world_name, "agent": config_name, "seed": seed, "start": list(start),
            "oracle": oracle(world, start).value, **trace.summary()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--configs", default=",".join(CONFIGS))
    args = parser.parse_args()
    names = args.configs.split(",")
    runs = [run(w, c, s) for c in names for w in WORLDS for s in range(args.seeds)]
    cells = summarise(runs)
    table = markdown_table(cells)
    ratios = ["### Rooms discovered / oracle (same starts)", "", "| agent | " + " | ".join(WORLDS) + " |",
              "|---|" + "---|" * len(WORLDS)]
    for c in names:
        row = [f"{next(x.discovery_mean / x.oracle_mean for x in cells if x.world == w and x.agent == c):.2f}"
               for w in WORLDS]
        ratios.append(f"| {c} | " + " | ".join(row) + " |")
    ratios.append("| paper's agent | " + " | ".join(
        f"{PAPER_DISCOVERY[w] / next(x.oracle_mean for x in cells if x.world == w):.2f}" for w in WORLDS) + " |")
    paper = ["### The paper's fixed-point agent (their notebook)", "", "| | " + " | ".join(WORLDS) + " |",
             "|---|" + "---|" * len(WORLDS),
             "| structure | " + " | ".join(str(PAPER_STRUCTURE[w]) for w in WORLDS) + " |",
             "| discovery | " + " | ".join(str(PAPER_DISCOVERY[w]) for w in WORLDS) + " |"]
    text = "\n".join([table, *ratios, "", *paper])
    print(text)
    write_results("agent_sweep", {"configs": {c: asdict(CONFIGS[c]) for c in names}, "seeds": args.seeds,
                                  "summary": [asdict(c) for c in cells], "runs": runs, "markdown": text})


if __name__ == "__main__":
    main()
