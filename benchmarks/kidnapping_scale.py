"""Kidnapping while exploring a large world: is it noticed, and does the map survive it?

Per seed, on ``random_world(N, N, 16, seed)`` (a full grid): the start room, the kidnapping step ``t_k``
(uniform in ``[rooms / 4, 3 rooms / 4)``) and the room the agent is carried to are drawn from the seed. The
destination is one the agent has already been in (``--into visited``, the default: the agent is carried to a
place of its map, while its dead-reckoned room is usually a new one) or one it has not (``--into
unvisited``: nothing it sees there contradicts dead reckoning until it walks into rooms it knows). The
trajectory up to ``t_k`` is that of the same seeded agent without a kidnapping (run first to find the rooms
visited by then). Then the episode runs in ``RoomsEnv(world, kidnap=...)`` until, after the kidnapping,
the structure is learned (`experiments.scoring.structure_learned`, checked every 25 steps once every room
has been seen), or ``4 N**2`` steps. Per trial:

- ``noticed``: steps from the kidnapping to the first step the agent is not tracking its dead-reckoned pose
  (re-localised or lost), None if never; ``placed_right``: whether, at that step, its pose (if it has one)
  is the true room's (the agent's frame is the world's shifted by the start room);
- ``steps`` (until the structure was learned, or the limit), ``all_visited``; ``states``: the agent's states
  at the end (one per room when the map is right);
- ``rooms_mapped_twice``, ``false_edges`` (`experiments.scoring.map_errors` over the agent's believed states,
  as it believes them at the end) and ``structure_learned`` at the end;
- ``false_alarms``: steps before ``t_k`` at which the agent was not tracking (there is no displacement then);
- ``median_step_ms``: median CPU time of one ``agent.step``; ``displacements``: the displacements the
  agent undid, ``(step found, onset, offset)``.

Configurations, in the same run: ``improved`` (``IMPROVED``, with ``displacement_filter``) and
``improved-no-filter`` (the same without it, the agent before the filter). Each trial runs in the calling
process, one after another; ``load`` is ``os.getloadavg()`` at its start and end.

Writes ``benchmarks/results/kidnapping_scale[_unvisited].json`` and ``.md``.

    python benchmarks/kidnapping_scale.py [--size 50] [--seeds 10] [--into visited|unvisited]
"""

from __future__ import annotations

import argparse
import os
import time
from dataclasses import replace

import numpy as np

from aifgraph.envs import RoomsEnv
from aifgraph.envs.generate import random_world
from aifgraph.experiments.episode import cell_to_state
from aifgraph.experiments.scoring import map_errors, structure_learned
from aifgraph.models.navigation.agent import NavigationAgent
from aifgraph.models.navigation.config import IMPROVED
from results_file import RESULTS_DIR, write_results

CHECK_EVERY = 25
"""Steps between two checks of the structure once every room has been seen (the episode stops when it is
learned)."""
CONFIGS = {"improved": IMPROVED, "improved-no-filter": replace(IMPROVED, displacement_filter=False)}
COLOURS = 16


def trial(size: int, seed: int, config_name: str, into: str) -> dict:
    """One kidnapping trial (module docstring)."""
    load_before = os.getloadavg()
    config = CONFIGS[config_name]
    world = random_world(size, size, COLOURS, seed=seed)
    rng = np.random.default_rng(1000 + seed)
    start = world.rooms[int(rng.integers(world.n_rooms))]
    t_k = int(rng.integers(world.n_rooms // 4, 3 * world.n_rooms // 4))
    env = RoomsEnv(world)
    observation, info = env.reset(options={"start": start})
    before = np.zeros(world.n_rooms, dtype=bool)
    before[world.index(start)] = True
    scout = NavigationAgent(config, seed=seed)
    for _ in range(t_k):
        action = scout.step({**observation, "moved": bool(info["moved"])})
        observation, _, _, _, info = env.step(action)
        before[world.index(info["pose"])] = True
    pool = np.flatnonzero(before if into == "visited" else ~before)
    pool = pool[pool != world.index(info["pose"])]
    destination = world.rooms[int(rng.choice(pool))]

    env = RoomsEnv(world, kidnap={"step": t_k, "to": destination})
    observation, info = env.reset(options={"start": start})
    agent = NavigationAgent(config, seed=seed)
    cells, cpu = [world.index(start)], []
    seen = np.zeros(world.n_rooms, dtype=bool)
    seen[cells[0]] = True
    noticed, placed_right, false_alarms, learned = None, None, 0, False
    for t in range(4 * world.n_rooms):
        began = time.process_time()
        action = agent.step({**observation, "moved": bool(info["moved"])})
        cpu.append(time.process_time() - began)
        if agent.status != "tracking":
            if t < t_k:
                false_alarms += 1
            elif noticed is None:
                noticed = t - t_k
                true_pose = (info["pose"][0] - start[0], info["pose"][1] - start[1])
                placed_right = agent.pose == true_pose
        if t > t_k and t % CHECK_EVERY == 0 and seen.all():
            learned = structure_learned(agent.model, cell_to_state(agent, world, start), world.successors)
            if learned:
                break
        observation, _, _, _, info = env.step(action)
        cells.append(world.index(info["pose"]))
        seen[cells[-1]] = True
    cells = cells[:len(agent.believed_states)]
    errors = map_errors(agent.model, cells, agent.believed_states, world.successors)
    return {"size": size, "seed": seed, "agent": config_name, "into": into, "kidnap_step": t_k,
            "destination": list(destination), "noticed": noticed, "placed_right": placed_right,
            "false_alarms": false_alarms, "steps": len(cells) - 1, "all_visited": bool(seen.all()),
            "rooms": world.n_rooms, "states": agent.model.num_states, **errors, "structure_learned": learned,
            "median_step_ms": float(np.median(cpu) * 1e3), "max_step_ms": float(np.max(cpu) * 1e3),
            "displacements": [[found, onset, list(offset)] for found, onset, offset in agent.displacements],
            "load": [list(load_before), list(os.getloadavg())]}


def markdown(runs: list[dict]) -> str:
    lines = ["| agent | seed | kidnap step | noticed after | placed right | false alarms | steps | all visited "
             "| states / rooms | rooms mapped twice | false edges | structure learned | median ms/step | load |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in runs:
        lines.append(f"| {r['agent']} | {r['seed']} | {r['kidnap_step']} | {r['noticed']} | {r['placed_right']} | "
                     f"{r['false_alarms']} | {r['steps']} | {r['all_visited']} | {r['states']} / {r['rooms']} | "
                     f"{r['rooms_mapped_twice']} | {r['false_edges']} | {r['structure_learned']} | "
                     f"{r['median_step_ms']:.2f} | {r['load'][0][0]:.1f}, {r['load'][1][0]:.1f} |")
    return "\n".join(lines)


def summary(runs: list[dict]) -> str:
    lines = ["| agent | trials | noticed within 30 steps | placed right | no room mapped twice | structure learned "
             "| false alarms |", "|---|---|---|---|---|---|---|"]
    for name in CONFIGS:
        mine = [r for r in runs if r["agent"] == name]
        if not mine:
            continue
        within = sum(r["noticed"] is not None and r["noticed"] <= 30 for r in mine)
        lines.append(f"| {name} | {len(mine)} | {within} | {sum(bool(r['placed_right']) for r in mine)} | "
                     f"{sum(r['rooms_mapped_twice'] == 0 for r in mine)} | {sum(r['structure_learned'] for r in mine)} "
                     f"| {sum(r['false_alarms'] for r in mine)} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=50)
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--into", choices=("visited", "unvisited"), default="visited")
    parser.add_argument("--agents", default=",".join(CONFIGS))
    args = parser.parse_args()
    runs = []
    for name in args.agents.split(","):
        for seed in range(args.seeds):
            runs.append(trial(args.size, seed, name, args.into))
            print(markdown(runs[-1:]).splitlines()[-1], flush=True)
    stem = "kidnapping_scale" + ("" if args.into == "visited" else "_unvisited")
    command = (f"python benchmarks/kidnapping_scale.py --size {args.size} --seeds {args.seeds} --into {args.into} "
               f"--agents {args.agents}")
    write_results(stem, {"command": command, "colours": COLOURS, "runs": runs})
    text = (f"# Kidnapping at scale ({args.size}x{args.size}, carried into a {args.into} room)\n\n`{command}`\n\n"
            f"{summary(runs)}\n\n{markdown(runs)}\n")
    (RESULTS_DIR / f"{stem}.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
