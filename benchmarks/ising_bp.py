"""Loopy BP throughput on a 50x50 binary Ising grid: the engine against a plain numpy edge-list BP.

Both run 50 parallel sweeps with damping 0.5 from uniform messages on the same seeded model
(couplings J_ij ~ N(0, 1) on the 4900 grid edges, fields h_i ~ N(0, 1), potentials exp(J s_i s_j)
and exp(h_i s_i) with s = -1, +1). The fields enter the engine as soft evidence, the baseline as
node potentials, so both compute exactly the same messages. Counted: the factor-to-variable
messages, two per pairwise factor per sweep (9800 per sweep). Both must end with the same beliefs.
Times are CPU seconds of this process (``time.process_time``; the machine is shared, so the ratio to
the same-run baseline is the figure). The machine's load average (before and after) and the peak
RSS are recorded with the figures.

**Max-product decoding** (``--decoding``, ``ising_bp_decoding.json``): on ``decoding_seeds`` seeded
12x12 grids of the same model (frustrated: J of both signs), the CPU time of a whole
``infer("bp", semiring="max")`` under libDAI's max-product test settings (``max_iters = 10000,
tol = 1e-9``), parallel against serial, the median of ``decoding_repeats``; for each grid, whether
the first run converged, how many sweeps it and sequential decoding ran (the sweeps of every call
of the compiled loop, counted), and ``ln p`` of the decoded assignment beside the exact log max
(``infer("exact", semiring="max")``). The figure is the parallel / serial ratio on the grids where
neither schedule converged.

Run: ``python benchmarks/ising_bp.py`` (writes ``benchmarks/results/ising_bp.json``),
``python benchmarks/ising_bp.py --decoding`` (writes ``benchmarks/results/ising_bp_decoding.json``).
"""

from __future__ import annotations

import argparse
import os
import resource
import time
from dataclasses import asdict, dataclass, replace

import numpy as np

from aifgraph.factorgraph import FactorGraph, bp
from libdai_bp import around_sweeps, our_sweeps
from results_file import write_results


@dataclass(frozen=True)
class Settings:
    side: int = 50
    sweeps: int = 50
    damping: float = 0.5
    seed: int = 0
    repeats: int = 15
    fixed_cost_repeats: int = 61
    decoding_side: int = 12
    decoding_seeds: int = 30
    decoding_max_iters: int = 10000
    decoding_tol: float = 1e-9
    decoding_repeats: int = 3


def ising_model(settings: Settings):
    """Seeded couplings and fields: edges ``(E, 2)`` of node indices, ``couplings (E,)``, ``fields (N,)``."""
    rng = np.random.default_rng(settings.seed)
    side = settings.side
    index = np.arange(side * side).reshape(side, side)
    edges = np.concatenate(
        [
            np.stack([index[:, :-1].ravel(), index[:, 1:].ravel()], axis=1),
            np.stack([index[:-1, :].ravel(), index[1:, :].ravel()], axis=1),
        ]
    )
    return edges, rng.normal(size=len(edges)), rng.normal(size=side * side)


def pair_potential(coupling: float) -> np.ndarray:
    spins = np.array([-1.0, 1.0])
    return np.exp(coupling * np.outer(spins, spins))


def build_graph(edges, couplings, fields) -> FactorGraph:
    graph = FactorGraph()
    nodes = [graph.add_variable(f"s{i}", 2) for i in range(len(fields))]
    spins = np.array([-1.0, 1.0])
    for i, h in enumerate(fields):
        graph.observe(nodes[i], np.exp(h * spins))
    for (i, j), coupling in zip(edges, couplings):
        graph.add_factor((nodes[i], nodes[j]), pair_potential(coupling))
    return graph


def numpy_edge_list_bp(edges, couplings, fields, settings: Settings) -> np.ndarray:
    """Plain numpy BP on the pairwise MRF: directed edge messages, beliefs by bincount in log space."""
    spins = np.array([-1.0, 1.0])
    num_nodes = len(fields)
    source = np.concatenate([edges[:, 0], edges[:, 1]])
    target = np.concatenate([edges[:, 1], edges[:, 0]])
    reverse = np.concatenate([np.arange(len(edges)) + len(edges), np.arange(len(edges))])
    potentials = np.concatenate([np.stack([pair_potential(c) for c in couplings])] * 2)  # [source, target]
    log_node = fields[:, None] * spins[None, :]
    messages = np.full((len(source), 2), 0.5)
    for _ in range(settings.sweeps):
        log_messages = np.log(messages)
        log_belief = log_node + np.stack(
            [np.bincount(target, weights=log_messages[:, s], minlength=num_nodes) for s in range(2)], axis=1
        )
        cavity = np.exp(log_belief[source] - log_messages[reverse])
        fresh = np.einsum("eab,ea->eb", potentials, cavity)
        fresh /= fresh.sum(axis=1, keepdims=True)
        messages = (1 - settings.damping) * fresh + settings.damping * messages
    log_messages = np.log(messages)
    log_belief = log_node + np.stack(
        [np.bincount(target, weights=log_messages[:, s], minlength=num_nodes) for s in range(2)], axis=1
    )
    belief = np.exp(log_belief - log_belief.max(axis=1, keepdims=True))
    return belief / belief.sum(axis=1, keepdims=True)


def best_and_median(function, repeats: int) -> tuple[float, float, object]:
    times, value = [], None
    for _ in range(repeats):
        start = time.process_time()
        value = function()
        times.append(time.process_time() - start)
    return min(times), float(np.median(times)), value


def main(settings: Settings = Settings()) -> dict:
    load_before = os.getloadavg()
    edges, couplings, fields = ising_model(settings)
    options = dict(semiring="sum", schedule="parallel", damping=settings.damping, max_iters=settings.sweeps, tol=0.0)
    messages_counted = 2 * len(edges) * settings.sweeps

    build_graph(edges, couplings, fields).infer("bp", **options)  # compiles the numba kernels (cached on disk)

    def build_compile_infer():
        graph = build_graph(edges, couplings, fields)
        start = time.process_time()
        graph.compile()
        compiled = time.process_time()
        result = graph.infer("bp", **options)
        return compiled - start, time.process_time() - start, result

    compile_times, total_times = [], []
    for _ in range(settings.repeats):
        compile_time, total_time, _ = build_compile_infer()
        compile_times.append(compile_time)
        total_times.append(total_time)

    graph = build_graph(edges, couplings, fields)
    graph.compile()
    engine_best, engine_median, result = best_and_median(lambda: graph.infer("bp", **options), settings.repeats)
    assert result.iterations == settings.sweeps, "the engine must run every sweep for the count to hold"
    problem = result.problem.scaled()
    around = around_sweeps(lambda: graph.infer("bp", **options),
                           lambda: our_sweeps(problem, "parallel", settings.sweeps, settings.damping),
                           settings.fixed_cost_repeats)
    baseline_best, baseline_median, baseline_beliefs = best_and_median(
        lambda: numpy_edge_list_bp(edges, couplings, fields, settings), settings.repeats
    )
    engine_beliefs = np.stack([result.marginal(f"s{i}") for i in range(len(fields))])
    difference = float(np.max(np.abs(engine_beliefs - baseline_beliefs)))

    report = {
        "settings": asdict(settings),
        "counted": "factor-to-variable messages: 2 per pairwise factor per sweep "
        f"({2 * len(edges)} per sweep, {len(edges)} factors); fields are soft evidence, not factors",
        "messages_counted": messages_counted,
        "engine_infer_seconds_best": engine_best,
        "engine_infer_seconds_median": engine_median,
        "engine_messages_per_second_best": messages_counted / engine_best,
        "engine_messages_per_second_median": messages_counted / engine_median,
        "engine_infer_and_sweeps_alone_alternated": around,
        "engine_infer_fixed_over_one_sweep": around["fixed_seconds"]
        / (around["sweeps_alone_seconds"] / settings.sweeps),
        "engine_compile_seconds_median": float(np.median(compile_times)),
        "engine_compile_plus_infer_seconds_median": float(np.median(total_times)),
        "engine_messages_per_second_including_compile_median": messages_counted / float(np.median(total_times)),
        "baseline_seconds_best": baseline_best,
        "baseline_seconds_median": baseline_median,
        "baseline_messages_per_second_median": messages_counted / baseline_median,
        "speedup_over_baseline_median": baseline_median / engine_median,
        "max_belief_difference": difference,
        "target_messages_per_second": 20e6,
        "load_average_before": load_before,
        "load_average_after": os.getloadavg(),
        "cpu_count": os.cpu_count(),
        "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "timing": "CPU seconds (time.process_time)",
        "note": "engine_infer is graph.infer on a compiled graph: copying the tables into the table vector, the "
        "sweeps, and the read-out (beliefs, factor beliefs, Bethe free energy); sweeps_alone is the compiled "
        "sweep loop alone for the same sweeps (libdai_bp.our_sweeps), the two alternated "
        "(libdai_bp.around_sweeps); fixed_seconds, the median difference, is what infer costs around the "
        "sweeps. compile (the flat layout, cached "
        "until the structure changes) is timed separately; compile_plus_infer is a fresh graph's first infer, "
        "which also builds the flat evidence vector and the schedule",
    }
    if difference > 1e-8:
        raise AssertionError(f"engine and baseline beliefs differ by {difference:.3g}")
    for key, value in report.items():
        print(f"{key}: {value:.6g}" if isinstance(value, float) else f"{key}: {value}")
    write_results("ising_bp", report)
    return report


def counted_sweeps(function):
    """``function()``'s value and the sweeps of each call of the compiled sweep loop it made, in order."""
    sweeps, run_sweeps = [], bp.run_sweeps

    def counting(*arguments):
        change, iterations = run_sweeps(*arguments)
        sweeps.append(iterations)
        return change, iterations

    bp.run_sweeps = counting
    try:
        return function(), sweeps
    finally:
        bp.run_sweeps = run_sweeps


def decoding(settings: Settings = Settings()) -> dict:
    """Max-product parallel against serial on seeded frustrated grids (module docstring)."""
    load_before = os.getloadavg()
    options = dict(semiring="max", max_iters=settings.decoding_max_iters, tol=settings.decoding_tol)
    grids, ratios = [], []
    for seed in range(settings.decoding_seeds):
        model = ising_model(replace(settings, side=settings.decoding_side, seed=seed))
        graph = build_graph(*model)
        exact = graph.infer("exact", semiring="max").log_z
        row = {"seed": seed, "exact_log_max": exact}
        for schedule in ("parallel", "serial"):
            result, sweeps = counted_sweeps(lambda: graph.infer("bp", schedule=schedule, **options))
            _, seconds, _ = best_and_median(lambda: graph.infer("bp", schedule=schedule, **options),
                                            settings.decoding_repeats)
            row[schedule] = {
                "infer_seconds_median": seconds,
                "converged": result.converged,
                "first_run_sweeps": sweeps[0],
                "clamps_tried": len(sweeps) - 1,
                "decoding_sweeps": sum(sweeps[1:]),
                "log_p_of_map_minus_exact": result.log_z - exact,
            }
        neither = not row["parallel"]["converged"] and not row["serial"]["converged"]
        row["parallel_over_serial"] = row["parallel"]["infer_seconds_median"] / row["serial"]["infer_seconds_median"]
        if neither:
            ratios.append(row["parallel_over_serial"])
        grids.append(row)
        print(seed, row["parallel_over_serial"], row["parallel"]["clamps_tried"], row["serial"]["clamps_tried"],
              flush=True)
    report = {
        "settings": asdict(settings),
        "model": f"{settings.decoding_side}x{settings.decoding_side} grid, J and h ~ N(0, 1), seeds 0.."
        f"{settings.decoding_seeds - 1}; fields as soft evidence",
        "grids": grids,
        "non_converging_grids": len(ratios),
        "parallel_over_serial_non_converging_median": float(np.median(ratios)) if ratios else None,
        "parallel_over_serial_non_converging_largest": max(ratios) if ratios else None,
        "load_average_before": load_before,
        "load_average_after": os.getloadavg(),
        "cpu_count": os.cpu_count(),
        "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "timing": "CPU seconds (time.process_time) of a whole infer, median of decoding_repeats",
    }
    for key in ("non_converging_grids", "parallel_over_serial_non_converging_median",
                "parallel_over_serial_non_converging_largest", "load_average_before", "load_average_after",
                "peak_rss_mib"):
        print(f"{key}: {report[key]}")
    write_results("ising_bp_decoding", report)
    return report


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--decoding", action="store_true", help="max-product decoding, parallel against serial")
    decoding() if parser.parse_args().decoding else main()
