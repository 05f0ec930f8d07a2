"""Building a POMDP: its matrices become engine factors, and bad matrices are refused where they enter."""

import numpy as np
import pytest

from aifgraph.models.pomdp import POMDP, PYMDP_JAX, PYMDP_LEGACY

from pomdp_test_models import conditional, random_pomdp


def two_factor_matrices(seed: int = 0):
    rng = np.random.default_rng(seed)
    A = [conditional(rng, (3, 4)), conditional(rng, (2, 4, 2))]
    B = [conditional(rng, (4, 4, 3)), conditional(rng, (2, 2, 4, 2))]
    return A, B, dict(A_dependencies=[[0], [0, 1]], B_dependencies=[[0], [1, 0]])


def test_dimensions_come_from_the_matrices():
    A, B, deps = two_factor_matrices()
    model = POMDP(A, B, **deps)
    assert model.num_states == [4, 2]
    assert model.num_obs == [3, 2]
    assert model.num_controls == [3, 2]
    assert (model.num_factors, model.num_modalities) == (2, 2)


def test_matrices_are_factors_of_the_engine_graph():
    A, B, deps = two_factor_matrices()
    model = POMDP(A, B, **deps)
    b1 = model.graph.factor("B[1]")
    assert [v.name for v in b1.variables] == ["s[1]", "s[1]", "s[0]", "u[1]"]
    np.testing.assert_array_equal(b1.table, B[1])
    assert {f.name for f in model.graph.factors_of("s[0]")} == {"A[0]", "A[1]", "B[0]", "B[1]", "D[0]"}


def test_defaults_are_pymdps():
    A, B, _ = two_factor_matrices()
    model = POMDP([A[0][:, :, None].repeat(2, axis=2) / 1.0], B, B_dependencies=[[0], [1, 0]])
    assert model.A_dependencies == [[0, 1]]  # every modality reads every factor
    np.testing.assert_array_equal(model.D[0], np.full(4, 0.25))
    np.testing.assert_array_equal(model.C[0], np.zeros(3))
    assert model.E is None and model.pA is None
    assert model.conventions == PYMDP_JAX
    assert POMDP([A[0]], [B[0]]).B_dependencies == [[0]]


def test_D_defaults_to_the_normalised_pD():
    A, B, deps = two_factor_matrices()
    model = POMDP(A, B, pD=[np.array([1.0, 1.0, 2.0, 0.0]), np.array([3.0, 1.0])], **deps)
    np.testing.assert_allclose(model.D[0], [0.25, 0.25, 0.5, 0.0])


def test_returned_matrices_are_read_only():
    model = random_pomdp(0)
    with pytest.raises(ValueError):
        model.A[0][0, 0] = 1.0


def test_a_single_array_instead_of_a_list_is_refused():
    A, B, _ = two_factor_matrices()
    with pytest.raises(TypeError, match=r"A must be a list of arrays, one per modality"):
        POMDP(A[0], [B[0]])


def test_wrong_state_axis_names_the_matrix_axis_and_dependency():
    A, B, deps = two_factor_matrices()
    with pytest.raises(ValueError, match=r"A\[1\] has shape \(2, 4, 3\).*axis 2 indexes states of factor 1 \(A_dependencies\[1\]\[1\]\)"):
        POMDP([A[0], np.ones((2, 4, 3)) / 2], B, **deps)


def test_dependency_list_of_the_wrong_length_is_refused():
    A, B, _ = two_factor_matrices()
    with pytest.raises(ValueError, match=r"A_dependencies must be a list of 2 lists"):
        POMDP(A, B, A_dependencies=[[0]], B_dependencies=[[0], [1, 0]])


def test_dependency_on_a_missing_factor_is_refused():
    A, B, _ = two_factor_matrices()
    with pytest.raises(ValueError, match=r"B_dependencies\[1\] = \[1, 2\] has factor index 2"):
        POMDP(A, B, A_dependencies=[[0], [0, 1]], B_dependencies=[[0], [1, 2]])


def test_unnormalised_column_is_refused_with_its_position():
    A, B, deps = two_factor_matrices()
    bad = A[1].copy()
    bad[0, 2, 1] += 0.1
    with pytest.raises(ValueError, match=r"A\[1\]: columns must sum to 1 over axis 0 \(outcomes of modality 1\); column \(2, 1\)"):
        POMDP([A[0], bad], B, **deps)


def test_normalise_true_normalises_columns():
    A, B, deps = two_factor_matrices()
    model = POMDP([A[0] * 3.0, A[1]], [B[0] * 2.0, B[1]], normalise=True, **deps)
    np.testing.assert_allclose(model.A[0], A[0])
    np.testing.assert_allclose(model.B[0], B[0])


def test_all_zero_column_is_refused_even_when_normalising():
    A, B, deps = two_factor_matrices()
    bad = B[0].copy()
    bad[:, 1, 0] = 0.0
    with pytest.raises(ValueError, match=r"B\[0\]: column \(1, 0\) is all zero"):
        POMDP(A, [bad, B[1]], normalise=True, **deps)


@pytest.mark.parametrize("value, message", [(np.nan, "contains NaN"), (-0.1, "negative entry")])
def test_nan_and_negative_entries_are_refused(value, message):
    A, B, deps = two_factor_matrices()
    bad = A[0].copy()
    bad[0, 0] = value
    with pytest.raises(ValueError, match=message):
        POMDP([bad, A[1]], B, **deps)


def test_counts_of_the_wrong_shape_are_refused():
    A, B, deps = two_factor_matrices()
    with pytest.raises(ValueError, match=r"pA\[1\] has shape \(2, 4\), expected \(2, 4, 2\)"):
        POMDP(A, B, pA=[A[0], np.ones((2, 4))], **deps)


def test_preferences_must_be_per_outcome_or_per_step_and_outcome():
    A, B, deps = two_factor_matrices()
    POMDP(A, B, C=[np.zeros(3), np.zeros((5, 2))], **deps)
    with pytest.raises(ValueError, match=r"C\[1\] must have shape \(2,\) or \(T, 2\)"):
        POMDP(A, B, C=[np.zeros(3), np.zeros((2, 5))], **deps)


def test_a_square_time_varying_C_must_say_its_layout():
    # C[1] is (2, 2): two steps of two outcomes in pymdp JAX's layout, or legacy pymdp's transpose
    A, B, deps = two_factor_matrices()
    square = np.array([[0.0, 1.0], [2.0, 3.0]])
    with pytest.raises(ValueError, match=r"C\[1\] has shape \(2, 2\).*C_layout='jax' or C_layout='legacy'"):
        POMDP(A, B, C=[np.zeros(3), square], **deps)
    np.testing.assert_array_equal(POMDP(A, B, C=[np.zeros(3), square], C_layout="jax", **deps).C[1], square)
    np.testing.assert_array_equal(POMDP(A, B, C=[np.zeros(3), square], C_layout="legacy", **deps).C[1], square.T)


def test_legacy_layout_C_is_transposed_when_said_and_named_when_not():
    A, B, deps = two_factor_matrices()
    legacy = np.arange(10.0).reshape(2, 5)  # (num_obs, T): 5 steps of modality 1's 2 outcomes
    with pytest.raises(ValueError, match=r"got \(2, 5\); legacy pymdp's \(num_obs, T\) is read with C_layout='legacy'"):
        POMDP(A, B, C=[np.zeros(3), legacy], **deps)
    np.testing.assert_array_equal(POMDP(A, B, C=[np.zeros(3), legacy], C_layout="legacy", **deps).C[1], legacy.T)
    with pytest.raises(ValueError, match=r"C\[1\] must have shape \(2,\) or \(2, T\)"):
        POMDP(A, B, C=[np.zeros(3), legacy.T], C_layout="legacy", **deps)


def test_policy_prior_must_be_normalised():
    A, B, deps = two_factor_matrices()
    with pytest.raises(ValueError, match=r"E must sum to 1 over policies, sums to 4"):
        POMDP(A, B, E=np.ones(4), **deps)


def test_changing_conventions_drops_cached_tables():
    model = random_pomdp(1)
    qs = model.infer_states([0, 1, 2])
    policies = np.zeros((1, 1, 2), dtype=int)
    jax_value = model.neg_efe(qs, policies, use_states_info_gain=False)
    model.conventions = PYMDP_LEGACY  # ln softmax(C) instead of raw C: a different utility
    assert model.neg_efe(qs, policies, use_states_info_gain=False)[0] != pytest.approx(jax_value[0])


def float32_matrices(seed: int = 0):
    """The two-factor matrices normalised in float32, as pymdp JAX holds them by default."""
    A, B, deps = two_factor_matrices(seed)
    narrow = lambda xs: [(x / x.sum(axis=0)).astype(np.float32) for x in xs]  # noqa: E731
    A, B = narrow(A), narrow(B)
    for x in A + B:
        x /= x.sum(axis=0)  # normalised in float32 arithmetic
    return A, B, deps


def test_float32_matrices_are_accepted_within_float32s_tolerance_and_stored_in_float64():
    A, B, deps = float32_matrices()
    # the premise: their float64 column sums miss 1 by more than float64's tolerance
    assert max(np.abs(x.astype(np.float64).sum(axis=0) - 1.0).max() for x in A + B) > 1e-8
    model = POMDP(A, B, **deps)
    for ours, given in zip(model.A + model.B, A + B):
        assert ours.dtype == np.float64
        np.testing.assert_allclose(ours.sum(axis=0), 1.0, atol=1e-14, rtol=0)
        np.testing.assert_allclose(ours, given, atol=0, rtol=4 * np.finfo(np.float32).eps)


def test_float32_matrices_cast_to_float64_are_read_as_float32():
    # pymdp's environments hold float32 arrays; np.asarray(env.A[m], dtype=float) keeps their column sums
    A, B, deps = float32_matrices()
    wide = lambda xs: [x.astype(np.float64) for x in xs]  # noqa: E731
    model = POMDP(wide(A), wide(B), **deps)
    for ours, given in zip(model.A + model.B, A + B):
        np.testing.assert_allclose(ours.sum(axis=0), 1.0, atol=1e-14, rtol=0)  # renormalised in float64
        np.testing.assert_allclose(ours, given, atol=0, rtol=4 * np.finfo(np.float32).eps)


def test_float64_columns_off_by_float32_rounding_are_refused():
    # the same miss in values that are not float32 values keeps float64's tolerance
    A, B, deps = two_factor_matrices()
    A[0] = A[0] * (1.0 + 3e-8)
    assert not np.array_equal(A[0].astype(np.float32), A[0])
    with pytest.raises(ValueError, match=r"A\[0\].*tolerance 1.0e-08"):
        POMDP(A, B, **deps)


def test_float32_columns_off_by_more_than_float32_rounding_are_refused():
    A, B, deps = float32_matrices()
    B[0][0] += np.float32(1e-4)
    with pytest.raises(ValueError, match=r"B\[0\].*tolerance"):
        POMDP(A, B, **deps)


def test_from_pymdp_normalises_when_asked():
    A, B, deps = two_factor_matrices()
    source = dict(A=[a * 2.0 for a in A], B=B, **deps)
    with pytest.raises(ValueError, match="normalise=True"):
        POMDP.from_pymdp(source)
    model = POMDP.from_pymdp(source, normalise=True)
    for ours, expected in zip(model.A, A):
        np.testing.assert_allclose(ours, expected, atol=1e-15, rtol=0)
