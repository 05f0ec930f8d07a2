"""``PAPER`` against the authors' own agent, number for number, along two of its exploration episodes.

The numbers in ``tests/reference/authors/*.npz`` were computed by the authors' code (its README there says
how). The same actions are replayed through ``NavigationAgent(PAPER)``, and after every step its belief,
``B`` (the authors' ``pB`` normalised), ``A_o`` and ``A_p`` must equal theirs to 1e-9, and the policies'
``neg_efe`` to 2e-4 nats: their ``spm_MDP_G`` adds ``exp(-16)`` inside its logarithms and drops states below
``exp(-16)``, which moves a six-step sum over up to 16 x 16 joint outcomes by ~1e-4 at most (measured: 5e-5),
while every other step of the computation is the same arithmetic. The structure check must first hold at the
step theirs did.
"""

from pathlib import Path

import numpy as np
import pytest

from envs import named_world
from experiments.episode import cell_to_state
from experiments.scoring import structure_learned
from envs.truth import true_transitions
from models.navigation.agent import NavigationAgent
from models.navigation.config import PAPER
from models.navigation.planning import local_view
from planners import PrefixTree, corner_policies, policy_neg_efe

FIXTURES = Path(__file__).parent / "authors"
CASES = {"grid_3x3": "grid_3x3_seed0.npz", "grid_4x4_alias": "grid_4x4_alias_seed0.npz"}


def replay(world_name):
    """Yield ``(t, agent, reference)`` after each step of the authors' episode replayed through PAPER."""
    reference = np.load(FIXTURES / CASES[world_name])
    world = named_world(world_name)
    rooms = reference["rooms"]
    assert all(world.colour((r, c)) == rooms[r, c] for r in range(rooms.shape[0]) for c in range(rooms.shape[1])
               if rooms[r, c] >= 0)
    agent = NavigationAgent(PAPER, seed=0)
    cell = (0, 0)
    actions = reference["actions"]
    for t in range(actions.size + 1):
        agent.step({"colour": world.colour(cell), "doors": world.open_moves(cell)})
        yield t, agent, reference, world
        if t < actions.size:
            agent.replace_action(int(actions[t]))
            cell = world.move(cell, int(actions[t]))


@pytest.mark.parametrize("world_name", CASES)
def test_belief_and_every_learnt_table_equal_the_authors_after_every_step(world_name):
    for t, agent, reference, _ in replay(world_name):
        model = agent.model
        pB = reference[f"pB_{t}"]
        B = pB / pB.sum(axis=0, keepdims=True)
        assert model.num_states == pB.shape[0], t
        np.testing.assert_allclose(agent.belief, reference[f"q_{t}"], atol=1e-9, err_msg=f"q at step {t}")
        np.testing.assert_allclose(model.transition_tensor()[:, :, :4], B, atol=1e-9, err_msg=f"B at step {t}")
        np.testing.assert_allclose(model.colour_table(), reference[f"A0_{t}"], atol=1e-9, err_msg=f"A_o at step {t}")
        np.testing.assert_allclose(model.pose_tensor(), reference[f"A1_{t}"], atol=1e-9, err_msg=f"A_p at step {t}")
        assert np.array_equal(model.transition_tensor()[:, :, 4], np.eye(model.num_states))


@pytest.mark.parametrize("world_name", CASES)
def test_policy_scores_equal_the_authors_at_every_step(world_name):
    policies = np.asarray(corner_policies(PAPER.lookahead))
    tree = PrefixTree.from_policies(policies)
    for t, agent, reference, _ in replay(world_name):
        if f"G_{t}" not in reference:
            continue
        view, states = local_view(agent.model, agent.belief, PAPER.lookahead, agent.score_terms())
        ours = dict(zip(map(tuple, policies.reshape(len(policies), -1).tolist()),
                        policy_neg_efe(view, agent.belief[states], tree)))
        theirs = dict(zip(map(tuple, reference["policies"].tolist()), reference[f"G_{t}"]))
        assert ours.keys() == theirs.keys()
        worst = max(abs(ours[k] - theirs[k]) for k in ours)
        assert worst < 2e-4, (t, worst)


@pytest.mark.parametrize("world_name", CASES)
def test_the_structure_is_first_learned_at_the_authors_step(world_name):
    learned = None
    for t, agent, reference, world in replay(world_name):
        B_true, _ = true_transitions(world)
        mapping = cell_to_state(agent, world, (0, 0))
        if (mapping >= 0).all() and structure_learned(agent.model.transition_tensor(), mapping, B_true):
            learned = t
            break
    assert learned == int(reference["steps_structure"])
