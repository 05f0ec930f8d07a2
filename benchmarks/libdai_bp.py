"""Belief propagation on libDAI's test graphs: the engine against a libDAI build, measured in the same run.

For each graph (default: ``alarm.fg``, 37 variables, 37 factors of 21 table shapes, and ``testfast.fg``)
from ``tests/factorgraph/data/libdai``:

- **one sweep**, sum-product, ``parallel`` against libDAI's ``PARALL`` and ``serial`` against its
  ``SEQFIX``: the CPU time of ``sweeps`` sweeps run back to back, divided by the sweeps run. Ours is
  the compiled sweep loop (:func:`aifgraph.factorgraph.messages.run_sweeps`, forced to run every
  sweep); libDAI's is ``BP::run()`` with ``maxiter = sweeps, tol = 0`` (each of its iterations also
  recomputes every belief to measure its change). Both sides must agree: after the parallel sweeps
  the marginals to 1e-9; after the serial ones (different update orders) to 1e-6 once converged.
  **N sweeps mean N on both sides.** libDAI's ``maxiter`` counts full sweeps (each iteration updates
  every message once, all at once under ``PARALL``, one after another under ``SEQFIX``) and its
  beliefs are those of the messages after the last one. Our compiled loop refreshes a variable's
  belief before the factors' messages to it are updated, so after N sweeps its beliefs are those of
  sweep N - 1; the beliefs compared here are refreshed once more from the final messages, as
  ``infer`` reads them out (that refresh is timed with the sweeps, as libDAI times its beliefs).
  The sweeps use the message floor ``infer`` uses
  (:data:`aifgraph.factorgraph.messages.MESSAGE_FLOOR`; it changes no message on these graphs).
- **one infer**: the CPU time of a whole ``graph.infer("bp", max_iters=1)`` (tables copied and
  checked, one sweep, beliefs, factor beliefs, Bethe free energy); libDAI's side is the construction
  and ``init()`` of its ``BP`` object, which its run then needs.
- **one converged infer**: the CPU time of a whole ``graph.infer("bp", max_iters=map_maxiter,
  tol=map_tol)`` (sum-product, parallel, run to convergence), beside the sweeps alone (the compiled
  loop for as many sweeps, :func:`our_sweeps`), the two timed alternately ``fixed_cost_repeats``
  times (:func:`around_sweeps`): the median difference is ``infer``'s fixed cost around the sweeps.
  libDAI's side is construction, ``init()`` and ``run()`` with ``PARALL``, the same ``maxiter`` and ``tol`` (its ``tol`` bounds the change of the beliefs, ours of the messages, so
  the sweeps each ran are recorded).
- **libDAI's max-product test settings** (``MP_PARALL`` / ``MP_SEQFIX`` of its ``tests/aliases.conf``:
  ``maxiter = 10000, tol = 1e-9``): the CPU time of our whole ``infer("bp", semiring="max")``
  (sweeps and sequential decoding) and of libDAI's ``run()``, the sweeps each ran, and the log
  probability ``ln p(x*)`` (unnormalised, evidence included) of each side's MAP assignment beside the
  exact ``ln max`` (``infer("exact", semiring="max")``).

Every time is CPU time of this process (``time.process_time``) or of the driver (its own
``CLOCK_PROCESS_CPUTIME_ID``), the median of ``repeats``; the machine is shared, so the ratios are
the figures. The load average before and after and the peak RSS are recorded.

libDAI is not part of this repository. The libDAI side runs a driver program, given by
``--libdai-driver PATH`` or the environment variable ``LIBDAI_BP_DRIVER``, linked against a libDAI
build; without one, that side is skipped and reported as such. Its interface::

    DRIVER FILE.fg UPDATES INFERENCE MAXITER TOL REPEATS

(``UPDATES`` is ``PARALL`` or ``SEQFIX``, ``INFERENCE`` is ``SUMPROD`` or ``MAXPROD``; ``logdomain=0``,
``damping=0``) constructs ``dai::BP`` on the file ``REPEATS`` times and prints one JSON object: the
median CPU seconds of ``run()`` (``run_cpu_s``) and of construction plus ``init()``
(``construct_cpu_s``), ``iterations``, ``max_diff``, ``marginals`` (one list per variable, libDAI's
variable order, which is our increasing label order) and, under ``MAXPROD``, ``map`` (libDAI's
``findMaximum()``). ``--libdai-commit`` records which libDAI the driver was built from.

Run: ``python benchmarks/libdai_bp.py --libdai-driver /path/to/driver --libdai-commit HASH``
(writes ``benchmarks/results/libdai_bp.json``).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from aifgraph.factorgraph import io
from aifgraph.factorgraph.bp import _Messages
from aifgraph.factorgraph.decode import log_joint
from aifgraph.factorgraph.layout import Problem
from aifgraph.factorgraph.messages import MESSAGE_FLOOR, run_sweeps, variable_to_factor
from aifgraph.factorgraph.schedule import bp_sweep
from aifgraph.factorgraph.semiring import SUM
from aifgraph.factorgraph.support import positive_messages
from results_file import write_results

DATA = Path(__file__).resolve().parents[1] / "tests" / "factorgraph" / "data" / "libdai"
UPDATES = {"parallel": "PARALL", "serial": "SEQFIX"}


@dataclass(frozen=True)
class Settings:
    graphs: tuple[str, ...] = ("alarm.fg", "testfast.fg")
    sweeps: int = 1000
    repeats: int = 7
    map_maxiter: int = 10000
    map_tol: float = 1e-9
    map_repeats: int = 3
    fixed_cost_repeats: int = 301


def cpu_median(function, repeats: int) -> tuple[float, object]:
    """The median CPU seconds of ``repeats`` calls of ``function``, and its last value."""
    times, value = [], None
    for _ in range(repeats):
        start = time.process_time()
        value = function()
        times.append(time.process_time() - start)
    return float(np.median(times)), value


def around_sweeps(infer, sweeps, repeats: int) -> dict:
    """``infer`` (a whole call) and ``sweeps`` (the same sweeps alone) timed alternately, ``repeats``
    pairs: the median CPU seconds of each and the median of the pairs' differences, the fixed cost
    ``infer`` adds around its sweeps (alternating keeps both under the same machine load)."""
    whole, alone = [], []
    for _ in range(repeats):
        for function, times in ((infer, whole), (sweeps, alone)):
            start = time.process_time()
            function()
            times.append(time.process_time() - start)
    return {
        "infer_seconds": float(np.median(whole)),
        "sweeps_alone_seconds": float(np.median(alone)),
        "fixed_seconds": float(np.median(np.subtract(whole, alone))),
    }


def frozen_problem(graph) -> Problem:
    """The graph (no evidence) frozen as ``infer`` freezes it."""
    layout = graph.compile()
    return Problem(layout, layout.load_tables(), np.ones(layout.num_belief_entries), tuple(graph.variables),
                   tuple(graph.factors))


def our_sweeps(problem: Problem, schedule: str, sweeps: int, damping: float = 0.0) -> tuple[np.ndarray, int]:
    """Run exactly ``sweeps`` sum-product sweeps from uniform messages; the beliefs of the last one and
    the sweeps run."""
    layout = problem.layout
    state = _Messages(problem)
    floor = MESSAGE_FLOOR * positive_messages(problem)
    _, iterations = run_sweeps(layout, problem.table_data, problem.evidence, bp_sweep(layout, schedule), SUM,
                               damping, sweeps, -1.0, floor, state.to_variable, state.to_factor, state.beliefs)
    variable_to_factor(layout, state.to_variable, problem.evidence, layout.all_variables, state.to_factor,
                       state.beliefs)
    return state.beliefs.copy(), iterations


def per_variable(layout, beliefs: np.ndarray) -> list[np.ndarray]:
    return [beliefs[layout.var_offset[v] : layout.var_offset[v + 1]] for v in range(layout.num_variables)]


def libdai(driver: str | None, path: Path, updates: str, inference: str, maxiter: int, tol: float, repeats: int):
    """The driver's JSON report, or None without a driver."""
    if driver is None:
        return None
    command = [driver, str(path), updates, inference, str(maxiter), repr(tol), str(repeats)]
    done = subprocess.run(command, check=True, capture_output=True, text=True)
    return json.loads(done.stdout)


def largest_difference(ours: list[np.ndarray], theirs: list[list[float]]) -> float:
    return float(max(np.max(np.abs(np.asarray(t) - o)) for o, t in zip(ours, theirs)))


def sweep_rows(graph, path: Path, settings: Settings, driver: str | None) -> dict:
    problem = frozen_problem(graph).scaled()
    layout = problem.layout
    rows = {}
    for schedule, updates in UPDATES.items():
        our_sweeps(problem, schedule, 1)
        seconds, (beliefs, iterations) = cpu_median(lambda: our_sweeps(problem, schedule, settings.sweeps),
                                                    settings.repeats)
        row = {"ours_sweeps_run": iterations, "ours_seconds_per_sweep": seconds / iterations}
        theirs = libdai(driver, path, updates, "SUMPROD", settings.sweeps, 0.0, settings.repeats)
        if theirs is not None:
            difference = largest_difference(per_variable(layout, beliefs), theirs["marginals"])
            limit = 1e-9 if schedule == "parallel" else 1e-6
            if difference > limit:
                raise AssertionError(f"{path.name} {schedule}: marginals differ from libDAI's by {difference:.3g}")
            row.update(
                libdai_sweeps_run=theirs["iterations"],
                libdai_seconds_per_sweep=theirs["run_cpu_s"] / theirs["iterations"],
                ours_over_libdai_per_sweep=row["ours_seconds_per_sweep"]
                / (theirs["run_cpu_s"] / theirs["iterations"]),
                largest_marginal_difference=difference,
            )
        rows[schedule] = row
    graph.infer("bp", max_iters=1)
    seconds, _ = cpu_median(lambda: graph.infer("bp", max_iters=1), settings.repeats)
    theirs = libdai(driver, path, "PARALL", "SUMPROD", 1, 0.0, settings.repeats)
    rows["one_infer"] = {"ours_infer_one_sweep_seconds": seconds}
    if theirs is not None:
        rows["one_infer"].update(
            libdai_construct_and_init_seconds=theirs["construct_cpu_s"],
            libdai_construct_init_and_one_sweep_seconds=theirs["construct_cpu_s"] + theirs["run_cpu_s"],
        )
    rows["converged_infer"] = converged_infer_row(graph, problem, path, settings, driver)
    return rows


def converged_infer_row(graph, problem: Problem, path: Path, settings: Settings, driver: str | None) -> dict:
    options = dict(max_iters=settings.map_maxiter, tol=settings.map_tol)
    result = graph.infer("bp", **options)
    times = around_sweeps(lambda: graph.infer("bp", **options),
                          lambda: our_sweeps(problem, "parallel", result.iterations), settings.fixed_cost_repeats)
    seconds = times["infer_seconds"]
    row = {"ours_converged": result.converged, "ours_sweeps": result.iterations}
    row.update({f"ours_{key}": value for key, value in times.items()})
    row["ours_fixed_over_one_sweep"] = times["fixed_seconds"] / (times["sweeps_alone_seconds"] / result.iterations)
    theirs = libdai(driver, path, "PARALL", "SUMPROD", settings.map_maxiter, settings.map_tol, settings.repeats)
    if theirs is not None:
        total = theirs["construct_cpu_s"] + theirs["run_cpu_s"]
        row.update(
            libdai_sweeps=theirs["iterations"],
            libdai_construct_init_and_run_seconds=total,
            ours_over_libdai=seconds / total,
        )
    return row


def map_rows(graph, path: Path, settings: Settings, driver: str | None) -> dict:
    problem = frozen_problem(graph)
    exact = graph.infer("exact", semiring="max")
    rows = {"exact_log_max": exact.log_z}
    options = dict(semiring="max", max_iters=settings.map_maxiter, tol=settings.map_tol)
    for schedule, updates in UPDATES.items():
        seconds, result = cpu_median(lambda: graph.infer("bp", schedule=schedule, **options), settings.map_repeats)
        row = {
            "ours_infer_seconds": seconds,
            "ours_sweeps_first_run": result.iterations,
            "ours_converged": result.converged,
            "ours_log_p_of_map": result.log_z,
        }
        theirs = libdai(driver, path, updates, "MAXPROD", settings.map_maxiter, settings.map_tol, settings.map_repeats)
        if theirs is not None:
            assignment = np.asarray(theirs["map"], dtype=np.int64)
            row.update(
                libdai_run_seconds=theirs["run_cpu_s"],
                libdai_sweeps=theirs["iterations"],
                libdai_max_diff=theirs["max_diff"],
                libdai_log_p_of_map=log_joint(problem, assignment),
                ours_over_libdai=seconds / theirs["run_cpu_s"],
                same_assignment=bool(np.array_equal(assignment, result.assignment)),
            )
        rows[schedule] = row
    return rows


def main(settings: Settings, driver: str | None, commit: str | None) -> dict:
    load_before = os.getloadavg()
    graphs = {}
    for name in settings.graphs:
        path = DATA / name
        graph = io.read_fg(path)
        layout = graph.compile()
        graphs[name] = {
            "variables": layout.num_variables,
            "factors": layout.num_factors,
            "table_shapes": len(layout.groups),
            "sum_product_sweeps": sweep_rows(graph, path, settings, driver),
            "max_product_libdai_settings": map_rows(graph, path, settings, driver),
        }
    report = {
        "settings": asdict(settings),
        "libdai": {"driver": driver, "commit": commit} if driver else "skipped: no --libdai-driver / LIBDAI_BP_DRIVER",
        "graphs": graphs,
        "load_average_before": load_before,
        "load_average_after": os.getloadavg(),
        "cpu_count": os.cpu_count(),
        "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }
    print(json.dumps(report, indent=2))
    write_results("libdai_bp", report)
    return report


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--libdai-driver", default=os.environ.get("LIBDAI_BP_DRIVER"))
    parser.add_argument("--libdai-commit", default=os.environ.get("LIBDAI_COMMIT"))
    parser.add_argument("--sweeps", type=int, default=Settings.sweeps)
    arguments = parser.parse_args()
    main(Settings(sweeps=arguments.sweeps), arguments.libdai_driver, arguments.libdai_commit)
