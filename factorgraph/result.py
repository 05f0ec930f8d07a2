"""The one result object every inference algorithm returns (libDAI's interface: beliefs, log Z, diagnostics).

A result is a snapshot: it keeps the beliefs of the graph as it was when ``infer`` ran, and is not
changed by later growth, evidence or learning.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .factor import Factor
from .layout import Problem, diagonal
from .semiring import Semiring
from .variable import Variable


@dataclass(frozen=True, eq=False)
class InferenceResult:
    """Beliefs and diagnostics of one run of an inference algorithm.

    Attributes:
        method: ``"exact"``, ``"bp"`` or ``"meanfield"``.
        semiring: sum-product (marginals) or max-product (max-marginals, MAP).
        problem: the graph as it was frozen for this run.
        beliefs: flat belief vector (layout module), each variable's belief normalised to sum 1.
        factor_beliefs: per shape group ``(B, *shape)``, each factor's belief normalised over its table.
        log_z: natural log of the partition function, evidence included: the Bethe estimate
            ``-bethe_free_energy`` for sum-product belief propagation (exact on trees), the lower
            bound ``-free_energy`` for mean field, the exact ``ln Z`` for ``"exact"``, and for
            max-product the log of the unnormalised joint at the assignment (the log max for
            ``"exact"`` and on a forest). ``-inf`` when no state is possible, or when loopy
            max-product decoded only an assignment of probability zero. NaN (sum-product) when
            belief propagation's messages underflowed into an all-zero belief that zero
            propagation does not confirm: nothing is known then, and ``converged`` is False.
        converged: whether the last sweep changed no message (or ``q``) by more than ``tol``.
        iterations: sweeps run (1 for ``"exact"``).
        max_change: largest absolute change of a normalised message (or ``q``) in the last sweep.
        free_energy: the free energy the algorithm minimises (Bethe for belief propagation,
            variational for mean field); None under max-product.
        bethe_free_energy: the Bethe free energy of the beliefs, for sum-product loopy belief
            propagation; None otherwise.
        assignment: ``(V,)`` the MAP state of each variable under max-product (``-1`` for
            ``"exact"`` when ``Z = 0``), else None.
        possible: False when the method proves that no assignment has positive probability
            (``Z = 0``); then no belief is defined. The same meaning in every method: ``"exact"``
            decides it exactly; loopy ``"bp"`` and ``"meanfield"`` by zero propagation
            (:mod:`factorgraph.support`), which is sound but can miss an impossibility on a graph
            with cycles. An all-zero belief from floating-point underflow is not a proof: BP then
            reports True (see ``log_z``).
    """

    method: str
    semiring: Semiring
    problem: Problem
    beliefs: np.ndarray
    factor_beliefs: tuple[np.ndarray, ...]
    log_z: float
    converged: bool
    iterations: int
    max_change: float
    free_energy: float | None = None
    bethe_free_energy: float | None = None
    assignment: np.ndarray | None = None
    possible: bool = True

    def marginal(self, variable: Variable | str) -> np.ndarray:
        """The belief over ``variable``, shape ``(num_states,)``, normalised (a max-marginal under max)."""
        self._require_possible()
        v = self._variable_index(variable)
        offsets = self.problem.layout.var_offset
        return self.beliefs[offsets[v] : offsets[v + 1]].copy()

    def factor_marginal(self, factor: Factor | str) -> np.ndarray:
        """The belief over ``factor``'s variables, shape of its table, normalised over all its entries.

        For a factor holding a variable on several axes the belief lies on the diagonal (zero wherever
        the repeated axes disagree); see :mod:`factorgraph.layout`."""
        self._require_possible()
        f = self._factor_index(factor)
        layout = self.problem.layout
        belief = self.factor_beliefs[layout.factor_group[f]][layout.factor_slot[f]]
        handle = self.problem.factors[f]
        if belief.ndim == len(handle.variables):
            return belief.copy()
        full = np.zeros(tuple(layout.num_states[v.index] for v in handle.variables))
        diagonal(handle.variables, full)[1][...] = belief
        return full

    def map_state(self) -> dict[str, int]:
        """The MAP assignment ``{variable name: state}`` (needs ``semiring="max"``); see :mod:`factorgraph.bp`.

        Never an assignment of probability zero: ValueError when decoding found none of positive
        probability (loopy max-product can fail where ``infer("exact", semiring="max")`` cannot)."""
        if self.assignment is None:
            raise ValueError(f"map_state needs semiring='max'; this result is from semiring={self.semiring.name!r}")
        self._require_possible()
        if self.log_z == -np.inf:
            raise ValueError(
                f"{self.method} max-product decoded no assignment of positive probability "
                "(sequential decoding failed); use method='exact'"
            )
        return {v.name: int(s) for v, s in zip(self.problem.variables, self.assignment)}

    @cached_property
    def _variable_by_name(self) -> dict[str, int]:
        return {v.name: v.index for v in self.problem.variables}

    @cached_property
    def _factor_by_name(self) -> dict[str, int]:
        return {f.name: i for i, f in enumerate(self.problem.factors)}

    @cached_property
    def _factor_by_id(self) -> dict[int, int]:
        return {id(f): i for i, f in enumerate(self.problem.factors)}

    def _variable_index(self, variable) -> int:
        if isinstance(variable, Variable):
            known = self.problem.variables
            if variable.index < len(known) and known[variable.index] is variable:
                return variable.index
            raise ValueError(f"variable {variable!r} is not a variable of the graph this result comes from")
        if isinstance(variable, str):
            if variable in self._variable_by_name:
                return self._variable_by_name[variable]
            raise ValueError(f"variable: no variable named {variable!r} in this result")
        raise TypeError(f"variable must be a Variable or a name, got {type(variable).__name__}")

    def _factor_index(self, factor) -> int:
        if isinstance(factor, Factor):
            if id(factor) in self._factor_by_id:
                return self._factor_by_id[id(factor)]
            raise ValueError(f"factor {factor!r} is not a factor of the graph this result comes from")
        if isinstance(factor, str):
            if factor in self._factor_by_name:
                return self._factor_by_name[factor]
            raise ValueError(f"factor: no factor named {factor!r} in this result")
        raise TypeError(f"factor must be a Factor or a name, got {type(factor).__name__}")

    def _require_possible(self) -> None:
        if not self.possible:
            raise ValueError("the evidence has probability zero under the model (log_z = -inf): no belief is defined")
