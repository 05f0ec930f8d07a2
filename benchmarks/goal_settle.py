"""Goal mode that settles: does each of our agents reach a room of the goal colour and stay there, in time?

For each of the paper's seven worlds, each seed and each agent of ``experiments.agents.OURS_CONFIGS``
(``ours``, ``ours_paper``, ``ours_robust``), ``ours`` with ``settle_on_goal`` or ``goal_search`` set
back to the paper's rule (``ours-settle_on_goal``, ``ours-goal_search``) and the paper's agent with
``settle_on_goal`` alone (``ours_paper+settle_on_goal``), goal mode is run twice
(``experiments.agents.run_goal``, the code behind ``aifgraph goal``): from scratch, and from a map saved
by ``aifgraph explore --world W --seed 0 --save-map`` (the default agent, ``ours``), read back from its
file for every run, on which the agent starts lost. The start room is drawn from the seed, the goal is
one colour (``--goal``, red by default: every paper world has it), the step limit the goal command's (200).

A run *settles* when the agent chooses STAY in a room of the goal colour (``success`` of the goal summary,
what ``aifgraph goal`` prints as "reached and stayed"; that choice ends the run). It settles *within the
bound* when, besides, its steps are at most ``steps_lost + 1.5 x shortest_found``: ``steps_lost`` the
actions the agent took to re-localise (the first step whose ``status`` is not ``"lost"``,
`experiments.agents.steps_lost`; 0 from scratch, where the agent knows its pose from the start),
``shortest_found`` the fewest moves to a goal room from the room it was in at that step (from scratch, the
start). The re-localising walk may end farther from the goal than the start was; the stricter reading,
``steps_lost + 1.5 x shortest`` with ``shortest`` from the start, is counted too (``within_from_start``).
From scratch the agent does not know where the goal colour is (it sees only the room it is in), so no agent
can keep to the shortest path but by luck; those rows measure its search. Writes
``benchmarks/results/goal_settle.json`` and ``.md``, with the machine's load.

    python benchmarks/goal_settle.py [--seeds 20] [--worlds W1,W2] [--agents A1,A2-SWITCH,A3+SWITCH] [--goal 0]
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from aifgraph.experiments.agents import OURS_CONFIGS, goal_distance, load_world, run, run_goal
from aifgraph.experiments.summary import PAPER_WORLDS
from aifgraph.models.navigation.config import SWITCHES
from results_file import RESULTS_DIR, git_commit
from aifgraph.models.navigation.persistence import load_map, save_map

BOUND = 1.5
"""A settled run is within the bound when its steps are at most ``BOUND x shortest + steps_lost``."""
AGENTS = (*OURS_CONFIGS, "ours-settle_on_goal", "ours-goal_search", "ours_paper+settle_on_goal")
"""The agents measured: ``NAME``, ``NAME-SWITCH`` (agent ``NAME`` with ``SWITCH`` the paper's rule) or
``NAME+SWITCH`` (with ``SWITCH`` ``IMPROVED``'s rule)."""


def variant(text: str) -> tuple[str, list[str], list[str]]:
    """``NAME``, ``NAME-SWITCH`` or ``NAME+SWITCH`` -> (agent name, paper rules, improved rules); ValueError
    for anything else."""
    for mark, paper in (("-", True), ("+", False)):
        if mark in text:
            name, rule = text.split(mark, 1)
            if name in OURS_CONFIGS and rule in SWITCHES:
                return (name, [rule], []) if paper else (name, [], [rule])
    if text in OURS_CONFIGS:
        return text, [], []
    raise ValueError(f"{text!r}: give NAME, NAME-SWITCH or NAME+SWITCH, NAME among {', '.join(OURS_CONFIGS)}, "
                     f"SWITCH among {', '.join(SWITCHES)}")
MAP_AGENT, MAP_SEED = "ours", 0
"""The exploration that makes each world's map (``aifgraph explore``'s default agent, seed 0)."""


def within_bound(record: dict, shortest: str = "shortest_found") -> bool:
    """The run settled in at most ``steps_lost + BOUND x record[shortest]`` steps."""
    return bool(record["success"]) and record["steps_run"] <= record["steps_lost"] + BOUND * record[shortest]


def measure(worlds, agents, seeds: int, goal: int, maps_dir: Path) -> list[dict]:
    records = []
    for name in worlds:
        world = load_world(name)
        explored = run(world, MAP_AGENT, seed=MAP_SEED)
        map_file = maps_dir / f"{name}.npz"
        save_map(map_file, explored.agent.model)
        for agent in agents:
            for seed in range(seeds):
                for from_map in (False, True):
                    model = load_map(map_file)[0] if from_map else None
                    name, paper_rules, improved_rules = variant(agent)
                    outcome = run_goal(world, goal, seed=seed, map_model=model, agent=name, paper_rules=paper_rules,
                                       improved_rules=improved_rules)
                    summary = outcome.summary
                    record = {key: summary[key] for key in ("world", "seed", "start", "from_map", "success",
                                                            "steps_run", "steps_lost", "shortest", "cpu_seconds")}
                    record = {"agent": agent, "label": summary["label"], **record}
                    found = outcome.poses[record["steps_lost"]]
                    record.update(found_at=list(found), shortest_found=goal_distance(world, found, goal))
                    records.append({**record, "within_bound": within_bound(record),
                                    "within_from_start": within_bound(record, "shortest"),
                                    "map_structure_learned": explored.summary["success"]})
            print(name, agent, "settled within the bound:",
                  {m: sum(r["within_bound"] for r in records if r["world"] == name and r["agent"] == agent
                          and r["from_map"] == m) for m in (False, True)}, flush=True)
    return records


def markdown(records: list[dict], load, seconds: float, command: str) -> str:
    lines = ["# Goal mode that settles", "",
             f"`{command}` at commit {git_commit(short=True)}; load average before the run {load[0]:.2f}, "
             f"{load[1]:.2f}, {load[2]:.2f} (2 cores), "
             f"{seconds / 60:.1f} minutes. Settled: the agent chose STAY in a room of the goal colour (the goal "
             f"summary's \"reached and stayed\"). Within the bound: settled in at most steps_lost + {BOUND} x "
             "shortest_found steps (steps_lost: the actions before the agent's status was first other than "
             "lost, 0 from scratch; shortest_found: fewest moves to a goal room from where it was then). "
             f"From start: the same with the shortest path from the start room (steps_lost + {BOUND} x shortest). "
             f"From a map: the map of `aifgraph explore --world W --seed {MAP_SEED}` (agent {MAP_AGENT}), the "
             "agent starting lost on it. From scratch the agent cannot know where the goal colour is (it sees only "
             "its own room): those rows measure a search, and the bound holds only where the search happens to "
             "go the right way first.",
             "", "| world | agent | start | runs | settled | within the bound | from start | mean steps | "
             "mean shortest | mean steps_lost | worst excess |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for world in dict.fromkeys(r["world"] for r in records):
        for agent in dict.fromkeys(r["agent"] for r in records):
            for from_map in (False, True):
                rows = [r for r in records if r["world"] == world and r["agent"] == agent and r["from_map"] == from_map]
                if not rows:
                    continue
                excess = max(r["steps_run"] - BOUND * r["shortest_found"] - r["steps_lost"] for r in rows)
                lines.append(
                    f"| {world} | {agent} | {'map' if from_map else 'scratch'} | {len(rows)} | "
                    f"{sum(r['success'] for r in rows)} | {sum(r['within_bound'] for r in rows)} | "
                    f"{sum(r['within_from_start'] for r in rows)} | "
                    f"{np.mean([r['steps_run'] for r in rows]):.1f} | {np.mean([r['shortest'] for r in rows]):.1f} | "
                    f"{np.mean([r['steps_lost'] for r in rows]):.1f} | {excess:+.1f} |")
    lines.append("")
    for agent in dict.fromkeys(r["agent"] for r in records):
        for from_map in (False, True):
            rows = [r for r in records if r["agent"] == agent and r["from_map"] == from_map]
            worlds = {r["world"] for r in rows}
            short = sorted(w for w in worlds if sum(r["within_bound"] for r in rows if r["world"] == w)
                           < 0.95 * sum(r["world"] == w for r in rows))
            where = "from a map" if from_map else "from scratch"
            lines.append(f"- {agent}, {where}: {sum(r['success'] for r in rows)} of {len(rows)} settled, "
                         f"{sum(r['within_bound'] for r in rows)} within the bound "
                         f"({sum(r['within_from_start'] for r in rows)} from the start); worlds below 95% within "
                         f"the bound: {', '.join(short) or 'none'}.")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=20, help="seeds 0..N-1 per world, agent and start (20)")
    parser.add_argument("--worlds", default=",".join(PAPER_WORLDS), help="worlds (the paper's seven)")
    parser.add_argument("--agents", default=",".join(AGENTS),
                        help=f"agents: NAME, NAME-SWITCH (that switch the paper's rule) or NAME+SWITCH (IMPROVED's) "
                             f"({','.join(AGENTS)})")
    parser.add_argument("--goal", type=int, default=0, help="the goal colour (0, red)")
    parser.add_argument("--name", default="goal_settle", help="results/NAME.json and .md (goal_settle)")
    args = parser.parse_args()
    worlds, agents = args.worlds.split(","), args.agents.split(",")
    for agent in agents:
        try:
            variant(agent)
        except ValueError as error:
            parser.error(f"--agents: {error}")
    if args.seeds < 1:
        parser.error(f"--seeds must be >= 1, got {args.seeds}")
    for world in worlds:
        try:
            if args.goal not in load_world(world).colours:
                parser.error(f"--goal: no room of colour {args.goal} in {world}")
        except ValueError as error:
            parser.error(f"--worlds: {error}")
    load, began = os.getloadavg(), time.time()
    with tempfile.TemporaryDirectory() as maps_dir:
        records = measure(worlds, agents, args.seeds, args.goal, Path(maps_dir))
    seconds = time.time() - began
    command = (f"python benchmarks/goal_settle.py --seeds {args.seeds}"
               + ("" if worlds == list(PAPER_WORLDS) else f" --worlds {args.worlds}")
               + ("" if agents == list(AGENTS) else f" --agents {args.agents}")
               + ("" if args.goal == 0 else f" --goal {args.goal}"))
    RESULTS_DIR.mkdir(exist_ok=True)
    (RESULTS_DIR / f"{args.name}.json").write_text(json.dumps(
        {"command": command, "commit": git_commit(), "load_average": load, "seconds": seconds, "seeds": args.seeds,
         "goal": args.goal, "bound": BOUND, "records": records}, indent=1) + "\n")
    text = markdown(records, load, seconds, command)
    (RESULTS_DIR / f"{args.name}.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
