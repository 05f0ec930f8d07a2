"""The command line at cell level: ``explore`` in a real MiniGrid world (``--env MiniGrid-...`` or a world built
tile by tile, ``--world NAME --room-size N``), ``goal`` (explore, then reach a goal) and ``sweep``, the
resumable sweep of cell-level agents over environments and seeds.

The commands' parsers are built in `experiments.cli`; this module runs them (`experiments.cli_output.UsageError`
for bad input).
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from importlib.metadata import version as package_version
from pathlib import Path

import gymnasium
import numpy as np

from aifgraph.envs import NOISE_OPTIONS
from aifgraph.envs.minigrid_cells import MiniGridTask, make_task
from aifgraph.experiments import agents, files
from aifgraph.experiments.agents import source_hash
from aifgraph.experiments.cell_episode import CELL_AGENTS, run_cell_episode
from aifgraph.experiments.cell_scoring import places_in_world
from aifgraph.experiments.cli_output import (StepBar, UsageError, animation_file, layout_world, output_dir, swept,
                                             write_episode)
from aifgraph.experiments.sweep import RUNS_FILE, RunSpec, fingerprint_of

DEFAULT_ROOM_SIZE = 5
"""Floor tiles per room side of a project world built at tile level when ``--room-size`` is not given."""
CELL_OPTIONS = {"command", "world", "layout", "env", "agent", "seed", "max_steps", "out", "no_figures",
                "no_progress", "room_size", "animate", "fps", "slip"}
"""The ``explore`` options that apply at cell level; giving another is an error."""
EPISODE_FIGURE = "path.png"
COVERAGE_FIGURE = "coverage.png"
RUN_FIELDS = ("env", "agent", "seed", "coverage", "steps_coverage", "steps_run", "coverage_steps",
              "coverage_values", "cpu_ms_per_step_median")
"""What every sweep record holds (resume drops records without them)."""


def is_cell_level(args) -> bool:
    """Whether ``explore`` runs at cell level: a MiniGrid id as ``--env``, ``--room-size``, or a cell agent."""
    return (args.room_size is not None or args.env not in (None, *agents.ENVS) or args.agent in CELL_AGENTS)


def env_id(text: str) -> str:
    """``--env``: ``rooms``, ``minigrid`` (the room-level environments) or a registered MiniGrid id."""
    if text in agents.ENVS or text in gymnasium.registry and text.startswith("MiniGrid-"):
        return text
    known = ", ".join(sorted(i for i in gymnasium.registry if i.startswith("MiniGrid-"))[:5])
    raise ValueError(f"unknown env {text!r}: give rooms, minigrid or a MiniGrid environment id ({known}, ...)")


def task_of(args) -> MiniGridTask:
    """The task ``explore``'s or ``goal``'s arguments name (checked); ``--slip``, the probability that a
    ``forward`` fails, is the world's and the agent's belief (`models.cells.CellMap`)."""
    slip = args.slip or 0.0
    if args.room_size is not None and (args.room_size < 3 or args.room_size % 2 == 0):
        raise UsageError(f"--room-size must be odd and at least 3, got {args.room_size}")
    from_world = args.world is not None or args.layout is not None
    if args.env not in (None, *agents.ENVS):
        if from_world or args.room_size is not None:
            raise UsageError(f"--env {args.env} is a MiniGrid environment: give no --world, --layout or "
                             "--room-size with it")
        return MiniGridTask(args.env, slip=slip)
    if not from_world:
        raise UsageError("give --world or --layout (with --room-size), or --env MINIGRID_ID")
    if args.env is not None:
        raise UsageError(f"--env {args.env} is a room-level environment; at cell level the world is built "
                         "tile by tile from --world / --layout and --room-size")
    size = DEFAULT_ROOM_SIZE if args.room_size is None else args.room_size
    world = args.world if args.layout is None else layout_world(args.layout)
    return MiniGridTask(world=world, room_size=size, slip=slip)


def check_explore_args(args) -> None:
    """Refuse the room-level options at cell level, and an agent that is not a cell agent."""
    given = sorted(name for name, value in vars(args).items()
                   if name not in CELL_OPTIONS and value is not None and value is not False)
    if given:
        flags = ", ".join("--" + name.replace("_", "-") for name in given)
        raise UsageError(f"{flags}: room-level option(s), not for an agent in a MiniGrid world at cell level")
    if args.agent not in CELL_AGENTS:
        raise UsageError(f"--agent {args.agent!r} is a room-level agent; at cell level choose one of "
                         f"{', '.join(CELL_AGENTS)}")


def explore(args) -> int:
    """``explore`` at cell level."""
    check_explore_args(args)
    if args.fps is not None and args.animate is None:
        raise UsageError("--fps is the frame rate of --animate: give --animate too")
    try:
        task = task_of(args)
    except ValueError as error:
        raise UsageError(str(error)) from None
    out = output_dir(args.out or Path("results", "explore", f"{task.name.replace('/', '_')}-{args.agent}-s{args.seed}"),
                     "--out")
    animation = None if args.animate is None else animation_file(out, args.animate)
    with files.DirectoryLock(out):
        bar = StepBar(f"{task.name} {args.agent}", args.no_progress, first_step=1)
        try:
            episode = run_cell_episode(task, args.agent, args.seed, args.max_steps, on_step=bar)
        finally:
            bar.close()
        summary = episode.summary

        def write_rest() -> list[Path]:
            from aifgraph.experiments.figures.cells import coverage_figure, episode_animation, episode_figure

            title = f"{task.name}, {args.agent}, seed {args.seed}: {summary['steps_run']} steps"
            written = []
            if animation is not None:
                written.append(episode_animation(task.render(agent=False), episode.first_seen, episode.poses,
                                                 animation, fps=args.fps or 4, title=f"{task.name}, {args.agent}"))
            if args.no_figures:
                return written
            agent, places, exits = episode.agent, None, ()
            if agent.place_map is not None:
                places = places_in_world(agent.place_map, agent.cell_map, task.truth)
                exits = agent.place_map.exits()
            return written + [
                episode_figure(task.render(agent=False), episode.seen, episode.poses, out / EPISODE_FIGURE,
                               title=title + " (shaded: never seen)", places=places, exits=exits),
                coverage_figure({task.name: {args.agent: [episode.coverage_curve()]}}, out / COVERAGE_FIGURE,
                                title=title)]

        written = write_episode(out, summary, episode.steps, write_rest)
    print("\n".join(summary_lines(summary)))
    print("wrote " + ", ".join(str(p) for p in written))
    return 0


def summary_lines(summary: dict) -> list[str]:
    full = summary["steps_coverage"]
    return [
        f"{summary['env']}, {summary['agent']}, seed {summary['seed']}, start {tuple(summary['start'])}: "
        f"{summary['reachable_cells']} reachable cells in {summary['rooms']} rooms",
        f"  every reachable cell seen: {'step ' + str(full) if full is not None else 'no'} "
        f"(coverage {summary['coverage']:.3f}, {summary['steps_run']} steps of at most {summary['max_steps']})",
        f"  {summary['cpu_ms_per_step_median']:.2f} ms CPU per step (median), {summary['cpu_seconds']:.2f} CPU s",
    ]


def goal(args) -> int:
    """``goal`` at cell level: explore, then reach ``--goal`` (`experiments.cell_goal`)."""
    from aifgraph.experiments.cell_goal import parse_goal, run_cell_goal

    given = [flag for flag, value in (("--map", args.map), ("--start", args.start), ("--agent", args.agent))
             if value is not None]
    given += ["--" + name.replace("_", "-") for name in NOISE_OPTIONS
              if name != "slip" and getattr(args, name) is not None]
    given += [flag for flag, value, default in (("--inference", args.inference, "fixed-point"),
                                                 ("--planner", args.planner, "policies")) if value != default]
    if args.close or args.open:
        given.append("--close/--open")
    if given:
        raise UsageError(f"{', '.join(given)}: room-level option(s), not for the goal mode at cell level")
    if args.env == "rooms":
        args.env = None
    try:
        target = parse_goal(args.goal)
        task = task_of(args)
    except ValueError as error:
        raise UsageError(str(error)) from None
    out = output_dir(args.out or Path("results", "goal", f"{task.name}-{target.name.replace(' ', '_')}-s{args.seed}"),
                     "--out")
    with files.DirectoryLock(out):
        try:
            summary = run_cell_goal(task, args.goal, args.seed, args.max_steps)
        except ValueError as error:
            raise UsageError(f"--goal: {error}") from None
        files.remove_stray_temporaries(out)
        files.write_text(out / "summary.json", json.dumps(summary, indent=1) + "\n")
    how = "by its cognitive map" if summary["by_cognitive_map"] else "by its motion level"
    print(f"{summary['env']}, goal {summary['goal']}, seed {summary['seed']}: explored in "
          f"{summary['explore_steps']} steps (map of places correct: {summary['map_correct']})")
    outcome = "reached" if summary["reached"] else "did not reach"
    print(f"  {outcome} the goal {how} in {summary['steps']} steps (shortest from there: {summary['shortest']})")
    print(f"wrote {out / 'summary.json'}")
    return 0


# --- sweep -----------------------------------------------------------------------------------------------


def sweep_specs(envs: Sequence[str], agent_names: Sequence[str], runs: int, max_steps: int | None) -> list[RunSpec]:
    """Every environment x agent x seed ``0 .. runs - 1``; ``max_steps = 0`` in a spec means the default limit
    (`experiments.cell_episode.default_step_limit`)."""
    return [RunSpec(env, agent, seed, max_steps or 0) for env in envs for agent in agent_names for seed in range(runs)]


def run_spec(spec: RunSpec) -> dict:
    """One sweep run's record: the episode's summary, its coverage curve and the machine's load average (1
    minute) when it ended, beside its CPU times (the machines are shared)."""
    episode = run_cell_episode(make_task(spec.world), spec.agent, spec.seed, spec.max_steps or None)
    steps, values = episode.coverage_curve()
    return {**episode.summary, "coverage_steps": steps, "coverage_values": values,
            "load_average": os.getloadavg()[0]}


def fingerprint(spec: RunSpec) -> str:
    """A hash of the spec, the package's version and its source code."""
    return fingerprint_of({"spec": spec.to_json(), "version": package_version("aifgraph"), "source": source_hash()})


def check_env_list(text: str) -> list[str]:
    """``--envs``: MiniGrid ids and ``WORLD@ROOM_SIZE`` names, each buildable."""
    names = [n for n in text.split(",") if n]
    if not names:
        raise ValueError("give at least one environment")
    for name in names:
        make_task(name)
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ValueError(f"environment {', '.join(twice)} given twice: name each once")
    return names


def sweep(args) -> int:
    """``sweep``: run, resume and report (``summary.md``, ``coverage.png``)."""
    specs = sweep_specs(args.envs, args.agents, args.runs, args.max_steps)
    out = output_dir(args.out or Path("results", "sweep"), "--out")
    with files.DirectoryLock(out):
        records = swept("sweep", specs, run_spec, out, args, fingerprint=fingerprint, fields=RUN_FIELDS)
        table = summary_table(records)
        files.write_text(out / "summary.md", summary_markdown(records, table, figure=not args.no_figures))
        paths = [out / RUNS_FILE, out / "summary.md"]
        if not args.no_figures:
            from aifgraph.experiments.figures.cells import coverage_figure

            paths.append(coverage_figure(coverage_curves(records), out / COVERAGE_FIGURE,
                                         title="coverage against primitive steps (mean, range shaded)"))
    print(table)
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0


def coverage_curves(records: list[dict]) -> dict:
    curves: dict = {}
    for r in records:
        curves.setdefault(r["env"], {}).setdefault(r["agent"], []).append((r["coverage_steps"], r["coverage_values"]))
    return curves


def summary_table(records: list[dict]) -> str:
    """Markdown: per environment and agent, the runs, full coverage, steps to it, the paired ratio of steps to
    nearest-frontier exploration's (runs where both covered everything), the runs whose map of places was
    correct and those with a room mapped twice (agents with such a map), and CPU per step."""
    by = {}
    for r in records:
        by.setdefault((r["env"], r["agent"]), {})[r["seed"]] = r
    lines = ["| env | agent | runs | full coverage | steps to full coverage (mean ± std) | × frontier (paired) | "
             "map correct | rooms mapped twice | ms CPU / step (median) |", "|---|---|---|---|---|---|---|---|---|"]
    envs = list(dict.fromkeys(r["env"] for r in records))
    agent_order = list(dict.fromkeys(r["agent"] for r in records))
    for (env, agent), runs in sorted(by.items(), key=lambda kv: (envs.index(kv[0][0]), agent_order.index(kv[0][1]))):
        full = [r["steps_coverage"] for r in runs.values() if r["steps_coverage"] is not None]
        frontier = by.get((env, "frontier"), {})
        pairs = [(r["steps_coverage"], frontier[s]["steps_coverage"]) for s, r in runs.items()
                 if s in frontier and r["steps_coverage"] is not None and frontier[s]["steps_coverage"]]
        ratio = f"{np.mean([a for a, _ in pairs]) / np.mean([b for _, b in pairs]):.2f}" if pairs else "–"
        steps = f"{np.mean(full):.1f} ± {np.std(full):.1f}" if full else "–"
        cpu = np.median([r["cpu_ms_per_step_median"] for r in runs.values()])
        scored = [r for r in runs.values() if r.get("map_correct") is not None]
        correct = f"{sum(r['map_correct'] for r in scored)}/{len(scored)}" if scored else "–"
        twice = f"{sum(r['rooms_mapped_twice'] > 0 for r in scored)}/{len(scored)}" if scored else "–"
        lines.append(f"| {env} | {agent} | {len(runs)} | {len(full)}/{len(runs)} | {steps} | {ratio} | {correct} | "
                     f"{twice} | {cpu:.2f} |")
    return "\n".join(lines) + "\n"


def _load_line(records: list[dict]) -> list[str]:
    """The machine's load beside the CPU column: its 1-minute average when each run ended (runs recorded by an
    older version have none)."""
    loads = [r["load_average"] for r in records if "load_average" in r]
    if not loads:
        return ["The load of the machine was not recorded with these runs.", ""]
    return [f"Load average (1 minute) when the runs ended: median {np.median(loads):.1f}, {min(loads):.1f} to "
            f"{max(loads):.1f}.", ""]


def summary_markdown(records: list[dict], table: str, figure: bool = True) -> str:
    agents_run = list(dict.fromkeys(r["agent"] for r in records))
    return "\n".join([
        "# aifgraph sweep", "",
        f"{len(records)} runs. Run k resets the environment with seed k (the same layout and start for every "
        "agent) and seeds the agent with k. A run stops when every reachable cell has been seen, when the agent "
        "has nothing left to explore, or at its step limit (default 20 × the reachable cells). Coverage is the "
        "share of reachable cells seen; the × frontier column is the ratio of mean steps to full coverage over "
        "the seeds where both agents covered everything. Map correct: the places map one to one onto the true rooms "
        "and the exits are exactly the true doors; rooms mapped twice: runs where two places or more stand for "
        "one room (`experiments.cell_scoring`; agents with a map of places only).", "",
        *[f"- **{name}**: {CELL_AGENTS[name]}." for name in agents_run], "",
        *_load_line(records),
        table,
        *([f"![coverage against steps, agent against agent]({COVERAGE_FIGURE})", ""] if figure else []),
    ])
