"""Building a binary grid's pairwise factors: one ``add_factor`` call each against one ``add_factors`` call.

Both build the same ``side x side`` grid (``2 side (side - 1)`` pairwise factors, seeded Ising tables)
in the same process, alternating, ``repeats`` times each; the figures are their median CPU times
(``time.process_time``: the machine is shared) and the ratio of the medians, with the machine's load
average (``os.getloadavg``) before and after and the process's peak RSS. The two graphs must be
identical (names, scopes, tables). Also timed: compiling the batched graph into its flat layout
(``graph.compile()``, which the first ``infer`` does), and the variables' ``add_variable`` calls.

Run: ``python benchmarks/batch_construction.py`` (writes ``benchmarks/results/batch_construction.json``).
"""

from __future__ import annotations

import os
import resource
import time
from dataclasses import asdict, dataclass

import numpy as np

from aifgraph.factorgraph import FactorGraph
from results_file import write_results


@dataclass(frozen=True)
class Settings:
    side: int = 200
    repeats: int = 3
    seed: int = 0


def grid(settings: Settings) -> tuple[np.ndarray, np.ndarray]:
    """Edges ``(E, 2)`` of variable indices and tables ``(E, 2, 2)``: ``exp(J s s')``, ``J ~ N(0, 1)``."""
    index = np.arange(settings.side**2).reshape(settings.side, settings.side)
    edges = np.concatenate([
        np.stack([index[:, :-1].ravel(), index[:, 1:].ravel()], axis=1),
        np.stack([index[:-1, :].ravel(), index[1:, :].ravel()], axis=1),
    ])
    spins = np.array([-1.0, 1.0])
    couplings = np.random.default_rng(settings.seed).normal(size=len(edges))
    return edges, np.exp(couplings[:, None, None] * np.outer(spins, spins))


def variables(settings: Settings) -> FactorGraph:
    graph = FactorGraph()
    for i in range(settings.side**2):
        graph.add_variable(f"s{i}", 2)
    return graph


def one_call_each(settings, edges, tables) -> tuple[float, FactorGraph]:
    graph = variables(settings)
    nodes = graph.variables
    start = time.process_time()
    for (i, j), table in zip(edges.tolist(), tables):
        graph.add_factor((nodes[i], nodes[j]), table)
    return time.process_time() - start, graph


def one_batch(settings, edges, tables) -> tuple[float, FactorGraph]:
    graph = variables(settings)
    start = time.process_time()
    graph.add_factors(edges, tables)
    return time.process_time() - start, graph


def timed(function) -> float:
    start = time.process_time()
    function()
    return time.process_time() - start


def main(settings: Settings = Settings()) -> dict:
    edges, tables = grid(settings)
    load_before = os.getloadavg()
    loop_times, batch_times, compile_times, variable_times = [], [], [], []
    for _ in range(settings.repeats):
        seconds, looped = one_call_each(settings, edges, tables)
        loop_times.append(seconds)
        seconds, batched = one_batch(settings, edges, tables)
        batch_times.append(seconds)
        compile_times.append(timed(batched.compile))
        variable_times.append(timed(lambda: variables(settings)))
    assert [f.name for f in looped.factors] == [f.name for f in batched.factors]
    assert all(np.array_equal(a.table, b.table) for a, b in zip(looped.factors, batched.factors))
    report = {
        "settings": asdict(settings),
        "factors": len(edges),
        "timing": "CPU seconds (time.process_time)",
        "add_factor_loop_seconds_median": float(np.median(loop_times)),
        "add_factors_seconds_median": float(np.median(batch_times)),
        "loop_over_batch_ratio": float(np.median(loop_times) / np.median(batch_times)),
        "compile_seconds_median": float(np.median(compile_times)),
        "add_variable_loop_seconds_median": float(np.median(variable_times)),
        "loop_seconds": loop_times,
        "batch_seconds": batch_times,
        "load_average_before": load_before,
        "load_average_after": os.getloadavg(),
        "cpu_count": os.cpu_count(),
        "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }
    print(write_results("batch_construction", report))
    for key in ("factors", "add_factor_loop_seconds_median", "add_factors_seconds_median", "loop_over_batch_ratio",
                "compile_seconds_median", "add_variable_loop_seconds_median", "load_average_before",
                "load_average_after", "peak_rss_mib"):
        print(f"{key}: {report[key]}")
    return report


if __name__ == "__main__":
    main()
