"""``GrowableArray``: growth keeps contents, fills the new entries, and amortises reallocation."""

import copy
import pickle

import numpy as np
import pytest

from aifgraph.factorgraph import GrowableArray


def test_growth_keeps_the_existing_entries_and_fills_the_new_ones():
    values = np.arange(6.0).reshape(2, 3)
    grown = GrowableArray(values)
    grown.grow(1, 2, fill=7.0)
    np.testing.assert_array_equal(grown.array, [[0, 1, 2, 7, 7], [3, 4, 5, 7, 7]])
    assert grown.shape == (2, 5)


def test_array_fill_is_broadcast_over_the_new_slab():
    grown = GrowableArray(np.zeros((2, 2)))
    grown.grow(0, 1, fill=np.array([[1.0, 2.0]]))
    np.testing.assert_array_equal(grown.array, [[0, 0], [0, 0], [1, 2]])


def test_the_constructor_copies_its_input():
    values = np.ones(3)
    grown = GrowableArray(values)
    values[0] = 5.0
    assert grown.array[0] == 1.0


def test_array_is_a_writable_view():
    grown = GrowableArray(np.zeros(3))
    grown.array[1] = 4.0
    assert grown.array[1] == 4.0


def test_capacity_at_least_doubles_when_full_so_growth_is_amortised():
    grown = GrowableArray(np.zeros((4, 2)))
    grown.grow(0, 1)
    assert grown.capacity[0] >= 8
    reallocations, capacity = 0, grown.capacity[0]
    for _ in range(1000):
        grown.grow(0, 1)
        if grown.capacity[0] != capacity:
            reallocations, capacity = reallocations + 1, grown.capacity[0]
    assert reallocations <= 8, "1005 rows from 8 need at most 7 doublings"


def test_growth_within_capacity_writes_into_the_same_memory():
    grown = GrowableArray(np.zeros(4))
    grown.grow(0, 1)
    before = grown.array
    grown.grow(0, 1)
    assert np.shares_memory(before, grown.array)


def test_growth_on_a_missing_axis_is_refused():
    with pytest.raises(ValueError, match="axis must be in"):
        GrowableArray(np.zeros((2, 2))).grow(2, 1)


@pytest.mark.parametrize("clone", [copy.deepcopy, lambda a: pickle.loads(pickle.dumps(a))])
def test_a_copy_stays_a_view_of_its_own_buffer(clone):
    """Copied whole (``copy.deepcopy``, pickling), the array and its buffer stay one: a write through the
    copy's ``array`` survives its next growth, and the original is not touched."""
    original = GrowableArray(np.arange(3.0))
    original.grow(0, 1, 9.0)  # capacity 6, shape 4: room to grow in place
    copied = clone(original)
    copied.array[0] = -1.0
    copied.grow(0, 1, 7.0)
    np.testing.assert_array_equal(copied.array, [-1.0, 1.0, 2.0, 9.0, 7.0])
    np.testing.assert_array_equal(original.array, [0.0, 1.0, 2.0, 9.0])


def test_a_transposed_array_is_copied_in_c_order():
    """Tables read from libDAI files arrive transposed; the flat layout copies C-ordered tables whole."""
    values = np.arange(6.0).reshape(2, 3).T
    array = GrowableArray(values)
    assert array.array.flags.c_contiguous
    np.testing.assert_array_equal(array.array, values)
