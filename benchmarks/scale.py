"""Exploration at scale: ``aifgraph explore`` on random worlds of 50x50, 100x100 and 200x200 rooms (16 colours).

Each run is the command line itself, in a child process (``python -m aifgraph.experiments explore --world
random:NxN:16:0 ...``), as a user runs it. Recorded per world:

- ``steps_discovery`` (the step at which every room had been visited), the ``oracle`` (fewest moves from the
  same start, `envs.oracle`) and their ratio (the acceptance asks <= 1.3); ``steps_run``, ``success`` and
  ``steps_structure`` (the structure learned);
- ``median_step_cpu_ms``: the median CPU time of one agent step (``trace.jsonl``'s ``step_seconds``,
  ``time.process_time`` around ``agent.step``: the scoring is not in it), and the whole child's CPU time;
- ``peak_rss_mib``: the child's peak resident set (``os.wait4``'s ``ru_maxrss``: the whole command, the
  interpreter, the world, the agent, the scoring and the writes);
- the machine's load (``os.getloadavg``) before and after, and the wall time.

Also, per world, the scoring alone (``scoring``: `experiments.scoring` on the world's truth, believed by a model
of one state per room, and a record of one visit per room): CPU seconds and peak traced memory
(``tracemalloc``) of ``structure_learned`` and ``map_errors``, to show what the scoring costs at that size.

Beside them, in the same run, a baseline: the same command on ``grid_4x4``, so that the memory and the CPU per
step read as ratios to it (the machine is shared). A run that passes ``--timeout`` wall seconds is killed; its
record says so, with the last step its progress bar showed and its peak RSS up to then.

    python benchmarks/scale.py                          # 50, 100, 200
    python benchmarks/scale.py --sizes 200 --timeout 7200

Results: ``benchmarks/results/scale.json`` (the rows of earlier runs of other sizes are kept; a size run
again replaces its row) and ``scale.md``.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
import tracemalloc
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from results_file import RESULTS_DIR, git_commit, write_results  # noqa: E402

from aifgraph.envs import random_world_of_spec  # noqa: E402
from aifgraph.experiments.scoring import BelievedTransitions, map_errors, structure_learned  # noqa: E402

NAME = "scale"
COLOURS = 16
STEPS_PER_ROOM = 3
"""Step limit of a run: this many steps per room (the oracle needs about one)."""
BASELINE_WORLD = "grid_4x4"
PROGRESS = re.compile(r"(\d+)/(\d+)")


def _sizes(text: str) -> list[int]:
    try:
        sizes = [int(v) for v in text.split(",") if v]
    except ValueError:
        raise argparse.ArgumentTypeError(f"--sizes must be comma-separated ints, got {text!r}") from None
    if not sizes or min(sizes) < 2:
        raise argparse.ArgumentTypeError(f"--sizes must be ints >= 2, got {text!r}")
    return sizes


def explore(world: str, max_steps: int, seed: int, agent: str, timeout: float) -> dict:
    """One ``aifgraph explore`` in a child process; its summary, median step CPU, peak RSS and load."""
    with tempfile.TemporaryDirectory(prefix="aifgraph-scale-") as out:
        command = [sys.executable, "-m", "aifgraph.experiments", "explore", "--world", world, "--agent", agent,
                   "--seed", str(seed), "--max-steps", str(max_steps), "--out", out]
        load_before = os.getloadavg()
        began = time.perf_counter()
        with tempfile.TemporaryFile("w+") as stderr:
            child = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=stderr)
            timed_out = False
            while True:
                pid, status, usage = os.wait4(child.pid, os.WNOHANG)
                if pid:
                    break
                if time.perf_counter() - began > timeout:
                    child.kill()
                    _, status, usage = os.wait4(child.pid, 0)
                    timed_out = True
                    break
                time.sleep(0.5)
            child.returncode = os.waitstatus_to_exitcode(status)
            stderr.seek(0)
            errors = stderr.read()
        record = {"world": world, "agent": agent, "seed": seed, "max_steps": max_steps,
                  "exit_code": child.returncode, "timed_out": timed_out,
                  "peak_rss_mib": usage.ru_maxrss / 1024, "child_cpu_seconds": usage.ru_utime + usage.ru_stime,
                  "wall_seconds": time.perf_counter() - began,
                  "load_before": list(load_before), "load_after": list(os.getloadavg())}
        progress = PROGRESS.findall(errors.replace("\r", "\n"))
        if progress:
            record["last_step_shown"] = int(progress[-1][0]) - 1
        summary_path = Path(out, "summary.json")
        if child.returncode != 0 or not summary_path.exists():
            record["error"] = errors.strip().splitlines()[-1] if errors.strip() else None
            return record
        summary = json.loads(summary_path.read_text())
        steps = [json.loads(line)["step_seconds"] for line in Path(out, "trace.jsonl").read_text().splitlines()]
    discovery, best = summary["steps_discovery"], summary["oracle"]
    record.update({
        "steps_run": summary["steps_run"], "steps_discovery": discovery, "oracle": best,
        "oracle_exact": summary["oracle_exact"], "discovery_over_oracle": None if discovery is None else discovery / best,
        "success": summary["success"], "steps_structure": summary["steps_structure"],
        "n_states": summary["n_states"], "median_step_cpu_ms": float(np.median(steps) * 1e3),
        "p90_step_cpu_ms": float(np.percentile(steps, 90) * 1e3), "episode_cpu_seconds": summary["cpu_seconds"],
    })
    return record


def scoring_alone(world_spec: str) -> dict:
    """CPU seconds and peak traced MiB of the scoring of a perfect map of ``world_spec`` (module docstring)."""
    world = random_world_of_spec(world_spec)
    n = world.n_rooms
    prev, action = np.meshgrid(np.arange(n), np.arange(world.successors.shape[1]), indexing="ij")
    believed = BelievedTransitions(world.successors.ravel(), prev.ravel(), action.ravel(), n_states=n,
                                   n_actions=world.successors.shape[1], threshold=0.6)
    rooms = np.arange(n)
    tracemalloc.start()
    began = time.process_time()
    try:
        learned = structure_learned(believed, rooms, world.successors)
        errors = map_errors(believed, rooms, rooms, world.successors)
        cpu = time.process_time() - began
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    return {"learned": learned, **errors, "cpu_seconds": cpu, "peak_traced_mib": peak / 2**20}


def markdown(rows: list[dict], baseline: dict) -> str:
    def number(value, form="{:.2f}"):
        return "–" if value is None else form.format(value)

    lines = [
        "# Exploration at scale: `aifgraph explore` on random worlds (16 colours)", "",
        "Written by `benchmarks/scale.py` (its docstring says what each column is). One child process per run: "
        "peak RSS is the whole command's (`ru_maxrss`). CPU per step is `time.process_time` around `agent.step` "
        f"(scoring excluded). Baseline, same run: `explore --world {BASELINE_WORLD}`: peak RSS "
        f"{number(baseline.get('peak_rss_mib'), '{:.0f}')} MiB, median step CPU "
        f"{number(baseline.get('median_step_cpu_ms'))} ms.", "",
        "| world | rooms | steps to visit all | oracle | ratio | structure learned | steps run | median step CPU ms "
        "(x baseline) | peak RSS MiB (x baseline) | child CPU s | wall s | load before / after | commit | note |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    scoring = []
    for row in rows:
        base = row.get("baseline", {})
        cpu, rss = row.get("median_step_cpu_ms"), row["peak_rss_mib"]
        cpu_ratio = None if cpu is None or not base.get("median_step_cpu_ms") else cpu / base["median_step_cpu_ms"]
        note = ("killed after the timeout" + (f" at step {row['last_step_shown']}" if "last_step_shown" in row else "")
                if row["timed_out"] else row.get("error") or "")
        lines.append(
            f"| {row['world']} | {row['rooms']} | {number(row.get('steps_discovery'), '{}')} | "
            f"{number(row.get('oracle'), '{}')}{'' if row.get('oracle_exact', True) else ' (bound)'} | "
            f"{number(row.get('discovery_over_oracle'))} | {number(row.get('steps_structure'), '{}')} | "
            f"{number(row.get('steps_run'), '{}')} | {number(cpu)} ({number(cpu_ratio, '{:.1f}')}) | "
            f"{rss:.0f} ({rss / base['peak_rss_mib']:.1f}) | {row['child_cpu_seconds']:.0f} | "
            f"{row['wall_seconds']:.0f} | {row['load_before'][0]:.1f} / {row['load_after'][0]:.1f} | "
            f"{(row.get('commit') or '')[:8]} | {note} |")
        if "scoring" in row:
            scoring.append(f"| {row['world']} | {row['scoring']['cpu_seconds']:.3f} | "
                           f"{row['scoring']['peak_traced_mib']:.1f} | {row['scoring']['learned']} |")
    if scoring:
        lines += ["", "The scoring alone (`structure_learned` and `map_errors` of a perfect map, one state per room):",
                  "", "| world | CPU s | peak traced MiB | learned |", "|---|---|---|---|", *scoring]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sizes", type=_sizes, default=[50, 100, 200], help="world sides, e.g. 50,100,200")
    parser.add_argument("--seed", type=int, default=0, help="the world's and the run's seed (0)")
    parser.add_argument("--agent", default="ours", help="agent name (ours)")
    parser.add_argument("--timeout", type=float, default=4 * 3600.0, help="wall seconds per run before it is "
                        "killed (14400)")
    args = parser.parse_args(argv)
    previous = {}
    path = RESULTS_DIR / f"{NAME}.json"
    if path.exists():
        previous = {row["world"]: row for row in json.loads(path.read_text()).get("rows", [])}
    commit = git_commit()
    baseline = explore(BASELINE_WORLD, 600, args.seed, args.agent, args.timeout)
    print(f"baseline {BASELINE_WORLD}: {baseline.get('median_step_cpu_ms')} ms/step, "
          f"{baseline['peak_rss_mib']:.0f} MiB", flush=True)
    for size in args.sizes:
        world = f"random:{size}x{size}:{COLOURS}:{args.seed}"
        row = explore(world, STEPS_PER_ROOM * size * size, args.seed, args.agent, args.timeout)
        row.update({"rooms": size * size, "commit": commit, "baseline": baseline, "scoring": scoring_alone(world),
                    "measured_at": datetime.now(timezone.utc).isoformat(timespec="seconds")})
        previous[world] = row
        rows = sorted(previous.values(), key=lambda r: r["rooms"])
        write_results(NAME, {"colours": COLOURS, "steps_per_room": STEPS_PER_ROOM, "rows": rows})
        (RESULTS_DIR / f"{NAME}.md").write_text(markdown(rows, baseline))
        print(json.dumps({k: v for k, v in row.items() if k != "baseline"}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
