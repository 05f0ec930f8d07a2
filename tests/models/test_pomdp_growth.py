"""Growth of hidden states and outcomes through the engine's FactorGraph.grow."""

import numpy as np
import pytest

from aifgraph.models.pomdp import POMDP, construct_policies

from pomdp_test_models import random_beliefs, random_pomdp

EXACT = 1e-12


def paper_shaped(seed=0, **kwargs) -> POMDP:
    """One state factor, two modalities (colour, pose), the shape the navigation model grows."""
    return random_pomdp(
        seed, num_states=(4,), num_obs=(3, 4), num_controls=(3,), A_dependencies=((0,), (0,)), B_dependencies=((0,),), **kwargs
    )


def test_growing_states_pads_every_matrix_over_the_factor():
    model = random_pomdp(1, counts=True)
    model.grow_states(0, 2)
    assert model.num_states == [5, 2]
    assert model.A[0].shape == (3, 5) and model.A[2].shape == (4, 5, 2)
    assert model.B[0].shape == (5, 5, 3) and model.B[1].shape == (2, 5, 2, 2)
    assert model.D[0].shape == (5,) and model.pA[2].shape == (4, 5, 2) and model.pB[0].shape == (5, 5, 3)


def test_zero_growth_leaves_every_belief_and_score_unchanged():
    model = paper_shaped(2)
    policies = construct_policies(model.num_controls, 2)
    qs = model.infer_states([1, 2])
    before = model.neg_efe(qs, policies)
    model.grow_states(0, 1, "zero")
    grown = model.infer_states([1, 2])[0]
    np.testing.assert_allclose(grown[:4], qs[0], atol=EXACT)
    assert grown[4] < 1e-20  # no prior mass and no likelihood: only the log floor's trace
    np.testing.assert_allclose(model.neg_efe([np.append(qs[0], 0.0)], policies), before, atol=EXACT)


def test_per_matrix_fills_give_a_new_state_with_unknown_outcomes():
    model = paper_shaped(3)
    model.grow_states(0, 1, {"A[0]": "uniform", "A[1]": "uniform"})
    np.testing.assert_allclose(model.A[0][:, 4], 1 / 3, atol=EXACT)
    np.testing.assert_allclose(model.A[1][:, 4], 1 / 4, atol=EXACT)
    assert model.D[0][4] == 0.0 and not model.B[0][4].any()


def test_growth_is_seen_by_the_next_prediction():
    model = paper_shaped(4)
    model.grow_states(0, 1, {"A[0]": np.array([[1.0], [0.0], [0.0]]), "A[1]": "uniform"})
    qo = model.predict_obs([np.eye(5)[4]])
    np.testing.assert_allclose(qo[0], [1.0, 0.0, 0.0], atol=EXACT)


def test_growing_outcomes_adds_rows_to_A_and_preferences_to_C():
    model = paper_shaped(5, counts=True)
    model.grow_outcomes(0, 2, "zero", preference=np.array([1.5, -1.0]))
    assert model.num_obs == [5, 4] and model.A[0].shape == (5, 4) and model.pA[0].shape == (5, 4)
    assert not model.A[0][3:].any()
    np.testing.assert_array_equal(model.C[0][3:], [1.5, -1.0])
    qs = random_beliefs(np.random.default_rng(6), (4,))
    model.update_A([4, 0], qs)  # the new outcome is observed and learned
    assert (model.A[0][4] > 0).all()


def test_growing_outcomes_of_a_time_varying_preference_grows_every_step():
    base = paper_shaped(7)
    model = POMDP(base.to_pymdp()["A"], base.to_pymdp()["B"], C=[np.zeros((2, 3)), np.zeros(4)])
    model.grow_outcomes(0, 1, "uniform", preference=2.0)
    assert model.C[0].shape == (2, 4) and (model.C[0][:, 3] == 2.0).all()
    np.testing.assert_allclose(model.A[0].sum(axis=0), 1.0, atol=EXACT)


def test_growth_of_a_missing_factor_is_refused():
    with pytest.raises(ValueError, match=r"factor must be in 0..0, got 1"):
        paper_shaped().grow_states(1, 1)


def test_a_fill_naming_a_matrix_that_does_not_touch_the_factor_is_refused():
    with pytest.raises(ValueError, match=r"fill names factors \['B\[1\]'\]"):
        paper_shaped().grow_states(0, 1, {"B[1]": "uniform"})
