"""CSCG learning at scale: the engine's block kernel against a same-run baseline, time and peak memory.

The baseline is :mod:`cscg_reference` (beside this file): our numba reimplementation of the algorithm of
the CSCG reference implementation (``chmm_actions.py``, George et al.; dense ``(A, N, N)`` counts and
transitions, a BLAS product per step, float32), written from its description, not copied. Both sides get
identical inputs (walk, initial counts, pseudocount, precision) in the same process; every ratio is
baseline CPU time over ours, the median of ``--repeats`` runs after a warm-up, the sides taking turns
(so that a change of the machine's load hits both alike), with the machine load
(``os.getloadavg()``) recorded before and after. Peak memory is the peak resident set size
(``VmHWM``) of a fresh subprocess (``cscg_memory_child.py``) that loads one problem and runs it on one side
only, importing no environment code.

Commands (each writes ``benchmarks/results/<name>.json``):

- ``python benchmarks/cscg_em.py`` (``cscg_em.json``): the CSCG paper's case, a seeded 50,000-step random
  walk in the 6x8 room (``models.cscg.walks.ROOM_6X8``), 4 observations x 70 clones (N = 280), 4 actions,
  pseudocount 2e-3, in float32 and float64: CPU seconds and ratios of one EM iteration (also with
  ``checkpoint_every = ceil(sqrt(T))``, which trades one more forward pass for the memory of the forward
  messages), the forward pass, decoding and one ``learn_viterbi`` iteration; the bits per step of both
  sides after three EM iterations; our max-product forward pass against our sum-product one (the same
  transitions, built once; the two take turns, 3 x ``--repeats`` runs each); peak RSS of one EM
  iteration of each side; the fresh-process time of a first iteration.
- ``--reference FOLDER`` (with the default run or ``--memory``): the source folder of the reference
  implementation itself (``chmm_actions.py`` of ``vicariousinc/naturecomm_cscg``, unmodified, e.g. exported
  with ``git archive``); without it that side is skipped. The default run then adds
  ``against_the_reference``: on the reference's own walk (its ``datagen_structured_obs_room`` of the 6x8
  room, seed 42, 50,000 steps) and its own ``CHMM`` (70 clones per observation, pseudocount 2e-3, seed 42),
  our model started from that ``CHMM``'s counts, in float32 and float64: CPU seconds and ratios of one
  iteration of its ``learn_em_T`` against our ``em_step`` and of its ``decode`` against ours (median of
  ``--repeats`` after a warm-up, the sides taking turns, the load before and after), the bits per step of
  both over three EM iterations, and the sha256 of the ``chmm_actions.py`` that ran. ``--memory`` adds the
  reference's peak RSS at N = 2,000.
- ``--precision`` (``cscg_em_precision.json``): 100 EM iterations (no early stop) of the 6x8 case in
  float32 and in float64 on our kernel, and the largest relative difference of their bits-per-step
  histories; as a control of how much EM itself amplifies one rounding, the same for a float64 run whose
  initial counts were rounded to float32 once.
- ``--memory`` (``cscg_em_memory.json``): peak RSS of (0) the default constructor alone at N = 280 (the 6x8
  case), 2,000 and 50,000 (the two cases below), and with ``dense_init=True`` at N = 280 and 2,000; (a) one EM
  iteration in a seeded 12x12 room with 10 colours, 200 clones each (N = 2,000), 50,000 steps, float32, ours
  (the default constructor, keeping every forward message, and with ``checkpoint_every = ceil(sqrt(T))``), the
  baseline and, with ``--reference``, the reference itself (its own random start), each with its breakdown (resident set after
  the imports, numba's runtime and the model; the sizes of the arrays at the peak); (b) five EM
  iterations with 1,000 observations x 50 clones (N = 50,000) on a 100,000-step sparse walk (each
  observation has 8 possible successors, 2 per action; pseudocount 0), float32, ours only (the baseline's
  dense counts alone would be 4 x 50,000^2 x 4 bytes = 37 GiB), with its bits per step, from the default
  constructor; and the same run followed by sampling 1,000 steps, a bridge and one iteration of emission
  re-learning on the first 200 steps, each with the peak RSS after it.
- ``--full``: the 6x8 case trained to convergence (EM up to 1000 iterations, then Viterbi training at
  pseudocount 0), decoded clones counted (added to ``cscg_em.json``).
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import importlib.util
import io
import json
import math
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from cscg_reference import ReferenceCSCG, forward_sum
from aifgraph.envs.world import World
from aifgraph.models.cscg import CSCG, learning
from aifgraph.models.cscg.walks import ROOM_6X8, random_walk
from results_file import git_commit, write_results

LENGTH, CLONES, ACTIONS, PSEUDOCOUNT = 50_000, 70, 4, 2e-3
WALK_SEED, MODEL_SEED, TIE_SEED = 0, 1, 2
AGREEMENT_ITERATIONS = 3
PRECISION_ITERATIONS = 100
BIG_ROOM_SIDE, BIG_ROOM_COLOURS, BIG_ROOM_CLONES = 12, 10, 200
SPARSE_SYMBOLS, SPARSE_CLONES, SPARSE_LENGTH, SPARSE_CHOICES, SPARSE_ITERATIONS = 1000, 50, 100_000, 2, 5
DTYPES = {"float32": np.float32, "float64": np.float64}

FRESH_PROCESS = """
import time
start = time.perf_counter()
import numpy as np
from aifgraph.envs.world import World
from aifgraph.models.cscg import CSCG, learning
from aifgraph.models.cscg.walks import ROOM_6X8, random_walk
w = random_walk(World(ROOM_6X8), 500, np.random.default_rng(0))
m = CSCG(np.full(4, 10), 4, pseudocount=2e-3, rng=np.random.default_rng(1))
m.learn_em(w.x, w.a, n_iter=1)
m.learn_viterbi(w.x, w.a, n_iter=1)
print(time.perf_counter() - start)
"""


def room_problem():
    """The 6x8 case: ``(x, a, n_clones, initial counts (A, N, N) float64)``."""
    walk = random_walk(World(ROOM_6X8), LENGTH, np.random.default_rng(WALK_SEED))
    n_clones = np.full(4, CLONES, dtype=np.int64)
    n = int(n_clones.sum())
    return walk.x, walk.a, n_clones, np.random.default_rng(MODEL_SEED).random((ACTIONS, n, n))


def big_room_walk():
    """The N = 2,000 case: a 50,000-step walk in a seeded 12x12 room of 10 colours."""
    colours = np.random.default_rng(WALK_SEED).integers(BIG_ROOM_COLOURS, size=(BIG_ROOM_SIDE, BIG_ROOM_SIDE))
    colours[0, :BIG_ROOM_COLOURS] = np.arange(BIG_ROOM_COLOURS)  # every colour present
    walk = random_walk(World(colours), LENGTH, np.random.default_rng(WALK_SEED))
    return walk.x, walk.a, np.full(BIG_ROOM_COLOURS, BIG_ROOM_CLONES, dtype=np.int64)


def sparse_walk():
    """The N = 50,000 case: ``next = successors[x, a, coin]``, 8 successors per observation (2 per action)."""
    rng = np.random.default_rng(WALK_SEED)
    successors = rng.integers(SPARSE_SYMBOLS, size=(SPARSE_SYMBOLS, ACTIONS, SPARSE_CHOICES))
    a = rng.integers(ACTIONS, size=SPARSE_LENGTH)
    coins = rng.integers(SPARSE_CHOICES, size=SPARSE_LENGTH)
    x = np.empty(SPARSE_LENGTH, dtype=np.int64)
    x[0] = 0
    for t in range(1, SPARSE_LENGTH):
        x[t] = successors[x[t - 1], a[t - 1], coins[t - 1]]
    return x, a, np.full(SPARSE_SYMBOLS, SPARSE_CLONES, dtype=np.int64)


def peak_rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def cpu_seconds(call) -> float:
    start = time.process_time()
    call()
    return time.process_time() - start


def interleaved_median_cpu(calls: dict, repeats: int) -> dict:
    """Median CPU seconds of each call, the calls taking turns (so a change of load hits them alike)."""
    for call in calls.values():
        call()
    times = {name: [] for name in calls}
    for _ in range(repeats):
        for name, call in calls.items():
            times[name].append(cpu_seconds(call))
    return {name: statistics.median(values) for name, values in times.items()}


def fresh_process_seconds(cache_dir: str | None) -> float:
    env = dict(os.environ)
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    done = subprocess.run([sys.executable, "-c", FRESH_PROCESS], env=env, capture_output=True, text=True, check=True)
    return float(done.stdout.strip().splitlines()[-1])


def checkpoints(steps: int) -> int:
    """The ``checkpoint_every`` that keeps the fewest forward messages, ``ceil(sqrt(T))``."""
    return math.isqrt(steps - 1) + 1


def child_run(problem: dict, side: str, dtype: str, iterations: int, checkpoint_every: int = 1) -> dict:
    """Run ``iterations`` EM iterations of ``problem`` (arrays: ``x``, ``a``, ``n_clones``, ``pseudocount``,
    ``seed``, optionally ``init``) on ``side`` in a fresh process (``cscg_memory_child.py``); its figures."""
    child = Path(__file__).resolve().parent / "cscg_memory_child.py"
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "problem.npz"
        np.savez(path, **problem)
        done = subprocess.run([sys.executable, str(child), str(path), side, dtype, str(iterations),
                               str(checkpoint_every)],
                              capture_output=True, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def relative(a: float, b: float) -> float:
    return abs(a - b) / abs(b)


def speed(args) -> dict:
    """The 6x8 case, both sides in this process, both precisions."""
    x, a, n_clones, init = room_problem()
    results: dict = {}
    for name, kind in DTYPES.items():
        ours = CSCG(n_clones, ACTIONS, pseudocount=PSEUDOCOUNT, init_counts=init, rng=np.random.default_rng(TIE_SEED),
                    dtype=kind)
        base = ReferenceCSCG(n_clones, init, PSEUDOCOUNT, dtype=kind)
        ours_history = ours.learn_em(x, a, n_iter=AGREEMENT_ITERATIONS, early_stop=False)
        base_history = [base.em_iteration(x, a) for _ in range(AGREEMENT_ITERATIONS)]
        rng = np.random.default_rng(TIE_SEED)
        every = checkpoints(x.size)
        em = interleaved_median_cpu({"ours": lambda: ours.em_step(x, a),
                                     "ours_checkpointed": lambda: ours.em_step(x, a, checkpoint_every=every),
                                     "baseline": lambda: base.em_iteration(x, a)}, args.repeats)
        times = {"em_iteration": (em["ours"], em["baseline"]),
                 "em_iteration_checkpointed": (em["ours_checkpointed"], em["baseline"])}
        pairs = {
            "forward": (lambda: ours.step_bits(x, a),
                        lambda: forward_sum(base.T.transpose(0, 2, 1), base.n_clones, x, a)),
            "decode": (lambda: ours.decode(x, a), lambda: base.decode(x, a, rng)),
            "learn_viterbi_iteration": (lambda: ours.learn_viterbi(x, a, n_iter=1),
                                        lambda: base.viterbi_iteration(x, a, rng)),
        }
        for key, (ours_call, base_call) in pairs.items():
            taken = interleaved_median_cpu({"ours": ours_call, "baseline": base_call}, args.repeats)
            times[key] = (taken["ours"], taken["baseline"])
        transitions = ours.transition_blocks(x)
        passes = interleaved_median_cpu({semiring: (lambda s=semiring: learning.forward(transitions, x, a, semiring=s))
                                         for semiring in ("sum", "max")}, 3 * args.repeats)
        results[name] = {
            "cpu_s": {k: {"ours": o, "baseline": b, "ratio": b / o} for k, (o, b) in times.items()},
            "ours_forward_pass_cpu_s": passes,
            "ours_max_product_over_sum_product_forward": passes["max"] / passes["sum"],
            "bits_per_step_history": {"ours": ours_history, "baseline": base_history},
            "bits_per_step_max_relative_difference": max(relative(o, b) for o, b in zip(ours_history, base_history)),
        }
    problem = dict(x=x, a=a, n_clones=n_clones, pseudocount=PSEUDOCOUNT, seed=MODEL_SEED, init=init)
    results["peak_rss_one_em_iteration_float32_mib"] = {
        side: child_run(problem, side, "float32", 1)["peak_rss_mib"] for side in ("ours", "baseline")}
    with tempfile.TemporaryDirectory() as empty_cache:
        cold = fresh_process_seconds(empty_cache)
    results["fresh_process_first_iteration_s"] = {"cached": fresh_process_seconds(None), "cold": cold}
    return results


def precision() -> dict:
    """100 EM iterations in float32 and float64 on our kernel, from identical counts."""
    x, a, n_clones, init = room_problem()
    histories = {}
    for name, kind in DTYPES.items():
        model = CSCG(n_clones, ACTIONS, pseudocount=PSEUDOCOUNT, init_counts=init, dtype=kind)
        histories[name] = model.learn_em(x, a, n_iter=PRECISION_ITERATIONS, early_stop=False)
    rounded = init.astype(np.float32).astype(np.float64)
    model = CSCG(n_clones, ACTIONS, pseudocount=PSEUDOCOUNT, init_counts=rounded)
    histories["float64_from_float32_rounded_counts"] = model.learn_em(x, a, n_iter=PRECISION_ITERATIONS,
                                                                      early_stop=False)
    gaps = {name: max(relative(s, d) for s, d in zip(histories[name], histories["float64"]))
            for name in ("float32", "float64_from_float32_rounded_counts")}
    return {"em_iterations": PRECISION_ITERATIONS, "max_relative_difference": gaps["float32"],
            "sensitivity_max_relative_difference_float64_from_rounded_counts": gaps[
                "float64_from_float32_rounded_counts"],
            "final_bits_per_step": {k: v[-1] for k, v in histories.items()}, "histories": histories}


def memory(reference: str | None) -> dict:
    """Peak RSS, one fresh process per figure (module docstring)."""
    room_x, room_a, room_clones, _ = room_problem()
    x, a, n_clones = big_room_walk()
    sparse_x, sparse_a, sparse_clones = sparse_walk()
    construction = {}
    for label, (cx, ca, clones) in {"N280": (room_x, room_a, room_clones), "N2000": (x, a, n_clones),
                                    "N50000": (sparse_x, sparse_a, sparse_clones)}.items():
        problem = dict(x=cx, a=ca, n_clones=clones, pseudocount=PSEUDOCOUNT, seed=MODEL_SEED)
        construction[label] = {"ours_default": child_run(problem, "ours", "float32", 0)}
        if label != "N50000":  # dense counts at N = 50,000: 4 x 50,000^2 x 4 bytes = 37 GiB
            construction[label]["ours_dense_init"] = child_run(dict(problem, start="dense"), "ours", "float32", 0)
    problem = dict(x=x, a=a, n_clones=n_clones, pseudocount=PSEUDOCOUNT, seed=MODEL_SEED)
    big = {"ours": child_run(problem, "ours", "float32", 1),
           "ours_checkpointed": child_run(problem, "ours", "float32", 1, checkpoints(x.size)),
           "baseline": child_run(problem, "baseline", "float32", 1)}
    if reference is not None:
        big["reference"] = child_run(dict(problem, reference=reference), "reference", "float32", 1)
    problem = dict(x=sparse_x, a=sparse_a, n_clones=sparse_clones, pseudocount=0.0, seed=MODEL_SEED)
    sparse = child_run(problem, "ours", "float32", SPARSE_ITERATIONS)
    history = sparse["bits_per_step_history"]
    sparse["bits_per_step_never_increase"] = bool(np.all(np.diff(history) <= 0))
    then = child_run(dict(problem, then="sample,bridge,emissions"), "ours", "float32", SPARSE_ITERATIONS)
    return {"construction_peak_rss": construction,
            "room12x12_N2000_one_em_iteration": big, "sparse_N50000_five_em_iterations": sparse,
            "sparse_N50000_five_em_iterations_then_sample_bridge_emissions": then,
            "problems": {"room12x12": {"side": BIG_ROOM_SIDE, "colours": BIG_ROOM_COLOURS, "clones": BIG_ROOM_CLONES,
                                       "steps": LENGTH, "pseudocount": PSEUDOCOUNT, "seed": WALK_SEED},
                         "sparse": {"observations": SPARSE_SYMBOLS, "clones": SPARSE_CLONES, "steps": SPARSE_LENGTH,
                                    "successors_per_action": SPARSE_CHOICES, "pseudocount": 0.0, "seed": WALK_SEED}}}


def full() -> dict:
    x, a, n_clones, init = room_problem()
    model = CSCG(n_clones, ACTIONS, pseudocount=PSEUDOCOUNT, init_counts=init, rng=np.random.default_rng(TIE_SEED))
    start = time.process_time()
    em_history = model.learn_em(x, a, n_iter=1000)
    model.pseudocount = 0.0
    viterbi_history = model.learn_viterbi(x, a, n_iter=100)
    return {"em_iterations": len(em_history), "em_final_bits_per_step": em_history[-1],
            "viterbi_iterations": len(viterbi_history), "viterbi_final_bits_per_step": viterbi_history[-1],
            "bits_per_step_after_training": model.bits_per_step(x, a),
            "decoded_clones_used": int(np.unique(model.decode(x, a)).size), "cells": int(ROOM_6X8.size),
            "cpu_s": time.process_time() - start}


def reference_folder(folder: str | None) -> str | None:
    """``folder`` checked to hold ``chmm_actions.py`` (absolute), or None."""
    if folder is None:
        return None
    path = Path(folder).resolve()
    if not (path / "chmm_actions.py").is_file():
        raise ValueError(f"--reference must be the folder holding chmm_actions.py, got {folder} (no {path / 'chmm_actions.py'})")
    return str(path)


def load_reference(folder: str):
    """The reference implementation's module ``chmm_actions``, from its source folder, unmodified."""
    spec = importlib.util.spec_from_file_location("chmm_actions", Path(folder) / "chmm_actions.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def reference_speed(folder: str, repeats: int) -> dict:
    """Our CSCG against the reference implementation itself, in this process, on the reference's own walk.

    The walk is the reference's ``datagen_structured_obs_room`` of the 6x8 room (its seed, 42), 50,000
    steps; its ``CHMM`` with 70 clones per observation, pseudocount 2e-3, seed 42, in each precision; our
    model starts from that ``CHMM``'s initial counts. Timed (CPU, median of ``repeats`` after a warm-up,
    the sides taking turns): one iteration of its ``learn_em_T`` against our ``em_step``, and its
    ``decode`` against ours. Its progress bar and prints go to a discarded stream.
    """
    ref = load_reference(folder)
    quiet = io.StringIO()
    with contextlib.redirect_stdout(quiet), contextlib.redirect_stderr(quiet):
        a, x, _ = ref.datagen_structured_obs_room(ROOM_6X8, length=LENGTH)
    n_clones = np.full(4, CLONES, dtype=np.int64)
    source = (Path(folder) / "chmm_actions.py").read_bytes()
    results: dict = {"source": {"folder": folder, "chmm_actions_sha256": hashlib.sha256(source).hexdigest()},
                     "walk": {"steps": LENGTH, "generator": "datagen_structured_obs_room(ROOM_6X8), seed 42",
                              "clones_per_observation": CLONES, "pseudocount": PSEUDOCOUNT, "chmm_seed": 42}}
    for name, kind in DTYPES.items():
        with contextlib.redirect_stdout(quiet), contextlib.redirect_stderr(quiet):
            theirs = ref.CHMM(n_clones=n_clones, x=x, a=a, pseudocount=PSEUDOCOUNT, dtype=kind, seed=42)
            ours = CSCG(n_clones, ACTIONS, pseudocount=PSEUDOCOUNT, init_counts=theirs.C,
                        rng=np.random.default_rng(TIE_SEED), dtype=kind)
            ours_history = ours.learn_em(x, a, n_iter=AGREEMENT_ITERATIONS, early_stop=False)
            their_history = [float(h) for h in theirs.learn_em_T(x, a, n_iter=AGREEMENT_ITERATIONS, term_early=False)]
            load_before = os.getloadavg()
            em = interleaved_median_cpu({"ours": lambda: ours.em_step(x, a),
                                         "reference": lambda: theirs.learn_em_T(x, a, n_iter=1)}, repeats)
            decode = interleaved_median_cpu({"ours": lambda: ours.decode(x, a),
                                             "reference": lambda: theirs.decode(x, a)}, repeats)
            load_after = os.getloadavg()
        results[name] = {
            "cpu_s": {key: {"ours": taken["ours"], "reference": taken["reference"],
                            "ratio": taken["reference"] / taken["ours"]}
                      for key, taken in (("em_iteration", em), ("decode", decode))},
            "bits_per_step_history": {"ours": ours_history, "reference": their_history},
            "bits_per_step_max_relative_difference": max(relative(o, b) for o, b in zip(ours_history, their_history)),
            "load_average_before": list(load_before), "load_average_after": list(load_after),
        }
    return results


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--reference", metavar="FOLDER",
                        help="the source folder of the reference implementation (chmm_actions.py of "
                             "vicariousinc/naturecomm_cscg); without it, that side is skipped")
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--precision", action="store_true", help="float32 against float64 over 100 EM iterations")
    group.add_argument("--memory", action="store_true", help="peak RSS at N = 2,000 and N = 50,000")
    group.add_argument("--full", action="store_true", help="also train the 6x8 case to convergence")
    args = parser.parse_args()
    load_before = os.getloadavg()
    if args.precision:
        name, results = "cscg_em_precision", precision()
    elif args.memory:
        name, results = "cscg_em_memory", memory(reference_folder(args.reference))
    else:
        name, results = "cscg_em", speed(args)
        folder = reference_folder(args.reference)
        results["against_the_reference"] = (reference_speed(folder, args.repeats) if folder is not None else
                                            "skipped: no --reference FOLDER")
        if args.full:
            results["full"] = full()
    if not args.memory:
        results["problem"] = {"steps": LENGTH, "clones_per_observation": CLONES, "actions": ACTIONS,
                              "pseudocount": PSEUDOCOUNT, "walk_seed": WALK_SEED, "model_seed": MODEL_SEED}
    results["machine"] = {"commit": git_commit(), "load_average_before": list(load_before),
                          "load_average_after": list(os.getloadavg()),
                          "cpus": os.cpu_count(), "peak_rss_this_process_mib": peak_rss_mib()}
    for key, value in results.items():
        print(f"{key}: {value if key != 'histories' else '...'}")
    write_results(name, results)


if __name__ == "__main__":
    main()
