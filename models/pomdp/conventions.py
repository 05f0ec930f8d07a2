"""Numerical conventions where pymdp's two APIs differ, so that either can be matched number for number.

pymdp 1.0 ships two agents that agree on the mathematics but not on a few numerical details. A
:class:`Conventions` value bundles those details; :data:`PYMDP_JAX` (the default of
:class:`~models.pomdp.model.POMDP`) reproduces ``pymdp`` (JAX), :data:`PYMDP_LEGACY` reproduces
``pymdp.legacy`` (numpy).

- log of a probability: JAX ``log(max(x, eps))`` with eps = 2.22e-16; legacy ``log(x + 1e-16)``.
- log inside the ambiguity ``H[P(o|s)]``: JAX as above; legacy ``log(x + exp(-16))`` (``spm_MDP_G``).
- expected utility: JAX ``q(o) . C`` (raw ``C``); legacy ``q(o) . ln softmax(C)``.
- novelty weight: JAX exact, ``ln a0 - ln a + psi(a + 1) - psi(a0 + 1)``; legacy ``1/a - 1/a0``
  (``spm_wnorm``).
- Dirichlet learning: JAX updates every entry; legacy masks the structural zeros of ``A``, of the
  ``B`` slice of the action taken, and of ``pD``.

The two utilities give the same policy posterior: ``ln softmax(C)`` is ``C`` shifted by a constant per
modality, and every policy predicts a normalised ``q(o)``, so the shift is the same for every policy.

Other differences are not options here:

- legacy fixed-point iteration stops early once the free energy moves by less than 1e-3; ours (and
  JAX's) runs ``num_iter`` iterations, so compare at a fixed count (legacy's ``compute_vfe=False``);
- a time-varying ``C[m]`` is ``(T, num_obs)`` here and in JAX, ``(num_obs, T)`` in legacy
  (:meth:`~models.pomdp.model.POMDP.to_pymdp` and ``from_pymdp`` transpose it);
- legacy's ``spm_MDP_G`` skips states whose predicted probability is below ``exp(-16)``; we sum over
  every state (the difference is below ``exp(-16) * ln(num_obs)`` per such state);
- legacy's deterministic action choice breaks near-ties (within 1e-8) with numpy's global random
  generator; ours takes the lowest index, as JAX's ``argmax``;
- MMP's likelihood message (:attr:`Conventions.mmp_likelihood`): ours and pymdp JAX's ``run_mmp`` send
  ``E_q[ln P(o|s)]`` (the other factors averaged in log space, per modality); SPM's ``spm_MDP_VB_X`` and
  legacy's ``run_mmp`` send ``ln E_q[P(o|s)]`` of the joint likelihood of all modalities
  (``mmp_likelihood="log_expected"``). With one state factor, or when no modality reads a factor
  together with another, the two differ by a constant and give the same marginals, so ours then has
  the fixed point of both ``run_mmp``; with a modality over several factors the fixed points differ
  (``tests/reference/test_pymdp_inference.py`` measures both). Neither preset sets ``"log_expected"``: the legacy
  *Agent* runs neither scheme but ``run_mmp_factorized``, which sends ``ln E_q[P(o_m|s)]`` per
  modality and weighs its messages differently, so it converges elsewhere again.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

EPS = float(np.finfo(np.float64).eps)
"""Machine epsilon of float64 (2.22e-16), pymdp JAX's ``MINVAL``."""

LOG_MODES = ("clip", "add")
UTILITIES = ("raw", "log_softmax")
MMP_LIKELIHOODS = ("expected_log", "log_expected")
NOVELTIES = ("exact", "inverse")


@dataclass(frozen=True)
class LogFloor:
    """How the log of a probability that may be 0 is taken.

    Attributes:
        value: the floor.
        mode: ``"clip"``: ``log(max(x, value))``; ``"add"``: ``log(x + value)``.
    """

    value: float = EPS
    mode: str = "clip"

    def __post_init__(self):
        if self.mode not in LOG_MODES:
            raise ValueError(f"LogFloor.mode must be one of {LOG_MODES}, got {self.mode!r}")
        if not (np.isfinite(self.value) and self.value > 0):
            raise ValueError(f"LogFloor.value must be finite and > 0, got {self.value!r}")

    def floor(self, x: np.ndarray) -> np.ndarray:
        """``x`` raised off zero: ``max(x, value)`` or ``x + value``."""
        if self.mode == "clip":
            return np.maximum(x, self.value)
        return x + self.value

    def log(self, x: np.ndarray) -> np.ndarray:
        """``log(floor(x))``."""
        return np.log(self.floor(x))


@dataclass(frozen=True)
class Conventions:
    """The numerical choices of one pymdp API (see the module docstring for the table).

    Attributes:
        log: every log of a probability: ``ln A``, ``ln B``, ``ln D``, ``ln E``, ``ln q`` and the
            entropy of predicted outcomes ``H[q(o)]``.
        ambiguity_log: the log inside the ambiguity ``H[P(o|s)]``.
        utility: ``"raw"`` (``q(o) . C``) or ``"log_softmax"`` (``q(o) . ln softmax(C)``, softmax over
            outcomes).
        novelty: Dirichlet weight of the parameter information gain, ``"exact"`` or ``"inverse"``.
        mask_learning: if True, Dirichlet updates skip the entries where ``A`` (or the ``B`` slice of
            the action taken, or ``pD``) is zero, so structural zeros stay zero.
        mmp_likelihood: MMP's likelihood message, ``"expected_log"`` (``E_q[ln P(o|s)]``, pymdp JAX)
            or ``"log_expected"`` (``ln E_q[P(o|s)]`` of the joint over modalities, SPM and legacy
            ``run_mmp``); see the module docstring.
    """

    log: LogFloor = LogFloor()
    ambiguity_log: LogFloor = LogFloor()
    utility: str = "raw"
    novelty: str = "exact"
    mask_learning: bool = False
    mmp_likelihood: str = "expected_log"

    def __post_init__(self):
        if self.utility not in UTILITIES:
            raise ValueError(f"Conventions.utility must be one of {UTILITIES}, got {self.utility!r}")
        if self.novelty not in NOVELTIES:
            raise ValueError(f"Conventions.novelty must be one of {NOVELTIES}, got {self.novelty!r}")
        if self.mmp_likelihood not in MMP_LIKELIHOODS:
            raise ValueError(f"Conventions.mmp_likelihood must be one of {MMP_LIKELIHOODS}, got {self.mmp_likelihood!r}")


PYMDP_JAX = Conventions()
"""pymdp 1.0 (JAX): clipped logs, raw utility, exact novelty, no masking."""

PYMDP_LEGACY = Conventions(
    log=LogFloor(1e-16, "add"),
    ambiguity_log=LogFloor(float(np.exp(-16.0)), "add"),
    utility="log_softmax",
    novelty="inverse",
    mask_learning=True,
)
"""pymdp.legacy (numpy): additive log floors, ``ln softmax(C)`` utility, ``1/a - 1/a0`` novelty, masking."""
