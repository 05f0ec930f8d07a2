"""Reading a model out of pymdp objects, without importing pymdp.

Both pymdp agents are read by their attributes: the JAX ``pymdp.agent.Agent`` (arrays with a leading
batch axis, which must be 1; ``A_dependencies``, ``B_dependencies``; ``C`` as ``(T, num_obs)``) and the
legacy ``pymdp.legacy.agent.Agent`` (numpy object arrays; ``A_factor_list``, ``B_factor_list``; ``C``
as ``(num_obs, T)``; ``pD``). The other direction is :meth:`models.pomdp.model.POMDP.to_pymdp`.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

JAX_KEYS = ("A", "B", "C", "D", "E", "pA", "pB", "A_dependencies", "B_dependencies")
LEGACY_KEYS = ("A", "B", "C", "D", "E", "pA", "pB", "pD", "A_factor_list", "B_factor_list")


def arrays_from_pymdp(source) -> tuple[dict, bool]:
    """Keyword arguments of :class:`~models.pomdp.model.POMDP` read from ``source``, and whether it is legacy
    (``C_layout`` among them: the source's API says how a time-varying ``C`` is laid out).

    Args:
        source: a JAX or legacy pymdp ``Agent``, or a dict of either's keyword arguments (legacy when
            it has ``A_factor_list``).
    """
    if isinstance(source, Mapping):
        legacy = "A_factor_list" in source
        unknown = sorted(set(source) - set(LEGACY_KEYS if legacy else JAX_KEYS))
        if unknown:
            raise ValueError(f"source has keys {unknown} that a POMDP does not take")
        values = dict(source)
        batch = False
    elif hasattr(source, "A_factor_list"):
        legacy, batch = True, False
        values = {key: getattr(source, key, None) for key in LEGACY_KEYS}
    elif hasattr(source, "A_dependencies") and hasattr(source, "batch_size"):
        legacy, batch = False, True
        if source.batch_size != 1:
            raise ValueError(f"only a pymdp Agent with batch_size 1 converts to one POMDP, got {source.batch_size}")
        if getattr(source, "action_maps", None) is not None:
            raise ValueError("a pymdp Agent with B_action_dependencies (flattened actions) is not supported")
        values = {key: getattr(source, key, None) for key in JAX_KEYS}
    else:
        raise TypeError(f"source must be a pymdp Agent or a dict of its arrays, got {type(source).__name__}")

    def arrays(key):
        value = values.get(key)
        if value is None:
            return None
        return [np.asarray(v)[0] if batch else np.asarray(v) for v in value]  # dtype kept for the checks

    out = {key: arrays(key) for key in ("A", "B", "C", "D", "pA", "pB")}
    out["C_layout"] = "legacy" if legacy else "jax"
    if legacy:
        out["pD"] = arrays("pD")
        out["A_dependencies"] = _lists(values.get("A_factor_list"))
        out["B_dependencies"] = _lists(values.get("B_factor_list"))
    else:
        out["A_dependencies"] = _lists(values.get("A_dependencies"))
        out["B_dependencies"] = _lists(values.get("B_dependencies"))
    E = values.get("E")
    if E is not None:
        E = np.asarray(E)
        out["E"] = E[0] if batch else E
    return out, legacy


def _lists(dependencies):
    return None if dependencies is None else [[int(d) for d in deps] for deps in dependencies]
