"""Exact inference on libDAI's test graphs: the junction tree against numpy's einsum contraction.

For each graph of ``tests/factorgraph/data/libdai``: the median time of ``infer("exact")`` (every
marginal and ``ln Z``) and of ``infer("exact", semiring="max")`` (max-marginals and the MAP), and, in
the same run, of ``numpy.einsum`` with a greedy path computing ``Z`` alone (one contraction, no
marginals), as the baseline. Both must agree on ``ln Z`` to 1e-9. The load average and peak RSS
are recorded.

Run: ``python benchmarks/exact_libdai.py`` (writes ``benchmarks/results/exact_libdai.json``).
"""

from __future__ import annotations

import os
import resource
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from aifgraph.factorgraph import io
from aifgraph.factorgraph.elimination import clique_tree
from results_file import write_results

DATA = Path(__file__).resolve().parents[1] / "tests" / "factorgraph" / "data" / "libdai"


@dataclass(frozen=True)
class Settings:
    repeats: int = 7


def median_seconds(function, repeats: int):
    times, value = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        value = function()
        times.append(time.perf_counter() - start)
    return float(np.median(times)), value


def einsum_z(graph) -> float:
    operands = []
    for factor in graph.factors:
        operands += [factor.table, [v.index for v in factor.variables]]
    return float(np.einsum(*operands, [], optimize="greedy"))


def main(settings: Settings = Settings()) -> dict:
    load_before = os.getloadavg()
    rows = {}
    for path in sorted(DATA.glob("*.fg")):
        graph = io.read_fg(path)
        graph.infer("exact")
        sum_seconds, result = median_seconds(lambda: graph.infer("exact"), settings.repeats)
        max_seconds, _ = median_seconds(lambda: graph.infer("exact", semiring="max"), settings.repeats)
        einsum_seconds, z = median_seconds(lambda: einsum_z(graph), settings.repeats)
        assert abs(result.log_z - np.log(z)) <= 1e-9, path.name
        rows[path.name] = {
            "variables": len(graph.variables),
            "factors": len(graph.factors),
            "largest_clique_variables": clique_tree(graph.compile()).largest_clique,
            "exact_sum_seconds_median": sum_seconds,
            "exact_max_seconds_median": max_seconds,
            "einsum_z_seconds_median": einsum_seconds,
            "exact_sum_over_einsum_z": sum_seconds / einsum_seconds,
        }
    report = {
        "settings": asdict(settings),
        "graphs": rows,
        "load_average_before": load_before,
        "load_average_after": os.getloadavg(),
        "cpu_count": os.cpu_count(),
        "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }
    print(write_results("exact_libdai", report))
    for name, row in rows.items():
        print(f"{name:<16} V={row['variables']:<3} clique={row['largest_clique_variables']:<2} "
              f"exact {row['exact_sum_seconds_median'] * 1e3:7.2f} ms  max {row['exact_max_seconds_median'] * 1e3:7.2f} ms  "
              f"einsum Z {row['einsum_z_seconds_median'] * 1e3:7.2f} ms")
    print(f"load {load_before} -> {report['load_average_after']}, peak RSS {report['peak_rss_mib']:.0f} MiB")
    return report


if __name__ == "__main__":
    main()
