"""One measured run for ``cscg_em.py``: EM iterations on one side, in a fresh process, with its peak RSS.

Run by ``cscg_em.py`` as ``python cscg_memory_child.py PROBLEM.npz SIDE DTYPE ITERATIONS [CHECKPOINT_EVERY]``:
``PROBLEM.npz`` holds ``x``, ``a``, ``n_clones``, ``pseudocount``, ``seed`` and optionally ``init`` (dense initial
counts), ``start`` and ``then``; ``SIDE`` is

- ``ours``, the engine's CSCG: with ``init``, started from it; else by ``start``: ``default`` (the default
  constructor, which stores nothing until ``learn_em`` gives it ``x``; the default), ``init_x`` or ``dense``
  (``dense_init=True``). ``CHECKPOINT_EVERY`` is passed to ``learn_em``, default 1. ``then`` (a comma-separated
  list) runs after learning: ``sample`` (1,000 steps), ``bridge`` (from the filtered belief to the clones of
  observation 1, no pseudocount), ``emissions`` (one iteration of emission re-learning on the first 200
  steps); the peak RSS after each is recorded;
- ``baseline``, :mod:`cscg_reference` (without ``init``, dense random float32 counts);
- ``reference``, the reference implementation itself (``chmm_actions.CHMM``, its own random start, its
  ``learn_em_T``), imported from the source folder named by the problem's ``reference``.

``ITERATIONS = 0`` builds the model only. Prints one JSON line (the reference's own printing goes to stderr). It imports only what the side needs (no
environments), so the peak resident set size (``VmHWM``) is that of the model, its inputs and the Python, NumPy
and numba runtime.

The breakdown: ``rss_mib`` is the resident set (``VmRSS``) after each stage: ``python_numpy_problem`` (NumPy
imported, the problem loaded), ``imports`` (the side's modules, numba among them), ``numba_runtime`` (after
the first call of a compiled function: numba loads its runtime and LLVM then, whatever the function),
``model`` (the model built, its counts held). For ``ours``, ``arrays_mib`` gives the sizes of the arrays
one EM iteration holds at its peak: the transitions and the new counts (both over the blocks ``x`` uses)
and the forward messages kept.
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np


def peak_rss_mib() -> float:
    """``VmHWM`` of ``/proc/self/status``: the peak RSS of this process's memory since ``exec``.

    Not ``ru_maxrss``, which on Linux also keeps the RSS of the parent at ``fork`` (carried across ``exec``).
    """
    with open("/proc/self/status") as status:
        for line in status:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024.0
    raise RuntimeError("no VmHWM in /proc/self/status (peak RSS needs Linux)")


def rss_mib() -> float:
    """``VmRSS`` of ``/proc/self/status``: the resident set now."""
    with open("/proc/self/status") as status:
        for line in status:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    raise RuntimeError("no VmRSS in /proc/self/status (needs Linux)")


def main(path: str, side: str, dtype: str, iterations: int, checkpoint_every: int) -> None:
    kind = {"float32": np.float32, "float64": np.float64}[dtype]
    with np.load(path) as problem:
        x, a, n_clones = problem["x"], problem["a"], problem["n_clones"]
        pseudocount, seed = float(problem["pseudocount"]), int(problem["seed"])
        init = problem["init"] if "init" in problem else None
        start_mode = str(problem["start"]) if "start" in problem else "default"
        then = [task for task in str(problem["then"]).split(",") if task] if "then" in problem else []
        reference = str(problem["reference"]) if "reference" in problem else None
    stages = {"python_numpy_problem": rss_mib()}
    start_rss = peak_rss_mib()
    rng = np.random.default_rng(seed)
    arrays = None
    if side == "ours":
        from aifgraph.factorgraph.chain_kernels import multiply
        from aifgraph.models.cscg import CSCG

        stages["imports"] = rss_mib()
        multiply(np.ones(1), np.ones(1))
        stages["numba_runtime"] = rss_mib()
        starts = {"default": {}, "init_x": {"init_x": x}, "dense": {"dense_init": True}}
        if init is None:
            model = CSCG(n_clones, int(a.max()) + 1, pseudocount=pseudocount, rng=rng, dtype=kind, **starts[start_mode])
        else:
            model = CSCG(n_clones, int(a.max()) + 1, pseudocount=pseudocount, init_counts=init, rng=rng, dtype=kind)
        del init
        stages["model"] = rss_mib()
        built = peak_rss_mib()
        start = time.process_time()
        history = []
        if iterations:
            history = model.learn_em(x, a, n_iter=iterations, early_stop=False, checkpoint_every=checkpoint_every)
        blocks = len(model.block_pairs)
        learnt_cpu = time.process_time() - start
        extras = {}
        for task in then:
            begin = time.process_time()
            if task == "sample":
                model.sample(1000)
            elif task == "bridge":
                path = model.bridge(model.filtered_belief(x, a), np.arange(model.offsets[1], model.offsets[2]))
                extras["bridge_steps"] = None if path is None else int(path.actions.size)
            elif task == "emissions":
                model.learn_emissions(x[:200], a[:200], n_iter=1)
            else:
                raise ValueError(f"unknown task {task!r} in then (expected sample, bridge or emissions)")
            extras[task] = {"cpu_s": time.process_time() - begin, "peak_rss_mib": peak_rss_mib()}
        counts = model.counts.values.nbytes / 2**20  # the counts live over the pairs of x, as the transitions do
        arrays = {"transitions": counts, "new_counts": counts,
                  "forward_messages_kept": int(n_clones[x[::checkpoint_every]].sum()) * np.dtype(kind).itemsize / 2**20}
    elif side == "reference":
        import contextlib

        sys.path.insert(0, reference)
        with contextlib.redirect_stdout(sys.stderr):
            import chmm_actions

            stages["imports"] = rss_mib()
            model = chmm_actions.CHMM(n_clones=n_clones, x=x, a=a, pseudocount=pseudocount, dtype=kind, seed=seed)
            stages["model"] = rss_mib()
            built = peak_rss_mib()
            start = time.process_time()
            history = model.learn_em_T(x, a, n_iter=iterations, term_early=False) if iterations else []
        learnt_cpu = time.process_time() - start
        history = [float(h) for h in history]
        blocks, extras = None, {}
    else:
        from cscg_reference import ReferenceCSCG

        stages["imports"] = rss_mib()
        n = int(n_clones.sum())
        if init is None:
            init = rng.random((int(a.max()) + 1, n, n), dtype=np.float32)
        model = ReferenceCSCG(n_clones, init, pseudocount, dtype=kind)
        del init
        stages["model"] = rss_mib()
        built = peak_rss_mib()
        start = time.process_time()
        history = [model.em_iteration(x, a) for _ in range(iterations)]
        learnt_cpu = time.process_time() - start
        blocks, extras = None, {}
    print(json.dumps({"side": side, "start": start_mode if side == "ours" else None, "dtype": dtype,
                      "states": int(n_clones.sum()), "steps": int(x.size),
                      "em_iterations": iterations, "checkpoint_every": checkpoint_every if side == "ours" else None,
                      "cpu_s": learnt_cpu, "then": extras, "peak_rss_before_model_mib": start_rss,
                      "peak_rss_after_construction_mib": built, "peak_rss_mib": peak_rss_mib(), "rss_mib": stages,
                      "arrays_mib": arrays, "bits_per_step_history": history, "stored_blocks": blocks}))


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4]), int(sys.argv[5]) if len(sys.argv) > 5 else 1)
