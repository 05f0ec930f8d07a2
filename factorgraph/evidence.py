"""Evidence on a variable: a clamp to one state, or soft evidence (a likelihood vector).

Evidence is stored as a non-negative vector ``e`` over the variable's states (linear space, not
normalised: its scale enters ``log Z``); a clamp is the one-hot vector of its state. Inference
multiplies it into the variable's belief, as a unary factor would.

When the variable grows, every evidence vector is padded with zeros: the evidence was given over
the states that existed, so a clamped variable stays clamped to its state and soft evidence gives
the new states likelihood 0.
"""

from __future__ import annotations

import numpy as np

from .layout import FlatLayout
from .variable import Variable


def as_evidence(variable: Variable, value) -> np.ndarray:
    """The evidence vector, shape ``(num_states,)``, of a state index (clamp) or a likelihood vector."""
    if isinstance(value, (bool, np.bool_)):
        raise TypeError(f"value for {variable.name} must be a state index or a likelihood vector, got a bool")
    if isinstance(value, (int, np.integer)):
        if not 0 <= value < variable.num_states:
            raise ValueError(
                f"value for {variable.name} is state {value}, out of range [0, {variable.num_states})"
            )
        evidence = np.zeros(variable.num_states)
        evidence[value] = 1.0
        return evidence
    vector = np.asarray(value)
    if not (np.issubdtype(vector.dtype, np.floating) or np.issubdtype(vector.dtype, np.integer)):
        raise TypeError(f"value for {variable.name} must be a state index or a likelihood vector, got {value!r}")
    vector = vector.astype(np.float64)
    if vector.shape != (variable.num_states,):
        raise ValueError(
            f"likelihood for {variable.name} has shape {vector.shape}, expected ({variable.num_states},)"
        )
    if not np.all(np.isfinite(vector)):
        raise ValueError(f"likelihood for {variable.name} contains NaN or infinite entries")
    if np.any(vector < 0):
        raise ValueError(f"likelihood for {variable.name} contains negative entries")
    if not np.any(vector > 0):
        raise ValueError(f"likelihood for {variable.name} is all zero: no state would be possible")
    return vector


def flat_evidence(layout: FlatLayout, evidence: dict[int, np.ndarray]) -> np.ndarray:
    """The flat belief vector of ``evidence`` (variable index -> vector), ones where nothing is observed."""
    flat = np.ones(layout.num_belief_entries)
    for v, vector in evidence.items():
        flat[layout.var_offset[v] : layout.var_offset[v + 1]] = vector
    return flat
