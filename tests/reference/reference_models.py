"""Seeded random POMDPs for the pymdp reference checks.

:func:`random_model` draws matrices for one of the :data:`CASES`, which cover 1 and 2 state factors,
1 to 3 modalities, and coupled dependencies (a modality reading two factors, a factor whose
transition reads another). Entries are bounded away from 0, so that no log floor is hit unless a
test puts a zero in on purpose.
"""

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Case:
    """The dimensions and dependency lists of a random model."""

    num_states: tuple[int, ...]
    num_obs: tuple[int, ...]
    num_controls: tuple[int, ...]
    A_dependencies: tuple[tuple[int, ...], ...]
    B_dependencies: tuple[tuple[int, ...], ...]


CASES = {
    "one_factor": Case((4,), (3,), (3,), ((0,),), ((0,),)),
    "one_factor_two_modalities": Case((5,), (3, 4), (4,), ((0,), (0,)), ((0,),)),
    "two_factors_coupled": Case((3, 2), (3, 2, 4), (3, 2), ((0,), (1,), (0, 1)), ((0,), (0, 1))),
    "two_factors_full": Case((3, 4), (4, 3), (2, 3), ((0, 1), (0, 1)), ((0, 1), (1,))),
}
"""Named model shapes; ``two_factors_full`` has every modality read every factor (what legacy pymdp's
non-factorised functions assume)."""


def conditional(rng: np.random.Generator, shape) -> np.ndarray:
    """A random conditional distribution over axis 0, bounded away from 0 (so no log floor is hit)."""
    x = rng.uniform(0.05, 1.0, size=shape)
    return x / x.sum(axis=0)


def random_model(case_name: str, seed: int, counts: bool = False) -> dict:
    """Seeded POMDP keyword arguments (``A``, ``B``, ``C``, ``D``, dependencies, optionally ``pA``/``pB``/``pD``)."""
    case = CASES[case_name]
    rng = np.random.default_rng(seed)
    A = [
        conditional(rng, (o, *[case.num_states[f] for f in deps]))
        for o, deps in zip(case.num_obs, case.A_dependencies)
    ]
    B = [
        conditional(rng, (n, *[case.num_states[d] for d in deps], u))
        for n, deps, u in zip(case.num_states, case.B_dependencies, case.num_controls)
    ]
    model = dict(
        A=A,
        B=B,
        C=[rng.normal(size=o) for o in case.num_obs],
        D=[conditional(rng, (n,)) for n in case.num_states],
        A_dependencies=[list(d) for d in case.A_dependencies],
        B_dependencies=[list(d) for d in case.B_dependencies],
    )
    if counts:
        model["pA"] = [a * rng.uniform(0.5, 4.0, size=a.shape[1:]) for a in A]
        model["pB"] = [b * rng.uniform(0.5, 4.0, size=b.shape[1:]) for b in B]
        model["pD"] = [d * 3.0 for d in model["D"]]
    return model


def random_beliefs(rng: np.random.Generator, num_states) -> list[np.ndarray]:
    """One random distribution per factor."""
    return [conditional(rng, (n,)) for n in num_states]
