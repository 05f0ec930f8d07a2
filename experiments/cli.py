"""``aifgraph``: the command line (also ``python -m aifgraph.experiments``).

Commands: ``worlds`` (the named worlds), ``explore`` (one episode, its summary, trace and figures; in a real
MiniGrid world at cell level with ``--env MINIGRID_ID`` or ``--room-size``, `experiments.cell_cli`),
``reproduce`` (the paper's experiment as a resumable sweep: tables and bar charts), ``sweep`` (cell-level
agents over MiniGrid worlds, resumable) and ``goal`` (goal-directed navigation, from scratch or from a map
saved by ``explore --save-map``). ``aifgraph COMMAND
--help`` describes each. Bad input, an output that cannot be written or is held by another sweep, and too
little memory give a one-line error and exit code 2 (:data:`EXPECTED_FAILURES`); output paths are checked
before an episode runs, and every file is written by `experiments.files` (replaced whole).
"""

from __future__ import annotations

import argparse
import os
import sys
import textwrap
import zipfile
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from aifgraph.envs import (NOISE_OPTIONS, RANDOM_SPEC, WORLD_NAMES, World, colour_name, format_layout, named_world,
                           oracle, parse_random_spec)
from aifgraph.envs.palette import COLOUR_NAMES
from aifgraph.envs.uncertainty import change_schedule
from aifgraph.experiments import agents, cell_cli, files
from aifgraph.experiments.agents import AGENTS, CSCG_CONFIGS, OURS_CONFIGS, AgentOptions
from aifgraph.experiments.cell_episode import CELL_AGENTS
from aifgraph.experiments.cli_output import (ANIMATION_DEFAULT, ANIMATION_IN_OUT, PROG, StepBar, UsageError,
                                             animation_file, layout_world, output_dir, output_file, swept,
                                             write_episode)
from aifgraph.experiments.summary import (PAPER_WORLDS, markdown_table, oracle_by_world, published_markdown, summarise,
                                          write_csv)
from aifgraph.experiments.sweep import EXECUTORS, RUNS_FILE, RunSpec, SchedulerUnreachable, check_scheduler

USAGE_ERROR = 2
"""Exit code of bad input (as argparse's own)."""
FULL_RUNS = 10
"""Runs per world and agent of the full ``reproduce`` (the paper's protocol: at least 10)."""


@dataclass(frozen=True)
class QuickPlan:
    """What ``reproduce --quick`` runs (measured to finish in under 5 minutes on 2 cores).

    Attributes:
        runs: runs per world of each of our agents (:data:`OURS_CONFIGS`), in each inference mode.
        cscg_runs: runs per world of each CSCG baseline (their runs are 10 to 100 times longer).
    """

    runs: int = 3
    cscg_runs: int = 1


QUICK = QuickPlan()


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line: ``aifgraph CMD: error: ... (see --help)``, exit 2."""

    def error(self, message: str):
        self.exit(USAGE_ERROR, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _cell(text: str) -> tuple[int, int]:
    try:
        row, col = (int(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected ROW,COL (two ints), got {text!r}") from None
    return row, col


def _door_change(kind: str):
    """An argparse type: ``STEP:R,C:R,C`` -> ``(step, kind, ((r, c), (r, c)))``."""

    def parse(text: str):
        try:
            step, first, second = text.split(":")
            wall = tuple(tuple(int(v) for v in cell.split(",")) for cell in (first, second))
            if int(step) < 1 or any(len(cell) != 2 for cell in wall):
                raise ValueError
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected STEP:ROW,COL:ROW,COL with STEP >= 1, got {text!r}") from None
        return int(step), kind, wall

    return parse


def _probability(text: str) -> float:
    """An argparse type: a probability in [0, 1)."""
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not 0 <= value < 1:
        raise argparse.ArgumentTypeError(f"expected a probability in [0, 1), got {text!r}")
    return value


def _int_at_least(minimum: int):
    """An argparse type: an int >= ``minimum``."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = minimum - 1
        if value < minimum:
            raise argparse.ArgumentTypeError(f"expected an int >= {minimum}, got {text!r}")
        return value
    return parse


_count = _int_at_least(1)
_non_negative = _int_at_least(0)


def _distinct(names: list[str], what: str) -> list[str]:
    """``names``, unless one is given twice (a sweep runs each once)."""
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise argparse.ArgumentTypeError(f"{what} {', '.join(twice)} given twice: name each once")
    return names


def _names(allowed: Sequence[str], what: str):
    def parse(text: str) -> list[str]:
        names = [n for n in text.split(",") if n]
        unknown = [n for n in names if n not in allowed]
        if unknown or not names:
            raise argparse.ArgumentTypeError(f"unknown {what} {', '.join(unknown) or repr(text)}; "
                                             f"choose from {', '.join(allowed)}")
        return _distinct(names, what)
    return parse


def _world_name(text: str) -> str:
    """A named world or a random world's spec (``random:ROWSxCOLS:COLOURS:SEED``, checked here)."""
    if text.startswith("random:"):
        try:
            parse_random_spec(text)
        except ValueError as error:
            raise argparse.ArgumentTypeError(str(error)) from None
        return text
    if text not in WORLD_NAMES:
        raise argparse.ArgumentTypeError(f"unknown world {text!r}: give one of {', '.join(WORLD_NAMES)} or "
                                         f"{RANDOM_SPEC} (e.g. random:200x200:16:0)")
    return text


def _world_list(text: str) -> list[str]:
    names = [n for n in text.split(",") if n]
    unknown = [n for n in names if n not in WORLD_NAMES and not n.startswith("random:") and not Path(n).is_file()]
    if unknown or not names:
        raise argparse.ArgumentTypeError(f"unknown world {', '.join(unknown) or repr(text)}: give names from "
                                         f"{', '.join(WORLD_NAMES)}, {RANDOM_SPEC} or layout files")
    for name in names:
        if name.startswith("random:"):
            _world_name(name)
    return _distinct(names, "world")


def _env(text: str) -> str:
    try:
        return cell_cli.env_id(text)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def _cell_envs(text: str) -> list[str]:
    try:
        return cell_cli.check_env_list(text)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def _colour(text: str) -> int:
    if text.isdigit():
        return int(text)
    if text in COLOUR_NAMES:
        return COLOUR_NAMES.index(text)
    raise argparse.ArgumentTypeError(f"expected a colour index or one of {', '.join(COLOUR_NAMES)}, got {text!r}")


DESCRIPTION = ("Active-inference agents that learn the structure of a world of coloured rooms. Commands: worlds "
               "(the named worlds), explore (one episode: summary, trace, figures), reproduce (the paper's "
               "experiment as a resumable sweep: tables and bar charts), sweep (cell-level agents over real "
               "MiniGrid worlds, resumable: a table and coverage curves), goal (goal-directed navigation, from "
               "scratch or from a map saved by 'explore --save-map'). 'aifgraph COMMAND --help' describes each; "
               "bad input gives a one-line error and exit code 2.")
AGENTS_EPILOG = ("agents (room level):\n" + "\n".join(f"  {name:<20} {what}" for name, what in AGENTS.items())
                 + "\nagents (cell level, in a MiniGrid world: --env MINIGRID_ID, or --world/--layout with "
                   "--room-size):\n" + "\n".join(f"  {name:<20} {what}" for name, what in CELL_AGENTS.items()))
WIDTH = 79


def _paragraph(text: str) -> str:
    return textwrap.fill(text, WIDTH)


def _command(commands, name: str, summary: str, description: str, agents_listed: bool = False):
    """A sub-command whose description is wrapped here (the formatter keeps line breaks, for the epilog)."""
    return commands.add_parser(name, help=summary, description=_paragraph(description),
                               epilog=AGENTS_EPILOG if agents_listed else None,
                               formatter_class=argparse.RawDescriptionHelpFormatter)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog=PROG, description=_paragraph(DESCRIPTION),
                     formatter_class=argparse.RawDescriptionHelpFormatter)
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=_Parser)

    worlds = _command(commands, "worlds", "the named worlds: rooms, colours, aliasing",
                      "List the named worlds: size, rooms, colours, aliasing, step limit, oracle range.")
    worlds.add_argument("--layouts", action="store_true", help="also print each layout (colour indices, # = void)")

    explore = _command(
        commands, "explore", "one exploration episode: progress, summary, trace, figures",
        "Run one exploration episode and write DIR/summary.json, DIR/trace.jsonl (one line per step) and the "
        "figures (path over the MiniGrid world; for our agent also the learnt map, the transition matrices and "
        "the EFE of imagined trajectories; for a CSCG baseline its transition matrices). --env applies to every "
        "agent, the other agent options to ours only. At cell level (--env MINIGRID_ID, or --room-size with "
        "--world/--layout: the world built tile by tile) the agent sees only MiniGrid's egocentric view and "
        "acts with its primitive actions; DIR/summary.json then holds coverage, steps_coverage and CPU per "
        "step, and the figures are the path over the world with the cells never seen shaded and the "
        "coverage curve (for an agent with a map of places, its places and exits drawn over the world); only "
        "--seed, --max-steps (default 20 x the reachable cells), --slip, --out, --no-figures, --animate, --fps "
        "and --no-progress apply there.", agents_listed=True)
    _add_world_arguments(explore, required=False)
    explore.add_argument("--agent", default="ours", choices=[*AGENTS, *CELL_AGENTS], metavar="AGENT",
                         help="the agent (default: ours; the list below)")
    explore.add_argument("--room-size", type=_count, metavar="N",
                         help=f"build --world/--layout tile by tile as a MiniGrid world with N x N floor tiles a "
                              f"room (odd, >= 3; {cell_cli.DEFAULT_ROOM_SIZE} when --env is a MiniGrid id is not "
                              f"given and a cell agent is)")
    _add_start_arguments(explore)
    explore.add_argument("--max-steps", type=_count, metavar="N",
                         help="step limit (default: 400 for the 3x3 worlds, 600 for the others)")
    _add_ours_arguments(explore)
    explore.add_argument("--out", type=Path, metavar="DIR",
                         help="output directory (default: results/explore/WORLD-AGENT-sSEED)")
    explore.add_argument("--no-figures", action="store_true", help="write no figures")
    explore.add_argument("--animate", type=Path, nargs="?", const=ANIMATION_IN_OUT, metavar="FILE",
                         help=f"our agent only: write the episode as an animation, a frame per step (its path on the "
                              f"MiniGrid world, its map, the EFE of its policies): FILE.gif, or FILE.mp4 when ffmpeg "
                              f"is on PATH (default: DIR/{ANIMATION_DEFAULT})")
    explore.add_argument("--fps", type=_count, metavar="N",
                         help="frames (steps) per second of --animate (2)")
    explore.add_argument("--save-map", type=Path, metavar="FILE", help="save our agent's learnt map to FILE (.npz)")
    explore.add_argument("--no-progress", action="store_true", help="no progress bar")

    reproduce = _command(
        commands, "reproduce", "the paper's experiment: a resumable sweep, tables and bar charts",
        "The paper's experiment: every agent in every world from seeded random starts (run k starts in the room "
        "drawn from seed k), step limits 400 (3x3 worlds) and 600 (others). Each finished run is appended to "
        f"DIR/{RUNS_FILE} at once; --resume skips the runs already there made with the same settings (agent "
        "configuration, step limit, noise, world content, package version) and runs the others again; one sweep "
        "at a time holds DIR. At the end: DIR/summary.csv, "
        "DIR/summary.md (mean, std, failures per world and agent, the oracle, the paper's published numbers) and "
        "the bar charts. Our agents run in both inference modes unless --inference says otherwise. --quick runs "
        f"every agent of --agents (by default all: {', '.join(OURS_CONFIGS)} in both inference modes, "
        f"{QUICK.runs} runs per world, and each CSCG baseline {QUICK.cscg_runs} run per world) in every world of "
        f"--worlds (by default the paper's seven); without it, {FULL_RUNS} runs per world and agent.",
        agents_listed=True)
    reproduce.add_argument("--worlds", type=_world_list, default=list(PAPER_WORLDS), metavar="W1,W2",
                           help=f"worlds (names, {RANDOM_SPEC} or layout files; default: the paper's seven)")
    reproduce.add_argument("--agents", type=_names(list(AGENTS), "agent"), default=list(AGENTS), metavar="A1,A2",
                           help=f"agents (default: all: {', '.join(AGENTS)})")
    reproduce.add_argument("--inference", type=_names(list(agents.INFERENCE), "inference mode"),
                           default=list(agents.INFERENCE), metavar="MODES",
                           help="inference modes of our agents (default: fixed-point,mmp)")
    reproduce.add_argument("--runs", type=_count, metavar="N",
                           help=f"runs per world and agent (default {FULL_RUNS}; --quick: {QUICK.runs}, CSCG "
                                f"{QUICK.cscg_runs})")
    reproduce.add_argument("--max-steps", type=_count, metavar="N", help="override the paper's step limits")
    reproduce.add_argument("--jobs", type=_count, default=os.cpu_count() or 1, metavar="N",
                           help="local worker processes, or workers of a local Dask cluster (default: CPU count)")
    reproduce.add_argument("--executor", choices=EXECUTORS, default="local",
                           help="local processes, or a Dask cluster (needs the extra: pip install 'aifgraph[dask]')")
    reproduce.add_argument("--scheduler", metavar="ADDRESS",
                           help="address of a running Dask scheduler (with --executor dask; default: a local cluster)")
    reproduce.add_argument("--out", type=Path, metavar="DIR",
                           help="output directory (default: results/reproduce, or results/quick with --quick)")
    reproduce.add_argument("--resume", action="store_true", help=f"continue the sweep in DIR/{RUNS_FILE}")
    _add_noise_arguments(reproduce)
    reproduce.add_argument("--quick", action="store_true",
                           help=f"the short sweep of the README's quick start: {QUICK.runs} runs per world of each "
                                f"of our agents ({', '.join(OURS_CONFIGS)}), {QUICK.cscg_runs} of each CSCG baseline")
    reproduce.add_argument("--no-figures", action="store_true", help="write no figures")
    reproduce.add_argument("--no-progress", action="store_true", help="no progress bar")

    sweep = _command(
        commands, "sweep", "cell-level agents in real MiniGrid worlds: a resumable sweep, a table, coverage curves",
        "Every cell-level agent in every environment, run k resetting the environment with seed k (the same "
        "layout and start for every agent) and seeding the agent with k; a run stops when every reachable cell "
        "has been seen, when the agent has nothing left to explore, or at its step limit (default 20 x the "
        f"reachable cells). Each finished run is appended to DIR/{RUNS_FILE} at once; --resume skips the runs "
        "already there made with the same settings and source. At the end: DIR/summary.md (full coverage, steps "
        "to it, the paired ratio to nearest-frontier exploration, CPU per step) and DIR/coverage.png (coverage "
        "against steps, agent against agent).")
    sweep.add_argument("--envs", type=_cell_envs, required=True, metavar="E1,E2",
                       help="MiniGrid environment ids and project worlds at tile level as WORLD@ROOM_SIZE "
                            "(e.g. MiniGrid-MultiRoom-N6-v0,grid_3x3@5)")
    sweep.add_argument("--agents", type=_names(list(CELL_AGENTS), "agent"), default=list(CELL_AGENTS),
                       metavar="A1,A2", help=f"cell-level agents (default: all: {', '.join(CELL_AGENTS)})")
    sweep.add_argument("--runs", type=_count, default=FULL_RUNS, metavar="N",
                       help=f"runs (seeds 0..N-1) per environment and agent ({FULL_RUNS})")
    sweep.add_argument("--max-steps", type=_count, metavar="N", help="step limit (default: 20 x the reachable cells)")
    sweep.add_argument("--jobs", type=_count, default=os.cpu_count() or 1, metavar="N",
                       help="local worker processes (default: CPU count)")
    sweep.add_argument("--out", type=Path, metavar="DIR", help="output directory (default: results/sweep)")
    sweep.add_argument("--resume", action="store_true", help=f"continue the sweep in DIR/{RUNS_FILE}")
    sweep.add_argument("--no-figures", action="store_true", help="write no figures")
    sweep.add_argument("--no-progress", action="store_true", help="no progress bar")

    goal = _command(
        commands, "goal", "goal-directed navigation to a room of a colour",
        "Goal-directed navigation of one of our agents (--agent; the paper's agent by default, in goal mode: "
        "utility on the goal colour, no "
        "information gain; or, with --planner viterbi, max-product paths to the rooms it believes of that "
        "colour) until it stays in a room of that colour. From scratch, or from a map saved by "
        "'explore --save-map' (the agent then starts lost and re-localises). At cell level (--env MINIGRID_ID, "
        "or --room-size with --world/--layout) the hierarchical agent explores first, then reaches the goal on "
        "what it learnt (a room colour by its cognitive map, an object by its motion level), scored against "
        "the shortest path; DIR/summary.json holds the result.")
    _add_world_arguments(goal, required=False)
    goal.add_argument("--goal", required=True, metavar="GOAL",
                      help=f"the goal colour: an index or a name ({', '.join(COLOUR_NAMES)}); at cell level also "
                           "an object: goal, key, ball, box")
    goal.add_argument("--room-size", type=_count, metavar="N",
                      help="build --world/--layout tile by tile as a MiniGrid world, N x N floor tiles a room (cell "
                           "level)")
    goal.add_argument("--map", type=Path, metavar="FILE", help="a map saved by 'explore --save-map'")
    goal.add_argument("--agent", choices=list(OURS_CONFIGS), metavar="AGENT",
                      help=f"room level: which of our agents ({', '.join(OURS_CONFIGS)}; default: ours_paper, the "
                           "paper's agent, which may never stay where rooms of the goal colour adjoin; ours and "
                           "ours_robust stay as soon as they see the goal colour)")
    _add_start_arguments(goal)
    goal.add_argument("--max-steps", type=_count, metavar="N",
                      help=f"step limit ({agents.GOAL_STEP_LIMIT}; at cell level, of the goal phase: 4 x the "
                           "reachable cells)")
    goal.add_argument("--inference", choices=list(agents.INFERENCE), default="fixed-point")
    goal.add_argument("--planner", choices=agents.PLANNERS, default="policies",
                      help="the paper's 145 policies, a tree search, or max-product paths to the goal-coloured "
                           "rooms (policies)")
    goal.add_argument("--env", type=_env, default="rooms", metavar="ENV",
                      help="rooms (room level), minigrid (MiniGrid underneath) or a MiniGrid environment id (cell "
                           "level) (rooms)")
    _add_noise_arguments(goal)
    goal.add_argument("--out", type=Path, metavar="DIR",
                      help="output directory (default: results/goal/WORLD-COLOUR-sSEED)")
    goal.add_argument("--no-figures", action="store_true", help="write no figures")
    goal.add_argument("--no-progress", action="store_true", help="no progress bar")
    return parser


def _add_world_arguments(parser: argparse.ArgumentParser, required: bool = True) -> None:
    where = parser.add_mutually_exclusive_group(required=required)
    where.add_argument("--world", type=_world_name, metavar="NAME",
                       help=f"a named world ({', '.join(WORLD_NAMES)}) or a random one, {RANDOM_SPEC} "
                            "(envs.random_world; e.g. random:200x200:16:0)")
    where.add_argument("--layout", type=Path, metavar="FILE", help="a layout file (rows of colours, # = void)")


def _add_start_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seed", type=_non_negative, default=0, metavar="N",
                        help="seed of the start room and of the agent (0)")
    parser.add_argument("--start", type=_cell, metavar="ROW,COL", help="start room (default: drawn from the seed)")


def _add_ours_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of our agents; None when not given, so that giving one to a CSCG agent is an error."""
    parser.add_argument("--inference", choices=list(agents.INFERENCE), help="our agent's inference (fixed-point)")
    parser.add_argument("--planner", choices=agents.PLANNERS,
                        help="our agent's planner: the paper's 145 policies, a tree search, or max-product "
                             "paths to the unvisited rooms (policies)")
    parser.add_argument("--env", type=_env, metavar="ENV",
                        help="rooms (the room-level env), minigrid (MiniGrid underneath) or a MiniGrid "
                             "environment id such as MiniGrid-MultiRoom-N6-v0 (cell level) (rooms)")
    parser.add_argument("--no-door-sense", action="store_true",
                        help="our agent learns walls by bumping (default: it senses doors)")
    _add_noise_arguments(parser)


def _add_noise_arguments(parser: argparse.ArgumentParser) -> None:
    """The world's uncertainty (`envs.uncertainty`), for every agent."""
    helps = {"slip": "probability that a move slips: it fails, or goes through another door (0); at cell level, "
                     "that a forward fails, which the agent's pose belief weighs against the next view",
             "colour_noise": "probability that the colour seen is another colour (0)",
             "door_noise": "probability that each door of the door sense is misread (0)",
             "kidnap_rate": "probability, each step, of being carried to a random room (0)"}
    for name in NOISE_OPTIONS:
        parser.add_argument(f"--{name.replace('_', '-')}", type=_probability, metavar="P", help=helps[name])
    for kind in ("close", "open"):
        parser.add_argument(f"--{kind}", type=_door_change(kind), action="append", metavar="STEP:R,C:R,C",
                            help=f"the door between rooms (R, C) and (R, C) {'closes' if kind == 'close' else 'opens'} "
                                 f"at step STEP (1 = after the first move, at most the step limit); repeatable, "
                                 f"one change (--close or --open) per step")


def _noise(args) -> dict:
    """The uncertainty options given on the command line (`_add_noise_arguments`), by name."""
    given = {name: getattr(args, name) for name in NOISE_OPTIONS if getattr(args, name) is not None}
    changes = sorted((args.close or []) + (args.open or []))
    return {**given, "changes": tuple(changes)} if changes else given


def _check_changes(args, max_steps: int | None, *worlds: World) -> None:
    """UsageError unless every ``--close`` / ``--open`` is possible in each of ``worlds`` and comes within the
    run's step limit there (``max_steps``, or the paper's limit of that world when None)."""
    given = _noise(args).get("changes", ())
    changes = AgentOptions(changes=given).door_changes()
    for world in worlds:
        limit = agents.step_limit(world) if max_steps is None else max_steps
        late = [(step, kind, wall) for step, kind, wall in given if step > limit]
        if late:
            step, kind, ((r1, c1), (r2, c2)) = late[0]
            raise UsageError(f"--{kind} {step}:{r1},{c1}:{r2},{c2}: step {step} is beyond the step limit of "
                             f"{limit} in {world.name or 'the world'}, so the door would never {kind}")
        try:
            change_schedule(changes, world)
        except ValueError as error:
            raise UsageError(f"--close/--open in {world.name or 'the world'}: {error}") from None


def _options(args) -> AgentOptions:
    given = {"inference": args.inference, "planner": args.planner, "env": args.env,
             "door_sense": False if args.no_door_sense else None}
    return AgentOptions(**{k: v for k, v in given.items() if v is not None}, **_noise(args))


def _world(args) -> World:
    if args.world is not None:
        return agents.load_world(args.world)
    return layout_world(args.layout)


def _check_start(world: World, start) -> None:
    if start is not None and not world.is_room(start):
        raise UsageError(f"--start {start[0]},{start[1]} is not a room of {world.name} ({world.shape[0]}x"
                         f"{world.shape[1]}; rooms: {', '.join(f'{r},{c}' for r, c in world.rooms[:6])}...)")


def _figures_drawn(world: World, no_figures: bool) -> bool:
    """Whether an episode's figures are drawn: not with ``--no-figures``, and not for a world beyond
    ``figures.FIGURE_ROOM_LIMIT`` rooms (then a line says so)."""
    if no_figures:
        return False
    from aifgraph.experiments.figures import FIGURE_ROOM_LIMIT

    if world.n_rooms > FIGURE_ROOM_LIMIT:
        print(f"no figures for a world of {world.n_rooms} rooms (they are drawn up to {FIGURE_ROOM_LIMIT}; "
              "--no-figures silences this)")
        return False
    return True


# --- commands ----------------------------------------------------------------------------------------------


def cmd_worlds(args) -> int:
    rows = [("name", "size", "rooms", "colours", "aliasing", "step limit", "oracle (min..max)")]
    for name in WORLD_NAMES:
        world = named_world(name)
        colours = world.colours[world.colours >= 0]
        _, counts = np.unique(colours, return_counts=True)
        shared = int(counts[counts > 1].sum())
        repeated = int((counts > 1).sum())
        aliasing = "none" if not shared else f"{shared} rooms share {repeated} colour{'s' * (repeated > 1)}"
        bests = [oracle(world, cell).value for cell in world.rooms]
        rows.append((name, f"{world.shape[0]}x{world.shape[1]}", str(world.n_rooms), str(len(counts)), aliasing,
                     str(agents.step_limit(world)), f"{min(bests)}..{max(bests)}"))
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    for row in rows:
        print("  ".join(value.ljust(width) for value, width in zip(row, widths)).rstrip())
    if args.layouts:
        for name in WORLD_NAMES:
            print(f"\n{name}:\n" + format_layout(named_world(name)).rstrip())
    return 0


def _episode_summary_lines(summary: dict) -> list[str]:
    oracle_text = f"{summary['oracle']}{'' if summary['oracle_exact'] else ' (best found, not proved minimal)'}"
    structure = summary["steps_structure"]
    discovery = summary["steps_discovery"]
    return [
        f"{summary['world']}, {summary['label']}, seed {summary['seed']}, start {tuple(summary['start'])}",
        f"  structure learned (the paper's criterion): {'step ' + str(structure) if structure is not None else 'no'}"
        f"{'' if summary['success'] else ' (within ' + str(summary['max_steps']) + ' steps)'}",
        f"  clean map (one state per room, no false edge): {_clean_map_text(summary)}",
        f"  every room visited: {'step ' + str(discovery) if discovery is not None else 'no'}"
        f" (oracle: {oracle_text} moves)",
        f"  {summary['steps_run']} steps, {summary['n_states']} states, {summary['cpu_seconds']:.2f} CPU s",
    ]


def _clean_map_text(summary: dict) -> str:
    """Whether a run's final map is clean, and if not, why (the summary's map errors)."""
    if summary.get("clean_map") is None:
        return "not scored (a CSCG baseline's map is not read room by room)"
    if summary["clean_map"]:
        return "yes"
    twice, false_edges = summary["rooms_mapped_twice"], summary["false_edges"]
    reasons = []
    if twice:
        reasons.append(f"{twice} room{'s' * (twice != 1)} mapped twice")
    if false_edges:
        reasons.append(f"{false_edges} false edge{'s' * (false_edges != 1)}")
    return f"no ({', '.join(reasons) if reasons else 'a room has no state standing for it'})"


def cmd_explore(args) -> int:
    if cell_cli.is_cell_level(args):
        return cell_cli.explore(args)
    if args.world is None and args.layout is None:
        raise UsageError("give --world or --layout (or --env MINIGRID_ID for a MiniGrid world at cell level)")
    world = _world(args)
    _check_changes(args, args.max_steps, world)
    options = _options(args)
    try:
        agents.check_agent(args.agent, options)
    except ValueError as error:
        raise UsageError(str(error)) from None
    _check_start(world, args.start)
    if args.save_map is not None and args.agent not in OURS_CONFIGS:
        raise UsageError(f"--save-map: agent {args.agent!r} has no map to save (only {', '.join(OURS_CONFIGS)})")
    if args.animate is not None and args.agent not in OURS_CONFIGS:
        raise UsageError(f"--animate: agent {args.agent!r} has no map or plans to draw (only {', '.join(OURS_CONFIGS)})")
    if args.fps is not None and args.animate is None:
        raise UsageError("--fps is the frame rate of --animate: give --animate too")
    out = output_dir(args.out or Path("results", "explore", f"{world.name}-{args.agent}-s{args.seed}"), "--out")
    if args.save_map is not None:
        output_file(args.save_map, "--save-map")
    if args.animate is not None:
        from aifgraph.experiments.figures import FIGURE_ROOM_LIMIT

        if world.n_rooms > FIGURE_ROOM_LIMIT:
            raise UsageError(f"--animate: a world of {world.n_rooms} rooms is beyond what the figures draw "
                             f"(up to {FIGURE_ROOM_LIMIT} rooms)")
    animation = None if args.animate is None else animation_file(out, args.animate)
    figures = _figures_drawn(world, args.no_figures)
    with files.DirectoryLock(out):
        bar = StepBar(f"{world.name} {args.agent}", args.no_progress)
        try:
            outcome = agents.run(world, args.agent, seed=args.seed, start=args.start, max_steps=args.max_steps,
                                 options=options, record_plans=figures or animation is not None,
                                 record_maps=animation is not None, on_step=bar)
        finally:
            bar.close()
        summary = {**outcome.summary, "description": AGENTS[args.agent], "config": _config_of(args.agent, options)}

        def write_rest() -> list[Path]:
            written = [] if args.save_map is None else [_save_map(outcome.agent, args.save_map)]
            if animation is not None:
                from aifgraph.experiments.figures.animation import DEFAULT_FPS, episode_animation

                written.append(episode_animation(
                    world, outcome.start, outcome.poses, outcome.maps, outcome.plans, animation,
                    fps=args.fps or DEFAULT_FPS, title=f"{world.name}, {outcome.summary['label']}, seed {args.seed}"))
            if not figures:
                return written
            from aifgraph.experiments.figures import EPISODE_FIGURES, episode_figures

            written += episode_figures(world, outcome, out)
            if outcome.cscg is not None:
                from aifgraph.experiments.figures.transitions import transitions_figure

                written.append(transitions_figure(
                    outcome.cscg, world, outcome.start, out / EPISODE_FIGURES["transitions"],
                    title=f"{world.name}, {outcome.summary['label']}: learnt transitions in true room order (red "
                          "rings: the true ones; grey: no clone)"))
            return written

        written = write_episode(out, summary, outcome.steps, write_rest)
    print("\n".join(_episode_summary_lines(outcome.summary)))
    print("wrote " + ", ".join(str(p) for p in written))
    return 0


def _config_of(agent: str, options: AgentOptions) -> dict:
    if agent in OURS_CONFIGS:
        return asdict(agents.navigation_config(agent, options))
    return asdict(CSCG_CONFIGS[agent])


def _save_map(agent, path: Path) -> Path:
    """``agent``'s map saved to ``path`` (``save_map`` replaces an old map only once the new one is whole)."""
    from aifgraph.models.navigation.persistence import save_map

    with files.naming(path):
        save_map(path, agent.model)
    return path


def _load_map(path: Path):
    """The model of a map file (the goal run gives it its own configuration)."""
    from aifgraph.models.navigation.persistence import load_map

    if path.is_file() and not zipfile.is_zipfile(path):
        raise UsageError(f"--map {path} is not a map file (an .npz archive written by 'explore --save-map')")
    try:
        return load_map(path)[0]
    except OSError as error:
        raise UsageError(f"--map: cannot read {path}: {error.strerror or error}") from None
    except ValueError as error:
        raise UsageError(f"--map {path}: {error}") from None


def reproduce_specs(worlds: Sequence[str], agent_names: Sequence[str], inference: Sequence[str], runs: int,
                    cscg_runs: int, max_steps: int | None, noise: dict | None = None) -> list[RunSpec]:
    """The sweep: for each agent (each inference mode for ours), world and seed ``0 .. runs - 1`` (``cscg_runs``
    for the CSCG baselines), the paper's step limit unless ``max_steps``, in worlds with ``noise`` (the
    probabilities of `envs.uncertainty`, by name)."""
    noise = {} if noise is None else dict(noise)
    specs = []
    for agent in agent_names:
        variants = ([AgentOptions(inference=mode, **noise) for mode in inference] if agent in OURS_CONFIGS
                    else [AgentOptions(**noise)])
        for options in variants:
            for world_name in worlds:
                limit = max_steps or agents.step_limit(agents.load_world(world_name))
                for seed in range(cscg_runs if agent in CSCG_CONFIGS else runs):
                    specs.append(RunSpec(world_name, agent, seed, limit, options.non_default()))
    return specs


def cmd_reproduce(args) -> int:
    if args.scheduler is not None and args.executor != "dask":
        raise UsageError("--scheduler is a Dask scheduler's address: give it with --executor dask")
    if args.executor == "dask":
        try:
            import dask.distributed  # noqa: F401
        except ImportError:
            raise UsageError("--executor dask needs the optional extra: pip install 'aifgraph[dask]'") from None
        if args.scheduler is not None:
            try:
                check_scheduler(args.scheduler)
            except ValueError as error:
                raise UsageError(f"--scheduler: {error}") from None
    try:
        worlds = {name: agents.load_world(name) for name in args.worlds}
    except ValueError as error:
        raise UsageError(f"--worlds: {error}") from None
    _check_changes(args, args.max_steps, *worlds.values())
    runs = args.runs or (QUICK.runs if args.quick else FULL_RUNS)
    cscg_runs = args.runs or (QUICK.cscg_runs if args.quick else FULL_RUNS)
    specs = reproduce_specs(list(worlds), args.agents, args.inference, runs, cscg_runs, args.max_steps, _noise(args))
    out = output_dir(args.out or Path("results", "quick" if args.quick else "reproduce"), "--out")
    with files.DirectoryLock(out):  # held across the sweep and its reports
        records = swept("reproduce", specs, agents.run_spec, out, args, executor=args.executor,
                         scheduler=args.scheduler, fingerprint=agents.fingerprint, fields=agents.RUN_FIELDS)
        paths = write_reports(records, out, figures=not args.no_figures, quick=args.quick)
    cells = summarise(records, label="label")
    print(markdown_table(cells, oracle_by_world(records)))
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0


def write_reports(records: list[dict], out: Path, *, figures: bool = True, quick: bool = False) -> list[Path]:
    """``summary.csv``, ``summary.md`` and (``figures``) the bar charts of a sweep's records, into ``out``."""
    cells = summarise(records, label="label")
    oracle = oracle_by_world(records)
    write_csv(cells, out / "summary.csv", oracle)
    files.write_text(out / "summary.md", summary_markdown(records, quick))
    paths = [out / "summary.csv", out / "summary.md"]
    if figures:
        from aifgraph.experiments.figures import sweep_figures

        paths += sweep_figures(cells, oracle, out)
    return paths


def summary_markdown(records: list[dict], quick: bool = False) -> str:
    """The sweep's ``summary.md``: how it was run, what the agents are, its tables, the published numbers."""
    cells = summarise(records, label="label")
    worlds = list(dict.fromkeys(r["world"] for r in records))
    runs_per_world = {}
    for c in cells:
        runs_per_world[c.agent] = max(runs_per_world.get(c.agent, 0), c.runs)
    by_limit: dict[int, list[str]] = {}
    for r in records:
        by_limit.setdefault(r["max_steps"], [])
        if r["world"] not in by_limit[r["max_steps"]]:
            by_limit[r["max_steps"]].append(r["world"])
    cpu: dict[str, list[float]] = {}
    for r in records:
        cpu.setdefault(r["label"], []).append(r["cpu_seconds"])
    lines = [
        "# aifgraph reproduce" + (" --quick" if quick else ""),
        "",
        f"{len(records)} runs. Run k starts in the room drawn from seed k (the same rooms for every agent); a run "
        "fails when the structure is not learned within its step limit; means and stds (population) of the "
        "structure are over the successful runs, of the rooms visited over the runs that visited every room. "
        "Step limits: " + "; ".join(f"{m} ({', '.join(ws)})" for m, ws in sorted(by_limit.items())) + ".",
        "",
        "## The agents",
        "",
        *[f"- **{name}**: {AGENTS[name]}." for name in dict.fromkeys(r["agent"] for r in records)],
        "- Our agents' rows name their inference: fixed-point (one-step fixed point) or mmp (marginal message "
        "passing over the last 6 steps).",
        "- **oracle**: the fewest moves that visit every room from the same starts (exact).",
        "",
        "Runs per world: " + ", ".join(f"{agent} {n}" for agent, n in runs_per_world.items()) + ".",
        "",
        "## This sweep",
        "",
        markdown_table(cells, oracle_by_world(records)),
        "### CPU seconds per run",
        "",
        "| agent | mean | max | total |",
        "|---|---|---|---|",
        *[f"| {name} | {np.mean(v):.2f} | {np.max(v):.2f} | {np.sum(v):.0f} |" for name, v in cpu.items()],
        "",
        "## The paper's numbers (docs/paper_agent.md section 5)",
        "",
        published_markdown([w for w in PAPER_WORLDS if w in worlds] or PAPER_WORLDS),
    ]
    return "\n".join(lines)


def cmd_goal(args) -> int:
    if args.env not in agents.ENVS or args.room_size is not None:
        return cell_cli.goal(args)
    if args.world is None and args.layout is None:
        raise UsageError("give --world or --layout (or --env MINIGRID_ID for a MiniGrid world at cell level)")
    try:
        args.goal = _colour(args.goal)
    except argparse.ArgumentTypeError as error:
        raise UsageError(f"--goal: {error}") from None
    if args.max_steps is None:
        args.max_steps = agents.GOAL_STEP_LIMIT
    world = _world(args)
    _check_changes(args, args.max_steps, world)
    _check_start(world, args.start)
    if args.goal not in set(world.colours[world.colours >= 0].tolist()):
        raise UsageError(f"--goal: no room of colour {args.goal} ({colour_name(args.goal)}) in {world.name}")
    options = AgentOptions(inference=args.inference, planner=args.planner, env=args.env, **_noise(args))
    agent = args.agent or "ours_paper"
    model = None if args.map is None else _load_map(args.map)
    try:
        agents.goal_config(agent, args.goal, options, model)
    except ValueError as error:
        raise UsageError(f"--agent {agent}{'' if args.map is None else f' --map {args.map}'}: {error}") from None
    figures = _figures_drawn(world, args.no_figures)
    out = output_dir(args.out or Path("results", "goal",
                                      f"{world.name}-{colour_name(args.goal).replace(' ', '_')}-s{args.seed}"), "--out")
    with files.DirectoryLock(out):
        bar = StepBar(f"{world.name} goal {colour_name(args.goal)}", args.no_progress)
        try:
            outcome = agents.run_goal(world, args.goal, seed=args.seed, start=args.start, max_steps=args.max_steps,
                                      options=options, map_model=model, on_step=bar, agent=agent)
        finally:
            bar.close()
        summary = {**outcome.summary, "goal_name": colour_name(args.goal),
                   "map": None if args.map is None else str(args.map)}

        def write_rest() -> list[Path]:
            if not figures:
                return []
            from aifgraph.experiments.figures import EPISODE_FIGURES
            from aifgraph.experiments.figures.path import path_figure

            return [path_figure(world, outcome.poses, out / EPISODE_FIGURES["path"],
                                title=f"{world.name}: to {colour_name(args.goal)}, {len(outcome.poses) - 1} steps")]

        written = write_episode(out, summary, outcome.steps, write_rest)
    reached = "reached and stayed in" if summary["success"] else "did not settle in"
    print(f"{world.name}, {agent}, goal {colour_name(args.goal)} ({args.goal}), seed {args.seed}, start "
          f"{tuple(summary['start'])}, {'from ' + str(args.map) if args.map else 'from scratch'}")
    print(f"  {reached} a goal room after {summary['steps_run']} steps (shortest path: {summary['shortest']} moves)")
    print("wrote " + ", ".join(str(p) for p in written))
    return 0


def cmd_sweep(args) -> int:
    return cell_cli.sweep(args)


COMMANDS = {"worlds": cmd_worlds, "explore": cmd_explore, "reproduce": cmd_reproduce, "sweep": cmd_sweep,
            "goal": cmd_goal}


EXPECTED_FAILURES = (UsageError, files.Locked, SchedulerUnreachable, OSError, MemoryError)
"""What the command line reports in one line with exit code 2: bad input, an output another process holds, a
Dask scheduler that does not answer, a file that cannot be read or written, too little memory. Anything else
is a bug and keeps its traceback."""


def _failure(error: BaseException) -> str:
    """The message of an expected failure (:data:`EXPECTED_FAILURES`)."""
    if isinstance(error, OSError) and error.filename is not None:
        return f"{error.filename}: {error.strerror or error}: check the path, its permissions and the free space"
    if isinstance(error, OSError):
        return str(error.strerror or error)
    if isinstance(error, MemoryError):
        return f"not enough memory ({error or 'an allocation failed'}): try a smaller world"
    return str(error)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code (2 on an expected failure: bad input, an unwritable or
    busy output, too little memory; with a one-line error on stderr)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return COMMANDS[args.command](args)
    except EXPECTED_FAILURES as error:
        message = " ".join(_failure(error).split())
        print(f"{PROG} {args.command}: error: {message}", file=sys.stderr)
        return USAGE_ERROR


if __name__ == "__main__":
    sys.exit(main())
