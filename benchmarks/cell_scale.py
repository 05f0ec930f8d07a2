"""The hierarchical agent at cell level on larger worlds: steps, CPU per step and memory against the area seen.

For each size ``R`` (``random:RxR:8:SEED`` built tile by tile, rooms of 5 x 5 cells, `envs.minigrid_cells`) and
seed, the hierarchical agent and, as the same-command baseline, nearest-frontier exploration each run one
episode to full coverage (`experiments.cell_episode.run_cell_episode`) in a fresh process, and the run records

- ``cells``: the reachable cells; ``steps``: primitive actions to full coverage (None if not reached);
  ``map_correct`` (the hierarchical agent's map of places);
- ``cpu_ms_per_step_median``: the agent's own CPU per step (``act`` and ``observe``), median;
- ``peak_traced_mib``: the peak of the memory allocated during the episode (Python objects and numpy arrays,
  ``tracemalloc``; the episode is run a second time, traced, after the timed run: the same seeded steps),
  the agent's maps and plans above all, the simulator's steps too; ``bytes_per_cell``: that over the
  reachable cells, which stays flat if memory grows with the area seen;
- ``peak_rss_mib``: the process's peak RSS (the interpreter and its imports included; a 30-step warm-up
  episode of the same agent on ``grid_3x3@3`` first loads and compiles what the agent uses);
- ``load``: ``os.getloadavg()`` at the start and end of the run (the machine is shared: CPU time, not wall).

Writes ``benchmarks/results/cell_scale.json`` and ``.md``.

    python benchmarks/cell_scale.py [--sizes 4,8,12,16] [--seeds 2]
"""

from __future__ import annotations

import argparse
import os
import resource
import tracemalloc

from alone import run_alone
from results_file import RESULTS_DIR, write_results

AGENTS = ("hierarchical", "frontier")


def explore(size: int, seed: int, agent: str) -> dict:
    """One episode (module docstring), in the calling process."""
    from aifgraph.envs.minigrid_cells import make_task
    from aifgraph.experiments.cell_episode import run_cell_episode

    load_before = os.getloadavg()
    run_cell_episode(make_task("grid_3x3@3"), agent, seed, max_steps=30)  # warm-up: imports, compilation
    task = make_task(f"random:{size}x{size}:8:{seed}@5")
    summary = run_cell_episode(task, agent, seed).summary
    tracemalloc.start()
    traced = run_cell_episode(task, agent, seed).summary
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    if traced["steps_run"] != summary["steps_run"]:
        raise RuntimeError(f"the traced run took {traced['steps_run']} steps, the timed one {summary['steps_run']}")
    return {"size": size, "seed": seed, "agent": agent, "cells": summary["reachable_cells"],
            "rooms": summary["rooms"], "steps": summary["steps_coverage"], "map_correct": summary["map_correct"],
            "cpu_ms_per_step_median": summary["cpu_ms_per_step_median"], "peak_traced_mib": peak / 2**20,
            "bytes_per_cell": peak / summary["reachable_cells"],
            "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
            "load": [list(load_before), list(os.getloadavg())]}


def markdown(runs: list[dict]) -> str:
    lines = ["| agent | world | rooms | reachable cells | seed | steps to full coverage | map correct | "
             "ms CPU / step (median) | peak traced MiB | bytes / cell | peak RSS MiB | load (start, end) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in runs:
        lines.append(f"| {r['agent']} | random:{r['size']}x{r['size']}:8:{r['seed']}@5 | {r['rooms']} | {r['cells']} | "
                     f"{r['seed']} | {r['steps'] if r['steps'] is not None else 'not reached'} | "
                     f"{'–' if r['map_correct'] is None else r['map_correct']} | {r['cpu_ms_per_step_median']:.2f} | "
                     f"{r['peak_traced_mib']:.2f} | {r['bytes_per_cell']:.0f} | {r['peak_rss_mib']:.0f} | "
                     f"{r['load'][0][0]:.1f}, {r['load'][1][0]:.1f} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="4,8,12,16")
    parser.add_argument("--seeds", type=int, default=2)
    args = parser.parse_args()
    runs = []
    for size in (int(v) for v in args.sizes.split(",")):
        for seed in range(args.seeds):
            for agent in AGENTS:
                runs.append(run_alone(explore, size, seed, agent))
                print(markdown(runs[-1:]).splitlines()[-1], flush=True)
    text = markdown(runs)
    write_results("cell_scale", {"runs": runs, "markdown": text})
    (RESULTS_DIR / "cell_scale.md").write_text(
        "# The hierarchical agent on larger MiniGrid worlds\n\n"
        f"`python benchmarks/cell_scale.py --sizes {args.sizes} --seeds {args.seeds}` (2 cores, shared). Peak "
        "traced: the most memory allocated at once during the episode (tracemalloc, a second run of the same "
        "seeded episode); peak RSS: the run's own process, interpreter and imports included.\n\n" + text + "\n")
    print(text)


if __name__ == "__main__":
    main()
