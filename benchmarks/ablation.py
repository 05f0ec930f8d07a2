"""The ablation ladder: the authors' agent (``PAPER``), each of our switches added to it alone, and all of them
(``IMPROVED``), on the paper's seven worlds, 10 seeded starts each.

For each rung and world: steps until the structure is learned and until every room is visited (mean and
std over the successful runs), failures (the paper's step limits, 400 and 600) and CPU milliseconds per
agent step (median over the runs of the episode's CPU time divided by its steps, scoring excluded). The
authors' measured means (``AUTHORS_MEASURED``, their code unchanged on a machine like ours) are context, not
a baseline. Writes ``docs/results/ablation.md``, ``docs/results/ablation.json`` and
``docs/results/ablation.png``, and prints the table with the machine's load.

    python benchmarks/ablation.py [--seeds 10] [--jobs 2] [--out docs/results] [--replot]
"""

from __future__ import annotations

import argparse
import json
import os
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

import numpy as np

from aifgraph.envs import RoomsEnv, named_world, oracle
from aifgraph.experiments.agents import start_room, step_limit
from aifgraph.experiments.summary import PAPER_WORLDS
from aifgraph.models.navigation.agent import NavigationAgent
from aifgraph.models.navigation.config import IMPROVED, PAPER, SWITCHES

AUTHORS_MEASURED = dict(zip(PAPER_WORLDS, (14.5, 16.5, 35.7, 44.7, 12.7, 14.0, 16.3)))
"""Mean steps until the structure is learned of the authors' agent, measured on their code unchanged
(``docs/paper_agent.md`` section 5; VANILLA inference): context for the ``PAPER`` row."""


CUMULATIVE = ("certain_pose", "imagine_known_links", "accumulate_colour_counts", "imagine_at_start",
              "support_floor", "sparse_transitions", "kidnap_detection", "seek_frontier")
"""The order in which the cumulative rungs add the switches (each rung keeps the ones before it)."""
NO_RUNG = ("mmp_shared_window", "goal_preference", "lost_view_limit", "displacement_filter", "settle_on_goal",
           "goal_search")
"""Switches that change nothing in fixed-point exploration of these worlds (MMP inference only, goal mode
only, steps while lost, which ``IMPROVED`` never is here, and displacements, of which there are none): they
get no rung of their own and are set with the last one (the MMP rows of ``docs/results/summary.md`` compare
``PAPER`` and ``IMPROVED`` there)."""


def ladder() -> dict[str, object]:
    """Rung name -> config: ``PAPER``; ``PAPER`` plus each switch of ``SWITCHES`` alone; then the switches
    added one after another in the order of :data:`CUMULATIVE`, the last of which is ``IMPROVED``."""
    rungs = {"PAPER (the authors' agent)": PAPER}
    for name in CUMULATIVE:
        rungs[f"PAPER + {name}"] = replace(PAPER, **{name: getattr(IMPROVED, name)})
    config = PAPER
    for k, name in enumerate(CUMULATIVE):
        config = replace(config, **{name: getattr(IMPROVED, name)})
        if k == len(CUMULATIVE) - 1:
            config = replace(config, **{other: getattr(IMPROVED, other) for other in NO_RUNG})
        rungs[f"{'PAPER' if k == 0 else '...'} + {name}" + (" = IMPROVED" if k == len(CUMULATIVE) - 1 else "")] = config
    if config != IMPROVED or set(CUMULATIVE) | set(NO_RUNG) != set(SWITCHES):
        raise AssertionError("the ladder must end at IMPROVED and name every switch")
    return rungs


def run(rung: str, world_name: str, seed: int) -> dict:
    """One seeded episode; the agent's CPU time is measured around its steps only."""
    world = named_world(world_name)
    start = start_room(world, seed)
    agent = NavigationAgent(ladder()[rung], seed=seed)
    cpu = [0.0]
    step = agent.step

    def timed(observation):
        began = time.process_time()
        action = step(observation)
        cpu[0] += time.process_time() - began
        return action

    agent.step = timed
    from aifgraph.experiments.episode import run_episode
    trace = run_episode(RoomsEnv(world), agent, max_steps=step_limit(world), start=start)
    return {"rung": rung, "world": world_name, "seed": seed, "start": list(start),
            "oracle": oracle(world, start).value, "steps_structure": trace.steps_structure,
            "steps_discovery": trace.steps_discovery, "steps": len(trace.actions),
            "cpu_ms_per_step": 1e3 * cpu[0] / len(trace.actions)}


def summarise(records: list[dict]) -> dict:
    cells = {}
    for rung in ladder():
        for world in PAPER_WORLDS:
            mine = [r for r in records if r["rung"] == rung and r["world"] == world]
            done = [r["steps_structure"] for r in mine if r["steps_structure"] is not None]
            found = [r["steps_discovery"] for r in mine if r["steps_discovery"] is not None]
            cells[rung, world] = {
                "runs": len(mine), "failures": len(mine) - len(done),
                "structure_mean": float(np.mean(done)) if done else None,
                "structure_std": float(np.std(done)) if done else None,
                "discovery_mean": float(np.mean(found)) if found else None,
                "oracle_mean": float(np.mean([r["oracle"] for r in mine])),
                "cpu_ms_per_step": float(np.median([r["cpu_ms_per_step"] for r in mine])),
            }
    return cells


def _cell(c: dict, key: str) -> str:
    if c[f"{key}_mean"] is None:
        return f"— ({c['failures']}/{c['runs']} failed)"
    text = f"{c[f'{key}_mean']:.1f}" + (f" ± {c['structure_std']:.1f}" if key == "structure" else "")
    return text + (f" ({c['failures']}/{c['runs']} failed)" if c["failures"] and key == "structure" else "")


def markdown(cells: dict, load: tuple[float, float, float], seeds: int) -> str:
    paper_3x3 = cells["PAPER (the authors' agent)", "grid_3x3"]["cpu_ms_per_step"]
    head = "| rung | " + " | ".join(PAPER_WORLDS) + " | CPU ms/step |"
    rule = "|---|" + "---|" * (len(PAPER_WORLDS) + 1)
    lines = [f"# Ablation ladder: the authors' agent, then each switch alone, then all", "",
             f"`python benchmarks/ablation.py --seeds {seeds}`: {seeds} seeded starts per world (the starts of "
             "`aifgraph reproduce`), the paper's step limits. Load average when run: "
             f"{load[0]:.2f}, {load[1]:.2f}, {load[2]:.2f}. CPU ms/step: the median over the runs of the agent's "
             "CPU time per step (scoring excluded), over all worlds.", "",
             "The first row is the paper's agent as its authors' code runs it (`PAPER`); every other row is ours: "
             "`PAPER` with one switch of `NavigationConfig` turned on alone (`PAPER + name`), then the switches "
             "added one after another from `PAPER + certain_pose` (`... + name` keeps it and every switch above "
             "it), the last of which is "
             "`IMPROVED`, all of them.", "",
             f"`{'`, `'.join(NO_RUNG)}` change nothing in fixed-point exploration of these worlds (MMP inference "
             "only, goal mode only, steps while lost, displacements), so they have no rung of their own: they are "
             "set with the last rung; the MMP rows of `summary.md` compare `PAPER` and `IMPROVED` there.", "",
             f"`PAPER`'s CPU per step on grid_3x3: {paper_3x3:.1f} ms (median over its runs).", "",
             "## Steps until the structure is learned (mean ± std over successful runs)", "", head, rule]
    for rung in ladder():
        row = [_cell(cells[rung, w], "structure") for w in PAPER_WORLDS]
        cpu = np.median([cells[rung, w]["cpu_ms_per_step"] for w in PAPER_WORLDS])
        lines.append(f"| {rung} | " + " | ".join(row) + f" | {cpu:.1f} |")
    lines.append("| *authors' agent, measured on their code (context)* | "
                 + " | ".join(f"*{AUTHORS_MEASURED[w]}*" for w in PAPER_WORLDS) + " | *~560* |")
    oracle_row = [f"{cells[next(iter(ladder())), w]['oracle_mean']:.1f}" for w in PAPER_WORLDS]
    lines.append("| oracle (exact, same starts) | " + " | ".join(oracle_row) + " | |")
    lines += ["", "## Steps until every room is visited (mean)", "", head.replace(" CPU ms/step |", ""),
              "|---|" + "---|" * len(PAPER_WORLDS)]
    for rung in ladder():
        lines.append(f"| {rung} | " + " | ".join(_cell(cells[rung, w], "discovery") for w in PAPER_WORLDS) + " |")
    return "\n".join(lines) + "\n"


def figure(cells: dict, path: Path) -> None:
    """A heat map, rungs by worlds: mean steps until the structure is learned over the oracle (log colour
    scale), each cell annotated with the mean and the failures."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm

    rungs = list(ladder())
    ratio = np.full((len(rungs), len(PAPER_WORLDS)), np.nan)
    for i, rung in enumerate(rungs):
        for j, world in enumerate(PAPER_WORLDS):
            c = cells[rung, world]
            if c["structure_mean"] is not None:
                ratio[i, j] = c["structure_mean"] / c["oracle_mean"]
    fig, ax = plt.subplots(figsize=(11, 0.45 * len(rungs) + 1.8))
    image = ax.imshow(ratio, cmap="viridis_r", norm=LogNorm(vmin=1.0, vmax=max(4.0, np.nanmax(ratio))), aspect="auto")
    for i, rung in enumerate(rungs):
        for j, world in enumerate(PAPER_WORLDS):
            c = cells[rung, world]
            text = "all failed" if c["structure_mean"] is None else f"{c['structure_mean']:.1f}"
            if c["failures"] and c["structure_mean"] is not None:
                text += f"\n{c['failures']}/{c['runs']} failed"
            ax.text(j, i, text, ha="center", va="center", fontsize=7,
                    color="white" if not np.isnan(ratio[i, j]) and ratio[i, j] > 2 else "black")
    ax.set_xticks(range(len(PAPER_WORLDS)), PAPER_WORLDS, rotation=15)
    ax.set_yticks(range(len(rungs)), rungs, fontsize=8)
    fig.colorbar(image, ax=ax, label="mean steps / oracle (successful runs)")
    ax.set_title("Steps until the structure is learned: PAPER, each switch alone, then added in turn")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def write(records: list[dict], load, seeds: int, out: Path) -> str:
    """``ablation.md``, ``ablation.json`` and ``ablation.png`` in ``out`` from the run records."""
    cells = summarise(records)
    out.mkdir(parents=True, exist_ok=True)
    text = markdown(cells, load, seeds)
    (out / "ablation.md").write_text(text)
    (out / "ablation.json").write_text(json.dumps({"load_average": list(load), "seeds": seeds, "runs": records},
                                                  indent=1) + "\n")
    figure(cells, out / "ablation.png")
    return text


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parent.parent / "docs" / "results")
    parser.add_argument("--replot", action="store_true",
                        help="rewrite the table and figure from OUT/ablation.json without running")
    args = parser.parse_args()
    if args.replot:
        saved = json.loads((args.out / "ablation.json").read_text())
        print(write(saved["runs"], saved["load_average"], saved.get("seeds", args.seeds), args.out))
        return
    jobs = [(rung, world, seed) for rung in ladder() for world in PAPER_WORLDS for seed in range(args.seeds)]
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        records = list(pool.map(run, *zip(*jobs)))
    print(write(records, os.getloadavg(), args.seeds, args.out))


if __name__ == "__main__":
    main()
