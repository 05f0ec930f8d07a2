"""``kernel.contract`` against an explicit loop over every table entry.

The reference multiplies each entry by its messages and accumulates it (sum or max) into the
output cell of its kept indices. 1e-12: the same products, summed in another order.
"""

import itertools

import numpy as np
import pytest

from aifgraph.factorgraph import MAX, SUM, contract


def reference(table, messages, keep, semiring):
    kept = () if keep is None else ((keep,) if isinstance(keep, int) else tuple(keep))
    batch, shape = table.shape[0], table.shape[1:]
    out = np.zeros((batch,) + tuple(shape[i] for i in kept))
    for b in range(batch):
        for index in itertools.product(*(range(d) for d in shape)):
            value = table[(b,) + index]
            for axis, message in enumerate(messages):
                if message is not None:
                    value *= message[b, index[axis]]
            cell = (b,) + tuple(index[i] for i in kept)
            out[cell] = out[cell] + value if semiring is SUM else max(out[cell], value)
    return out


def random_case(shape, present, seed=0, batch=3):
    rng = np.random.default_rng(seed)
    table = rng.random((batch,) + shape) * (rng.random((batch,) + shape) > 0.2)
    messages = [rng.random((batch, d)) if p else None for d, p in zip(shape, present)]
    return table, messages


KEEPS = [
    ((3,), (True,), 0),
    ((3,), (True,), None),
    ((2, 3), (False, True), 0),
    ((2, 3), (True, False), 1),
    ((2, 3), (True, True), (0, 1)),
    ((2, 3), (True, True), (1, 0)),
    ((2, 3), (True, True), None),
    ((2, 3), (False, False), 1),
    ((2, 3, 4), (True, False, True), 1),
    ((2, 3, 4), (True, True, False), (2, 0)),
    ((2, 3, 4), (True, True, True), None),
]


@pytest.mark.parametrize("semiring", [SUM, MAX], ids=["sum", "max"])
@pytest.mark.parametrize("shape, present, keep", KEEPS)
def test_contract_equals_an_explicit_loop(shape, present, keep, semiring):
    table, messages = random_case(shape, present)
    expected = reference(table, messages, keep, semiring)
    np.testing.assert_allclose(contract(table, messages, keep, semiring), expected, atol=1e-12)


@pytest.mark.parametrize("semiring", [SUM, MAX], ids=["sum", "max"])
def test_pairwise_message_path_equals_the_general_path_on_a_large_batch(semiring):
    """The compiled pairwise loop (one message, other axis kept) against the same call with the
    message given as a full array on a length-one extra axis, which takes the einsum path."""
    table, messages = random_case((4, 5), (False, True), seed=1, batch=200)
    fast = contract(table, messages, 0, semiring)
    general = contract(table[..., None], messages + [np.ones((200, 1))], 0, semiring)
    np.testing.assert_allclose(fast, general, atol=1e-12)


@pytest.mark.parametrize("semiring", [SUM, MAX], ids=["sum", "max"])
@pytest.mark.parametrize("shape, present, keep", KEEPS)
def test_a_shared_table_equals_the_same_table_repeated_over_the_batch(shape, present, keep, semiring):
    """A table of batch 1 against messages of batch 4 (the BLAS / unbatched-einsum path) must equal
    the table repeated 4 times. 1e-12: the same products, summed in another order."""
    if not any(present):
        pytest.skip("with no message the batch size comes from the table")
    table, messages = random_case(shape, present, seed=2, batch=4)
    shared = table[:1]
    repeated = np.repeat(shared, 4, axis=0)
    np.testing.assert_allclose(contract(shared, messages, keep, semiring),
                               contract(repeated, messages, keep, semiring), atol=1e-12)


def test_contract_never_returns_a_view_of_the_table():
    table = np.ones((1, 2, 2))
    for semiring in (SUM, MAX):
        contract(table, [None, None], (0, 1), semiring)[...] = 5.0
    assert (table == 1.0).all()


def test_contract_refuses_a_wrong_number_of_messages():
    with pytest.raises(ValueError, match="one entry per factor axis"):
        contract(np.ones((1, 2, 2)), [None], 0)


def test_contract_refuses_a_message_of_the_wrong_shape():
    with pytest.raises(ValueError, match=r"expected \(1, 2\)"):
        contract(np.ones((1, 2, 2)), [None, np.ones((1, 3))], 0)


def test_a_cached_einsum_plan_that_disagrees_with_numpy_is_not_kept(monkeypatch):
    from aifgraph.factorgraph import kernel

    monkeypatch.setattr(kernel, "_EINSUM_PATHS", {})
    monkeypatch.setattr(kernel, "_bmm_einsum", lambda step, a, b: np.einsum(step, a, b) + 1.0)  # a wrong step
    rng = np.random.default_rng(0)
    operands = [rng.random((3, 4)), rng.random((4, 5)), rng.random((5, 2))]
    expected = np.einsum("ab,bc,cd->ad", *operands, optimize="greedy")
    for _ in range(3):  # the first call plans, the later ones run the plan kept
        assert np.array_equal(kernel._einsum("ab,bc,cd->ad", operands), expected)
    assert all(steps is None for _, steps in kernel._EINSUM_PATHS.values())
