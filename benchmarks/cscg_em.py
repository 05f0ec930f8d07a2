"""CSCG learning speed: EM iterations on the engine's block-sparse chain kernel vs a dense numpy HMM.

The problem is the CSCG paper's acceptance case: a seeded 50,000-step random walk in the 6x8 room with 4
observation values (``models.cscg.walks.ROOM_6X8``), 70 clones per value (N = 280), 4 actions,
pseudocount 2e-3. Measured, all in this process unless said:

- ``em_iteration_s``: CPU seconds per EM iteration (forward, backward, expected counts, M-step), median of
  ``--repeats`` iterations after a warm-up.
- ``dense_em_iteration_s``: the same EM iteration written as a dense numpy HMM (every step a full
  ``N x N`` matrix-vector product and outer product, the observation as a mask), timed on the first
  ``--dense-steps`` steps and scaled to the whole sequence; ``speedup`` is the ratio.
- ``viterbi_iteration_s``: CPU seconds per Viterbi-training iteration.
- ``fresh_process_first_iteration_s``: wall seconds for a new process to import the package and run one
  EM iteration on a short sequence, with the numba on-disk cache warm (``cached``) and with an empty
  cache directory (``cold``, via ``NUMBA_CACHE_DIR``; the project's own cache is not touched).
- with ``--full``: EM to convergence (up to 1000 iterations, early stop), then Viterbi training (up to
  100) at pseudocount 0, and the number of distinct clones on the decoded path.

Run: ``python benchmarks/cscg_em.py [--full]``; prints the figures and writes
``benchmarks/results/cscg_em.json``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

from envs.world import World
from models.cscg import CSCG
from models.cscg.walks import ROOM_6X8, random_walk
from results_file import write_results

LENGTH, CLONES, ACTIONS, PSEUDOCOUNT = 50_000, 70, 4, 2e-3
WALK_SEED, MODEL_SEED = 0, 1

FRESH_PROCESS = """
import time
start = time.perf_counter()
import numpy as np
from envs.world import World
from models.cscg import CSCG
from models.cscg.walks import ROOM_6X8, random_walk
w = random_walk(World(ROOM_6X8), 500, np.random.default_rng(0))
m = CSCG(np.full(4, 10), 4, pseudocount=2e-3, rng=np.random.default_rng(1))
m.learn_em(w.x, w.a, n_iter=1)
m.learn_viterbi(w.x, w.a, n_iter=1)
print(time.perf_counter() - start)
"""


def dense_em_iteration(model: CSCG, x: np.ndarray, a: np.ndarray) -> np.ndarray:
    """One E-step of a plain dense HMM in numpy: returns the expected counts ``(A, N, N)``."""
    T = model.dense_transitions()
    n = model.n_states
    offsets = model.offsets
    masks = np.zeros((model.n_observations, n))
    for o in range(model.n_observations):
        masks[o, offsets[o] : offsets[o + 1]] = 1.0
    steps = x.size
    alpha = np.empty((steps, n))
    scale = np.empty(steps)
    message = masks[x[0]] / n
    for t in range(steps):
        if t:
            message = (alpha[t - 1] @ T[a[t - 1]]) * masks[x[t]]
        scale[t] = message.sum()
        alpha[t] = message / scale[t]
    beta = np.ones(n)
    counts = np.zeros_like(T)
    for t in range(steps - 2, -1, -1):
        weighted = masks[x[t + 1]] * beta / scale[t + 1]
        counts[a[t]] += np.outer(alpha[t], weighted) * T[a[t]]
        beta = T[a[t]] @ weighted
    return counts


def cpu_seconds(call) -> float:
    start = time.process_time()
    call()
    return time.process_time() - start


def fresh_process_seconds(cache_dir: str | None) -> float:
    env = dict(os.environ)
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    done = subprocess.run([sys.executable, "-c", FRESH_PROCESS], env=env, capture_output=True, text=True, check=True)
    return float(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--dense-steps", type=int, default=5000)
    parser.add_argument("--full", action="store_true", help="also train to convergence (several minutes)")
    args = parser.parse_args()

    walk = random_walk(World(ROOM_6X8), LENGTH, np.random.default_rng(WALK_SEED))
    model = CSCG(np.full(4, CLONES), ACTIONS, pseudocount=PSEUDOCOUNT, rng=np.random.default_rng(MODEL_SEED))
    model.learn_em(walk.x, walk.a, n_iter=1)
    em = statistics.median(cpu_seconds(lambda: model.learn_em(walk.x, walk.a, n_iter=1)) for _ in range(args.repeats))
    k = args.dense_steps
    dense = cpu_seconds(lambda: dense_em_iteration(model, walk.x[:k], walk.a[:k])) * LENGTH / k
    check = dense_em_iteration(model, walk.x[:k], walk.a[:k])
    agreement = float(np.abs(check - model.expected_counts(walk.x[:k], walk.a[:k])).max())
    viterbi_model = CSCG(np.full(4, CLONES), ACTIONS, pseudocount=PSEUDOCOUNT, rng=np.random.default_rng(MODEL_SEED))
    viterbi_model.learn_viterbi(walk.x, walk.a, n_iter=1)
    viterbi = statistics.median(
        cpu_seconds(lambda: viterbi_model.learn_viterbi(walk.x, walk.a, n_iter=1)) for _ in range(args.repeats)
    )
    with tempfile.TemporaryDirectory() as empty_cache:
        cold = fresh_process_seconds(empty_cache)
    cached = fresh_process_seconds(None)
    results = {
        "problem": {"steps": LENGTH, "clones_per_observation": CLONES, "states": int(model.n_states),
                    "actions": ACTIONS, "pseudocount": PSEUDOCOUNT, "walk_seed": WALK_SEED, "model_seed": MODEL_SEED},
        "em_iteration_s": em,
        "dense_em_iteration_s": dense,
        "speedup": dense / em,
        "dense_counts_max_abs_difference": agreement,
        "viterbi_iteration_s": viterbi,
        "fresh_process_first_iteration_s": {"cached": cached, "cold": cold},
        "reference_implementation_em_iteration_s": 2.2,
    }
    if args.full:
        full = CSCG(np.full(4, CLONES), ACTIONS, pseudocount=PSEUDOCOUNT, rng=np.random.default_rng(MODEL_SEED))
        start = time.process_time()
        em_history = full.learn_em(walk.x, walk.a, n_iter=1000)
        full.pseudocount = 0.0
        viterbi_history = full.learn_viterbi(walk.x, walk.a, n_iter=100)
        results["full"] = {
            "em_iterations": len(em_history),
            "em_final_bits_per_step": em_history[-1],
            "viterbi_iterations": len(viterbi_history),
            "viterbi_final_bits_per_step": viterbi_history[-1],
            "bits_per_step_after_training": full.bits_per_step(walk.x, walk.a),
            "decoded_clones_used": int(np.unique(full.decode(walk.x, walk.a)).size),
            "cells": int(ROOM_6X8.size),
            "cpu_s": time.process_time() - start,
        }
    for key, value in results.items():
        print(f"{key}: {value}")
    write_results("cscg_em", results)


if __name__ == "__main__":
    main()
