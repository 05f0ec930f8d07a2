"""Worlds whose moves fail: the motion level's pose belief against dead reckoning.

In each MiniGrid world every ``forward`` fails with probability ``slip`` (`envs.minigrid_cells.MiniGridTask`:
the agent stays where it was and is not told). Each agent runs twice on the same seeds and starts: with the
pose belief (`models.cells.CellMap` with ``slip`` equal to the world's: a failed move is one of the moves it
weighs against the next view) and with dead reckoning (``slip=0``: it takes every ``forward`` into a free cell
to have moved). Without failures (``slip=0``) the two are the same agent and run once.

For each world, slip, agent and pose model: the runs that saw every reachable cell, the share with a correct map
of places (hierarchical; `experiments.cell_scoring`), mean steps to full coverage over the runs that got there,
the hierarchical agent's ratio to the frontier's with the same pose model on the seeds both finished, the mean
pose conflicts (views that disagreed with the map), and the median CPU ms per step. Writes
``benchmarks/results/cell_slip.json`` and ``.md`` and prints the table with the machine's load.

    python benchmarks/cell_slip.py [--seeds 10] [--slips 0,0.1,0.2] [--envs MiniGrid-MultiRoom-N6-v0,...]
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

from aifgraph.envs.minigrid_cells import make_task
from aifgraph.experiments.cell_episode import run_cell_episode
from aifgraph.experiments.summary import PAPER_WORLDS

RESULTS = Path(__file__).resolve().parent / "results"
ENVS = ("MiniGrid-MultiRoom-N6-v0", "MiniGrid-FourRooms-v0", *(f"{w}@5" for w in PAPER_WORLDS))
AGENTS = ("hierarchical", "frontier")
MODELS = ("pose belief", "dead reckoning")
SAME = "either (the same agent)"
"""The pose model's label where no move fails: the pose belief is then dead reckoning."""


def measure(envs, slips, seeds: int) -> list[dict]:
    records = []
    for env in envs:
        for slip in slips:
            task = make_task(env, slip=slip)
            for seed in range(seeds):
                for agent in AGENTS:
                    for model in MODELS if slip else (SAME,):
                        summary = run_cell_episode(task, agent, seed,
                                                   slip=0.0 if model == "dead reckoning" else slip).summary
                        records.append({"env": env, "slip": slip, "agent": agent, "model": model, "seed": seed,
                                        "coverage": summary["coverage"], "steps_coverage": summary["steps_coverage"],
                                        "map_correct": summary["map_correct"],
                                        "pose_conflicts": summary["pose_conflicts"],
                                        "cpu_ms_per_step_median": summary["cpu_ms_per_step_median"]})
            print(f"{env} slip {slip}: done", flush=True)
    return records


def _cell(values, form: str) -> str:
    return form.format(np.mean(values)) if values else "–"


def markdown(records: list[dict], load: tuple[float, float, float], seeds: int, slips) -> str:
    lines = ["# Worlds whose moves fail: the pose belief against dead reckoning", "",
             f"`python benchmarks/cell_slip.py --seeds {seeds} --slips {','.join(str(s) for s in slips)}`; "
             f"load average before the run {load[0]:.2f}, {load[1]:.2f}, {load[2]:.2f} (2 cores). Each `forward` "
             "fails with probability `slip`. Full coverage: runs that saw every reachable cell; map correct: "
             "the hierarchical agent's places one to one with the rooms and its exits the doors; steps: mean "
             "primitive actions to full coverage over the runs that got there; × frontier: the hierarchical "
             "agent's mean steps over the frontier's with the same pose model, on the seeds both covered.", "",
             "| env | slip | agent | pose model | full coverage | map correct | mean steps | × frontier | "
             "conflicts (mean) | ms CPU / step (median) |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    key = lambda r: (r["env"], r["slip"], r["agent"], r["model"])  # noqa: E731
    groups: dict[tuple, list[dict]] = {}
    for record in records:
        groups.setdefault(key(record), []).append(record)
    for (env, slip, agent, model), rows in groups.items():
        full = [r for r in rows if r["steps_coverage"] is not None]
        correct = [r["map_correct"] for r in rows if r["map_correct"] is not None]
        ratio = "–"
        if agent == "hierarchical":
            base = {r["seed"]: r["steps_coverage"] for r in groups.get((env, slip, "frontier", model), [])}
            paired = [(r["steps_coverage"], base[r["seed"]]) for r in full if base.get(r["seed"]) is not None]
            if paired:
                ratio = f"{np.mean([a for a, _ in paired]) / np.mean([b for _, b in paired]):.3f}"
        lines.append(f"| {env} | {slip} | {agent} | {model} | {len(full)}/{len(rows)} | "
                     f"{f'{sum(correct)}/{len(correct)}' if correct else '–'} | "
                     f"{_cell([r['steps_coverage'] for r in full], '{:.1f}')} | {ratio} | "
                     f"{_cell([r['pose_conflicts'] for r in rows], '{:.1f}')} | "
                     f"{np.median([r['cpu_ms_per_step_median'] for r in rows]):.2f} |")
    lines += ["", "All worlds together:", ""]
    for slip in slips:
        for model in MODELS if slip else (SAME,):
            rows = [r for r in records if r["slip"] == slip and r["model"] == model and r["agent"] == "hierarchical"]
            full = sum(r["steps_coverage"] is not None for r in rows)
            correct = sum(bool(r["map_correct"]) for r in rows)
            lines.append(f"- slip {slip}, hierarchical, {model}: full coverage {full}/{len(rows)}, "
                         f"map correct {correct}/{len(rows)}.")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--slips", default="0,0.1,0.2")
    parser.add_argument("--envs", default=",".join(ENVS))
    args = parser.parse_args()
    slips = [float(s) for s in args.slips.split(",")]
    load = os.getloadavg()
    began = time.time()
    records = measure(args.envs.split(","), slips, args.seeds)
    RESULTS.mkdir(exist_ok=True)
    text = markdown(records, load, args.seeds, slips)
    (RESULTS / "cell_slip.json").write_text(json.dumps(
        {"load_average": load, "seconds": time.time() - began, "seeds": args.seeds, "slips": slips,
         "records": records}, indent=1))
    (RESULTS / "cell_slip.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
