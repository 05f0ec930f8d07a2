"""Semirings: what "combine" and "eliminate" mean when a factor is contracted with messages.

Tables and messages are in linear space (non-negative reals). Every semiring here combines by
multiplication; they differ in how a variable is eliminated:

- ``SUM`` (sum-product) sums it out: marginals and the partition function.
- ``MAX`` (max-product) maximises it out: MAP assignments and the value of the best one.

Kernels that are compiled (numba) cannot take a Python object, so each semiring also carries a small
integer ``code`` that compiled code branches on.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Semiring:
    """A commutative semiring over the non-negative reals, with multiplication as its product.

    Attributes:
        name: ``"sum"`` or ``"max"``, the name users pass to ``infer(..., semiring=name)``.
        code: integer tag for compiled kernels (0 = sum, 1 = max).
    """

    name: str
    code: int


SUM = Semiring("sum", 0)
MAX = Semiring("max", 1)

_BY_NAME = {SUM.name: SUM, MAX.name: MAX}


def as_semiring(semiring: str | Semiring) -> Semiring:
    """Return the :class:`Semiring` named by ``semiring`` (``"sum"`` or ``"max"``), or ``semiring`` itself."""
    if isinstance(semiring, Semiring):
        return semiring
    if isinstance(semiring, str) and semiring in _BY_NAME:
        return _BY_NAME[semiring]
    raise ValueError(f"semiring must be one of {sorted(_BY_NAME)}, got {semiring!r}")
