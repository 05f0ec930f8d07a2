"""Belief propagation: exact on forests (two passes), loopy with a schedule and damping.

On a forest the two passes (:func:`run_forest`) are how ``infer("exact")`` answers (one compiled
call for both passes); :mod:`factorgraph.exact` runs its junction tree on graphs with cycles.

Both run the same compiled sweep (:func:`factorgraph.messages.run_sweeps`) in the order a schedule
gives (:mod:`factorgraph.schedule`), from uniform factor-to-variable messages. Damping mixes each new
normalised message with the previous one in linear space, ``m <- (1 - damping) m_new + damping m_old``,
which keeps every fixed point. Loopy runs keep each message entry that zero propagation leaves
positive at least :data:`~factorgraph.messages.MESSAGE_FLOOR`, so that its zeros stay proofs in
floating point (:mod:`factorgraph.messages`). After the last sweep the beliefs are read out:

- sum-product: marginals, factor beliefs, and ``log_z = -F_Bethe`` (exact on a forest);
- max-product: max-marginals, factor max-beliefs, the MAP assignment and ``log_z`` = the log of
  the unnormalised joint at that assignment.

Decoding the MAP under max-product: on a forest, backtracking (:mod:`factorgraph.decode`). On a
graph with cycles, each variable's first state of largest max-marginal, when no max-marginal ties
and that assignment has positive probability; otherwise **sequential decoding**: variable by
variable, in index order, clamp it to its best state (next best when the clamp leaves some variable
no possible state) and re-run max-product from the current messages, so later choices see earlier
ones, until the max-marginals no longer tie and their argmax has positive probability. The re-runs
share one budget of ``max_iters`` sweeps: each stops when converged or after its share (the sweeps
left divided by the variables left, at least one), so decoding runs at most ``max_iters`` sweeps
beside one per clamp tried (re-running each clamp to ``max_iters`` made it ``max_iters`` per
variable on a graph that never converges). A zero message is a proof (BP's zeros are sound: a
state it rules out has probability zero in every assignment), and a clamp's re-run runs at least
one sweep, so once every variable is clamped with no belief all zero the assignment has
positive probability. When no state of some variable survives, decoding has failed: the result's
``log_z`` is the (``-inf``) value of the best-effort assignment and ``map_state`` refuses it.
Sequential decoding runs without the floor (its clamps change which entries may be positive), so an
underflow there can only reject a clamp, never prove the evidence impossible.

A belief left all zero at the read-out is a proof only when zero propagation
(:func:`factorgraph.support.support_is_possible`) agrees; otherwise it is an underflow the floor
could not prevent (a product of tiny entries, as in a forest's two passes, which run unfloored),
and the result says so: ``possible`` True, ``converged`` False, ``log_z`` NaN under sum.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .decode import argmax_each, backtrack, log_joint
from .free_energy import bethe_free_energy
from .layout import Problem
from .messages import MESSAGE_FLOOR, factor_beliefs, run_sweeps, variable_to_factor
from .result import InferenceResult
from .schedule import SCHEDULES, bp_sweep, forest, tree_sweep
from .semiring import SUM, Semiring, as_semiring
from .support import positive_messages, support_is_possible


@dataclass(frozen=True)
class LoopyBPConfig:
    """Options of loopy belief propagation (``infer("bp")``, alias ``"loopy"``).

    Attributes:
        semiring: ``"sum"`` or ``"max"``.
        schedule: ``"parallel"`` (all messages at once, the fast one) or ``"serial"``
            (Gauss-Seidel sweep over factors); see :mod:`factorgraph.schedule`.
        damping: weight of the old message, in ``[0, 1)``; 0 is no damping.
        max_iters: most sweeps to run, >= 1.
        tol: stop when no normalised message changes by more than this in a sweep, >= 0.
    """

    semiring: str | Semiring = "sum"
    schedule: str = "parallel"
    damping: float = 0.0
    max_iters: int = 100
    tol: float = 1e-9

    def __post_init__(self):
        object.__setattr__(self, "semiring", as_semiring(self.semiring))
        if self.schedule not in SCHEDULES:
            raise ValueError(f"schedule must be one of {SCHEDULES}, got {self.schedule!r}")
        if not isinstance(self.damping, (int, float)) or not 0.0 <= self.damping < 1.0:
            raise ValueError(f"damping must be a number in [0, 1), got {self.damping!r}")
        if isinstance(self.max_iters, bool) or not isinstance(self.max_iters, (int, np.integer)) or self.max_iters < 1:
            raise ValueError(f"max_iters must be an integer >= 1, got {self.max_iters!r}")
        if not isinstance(self.tol, (int, float)) or not 0.0 <= self.tol < np.inf:
            raise ValueError(f"tol must be a finite number >= 0, got {self.tol!r}")


class _Messages:
    """The flat message and belief vectors of one run."""

    def __init__(self, problem: Problem):
        layout = problem.layout
        self.to_variable = layout.uniform_messages()
        self.to_factor = np.empty(layout.num_entries)
        self.beliefs = np.empty(layout.num_belief_entries)


def run_forest(problem: Problem, semiring: Semiring) -> InferenceResult:
    """Exact inference on a forest by the two passes (method ``"exact"``); ValueError on a cycle.

    Its result has the fields of :func:`factorgraph.exact.run_exact`'s: ``free_energy = -log_z`` under
    sum, no Bethe free energy."""
    state, work = _Messages(problem), problem.scaled()
    sweep = tree_sweep(problem.layout)
    no_floor = np.zeros(problem.layout.num_entries)
    run_sweeps(work.layout, work.table_data, work.evidence, sweep, semiring, 0.0, 1, 0.0, no_floor, *_vectors(state))
    return _read_out(problem, work, "exact", semiring, state, converged=True, iterations=1, max_change=0.0)


def run_loopy(problem: Problem, config: LoopyBPConfig) -> InferenceResult:
    """Loopy belief propagation; stops after ``max_iters`` sweeps or when converged."""
    state, work = _Messages(problem), problem.scaled()
    floor = MESSAGE_FLOOR * positive_messages(work)
    change, iterations = _converge(work, config, state, floor, config.max_iters)
    return _read_out(
        problem,
        work,
        "bp",
        config.semiring,
        state,
        converged=change <= config.tol,
        iterations=iterations,
        max_change=change,
        decode=lambda: _decode_sequentially(work, config, state),
    )


def _vectors(state: _Messages) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return state.to_variable, state.to_factor, state.beliefs


def _converge(
    problem: Problem, config: LoopyBPConfig, state: _Messages, floor: np.ndarray, max_iters: int
) -> tuple[float, int]:
    """Sweep ``state`` in place until converged or ``max_iters`` sweeps; return the last change and the sweeps.

    ``floor``: the least value of each message entry (:func:`factorgraph.messages.run_sweeps`)."""
    sweep = bp_sweep(problem.layout, config.schedule)
    return run_sweeps(
        problem.layout,
        problem.table_data,
        problem.evidence,
        sweep,
        config.semiring,
        config.damping,
        max_iters,
        config.tol,
        floor,
        *_vectors(state),
    )


def _all_possible(layout, beliefs: np.ndarray) -> bool:
    return bool(np.all(np.add.reduceat(beliefs, layout.var_offset[:-1]) > 0))


def _decode_sequentially(problem: Problem, config: LoopyBPConfig, state: _Messages) -> np.ndarray:
    """The MAP assignment on a graph with cycles (module docstring), shape ``(V,)``."""
    layout = problem.layout
    first = _untied_argmax(problem, state.beliefs)
    if first is not None:
        return first
    evidence = problem.evidence.copy()
    current = _copy(state)
    no_floor = np.zeros(layout.num_entries)
    assignment = argmax_each(layout, state.beliefs)
    sweeps_left = config.max_iters
    for v in range(layout.num_variables):
        low, high = layout.var_offset[v], layout.var_offset[v + 1]
        belief = current.beliefs[low:high].copy()
        for s in np.argsort(-belief, kind="stable"):
            if not belief[s] > 0:
                return assignment
            clamped = evidence.copy()
            clamped[low:high] = 0.0
            clamped[low + s] = evidence[low + s]
            trial = _copy(current)
            share = max(1, sweeps_left // (layout.num_variables - v))
            _, used = _converge(replace(problem, evidence=clamped), config, trial, no_floor, share)
            sweeps_left -= used
            variable_to_factor(
                layout, trial.to_variable, clamped, layout.all_variables, trial.to_factor, trial.beliefs
            )
            if _all_possible(layout, trial.beliefs):
                evidence, current, assignment[v] = clamped, trial, s
                break
        else:
            return assignment
        done = _untied_argmax(replace(problem, evidence=evidence), current.beliefs)
        if done is not None:
            return done
    return assignment


def _untied_argmax(problem: Problem, beliefs: np.ndarray) -> np.ndarray | None:
    """Each variable's best state, if no max-marginal ties and that assignment has positive probability."""
    assignment = argmax_each(problem.layout, beliefs)
    if _has_ties(problem.layout, beliefs) or not np.isfinite(log_joint(problem, assignment)):
        return None
    return assignment


def _has_ties(layout, beliefs: np.ndarray, relative: float = 1e-9) -> bool:
    """Whether some variable has two states within ``relative`` of its largest belief."""
    best = np.maximum.reduceat(beliefs, layout.var_offset[:-1])
    near = beliefs >= np.repeat(best, layout.num_states) * (1.0 - relative)
    return bool(np.any(np.add.reduceat(near.astype(np.int64), layout.var_offset[:-1]) > 1))


def _copy(state: _Messages) -> _Messages:
    fresh = object.__new__(_Messages)
    for name in ("to_variable", "to_factor", "beliefs"):
        setattr(fresh, name, getattr(state, name).copy())
    return fresh


def _read_out(
    problem: Problem,
    work: Problem,
    method: str,
    semiring: Semiring,
    state: _Messages,
    converged: bool,
    iterations: int,
    max_change: float,
    decode=None,
) -> InferenceResult:
    """Beliefs from the final factor-to-variable messages, then log Z (and the MAP under max).

    ``work`` is ``problem.scaled()``, which the messages were computed on; ``log_z`` comes from
    ``problem``'s own tables."""
    layout = problem.layout
    variable_to_factor(layout, state.to_variable, work.evidence, layout.all_variables, state.to_factor, state.beliefs)
    beliefs_of_factors = factor_beliefs(layout, work.table_data, state.to_factor)
    possible = _all_possible(layout, state.beliefs)
    underflowed = not possible and support_is_possible(work)
    common = dict(
        method=method,
        semiring=semiring,
        problem=problem,
        beliefs=state.beliefs,
        factor_beliefs=layout.batches(beliefs_of_factors),
        converged=converged,
        iterations=iterations,
        max_change=float(max_change),
        possible=possible or underflowed,
    )
    if underflowed:
        return _underflowed(problem, semiring, common)
    if semiring is SUM:
        energy = bethe_free_energy(problem, state.beliefs, beliefs_of_factors) if possible else np.inf
        bethe = energy if method == "bp" else None
        return InferenceResult(log_z=-energy, free_energy=energy, bethe_free_energy=bethe, **common)
    if method == "exact" and not possible:
        return InferenceResult(log_z=-np.inf, assignment=np.full(layout.num_variables, -1), **common)
    tree = forest(layout)
    if tree is not None:
        assignment = backtrack(work, tree, state.to_factor, state.beliefs)
    elif possible:
        assignment = decode()
    else:
        assignment = argmax_each(layout, state.beliefs)
    log_z = log_joint(problem, assignment) if possible else -np.inf
    return InferenceResult(log_z=log_z, assignment=assignment, **common)


def _underflowed(problem: Problem, semiring: Semiring, common: dict) -> InferenceResult:
    """The result of a run whose messages underflowed into an all-zero belief that zero propagation
    does not confirm: nothing is proved, so ``possible`` stays True, ``converged`` is False and
    ``log_z`` is NaN (under max, the log joint of each variable's first best state)."""
    common.update(converged=False)
    if semiring is SUM:
        energy = np.nan if common["method"] == "bp" else None
        return InferenceResult(log_z=np.nan, free_energy=np.nan, bethe_free_energy=energy, **common)
    assignment = argmax_each(problem.layout, common["beliefs"])
    return InferenceResult(log_z=log_joint(problem, assignment), assignment=assignment, **common)
