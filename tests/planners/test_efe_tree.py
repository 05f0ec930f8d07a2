"""The tree search: depth, useless sequences, budget, and equality with enumeration when nothing is pruned."""

import itertools

import numpy as np

from aifgraph.planners import TreeSearchPlanner

from toy_planning_models import REVERSE, STAY, loop_neg_efe, random_model


def useful_sequences(depth):
    """Every move sequence without an immediate reverse, padded with STAY, plus all-STAY."""
    out = [(STAY,) * depth]
    for d in range(1, depth + 1):
        for moves in itertools.product(range(4), repeat=d):
            if all(b != REVERSE[a] for a, b in zip(moves, moves[1:])):
                out.append(moves + (STAY,) * (depth - d))
    return out


def test_with_no_pruning_the_tree_scores_every_useful_sequence_as_enumeration_does():
    model, rng = random_model(4, m=5)
    belief = rng.dirichlet(np.ones(5))
    planner = TreeSearchPlanner(depth=4, node_budget=10_000, prune_margin=1e9, blocked_tolerance=0.0)
    neg_efe, firsts, sequences, used = planner.search(model, belief, np.ones(5, dtype=bool))
    expected = {s: v for s, v in zip(useful_sequences(4), loop_neg_efe(model, belief, useful_sequences(4)))}
    found = {tuple(s): v for s, v in zip(sequences, neg_efe)}
    assert set(found) == set(expected)
    for s, v in expected.items():
        assert abs(found[s] - v) < 1e-12
    assert used == len(expected) - 1  # each move prefix predicted once; all-STAY needs no prediction


def test_the_tree_reaches_at_least_depth_six_and_never_moves_back():
    model, rng = random_model(5)
    belief = rng.dirichlet(np.ones(6))
    planner = TreeSearchPlanner(depth=8, node_budget=4096)
    _, _, sequences, used = planner.search(model, belief, np.ones(5, dtype=bool))
    assert (sequences[:, 5] != STAY).any()
    assert (sequences[:, 7] != STAY).any()
    for s in sequences:
        moves = [a for a in s if a != STAY]
        assert list(s[: len(moves)]) == moves
        assert all(b != REVERSE[a] for a, b in zip(moves, moves[1:]))
    assert used <= 4096


def test_the_node_budget_bounds_the_work():
    model, rng = random_model(6)
    belief = rng.dirichlet(np.ones(6))
    _, _, _, used = TreeSearchPlanner(depth=10, node_budget=300).search(model, belief, np.ones(5, dtype=bool))
    assert used <= 300


def test_a_move_the_model_predicts_blocked_is_not_expanded():
    model, rng = random_model(7)
    model.B[:, :, 0] = np.eye(6)  # LEFT never moves
    model._transposed[0] = np.eye(6)
    belief = rng.dirichlet(np.ones(6))
    _, firsts, sequences, _ = TreeSearchPlanner(depth=4).search(model, belief, np.ones(5, dtype=bool))
    assert not (sequences == 0).any()
