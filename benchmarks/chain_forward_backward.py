"""Chain forward-backward speed: the compiled chain kernel against a plain numpy loop, same process.

Two problems, both seeded:

- **dense**: 10,000 steps, 100 states, 4 actions, random row-stochastic transitions and random
  likelihoods. Timed: ``smooth`` (forward + backward + smoothed unary marginals, input validation
  included) and, separately, ``forward`` and ``backward``; the baseline is the obvious numpy loop
  (``alpha = (alpha @ T[a]) * lik[t]; alpha /= alpha.sum()``, then
  ``beta = T[a] @ (lik[t + 1] * beta) / c[t + 1]``, then ``alpha * beta``).
- **block** (CSCG-like): 4 observation values x 70 clones (N = 280), a 50,000-step random walk
  with 4 actions in a seeded 6 x 6 room of 4 colours; at step ``t`` only the 70 clones of the
  observed colour are allowed. Timed: ``forward``, ``backward``, ``expected_transition_counts`` (on
  a finished smoothing) and one E-step (``smooth`` + counts); the baseline is the same numpy loop
  run densely with the observation as a 0/1 likelihood mask.

Both sides must agree (smoothed marginals, log-likelihood; the block counts against a dense numpy
accumulation on a prefix). Figures are the minimum and median wall times over ``--repeats`` runs
after a warm-up call, and the same for the process's CPU time. The first call in a fresh process is
measured with the numba on-disk cache warm and with an empty cache directory (``NUMBA_CACHE_DIR``;
the package's own cache is untouched).

Run: ``/work/venv/bin/python benchmarks/chain_forward_backward.py [--repeats 15]``; prints the
figures and writes ``benchmarks/results/chain_forward_backward.json``.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

from aifgraph.factorgraph.chain import backward, expected_transition_counts, forward, smooth
from results_file import write_results


DENSE_STEPS, DENSE_STATES, DENSE_ACTIONS = 10_000, 100, 4
OBSERVATIONS, CLONES, BLOCK_STEPS, BLOCK_ACTIONS, ROOM_SIDE = 4, 70, 50_000, 4, 6
COUNTS_CHECK_STEPS = 2_000
AGREEMENT = 1e-9  # both sides compute the same normalised products; float64 rounding gives ~1e-15
# per value, so the log-likelihood (a sum over steps) is allowed AGREEMENT per step
TARGET_DENSE_S = 0.020
TARGET_EM_ITERATION_S = 0.5

FRESH_PROCESS = """
import time
start = time.perf_counter()
import numpy as np
from aifgraph.factorgraph.chain import smooth, expected_transition_counts, viterbi
rng = np.random.default_rng(0)
transitions = rng.random((2, 6, 6)); transitions /= transitions.sum(axis=2, keepdims=True)
actions = rng.integers(0, 2, 20); initial = np.full(6, 1 / 6); likelihoods = rng.random((20, 6))
expected_transition_counts(smooth(transitions, actions, initial, likelihoods))
viterbi(transitions, actions, initial, likelihoods)
print(time.perf_counter() - start)
"""


def numpy_forward_backward(transitions, actions, initial, likelihoods):
    """The straightforward per-step numpy loop: ``alpha``, ``beta`` ``(T, N)``, normalisers ``(T,)``,
    smoothed marginals ``alpha * beta``."""
    num_steps, num_states = likelihoods.shape
    alpha, beta, normalisers = np.empty((num_steps, num_states)), np.empty((num_steps, num_states)), np.empty(num_steps)
    a = initial * likelihoods[0]
    normalisers[0] = a.sum()
    alpha[0] = a / normalisers[0]
    for t in range(1, num_steps):
        a = (alpha[t - 1] @ transitions[actions[t - 1]]) * likelihoods[t]
        normalisers[t] = a.sum()
        alpha[t] = a / normalisers[t]
    beta[-1] = 1.0
    for t in range(num_steps - 2, -1, -1):
        beta[t] = transitions[actions[t]] @ (likelihoods[t + 1] * beta[t + 1]) / normalisers[t + 1]
    return alpha, beta, normalisers, alpha * beta


def numpy_transition_counts(transitions, actions, likelihoods, alpha, beta, normalisers):
    """Dense accumulation of ``q(z_t, z_{t+1})`` by action, for the agreement check."""
    counts = np.zeros(transitions.shape)
    for t in range(alpha.shape[0] - 1):
        a = actions[t]
        counts[a] += np.outer(alpha[t], likelihoods[t + 1] * beta[t + 1] / normalisers[t + 1]) * transitions[a]
    return counts


def check_agreement(what: str, gap: float, limit: float) -> None:
    if not gap < limit:
        raise RuntimeError(f"{what}: the engine and the numpy baseline differ by {gap:.3g} (limit {limit:.3g})")


def timed(call, repeats: int) -> dict:
    """Wall and CPU seconds of ``call`` after a warm-up: CPU time leaves out the time the process
    waited for a core, which on a shared machine is most of the noise."""
    call()
    wall, cpu = [], []
    for _ in range(repeats):
        start, start_cpu = time.perf_counter(), time.process_time()
        call()
        wall.append(time.perf_counter() - start)
        cpu.append(time.process_time() - start_cpu)
    return {"min_s": min(wall), "median_s": statistics.median(wall), "cpu_min_s": min(cpu),
            "cpu_median_s": statistics.median(cpu)}


def dense_problem():
    rng = np.random.default_rng(0)
    transitions = rng.random((DENSE_ACTIONS, DENSE_STATES, DENSE_STATES))
    transitions /= transitions.sum(axis=2, keepdims=True)
    actions = rng.integers(0, DENSE_ACTIONS, DENSE_STEPS)
    initial = np.full(DENSE_STATES, 1.0 / DENSE_STATES)
    likelihoods = rng.random((DENSE_STEPS, DENSE_STATES))
    return transitions, actions, initial, likelihoods


def block_problem():
    """A random walk in a room of coloured cells; the clones of colour ``c`` are ``[70 c, 70 (c + 1))``."""
    rng = np.random.default_rng(1)
    colours = rng.integers(0, OBSERVATIONS, (ROOM_SIDE, ROOM_SIDE))
    moves = np.array([[-1, 0], [1, 0], [0, -1], [0, 1]])
    actions = rng.integers(0, BLOCK_ACTIONS, BLOCK_STEPS)
    position = np.array([ROOM_SIDE // 2, ROOM_SIDE // 2])
    observations = np.empty(BLOCK_STEPS, dtype=np.int64)
    for t in range(BLOCK_STEPS):
        observations[t] = colours[position[0], position[1]]
        position = np.clip(position + moves[actions[t]], 0, ROOM_SIDE - 1)
    num_states = OBSERVATIONS * CLONES
    transitions = rng.random((BLOCK_ACTIONS, num_states, num_states))
    transitions /= transitions.sum(axis=2, keepdims=True)
    initial = np.full(num_states, 1.0 / num_states)
    blocks = np.stack([observations * CLONES, (observations + 1) * CLONES], axis=1)
    mask = np.zeros((BLOCK_STEPS, num_states))
    for t, (start, stop) in enumerate(blocks):
        mask[t, start:stop] = 1.0
    return transitions, actions, initial, blocks, mask


def first_call_seconds(cold: bool) -> float:
    env = dict(os.environ)
    with tempfile.TemporaryDirectory() as cache:
        if cold:
            env["NUMBA_CACHE_DIR"] = cache
        out = subprocess.run([sys.executable, "-c", FRESH_PROCESS], env=env, check=True, capture_output=True, text=True)
    return float(out.stdout.strip())


def bench_dense(repeats: int) -> dict:
    transitions, actions, initial, likelihoods = dense_problem()
    result = smooth(transitions, actions, initial, likelihoods)
    _, _, normalisers, reference = numpy_forward_backward(transitions, actions, initial, likelihoods)
    disagreement = float(np.abs(result.marginals.dense() - reference).max())
    log_likelihood_gap = abs(result.log_likelihood - np.log(normalisers).sum())
    check_agreement("dense marginals", disagreement, AGREEMENT)
    check_agreement("dense log-likelihood", log_likelihood_gap, AGREEMENT * DENSE_STEPS)
    log_normalisers = result.forward.log_normalisers
    engine = timed(lambda: smooth(transitions, actions, initial, likelihoods), repeats)
    baseline = timed(lambda: numpy_forward_backward(transitions, actions, initial, likelihoods), max(3, repeats // 3))
    return {
        "steps": DENSE_STEPS, "states": DENSE_STATES, "actions": DENSE_ACTIONS,
        "smooth": engine,
        "forward": timed(lambda: forward(transitions, actions, initial, likelihoods), repeats),
        "backward": timed(lambda: backward(transitions, actions, log_normalisers, likelihoods), repeats),
        "numpy_loop": baseline,
        "speedup_min": baseline["min_s"] / engine["min_s"],
        "target_s": TARGET_DENSE_S,
        "meets_target_min": engine["min_s"] <= TARGET_DENSE_S,
        "meets_target_median": engine["median_s"] <= TARGET_DENSE_S,
        "meets_target_cpu_min": engine["cpu_min_s"] <= TARGET_DENSE_S,
        "max_marginal_disagreement": disagreement,
        "log_likelihood_disagreement": log_likelihood_gap,
    }


def bench_block(repeats: int) -> dict:
    transitions, actions, initial, blocks, mask = block_problem()
    result = smooth(transitions, actions, initial, blocks=blocks)
    _, _, normalisers, reference = numpy_forward_backward(transitions, actions, initial, mask)
    disagreement = float(np.abs(result.marginals.dense() - reference).max())
    log_likelihood_gap = abs(result.log_likelihood - np.log(normalisers).sum())
    prefix = slice(0, COUNTS_CHECK_STEPS)
    prefix_counts = expected_transition_counts(smooth(transitions, actions[prefix], initial, blocks=blocks[prefix]))
    alpha, beta, normalisers, _ = numpy_forward_backward(transitions, actions[prefix], initial, mask[prefix])
    reference_counts = numpy_transition_counts(transitions, actions, mask[prefix], alpha, beta, normalisers)
    counts_gap = float(np.abs(prefix_counts - reference_counts).max())
    check_agreement("block marginals", disagreement, AGREEMENT)
    check_agreement("block prefix counts", counts_gap, AGREEMENT)
    check_agreement("block log-likelihood", log_likelihood_gap, AGREEMENT * BLOCK_STEPS)
    log_normalisers = result.forward.log_normalisers
    engine = timed(lambda: smooth(transitions, actions, initial, blocks=blocks), repeats)
    baseline = timed(lambda: numpy_forward_backward(transitions, actions, initial, mask), 3)
    return {
        "steps": BLOCK_STEPS, "states": OBSERVATIONS * CLONES, "clones_per_observation": CLONES,
        "actions": BLOCK_ACTIONS,
        "forward": timed(lambda: forward(transitions, actions, initial, blocks=blocks), repeats),
        "backward": timed(lambda: backward(transitions, actions, log_normalisers, blocks=blocks), repeats),
        "expected_transition_counts": timed(lambda: expected_transition_counts(result), repeats),
        "smooth": engine,
        "e_step_smooth_and_counts": timed(
            lambda: expected_transition_counts(smooth(transitions, actions, initial, blocks=blocks)), repeats),
        "dense_numpy_forward_backward": baseline,
        "speedup_smooth_vs_dense_numpy_min": baseline["min_s"] / engine["min_s"],
        "target_em_iteration_s": TARGET_EM_ITERATION_S,
        "max_marginal_disagreement": disagreement,
        "log_likelihood_disagreement": log_likelihood_gap,
        "prefix_counts_disagreement": counts_gap,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15, help="timed runs per figure (after one warm-up)")
    args = parser.parse_args()
    first_call_seconds(cold=False)  # make sure the on-disk cache is populated
    load_before = os.getloadavg()[0]
    results = {
        "machine": {"processor": platform.processor() or platform.machine(), "cpus": os.cpu_count(),
                    "python": platform.python_version(), "numpy": np.__version__,
                    "load_average_1min_before": load_before},
        "repeats": args.repeats,
        "dense": bench_dense(args.repeats),
        "block": bench_block(args.repeats),
        "first_call_fresh_process_s": {"warm_cache": first_call_seconds(cold=False),
                                       "cold_cache": first_call_seconds(cold=True)},
    }
    results["machine"]["load_average_1min_after"] = os.getloadavg()[0]
    path = write_results("chain_forward_backward", results)
    dense, block = results["dense"], results["block"]

    def ms(figure: dict) -> str:
        return f"{figure['min_s'] * 1e3:.1f} ms (median {figure['median_s'] * 1e3:.1f}, CPU {figure['cpu_min_s'] * 1e3:.1f})"

    print(f"dense {DENSE_STEPS} steps x {DENSE_STATES} states, target {TARGET_DENSE_S * 1e3:.0f} ms:")
    print(f"  smooth {ms(dense['smooth'])}, x{dense['speedup_min']:.1f} the numpy loop {ms(dense['numpy_loop'])}")
    print(f"  forward {ms(dense['forward'])}, backward {ms(dense['backward'])}")
    print(f"block {BLOCK_STEPS} steps, N={OBSERVATIONS * CLONES} in blocks of {CLONES}:")
    print(f"  forward {ms(block['forward'])}, backward {ms(block['backward'])}, "
          f"counts {ms(block['expected_transition_counts'])}")
    print(f"  E-step (smooth + counts) {ms(block['e_step_smooth_and_counts'])}; "
          f"dense numpy forward-backward {ms(block['dense_numpy_forward_backward'])}")
    first = results["first_call_fresh_process_s"]
    print(f"first call in a fresh process: {first['warm_cache']:.2f} s (warm cache), "
          f"{first['cold_cache']:.2f} s (cold cache)")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
