"""Small seeded POMDPs and brute-force references for the POMDP unit tests.

The brute-force functions enumerate joint states (and outcomes) explicitly, with none of the model's
stacked tables, contractions or caches, so that they can disagree with it.
"""

import itertools

import numpy as np

from aifgraph.models.pomdp import POMDP


def conditional(rng: np.random.Generator, shape) -> np.ndarray:
    """A random conditional distribution over axis 0, entries bounded away from 0."""
    x = rng.uniform(0.05, 1.0, size=shape)
    return x / x.sum(axis=0)


def random_pomdp(
    seed: int,
    num_states=(3, 2),
    num_obs=(3, 2, 4),
    num_controls=(3, 2),
    A_dependencies=((0,), (1,), (0, 1)),
    B_dependencies=((0,), (0, 1)),
    counts: bool = False,
    **kwargs,
) -> POMDP:
    """A random model; by default two factors, three modalities, one modality and one transition coupled."""
    rng = np.random.default_rng(seed)
    A = [conditional(rng, (o, *[num_states[f] for f in deps])) for o, deps in zip(num_obs, A_dependencies)]
    B = [
        conditional(rng, (n, *[num_states[d] for d in deps], u))
        for n, deps, u in zip(num_states, B_dependencies, num_controls)
    ]
    extra = {}
    if counts:
        extra = dict(pA=[a * 2.0 for a in A], pB=[b * 3.0 for b in B], pD=[np.full(n, 2.0) for n in num_states])
    return POMDP(
        A,
        B,
        C=[rng.normal(size=o) for o in num_obs],
        D=[conditional(rng, (n,)) for n in num_states],
        A_dependencies=[list(d) for d in A_dependencies],
        B_dependencies=[list(d) for d in B_dependencies],
        **extra,
        **kwargs,
    )


def random_beliefs(rng: np.random.Generator, num_states) -> list[np.ndarray]:
    return [conditional(rng, (n,)) for n in num_states]


def joint_states(num_states):
    """Every joint state, as tuples."""
    return list(itertools.product(*[range(n) for n in num_states]))


def outcome_likelihood(model: POMDP, m: int, state: tuple) -> np.ndarray:
    """``A[m][:, s_deps]`` at a joint state."""
    return model.A[m][(slice(None), *[state[f] for f in model.A_dependencies[m]])]


def product_belief(qs, state: tuple) -> float:
    return float(np.prod([q[s] for q, s in zip(qs, state)]))


def brute_predict_states(model: POMDP, qs, action) -> list[np.ndarray]:
    """``q(s_f') = sum_s B[f][s_f', s_deps, a_f] prod q(s)`` by enumeration."""
    out = [np.zeros(n) for n in model.num_states]
    for state in joint_states(model.num_states):
        weight = product_belief(qs, state)
        for f, deps in enumerate(model.B_dependencies):
            out[f] += weight * model.B[f][(slice(None), *[state[d] for d in deps], action[f])]
    return out


def brute_outcomes(model: POMDP, qs, modalities) -> dict[tuple, float]:
    """The predicted joint distribution of the outcomes of ``modalities``, by enumeration."""
    joint: dict[tuple, float] = {}
    for state in joint_states(model.num_states):
        weight = product_belief(qs, state)
        likelihoods = [outcome_likelihood(model, m, state) for m in modalities]
        for outcome in itertools.product(*[range(model.num_obs[m]) for m in modalities]):
            p = weight * np.prod([lik[o] for lik, o in zip(likelihoods, outcome)])
            joint[outcome] = joint.get(outcome, 0.0) + p
    return joint


def brute_mutual_information(model: POMDP, qs, modalities) -> float:
    """``I(o_modalities; s)`` under the product belief, by enumeration of states and outcomes."""
    marginal = brute_outcomes(model, qs, modalities)
    value = 0.0
    for state in joint_states(model.num_states):
        weight = product_belief(qs, state)
        likelihoods = [outcome_likelihood(model, m, state) for m in modalities]
        for outcome in itertools.product(*[range(model.num_obs[m]) for m in modalities]):
            p = np.prod([lik[o] for lik, o in zip(likelihoods, outcome)])
            value += weight * p * (np.log(p) - np.log(marginal[outcome]))
    return value
