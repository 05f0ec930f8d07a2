"""Exploration at scale: steps until every room is visited on large random worlds, against the oracle.

For each size ``N`` (``random_world(N, N, 16, seed)``, a full grid of ``N * N`` rooms) and seed: the start
room drawn from the seed, the agent run in ``RoomsEnv`` until it has been in every room (or ``4 N**2``
steps), and

- ``steps``: the moves until every room was visited; ``oracle``: the fewest moves that do it from the same
  start (`envs.oracle`: exact on a full grid when its lower bound ``N**2 - 1`` meets its heuristic walk,
  else the heuristic walk's length, flagged ``oracle_exact: false``); ``ratio = steps / oracle``;
- ``median_step_ms``: the median CPU time (``time.process_time``) of one ``agent.step``; ``max_step_ms``;
- ``peak_rss_mib``: the peak RSS of the process that ran that episode alone (a fresh process per run);
- ``states``: the agent's states at the end (one per room when the map is right);
- ``load``: ``os.getloadavg()`` when the run started and ended (the machine is shared: CPU time, not wall).

Configurations: ``improved`` (``IMPROVED``) and, as the same-run baseline, ``improved-no-frontier``
(``IMPROVED`` without ``seek_frontier``, the agent before it; run on the sizes given by ``--baseline-sizes``,
since it takes about twice the steps). The ground truth and the map are not scored (that needs the dense
truth; counting the rooms visited needs only the true poses).

Writes ``benchmarks/results/explore_scale.json`` and ``benchmarks/results/explore_scale.md``.

    python benchmarks/explore_scale.py [--sizes 50,100,200] [--seeds 3] [--baseline-sizes 50]
"""

from __future__ import annotations

import argparse
import os
import resource
import time
from dataclasses import replace

import numpy as np

from aifgraph.envs import RoomsEnv, oracle
from aifgraph.envs.generate import random_world
from aifgraph.models.navigation.agent import NavigationAgent
from aifgraph.models.navigation.config import IMPROVED
from alone import run_alone
from results_file import RESULTS_DIR, write_results

CONFIGS = {"improved": IMPROVED, "improved-no-frontier": replace(IMPROVED, seek_frontier=False)}
COLOURS = 16


def explore(size: int, seed: int, config_name: str) -> dict:
    """One episode (module docstring), in the calling process."""
    load_before = os.getloadavg()
    world = random_world(size, size, COLOURS, seed=seed)
    rng = np.random.default_rng(seed)
    start = world.rooms[int(rng.integers(world.n_rooms))]
    env = RoomsEnv(world)
    observation, info = env.reset(options={"start": start})
    agent = NavigationAgent(CONFIGS[config_name], seed=seed)
    visited = np.zeros(world.n_rooms, dtype=bool)
    visited[world.index(info["pose"])] = True
    count, steps, cpu = 1, 0, []
    limit = 4 * world.n_rooms
    while count < world.n_rooms and steps < limit:
        began = time.process_time()
        action = agent.step({**observation, "moved": bool(info["moved"])})
        cpu.append(time.process_time() - began)
        observation, _, _, _, info = env.step(action)
        steps += 1
        room = world.index(info["pose"])
        count += not visited[room]
        visited[room] = True
    best = oracle(world, start)
    return {"size": size, "rooms": world.n_rooms, "seed": seed, "agent": config_name, "start": list(start),
            "all_visited": bool(count == world.n_rooms), "steps": steps, "oracle": best.value,
            "oracle_exact": best.exact, "ratio": steps / best.value,
            "median_step_ms": float(np.median(cpu) * 1e3), "max_step_ms": float(np.max(cpu) * 1e3),
            "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
            "states": agent.model.num_states, "load": [list(load_before), list(os.getloadavg())]}


def markdown(runs: list[dict]) -> str:
    lines = ["| agent | size | rooms | seed | steps | oracle | ratio | median ms/step | max ms/step | peak RSS MiB "
             "| states | load (start, end) |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in runs:
        lines.append(f"| {r['agent']} | {r['size']}x{r['size']} | {r['rooms']} | {r['seed']} | "
                     f"{r['steps'] if r['all_visited'] else str(r['steps']) + ' (not all visited)'} | "
                     f"{r['oracle']}{'' if r['oracle_exact'] else ' (heuristic)'} | {r['ratio']:.3f} | "
                     f"{r['median_step_ms']:.2f} | {r['max_step_ms']:.1f} | {r['peak_rss_mib']:.0f} | {r['states']} | "
                     f"{r['load'][0][0]:.1f}, {r['load'][1][0]:.1f} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="50,100,200")
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--baseline-sizes", default="50")
    args = parser.parse_args()
    sizes = [int(v) for v in args.sizes.split(",")]
    baseline = [int(v) for v in args.baseline_sizes.split(",") if v]
    runs = []
    for size in sizes:
        for name in CONFIGS:
            if name != "improved" and size not in baseline:
                continue
            for seed in range(args.seeds):
                runs.append(run_alone(explore, size, seed, name))
                print(markdown(runs[-1:]).splitlines()[-1], flush=True)
    text = markdown(runs)
    write_results("explore_scale", {"colours": COLOURS, "runs": runs, "markdown": text})
    (RESULTS_DIR / "explore_scale.md").write_text("# Exploration at scale\n\n`python benchmarks/explore_scale.py "
                                                   f"--sizes {args.sizes} --seeds {args.seeds} --baseline-sizes "
                                                   f"{args.baseline_sizes}`\n\n{text}\n")
    print(text)


if __name__ == "__main__":
    main()
