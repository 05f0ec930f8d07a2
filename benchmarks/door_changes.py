"""Worlds that change: a door closes mid-run, and how soon the agent's map drops it (`envs.uncertainty`
``changes``).

For each paper world and seed, one open door (drawn with the seed's own generator among those whose closing
keeps every room reachable; a world whose every door is a bridge, as a T-maze, has none) closes at step ``--at`` (40: by then every agent here has learnt the world).
Each agent runs from the seed's start room (the starts of ``aifgraph reproduce``) for ``--steps`` steps,
and after the change, at every step, whether its map gives each side of the closed door's wall (the move's
self-loop) at least the scoring's threshold is read (``experiments.scoring.true_transitions_believed``). Reported per agent: the share of door sides the agent saw again (stood in that room after the change)
whose wall reached the scoring's threshold (0.6) within 20 steps of that first sight, the mean of those
steps, and the steps from the change until the whole structure was right again (mean over the runs that got
there, and how many did not).

Agents: ``ours`` (``IMPROVED``, the door counts never forgotten), ``ours_robust`` (``ROBUST``:
``door_forgetting`` 0.1) and ``ROBUST`` without ``door_forgetting`` (``ours_robust_no_forgetting``), so that
the switch is measured alone. Writes ``docs/results/door_changes.md`` and ``door_changes.json``.

    python benchmarks/door_changes.py [--seeds 10] [--at 40] [--steps 300] [--jobs 2] [--replot]
"""

from __future__ import annotations

import argparse
import json
import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

import numpy as np

from aifgraph.envs import RoomsEnv, Uncertainty
from aifgraph.envs.uncertainty import change_schedule
from aifgraph.experiments.agents import load_world, start_room
from aifgraph.experiments.episode import cell_to_state
from aifgraph.experiments.scoring import true_transitions_believed
from aifgraph.experiments.summary import PAPER_WORLDS
from aifgraph.models.navigation.agent import NavigationAgent
from aifgraph.models.navigation.config import IMPROVED, ROBUST
from aifgraph.models.navigation.model import DOWN, LEFT, RIGHT, UP

AGENTS = {"ours": IMPROVED, "ours_robust": ROBUST,
          "ours_robust_no_forgetting": replace(ROBUST, door_forgetting=1.0)}
WITHIN = 20
"""Steps after the first sight of a closed door within which its wall must be learnt."""


def closing_door(world, seed: int):
    """A door of ``world`` whose closing keeps every room reachable, drawn with the seed's own generator."""
    doors = sorted({tuple(sorted((cell, other))) for cell in world.rooms for other in world.neighbours(cell)})
    rng = np.random.default_rng(seed)
    for index in rng.permutation(len(doors)):
        door = doors[int(index)]
        try:
            change_schedule([{"step": 1, "close": door}], world)
        except ValueError:
            continue
        return door
    return None


def one(agent: str, world_name: str, seed: int, at: int, steps: int) -> dict:
    world = load_world(world_name)
    door = closing_door(world, seed)
    if door is None:  # every door is a bridge (a T-maze): none can close
        return {"agent": agent, "world": world_name, "seed": seed, "door": None}
    env = RoomsEnv(world, uncertainty=Uncertainty(changes=[{"step": at, "close": door}]))
    start = start_room(world, seed)
    navigator = NavigationAgent(AGENTS[agent], seed=seed)
    observation, info = env.reset(seed=seed, options={"start": start})
    (r0, c0), (r1, c1) = door
    move = RIGHT if c1 > c0 else DOWN
    sides = ((world.index(door[0]), move), (world.index(door[1]), LEFT if move == RIGHT else UP))
    seen, dropped, relearned = {}, {}, None
    for t in range(steps + 1):
        action = navigator.step({**observation, "moved": info["moved"]})
        if t >= at:
            mapping = cell_to_state(navigator, env.unwrapped.world, start)
            believed = true_transitions_believed(navigator.model, mapping, env.unwrapped.world.successors)
            here = world.index(tuple(info["pose"]))
            for side, (cell, wall) in enumerate(sides):
                if here == cell and side not in seen:
                    seen[side] = t
                if side in seen and side not in dropped and believed[cell, wall]:
                    dropped[side] = t - seen[side]
            if relearned is None and believed.all():
                relearned = t - at
                break
        observation, _, _, _, info = env.step(action)
    return {"agent": agent, "world": world_name, "seed": seed, "door": [list(c) for c in door],
            "sides_seen": len(seen), "drop_steps": [dropped.get(side) for side in sorted(seen)],
            "relearned": relearned}


def markdown(records: list[dict], load, at: int, steps: int, seeds: int) -> str:
    lines = ["# Doors that close", "",
             f"`python benchmarks/door_changes.py`: {seeds} seeds per world; one door closes at step {at}; "
             f"{steps} steps at most. Load average when run: {load[0]:.2f}, {load[1]:.2f}, {load[2]:.2f}.", "",
             f"Each cell: door sides seen again whose wall was learnt (>= 0.6) within {WITHIN} steps of that "
             "sight / sides seen, with the mean steps it took; then steps from the change until the whole "
             "structure was right again (mean of the runs that got there; runs that did not, in brackets).", "",
             "| agent | " + " | ".join(PAPER_WORLDS) + " |", "|---|" + "---|" * len(PAPER_WORLDS)]
    for agent in AGENTS:
        row = []
        for world in PAPER_WORLDS:
            mine = [r for r in records if r["agent"] == agent and r["world"] == world]
            if not mine:
                row.append("")
                continue
            if all(r["door"] is None for r in mine):
                row.append("no door can close")
                continue
            drops = [d for r in mine for d in r["drop_steps"]]
            quick = [d for d in drops if d is not None and d <= WITHIN]
            relearned = [r["relearned"] for r in mine if r["relearned"] is not None]
            mean_drop = f" ({np.mean(quick):.1f})" if quick else ""
            mean_relearn = f"{np.mean(relearned):.0f}" if relearned else "-"
            row.append(f"{len(quick)}/{len(drops)}{mean_drop}; {mean_relearn} [{len(mine) - len(relearned)}]")
        lines.append(f"| {agent} | " + " | ".join(row) + " |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--at", type=int, default=40)
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parent.parent / "docs" / "results")
    parser.add_argument("--replot", action="store_true", help="rewrite the table from OUT/door_changes.json")
    args = parser.parse_args()
    path = args.out / "door_changes.json"
    if args.replot:
        saved = json.loads(path.read_text())
        records, load = saved["runs"], saved["load_average"]
        args.at, args.steps, args.seeds = saved["at"], saved["steps"], saved["seeds"]
    else:
        jobs = [(agent, world, seed, args.at, args.steps)
                for agent in AGENTS for world in PAPER_WORLDS for seed in range(args.seeds)]
        with ProcessPoolExecutor(max_workers=args.jobs) as pool:
            records = list(pool.map(one, *zip(*jobs)))
        load = os.getloadavg()
        args.out.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps({"load_average": list(load), "at": args.at, "steps": args.steps,
                                    "seeds": args.seeds, "runs": records}, indent=1) + "\n")
    text = markdown(records, load, args.at, args.steps, args.seeds)
    (args.out / "door_changes.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
