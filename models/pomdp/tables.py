"""Arrays derived from a POMDP's matrices, built on first use and kept until the matrices change.

Scoring a batch of beliefs must cost a few array operations, not one per policy, modality and term.
So the tables the hot path multiplies with are prepared once, stacked so that one contraction yields
several quantities at once:

- :class:`ObservationTables`: modalities that depend on the same state factors form a group. Its
  scoring table stacks, along the outcome axis, every ``A_m`` of the group (giving ``q(o)``), then one
  row holding every term of the step's ``neg_efe`` that is linear in ``q(s)`` — the expected utility
  ``sum_m c_m,t . A_m`` minus the expected ambiguity ``sum_m H[A_m(.|s)]`` — and, for the ``pA``
  novelty, every ``W_m`` (giving ``W q(s)``). The scoring tables depend on which terms are on and, with
  a time-varying ``C``, on the step, and are built per combination on first use.
- :class:`TransitionTables`: each ``B_f`` with its action axis folded into the child axis,
  ``(U_f * n_f, *parents)``, optionally with ``W_f`` rows interleaved per action, so one contraction
  predicts the next state under every action (and ``W_f[..., a] q(s)`` for the ``pB`` novelty).

Every stacked table is a :class:`~models.pomdp.maths.SharedTable`, which presents it to
:func:`factorgraph.kernel.contract` as a batch of ``N`` identical tables (a view, no copy) for ``N``
beliefs.

The model drops a table object whenever the matrices it was derived from change (learning, growth, a
change of conventions); nothing here watches the matrices.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .conventions import Conventions
from .efe import entropy_rows, novelty_weights
from .maths import SharedTable, softmax


@dataclass(eq=False)
class ObservationGroup:
    """Modalities that read the same state factors.

    Attributes:
        factors: the state factors every modality of the group depends on, in axis order.
        modalities: the modalities, in model order.
        offsets: ``offsets[i]`` is the first row of modality ``modalities[i]`` in the stacked ``q(o)``;
            ``offsets[-1]`` is ``num_outcomes``.
        outcomes: ``(num_outcomes, *state dims)``: the group's ``A_m`` stacked.
    """

    factors: tuple[int, ...]
    modalities: tuple[int, ...]
    offsets: tuple[int, ...]
    outcomes: SharedTable

    @property
    def num_outcomes(self) -> int:
        return self.offsets[-1]


@dataclass(eq=False)
class JointOutcomeTable:
    """The joint outcome of every modality: ``P(o_1, ..., o_M | s) = prod_m A_m(o_m | s)``.

    Attributes:
        factors: the union of the modalities' state factors, sorted.
        table: ``(prod_m num_obs[m] + 1, *state dims)``: the joint outcome probabilities (modality 0
            slowest), then the ambiguity ``H[P(o_1, ..., o_M | s)]``.
    """

    factors: tuple[int, ...]
    table: SharedTable


class ObservationTables:
    """Tables derived from ``A``, ``C`` and ``pA`` under some conventions.

    Args:
        A: ``A[m]`` of shape ``(num_obs[m], *[num_states[f] for f in A_dependencies[m]])``.
        C: ``C[m]`` of shape ``(num_obs[m],)`` or ``(T, num_obs[m])`` (row ``t`` for policy step ``t``),
            log-space preferences.
        pA: Dirichlet counts like ``A``, or None.
        A_dependencies: the state factors of each modality.
        conventions: log floors, utility and novelty conventions.
    """

    def __init__(self, A, C, pA, A_dependencies, conventions: Conventions):
        self.A = A
        self.C = C
        self.pA = pA
        self.A_dependencies = A_dependencies
        self.conventions = conventions
        self._scoring: dict[tuple, SharedTable] = {}

    @property
    def has_counts(self) -> bool:
        return self.pA is not None

    @cached_property
    def log_A(self) -> list[np.ndarray]:
        """``ln A[m]`` under ``conventions.log``, same shapes as ``A``."""
        return [self.conventions.log.log(a) for a in self.A]

    @cached_property
    def groups(self) -> list[ObservationGroup]:
        """Modalities grouped by their dependency list, in order of first appearance."""
        by_factors: dict[tuple[int, ...], list[int]] = {}
        for m, deps in enumerate(self.A_dependencies):
            by_factors.setdefault(tuple(deps), []).append(m)
        groups = []
        for factors, modalities in by_factors.items():
            outcomes = SharedTable(np.concatenate([self.A[m] for m in modalities], axis=0))
            offsets = tuple(int(x) for x in np.cumsum([0] + [self.A[m].shape[0] for m in modalities]))
            groups.append(ObservationGroup(factors, tuple(modalities), offsets, outcomes))
        return groups

    @cached_property
    def ambiguity(self) -> list[np.ndarray]:
        """``H[A_m(.|s)]`` per modality under ``conventions.ambiguity_log``, shape ``(*deps of m)``."""
        return [entropy_rows(a, self.conventions.ambiguity_log) for a in self.A]

    def preferences(self, m: int, t: int) -> np.ndarray:
        """The utility of modality ``m``'s outcomes at policy step ``t``: ``C`` or ``ln softmax(C)``, ``(num_obs[m],)``."""
        c = self.C[m]
        if c.ndim == 2:
            if t >= c.shape[0]:
                raise ValueError(
                    f"C[{m}] has preferences for {c.shape[0]} policy steps (shape {c.shape}); step {t} was asked for"
                )
            c = c[t]
        if self.conventions.utility == "log_softmax":
            return self.conventions.log.log(softmax(c))
        return c

    def scoring(self, g: int, utility: bool, ambiguity: bool, novelty: bool, t: int) -> SharedTable:
        """Group ``g``'s scoring table: ``A`` rows, the linear row, then ``W`` rows if ``novelty``.

        The linear row is ``sum_m c_m,t . A_m`` (if ``utility``) minus ``sum_m H[A_m(.|s)]`` (if
        ``ambiguity``), so that its contraction with ``q(s)`` is that part of the step's ``neg_efe``.
        """
        group = self.groups[g]
        time_varying = any(self.C[m].ndim == 2 for m in group.modalities)
        key = (g, utility, ambiguity, novelty, t if utility and time_varying else 0)
        table = self._scoring.get(key)
        if table is None:
            first = self.A[group.modalities[0]]
            linear = np.zeros(first.shape[1:], dtype=first.dtype)
            for m in group.modalities:
                if utility:
                    linear = linear + np.tensordot(self.preferences(m, t), self.A[m], axes=(0, 0))
                if ambiguity:
                    linear = linear - self.ambiguity[m]
            rows = [group.outcomes.table, linear[None]]
            if novelty:
                rows += [novelty_weights(self.pA[m], self.conventions) for m in group.modalities]
            table = self._scoring[key] = SharedTable(np.concatenate(rows, axis=0))
        return table

    @cached_property
    def joint(self) -> JointOutcomeTable:
        """The joint outcome table of all modalities, for the joint state information gain."""
        factors = tuple(sorted({f for deps in self.A_dependencies for f in deps}))
        num_modalities = len(self.A)
        operands = []
        for m, a in enumerate(self.A):
            operands += [a, [m] + [num_modalities + factors.index(f) for f in self.A_dependencies[m]]]
        out = list(range(num_modalities)) + [num_modalities + i for i in range(len(factors))]
        joint = np.einsum(*operands, out)
        ambiguity = entropy_rows(joint, self.conventions.ambiguity_log, axes=num_modalities)
        state_shape = joint.shape[num_modalities:]
        flat = joint.reshape((-1,) + state_shape)
        return JointOutcomeTable(factors, SharedTable(np.concatenate([flat, ambiguity[None]], axis=0)))


class TransitionTables:
    """Tables derived from ``B`` and ``pB``.

    Args:
        B: ``B[f]`` of shape ``(num_states[f], *[num_states[d] for d in B_dependencies[f]], num_controls[f])``.
        pB: Dirichlet counts like ``B``, or None.
        B_dependencies: the state factors each factor's next state depends on.
        conventions: log floors and novelty convention.
    """

    def __init__(self, B, pB, B_dependencies, conventions: Conventions):
        self.B = B
        self.pB = pB
        self.B_dependencies = B_dependencies
        self.conventions = conventions

    @property
    def has_counts(self) -> bool:
        return self.pB is not None

    @cached_property
    def action_major(self) -> list[np.ndarray]:
        """``B[f]`` with the action axis first: ``(num_controls[f], num_states[f], *parents)``, contiguous."""
        return [np.ascontiguousarray(np.moveaxis(b, -1, 0)) for b in self.B]

    @cached_property
    def log_action_major(self) -> list[np.ndarray]:
        """``ln`` of :attr:`action_major` under ``conventions.log``."""
        return [self.conventions.log.log(b) for b in self.action_major]

    @cached_property
    def plain(self) -> list[SharedTable]:
        """``(U_f * n_f, *parents)``: row ``u * n_f + s`` is ``B[f][s, ..., u]``."""
        return [SharedTable(b.reshape((-1,) + b.shape[2:])) for b in self.action_major]

    @cached_property
    def with_novelty(self) -> list[SharedTable]:
        """``(U_f * 2 n_f, *parents)``: per action ``u``, the ``n_f`` rows of ``B[f][..., u]`` then those of ``W_f[..., u]``."""
        if self.pB is None:
            raise ValueError("the pB novelty needs Dirichlet counts pB")
        stacks = []
        for b, counts in zip(self.action_major, self.pB):
            weights = np.moveaxis(novelty_weights(counts, self.conventions), -1, 0)
            stacks.append(SharedTable(np.concatenate([b, weights], axis=1).reshape((-1,) + b.shape[2:])))
        return stacks

    def table(self, f: int, novelty: bool) -> SharedTable:
        return self.with_novelty[f] if novelty else self.plain[f]
