"""Exploring under uncertainty: success and steps against slip and colour noise (`envs.uncertainty`).

For each agent, slip and colour-noise level and world of the grid, seeded runs of ``experiments.agents.run``
(the starts of ``aifgraph reproduce``, the paper's step limits): the share of runs that learn the structure,
the mean steps of those that do, and the mean rooms mapped twice and false edges of the final maps (our
agents; the CSCG baselines are scored by their own runner, without map errors). Writes
``docs/results/noise.md``, ``noise.json`` and ``noise.png``, and prints the table with the machine's load.

    python benchmarks/noise.py [--agents ours_robust,ours,ours_paper,cscg] [--slips 0,0.05,0.1,0.2]
                               [--colour-noises 0,0.05,0.1] [--seeds 10] [--jobs 2] [--add] [--replot]

An agent named ``"ours_robust (mmp)"`` is that agent with MMP inference. ``--add`` merges the new runs into the saved ``noise.json`` (a run of the same agent, world, noise and seed
is replaced), so that agents can be measured on different grids of noise levels. The table's last section
checks the acceptance level (slip 0.1, colour noise 0.05) of every agent against its own noiseless runs:
share of runs that learned the structure, mean steps against the noiseless mean, share of final maps
without a false edge; then the median CPU time of one agent step of the robust agent at that level on
grid_4x4, beside ``IMPROVED`` without noise in the same run.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from aifgraph.experiments.agents import (AGENTS, OURS_CONFIGS, AgentOptions, load_world, make_env, run, start_room,
                                         step_limit)
from aifgraph.experiments.episode import run_episode
from aifgraph.experiments.summary import PAPER_WORLDS
from aifgraph.models.navigation.agent import NavigationAgent


def one(agent: str, world_name: str, slip: float, colour_noise: float, seed: int) -> dict:
    """One seeded run; ``agent`` is an agent name, or ``"name (mmp)"`` for one of ours with MMP."""
    name, _, mode = agent.partition(" (")
    inference = {"": "fixed-point", "mmp)": "mmp"}[mode]
    outcome = run(load_world(world_name), name, seed=seed,
                  options=AgentOptions(inference=inference, slip=slip, colour_noise=colour_noise))
    keep = ("success", "steps_structure", "steps_run", "clean_map", "success_clean", "rooms_mapped_twice", "false_edges",
            "steps_lost")
    return {"agent": agent, "world": world_name, "slip": slip, "colour_noise": colour_noise, "seed": seed,
            **{k: outcome.summary.get(k) for k in keep}}


class _Timed:
    """An agent whose every ``step`` is timed in CPU seconds of this process."""

    def __init__(self, agent):
        self.agent, self.cpu = agent, []

    def step(self, observation):
        began = time.process_time()
        action = self.agent.step(observation)
        self.cpu.append(time.process_time() - began)
        return action

    def __getattr__(self, name):
        return getattr(self.agent, name)


CPU_CHECK = (("ours_robust", "grid_4x4", 0.1, 0.05), ("ours", "grid_4x4", 0.0, 0.0))
"""The CPU check: the robust agent at the acceptance level, and (the same-run baseline) ``IMPROVED`` without
noise, on grid_4x4."""


def step_cpu(seeds: int) -> dict:
    """Median CPU ms of one agent step (scoring excluded) over ``seeds`` runs of each of :data:`CPU_CHECK`."""
    out = {}
    for agent, world_name, slip, colour_noise in CPU_CHECK:
        world, cpu = load_world(world_name), []
        for seed in range(seeds):
            timed = _Timed(NavigationAgent(OURS_CONFIGS[agent], seed=seed))
            run_episode(make_env(world, AgentOptions(slip=slip, colour_noise=colour_noise)), timed,
                        max_steps=step_limit(world), seed=seed, start=start_room(world, seed))
            cpu += timed.cpu
        out[f"{agent} on {world_name}, slip {slip:g}, colour noise {colour_noise:g}"] = float(np.median(cpu) * 1e3)
    return out


def cells(records: list[dict]) -> dict:
    """``(agent, slip, colour_noise, world) -> {runs, success_rate, mean_steps, twice, false_edges}``."""
    out = {}
    keys = sorted({(r["agent"], r["slip"], r["colour_noise"], r["world"]) for r in records})
    for key in keys:
        mine = [r for r in records if (r["agent"], r["slip"], r["colour_noise"], r["world"]) == key]
        done = [r["steps_structure"] for r in mine if r["success"]]
        errors = [r for r in mine if r["false_edges"] is not None]
        out[key] = {
            "runs": len(mine), "success_rate": len(done) / len(mine),
            "mean_steps": float(np.mean(done)) if done else None,
            "twice": float(np.mean([r["rooms_mapped_twice"] for r in errors])) if errors else None,
            "false_edges": float(np.mean([r["false_edges"] for r in errors])) if errors else None,
        }
    return out


def markdown(records: list[dict], load, seeds: int, cpu: dict | None = None) -> str:
    table = cells(records)
    agents = sorted({r["agent"] for r in records})
    worlds = [w for w in PAPER_WORLDS if any(r["world"] == w for r in records)]
    levels = sorted({(r["slip"], r["colour_noise"]) for r in records})
    lines = ["# Exploring under uncertainty", "",
             f"`python benchmarks/noise.py`: {seeds} seeded starts per world (the starts of `aifgraph reproduce`), "
             f"the paper's step limits; agents measured on different grids of levels are merged with `--add`, and "
             f"a level an agent was not run at has no row. Load average when run (the highest seen): "
             f"{load[0]:.2f}, {load[1]:.2f}, {load[2]:.2f}.", "",
             "Each cell: share of runs that learned the structure, mean steps of those (in brackets), and the mean "
             "rooms mapped twice / false edges of the final maps.", ""]
    for agent in agents:
        lines += [f"## {agent}: {AGENTS[agent.partition(' (')[0]]}", "", "| slip, colour noise | " + " | ".join(worlds) + " |",
                  "|---|" + "---|" * len(worlds)]
        for slip, colour in levels:
            row = []
            for world in worlds:
                c = table.get((agent, slip, colour, world))
                if c is None:
                    row.append("")
                    continue
                steps = f" ({c['mean_steps']:.1f})" if c["mean_steps"] is not None else ""
                errors = "" if c["twice"] is None else f"; {c['twice']:.1f} / {c['false_edges']:.1f}"
                row.append(f"{100 * c['success_rate']:.0f}%{steps}{errors}")
            if any(row):
                lines.append(f"| {slip:g}, {colour:g} | " + " | ".join(row) + " |")
        lines.append("")
    lines += acceptance(records, worlds)
    if cpu:
        (robust, robust_ms), (baseline, baseline_ms) = cpu.items()
        lines += ["## CPU per agent step", "",
                  f"Median CPU time of one agent step (`time.process_time`, scoring excluded), in this run: "
                  f"{robust}: {robust_ms:.1f} ms; the baseline {baseline}: {baseline_ms:.1f} ms "
                  f"(ratio {robust_ms / baseline_ms:.2f}).", ""]
    return "\n".join(lines)


ACCEPTANCE_LEVEL = (0.1, 0.05)
"""Slip and colour noise of the issue's acceptance check."""


def acceptance(records: list[dict], worlds: list[str]) -> list[str]:
    """The acceptance section: per agent and world at :data:`ACCEPTANCE_LEVEL`, against its noiseless runs."""
    table = cells(records)
    lines = [f"## At slip {ACCEPTANCE_LEVEL[0]:g}, colour noise {ACCEPTANCE_LEVEL[1]:g}, against the same agent "
             "without noise", "",
             "Each cell: runs that learned the structure; mean steps / noiseless mean steps; final maps without a "
             "false edge (our agents; the CSCG's map is not scored for errors).", "",
             "| agent | " + " | ".join(worlds) + " |", "|---|" + "---|" * len(worlds)]
    for agent in sorted({r["agent"] for r in records}):
        row = []
        for world in worlds:
            noisy = table.get((agent, *ACCEPTANCE_LEVEL, world))
            clean = table.get((agent, 0.0, 0.0, world))
            mine = [r for r in records if (r["agent"], r["slip"], r["colour_noise"], r["world"])
                    == (agent, *ACCEPTANCE_LEVEL, world)]
            if noisy is None:
                row.append("")
                continue
            ratio = ("" if noisy["mean_steps"] is None or clean is None or clean["mean_steps"] is None
                     else f"{noisy['mean_steps'] / clean['mean_steps']:.2f}x")
            scored = [r for r in mine if r["false_edges"] is not None]
            clean_maps = f"{100 * np.mean([r['false_edges'] == 0 for r in scored]):.0f}%" if scored else "-"
            row.append(f"{100 * noisy['success_rate']:.0f}%; {ratio or '-'}; {clean_maps}")
        lines.append(f"| {agent} | " + " | ".join(row) + " |")
    lines.append("")
    return lines


def figure(records: list[dict], path: Path) -> None:
    """Success rate and mean steps (over the worlds) against slip: a colour per agent, a line style per
    colour-noise level."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    agents = sorted({r["agent"] for r in records})
    colours = plt.get_cmap("tab10").colors
    styles = {noise: style for noise, style in zip(sorted({r["colour_noise"] for r in records}), ("-", "--", ":"))}
    for index, agent in enumerate(agents):
        for colour, style in styles.items():
            slips = sorted({r["slip"] for r in records if r["agent"] == agent and r["colour_noise"] == colour})
            if not slips:
                continue
            rate, steps = [], []
            for slip in slips:
                mine = [r for r in records if (r["agent"], r["colour_noise"], r["slip"]) == (agent, colour, slip)]
                done = [r["steps_structure"] for r in mine if r["success"]]
                rate.append(100 * len(done) / len(mine))
                steps.append(np.mean(done) if done else np.nan)
            kwargs = {"color": colours[index % len(colours)], "linestyle": style, "marker": "o"}
            axes[0].plot(slips, rate, label=f"{agent}, colour noise {colour:g}", **kwargs)
            axes[1].plot(slips, steps, **kwargs)
    axes[0].set(xlabel="slip", ylabel="runs that learned the structure (%)", ylim=(-5, 105))
    axes[1].set(xlabel="slip", ylabel="mean steps of those runs", yscale="log")
    fig.legend(loc="center right", fontsize=7)
    fig.suptitle("Exploring under uncertainty (all seven worlds together)")
    fig.tight_layout(rect=(0, 0, 0.8, 1))
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _floats(text: str) -> list[float]:
    return [float(v) for v in text.split(",")]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agents", default="ours_robust,ours,ours_paper,cscg",
                        help="agent names; 'NAME (mmp)' runs one of ours with MMP")
    parser.add_argument("--worlds", default=",".join(PAPER_WORLDS))
    parser.add_argument("--slips", type=_floats, default=[0.0, 0.05, 0.1, 0.2])
    parser.add_argument("--colour-noises", type=_floats, default=[0.0, 0.05, 0.1])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parent.parent / "docs" / "results")
    parser.add_argument("--add", action="store_true", help="merge the runs into OUT/noise.json")
    parser.add_argument("--replot", action="store_true", help="rewrite the table and figure from OUT/noise.json")
    args = parser.parse_args()
    if args.replot:
        saved = json.loads((args.out / "noise.json").read_text())
        records, load, seeds, cpu = saved["runs"], saved["load_average"], saved["seeds"], saved.get("cpu")
    else:
        jobs = list(itertools.product(args.agents.split(","), args.worlds.split(","), args.slips,
                                      args.colour_noises, range(args.seeds)))
        with ProcessPoolExecutor(max_workers=args.jobs) as pool:
            records = list(pool.map(one, *zip(*jobs)))
        cpu = step_cpu(args.seeds)
        load, seeds = os.getloadavg(), args.seeds
        if args.add and (args.out / "noise.json").exists():
            key = lambda r: (r["agent"], r["world"], r["slip"], r["colour_noise"], r["seed"])  # noqa: E731
            saved = json.loads((args.out / "noise.json").read_text())
            new = {key(r) for r in records}
            records = [r for r in saved["runs"] if key(r) not in new] + records
            load = [max(a, b) for a, b in zip(load, saved["load_average"])]
            seeds = max(seeds, saved["seeds"])
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "noise.json").write_text(json.dumps({"load_average": list(load), "seeds": seeds, "cpu": cpu,
                                                         "runs": records}, indent=1) + "\n")
    text = markdown(records, load, seeds, cpu)
    (args.out / "noise.md").write_text(text)
    figure(records, args.out / "noise.png")
    print(text)


if __name__ == "__main__":
    main()
