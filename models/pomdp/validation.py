"""Checks of a POMDP's matrices where they enter, with errors in pymdp's vocabulary.

Every check names the matrix (``A[1]``, ``pB[0]``, ...), what its axis means (outcomes of modality 1,
next states of factor 0, ...) and what was expected. Probabilities must be finite and non-negative;
conditional distributions must have columns (axis 0) summing to 1 within :func:`sum_tolerance` of their
dtype, or be normalised when the caller asks for it.

Precision: every matrix is stored in float64 (a POMDP computes in float64, or in float32 when built
with ``dtype=np.float32``, from copies of them). A conditional distribution given in a narrower float
type (pymdp JAX's default float32) is checked with that type's tolerance and then renormalised in
float64, a change below its own rounding. So is a float64 array every entry of which is a float32
value (:func:`rounding_dtype`): float32 arrays cast to float64, as pymdp's environments' arrays often
are (``np.asarray(env.A[1], dtype=float)``: columns summing to 0.99999998), are read as they came.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

SUM_TOLERANCE = 1e-8
"""Largest accepted ``|column sum - 1|`` of a float64 conditional distribution (the engine's own tolerance)."""


def sum_tolerance(dtype, length: int) -> float:
    """Largest accepted ``|column sum - 1|`` for a column of ``length`` entries of ``dtype``.

    :data:`SUM_TOLERANCE` for float64 and integer input; for a narrower float type, ``length`` times its
    machine epsilon when that is larger (a sum of ``length`` rounded entries is off by up to about
    that much: 1.2e-7 per entry in float32).
    """
    dtype = np.dtype(dtype)
    if dtype.kind != "f" or dtype.itemsize >= 8:
        return SUM_TOLERANCE
    return max(SUM_TOLERANCE, max(int(length), 1) * float(np.finfo(dtype).eps))


def rounding_dtype(array: np.ndarray) -> np.dtype:
    """The float type whose rounding ``array``'s values carry, for :func:`sum_tolerance`.

    ``array``'s own dtype; but float32 for a float64 array whose entries are all float32 values (a float32
    array cast to float64 is one; a float64 computation rarely gives one except for entries such as 0,
    1 or 0.5, which sum exactly).
    """
    if array.dtype == np.float64 and array.size:
        with np.errstate(over="ignore"):
            if np.array_equal(array.astype(np.float32), array):
                return np.dtype(np.float32)
    return array.dtype


def as_array_list(value, name: str, what: str, keep_precision: bool = False) -> list[np.ndarray]:
    """``value`` (a list or tuple of arrays, or a numpy object array) as a list of real arrays.

    Args:
        value: the matrices, one per ``what`` (e.g. ``"modality"``).
        name: the argument's name, for errors (``"A"``).
        what: what one entry is, for errors.
        keep_precision: keep a float type narrower than float64 (for :func:`check_columns` to choose
            its tolerance); else float64.
    """
    if isinstance(value, np.ndarray) and value.dtype == object:
        value = list(value)
    if isinstance(value, np.ndarray):
        raise TypeError(
            f"{name} must be a list of arrays, one per {what}; got a single {value.ndim}-d array "
            f"(wrap it in a list: {name}=[array])"
        )
    if not isinstance(value, (list, tuple)):
        raise TypeError(f"{name} must be a list of arrays, one per {what}; got {type(value).__name__}")
    if len(value) == 0:
        raise ValueError(f"{name} must hold at least one array (one per {what})")
    return [as_real_array(v, f"{name}[{i}]", keep_precision) for i, v in enumerate(value)]


def as_real_array(value, name: str, keep_precision: bool = False) -> np.ndarray:
    """``value`` as a float64 array (or, with ``keep_precision``, in its own narrower float type); real,
    finite entries only."""
    array = np.asarray(value)
    if array.dtype == object or not (
        np.issubdtype(array.dtype, np.floating) or np.issubdtype(array.dtype, np.integer)
    ):
        raise TypeError(f"{name} must hold real numbers, got dtype {array.dtype}")
    narrow = array.dtype.kind == "f" and array.dtype.itemsize < 8
    array = array if keep_precision and narrow else array.astype(np.float64)
    if np.isnan(array).any():
        raise ValueError(f"{name} contains NaN")
    if not np.isfinite(array).all():
        raise ValueError(f"{name} contains infinite entries")
    return array


def check_non_negative(array: np.ndarray, name: str) -> None:
    """Refuse negative entries (probabilities and Dirichlet counts are non-negative)."""
    if (array < 0).any():
        where = tuple(int(i) for i in np.argwhere(array < 0)[0])
        raise ValueError(f"{name} has a negative entry {array[where]:.6g} at index {where}")


def check_columns(array: np.ndarray, name: str, axis_meaning: str, normalise: bool) -> np.ndarray:
    """A conditional distribution over axis 0: non-negative, every column summing to 1.

    Args:
        array: shape ``(d_0, ...)``; each ``array[:, j...]`` is a distribution over axis 0; the float
            type of its values (:func:`rounding_dtype`) sets the tolerance (:func:`sum_tolerance`).
        name: e.g. ``"A[0]"``.
        axis_meaning: what axis 0 indexes, e.g. ``"outcomes of modality 0"``.
        normalise: if True, columns are normalised instead of checked; an all-zero column is refused
            either way.

    Returns:
        The array in float64, normalised if asked or if its values are of a narrower float type.
    """
    check_non_negative(array, name)
    tolerance = sum_tolerance(rounding_dtype(array), array.shape[0] if array.ndim else 1)
    renormalise = normalise or tolerance > SUM_TOLERANCE
    array = array.astype(np.float64)
    sums = array.sum(axis=0)
    if array.ndim == 1:
        if sums == 0:
            raise ValueError(f"{name} is all zero; it must be a distribution over {axis_meaning}")
        if not normalise and abs(sums - 1.0) > tolerance:
            raise ValueError(f"{name} must sum to 1 over {axis_meaning}, sums to {sums:.10g} "
                             f"(tolerance {tolerance:.1e}; pass normalise=True to normalise)")
        return array / sums if renormalise else array
    if (sums == 0).any():
        where = tuple(int(i) for i in np.argwhere(sums == 0)[0])
        raise ValueError(f"{name}: column {where} is all zero; each column must be a distribution over {axis_meaning}")
    if not normalise:
        error = np.abs(sums - 1.0)
        if (error > tolerance).any():
            where = np.unravel_index(int(np.argmax(error)), sums.shape)
            raise ValueError(
                f"{name}: columns must sum to 1 over axis 0 ({axis_meaning}); column "
                f"{tuple(int(i) for i in where)} sums to {sums[where]:.10g} "
                f"(tolerance {tolerance:.1e}; pass normalise=True to normalise)"
            )
    return array / sums if renormalise else array


def check_shape(array: np.ndarray, expected: tuple[int, ...], name: str, axes: Sequence[str]) -> None:
    """Refuse ``array`` unless its shape is ``expected``; ``axes[i]`` says what axis ``i`` indexes."""
    if array.shape == tuple(expected):
        return
    if array.ndim != len(expected):
        listing = ", ".join(axes)
        raise ValueError(f"{name} has {array.ndim} axes {array.shape}; expected {len(expected)}: ({listing})")
    axis = next(i for i, (a, b) in enumerate(zip(array.shape, expected)) if a != b)
    raise ValueError(
        f"{name} has shape {array.shape}, expected {tuple(expected)}: axis {axis} indexes {axes[axis]} "
        f"and should have length {expected[axis]}, not {array.shape[axis]}"
    )


def check_dependencies(dependencies, name: str, count: int, num_factors: int, what: str) -> list[list[int]]:
    """A dependency list: ``count`` lists of distinct factor indices in ``[0, num_factors)``.

    Args:
        dependencies: e.g. ``A_dependencies``, ``[[0], [0, 1]]``.
        name: the argument's name.
        count: how many lists (modalities for ``A``, factors for ``B``).
        num_factors: number of hidden-state factors.
        what: what one list belongs to (``"modality"`` or ``"factor"``).
    """
    if not isinstance(dependencies, (list, tuple)) or len(dependencies) != count:
        got = len(dependencies) if isinstance(dependencies, (list, tuple)) else type(dependencies).__name__
        raise ValueError(f"{name} must be a list of {count} lists (one per {what}), got {got}")
    result = []
    for i, deps in enumerate(dependencies):
        if not isinstance(deps, (list, tuple, np.ndarray)):
            raise TypeError(f"{name}[{i}] must be a list of factor indices, got {type(deps).__name__}")
        deps = [int(d) for d in deps]
        bad = [d for d in deps if not 0 <= d < num_factors]
        if bad:
            raise ValueError(f"{name}[{i}] = {deps} has factor index {bad[0]}, expected 0..{num_factors - 1}")
        if len(set(deps)) != len(deps):
            raise ValueError(f"{name}[{i}] = {deps} repeats a factor")
        result.append(deps)
    return result


def check_transitions(B: list[np.ndarray], B_dependencies: list[list[int]], normalise: bool) -> list[np.ndarray]:
    """``B[f]``: ``(num_states[f], *[num_states[d] for d in B_dependencies[f]], num_controls[f])``, columns normalised.

    ``num_states[f]`` is read from axis 0 of ``B[f]``, ``num_controls[f]`` from its last axis.
    """
    num_states = [b.shape[0] if b.ndim else 0 for b in B]
    out = []
    for f, (b, deps) in enumerate(zip(B, B_dependencies)):
        if b.ndim < 2:
            raise ValueError(f"B[{f}] must have axes (next state, *parent states, action), got shape {b.shape}")
        expected = (num_states[f], *[num_states[d] for d in deps], b.shape[-1])
        axes = [f"next states of factor {f}"]
        axes += [f"states of factor {d} (B_dependencies[{f}][{j}])" for j, d in enumerate(deps)]
        axes += [f"actions of factor {f}"]
        check_shape(b, expected, f"B[{f}]", axes)
        out.append(check_columns(b, f"B[{f}]", f"next states of factor {f}", normalise))
    return out


def check_likelihoods(
    A: list[np.ndarray], A_dependencies: list[list[int]], num_states: list[int], normalise: bool
) -> list[np.ndarray]:
    """``A[m]``: ``(num_obs[m], *[num_states[f] for f in A_dependencies[m]])``, columns normalised."""
    out = []
    for m, (a, deps) in enumerate(zip(A, A_dependencies)):
        axes = [f"outcomes of modality {m}"]
        axes += [f"states of factor {f} (A_dependencies[{m}][{j}])" for j, f in enumerate(deps)]
        if a.ndim == 0:
            raise ValueError(f"A[{m}] must have axes ({', '.join(axes)}), got a scalar")
        check_shape(a, (a.shape[0], *[num_states[f] for f in deps]), f"A[{m}]", axes)
        out.append(check_columns(a, f"A[{m}]", f"outcomes of modality {m}", normalise))
    return out


def check_priors(D, num_states: list[int], normalise: bool) -> list[np.ndarray]:
    """``D[f]``: ``(num_states[f],)``, summing to 1."""
    D = as_array_list(D, "D", "state factor", keep_precision=True)
    if len(D) != len(num_states):
        raise ValueError(f"D must have one array per state factor ({len(num_states)}), got {len(D)}")
    out = []
    for f, d in enumerate(D):
        check_shape(d, (num_states[f],), f"D[{f}]", [f"states of factor {f}"])
        out.append(check_columns(d, f"D[{f}]", f"states of factor {f}", normalise))
    return out


def check_counts(counts, name: str, like: list[np.ndarray]) -> list[np.ndarray]:
    """Dirichlet counts ``name`` (``"pA"``, ...): one non-negative array per matrix, shaped like ``like``."""
    counts = as_array_list(counts, name, "matrix")
    if len(counts) != len(like):
        raise ValueError(f"{name} must have {len(like)} arrays (one per {name[1:]} matrix), got {len(counts)}")
    for i, (c, ref) in enumerate(zip(counts, like)):
        if c.shape != ref.shape:
            raise ValueError(f"{name}[{i}] has shape {c.shape}, expected {ref.shape} (the shape of {name[1:]}[{i}])")
        check_non_negative(c, f"{name}[{i}]")
    return counts


C_LAYOUTS = ("jax", "legacy")
"""Layouts of a time-varying ``C[m]``: pymdp JAX's ``(T, num_obs[m])``, legacy pymdp's ``(num_obs[m], T)``."""


def check_preferences(C, num_obs: list[int], layout: str | None = None) -> list[np.ndarray]:
    """``C[m]``: ``(num_obs[m],)`` or ``(T, num_obs[m])`` log-preferences (any real values), in that layout.

    Args:
        C: one array per modality.
        num_obs: outcomes per modality.
        layout: the layout of a 2-d ``C[m]``: ``"jax"``, ``(T, num_obs[m])`` (row ``t`` for policy step
            ``t``); ``"legacy"``, ``(num_obs[m], T)``, transposed here; None, ``(T, num_obs[m])``, but a
            square ``C[m]`` (``T == num_obs[m] >= 2``), which reads either way, is refused.
    """
    if layout is not None and layout not in C_LAYOUTS:
        raise ValueError(f"C_layout must be None or one of {C_LAYOUTS}, got {layout!r}")
    C = as_array_list(C, "C", "modality")
    if len(C) != len(num_obs):
        raise ValueError(f"C must have one array per modality ({len(num_obs)}), got {len(C)}")
    out = []
    for m, (c, n) in enumerate(zip(C, num_obs)):
        given = c.shape
        if layout == "legacy" and c.ndim == 2:
            c = c.T
        if c.ndim not in (1, 2) or c.shape[-1] != n:
            expected = f"({n}, T) (column t for policy step t, C_layout='legacy')" if layout == "legacy" else \
                f"(T, {n}) (row t for policy step t)"
            hint = "; legacy pymdp's (num_obs, T) is read with C_layout='legacy'" if (
                layout is None and c.ndim == 2 and c.shape[0] == n) else ""
            raise ValueError(f"C[{m}] must have shape ({n},) or {expected}, got {given}{hint}")
        if layout is None and c.shape == (n, n) and n > 1:
            raise ValueError(
                f"C[{m}] has shape {given}, as many policy steps as outcomes: it reads as (T, num_obs) (pymdp "
                f"JAX's layout, row t for step t) or as (num_obs, T) (legacy pymdp's, column t for step t); "
                f"say which with C_layout='jax' or C_layout='legacy'"
            )
        out.append(c)
    return out


def check_policy_prior(E, normalise: bool) -> np.ndarray:
    """``E``: ``(num_policies,)``, summing to 1."""
    E = as_real_array(E, "E", keep_precision=True)
    if E.ndim != 1 or E.size == 0:
        raise ValueError(f"E must have shape (num_policies,), got {E.shape}")
    return check_columns(E, "E", "policies", normalise)
