"""The ``options`` of gymnasium's ``reset(seed=, options=)`` for the environments that take one option."""

from __future__ import annotations

from typing import Any


def reset_option(options: dict[str, Any] | None, name: str) -> Any:
    """The value of option ``name`` in ``options`` (None when ``options`` is None or has no ``name``);
    ValueError when ``options`` holds any other key. ``options`` itself is left as it is."""
    options = {} if options is None else dict(options)
    value = options.pop(name, None)
    if options:
        raise ValueError(f"options: unknown keys {sorted(options)} (expected only {name!r})")
    return value
