"""Conversion to pymdp's keyword arguments and back (without pymdp: agents are checked in tests/reference)."""

import types

import numpy as np
import pytest

from aifgraph.models.pomdp import POMDP, PYMDP_JAX, PYMDP_LEGACY

from pomdp_test_models import random_pomdp


def time_varying(seed=0) -> POMDP:
    base = random_pomdp(seed, counts=True)
    kwargs = base.to_pymdp("jax")
    kwargs["C"] = [np.arange(2 * c.size, dtype=float).reshape(2, c.size) for c in kwargs["C"]]
    return POMDP(**kwargs, pD=base.pD, C_layout="jax")


def test_jax_arguments_are_copies_in_pymdps_names():
    model = random_pomdp(1, counts=True)
    kwargs = model.to_pymdp("jax")
    assert set(kwargs) == {"A", "B", "C", "D", "pA", "pB", "A_dependencies", "B_dependencies"}
    kwargs["A"][0][0, 0] = 5.0
    assert model.A[0][0, 0] != 5.0


def test_legacy_arguments_are_object_arrays_with_preferences_transposed():
    model = time_varying(2)
    kwargs = model.to_pymdp("legacy")
    assert kwargs["A"].dtype == object and kwargs["A_factor_list"] == model.A_dependencies
    assert kwargs["C"][0].shape == (model.num_obs[0], 2)
    np.testing.assert_array_equal(kwargs["C"][0].T, model.C[0])


@pytest.mark.parametrize("api, conventions", [("jax", PYMDP_JAX), ("legacy", PYMDP_LEGACY)])
def test_arguments_read_back_give_the_same_model(api, conventions):
    model = time_varying(3)
    back = POMDP.from_pymdp(model.to_pymdp(api))
    assert back.conventions == conventions
    for name in ("A", "B", "C", "D", "pA", "pB"):
        for ours, theirs in zip(getattr(model, name), getattr(back, name)):
            np.testing.assert_array_equal(theirs, ours)


def test_an_agent_with_a_batch_of_several_models_is_refused():
    agent = types.SimpleNamespace(A_dependencies=[[0]], batch_size=3)
    with pytest.raises(ValueError, match=r"only a pymdp Agent with batch_size 1 converts"):
        POMDP.from_pymdp(agent)


def test_a_jax_agents_batch_axis_is_dropped():
    model = random_pomdp(4)
    kwargs = model.to_pymdp("jax")
    agent = types.SimpleNamespace(
        batch_size=1,
        action_maps=None,
        **{k: [v[None] for v in kwargs[k]] for k in ("A", "B", "C", "D")},
        pA=None,
        pB=None,
        E=None,
        A_dependencies=kwargs["A_dependencies"],
        B_dependencies=kwargs["B_dependencies"],
    )
    back = POMDP.from_pymdp(agent)
    np.testing.assert_array_equal(back.B[1], model.B[1])


def test_unknown_arguments_are_refused():
    kwargs = random_pomdp(5).to_pymdp("jax")
    kwargs["policy_len"] = 2
    with pytest.raises(ValueError, match=r"keys \['policy_len'\] that a POMDP does not take"):
        POMDP.from_pymdp(kwargs)
