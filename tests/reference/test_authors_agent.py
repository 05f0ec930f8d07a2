"""``PAPER`` against the authors' own agent, number for number, along every episode of theirs recorded in
``tests/reference/authors/*.npz`` (every world of the paper and a spiral, starts in corners, in dead ends and
at the T's base, fixed-point and MMP inference).

The numbers were computed by the authors' code (``tests/reference/authors/README.md`` says how; ``record.py``
there is the driver). The same actions are replayed through ``NavigationAgent(PAPER)`` (``inference="mmp"``
for the ``mmp_*`` files), and after every step its belief, ``B`` (the authors' ``pB`` normalised), ``A_o`` and
``A_p`` must equal theirs to 1e-9, and the policies' ``neg_efe`` to 2e-4 nats: their ``spm_MDP_G`` adds
``exp(-16)`` inside its logarithms and drops states below ``exp(-16)``, which moves a six-step sum over up
to 16 x 16 joint outcomes by ~1e-4 at most (measured: 5e-5), while every other step of the computation is
the same arithmetic. With MMP, each policy's free energy must equal theirs to 1e-9 and the policy posterior
to 1e-4 (the same ``spm_MDP_G`` floors, times ``gamma = 16``). The structure check must first hold at the
step theirs did.
"""

from dataclasses import replace
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from aifgraph.envs import named_world
from aifgraph.envs.layout import parse_layout
from aifgraph.envs.named_worlds import WORLD_NAMES
from aifgraph.experiments.episode import cell_to_state
from aifgraph.experiments.scoring import structure_learned
from aifgraph.models.navigation.agent import NavigationAgent
from aifgraph.models.navigation.config import PAPER
from aifgraph.models.navigation.planning import local_view
from aifgraph.planners import PrefixTree, corner_policies, policy_neg_efe

FIXTURES = Path(__file__).parent / "authors"
CASES = sorted(path.name for path in FIXTURES.glob("*.npz"))
"""Every recorded episode: the authors' free runs (``WORLD_START_seedS.npz``; the first three from (0, 0),
named ``WORLD_seed0``), and ``mmp_grid_t_maze_alias_seed7_replayed``: the first 50 actions of one of our
``PAPER`` MMP runs that fails (seed 7 from (3, 2)), replayed through their code: theirs does not learn the
structure either (``steps_structure`` -1)."""
MMP_CASES = [case for case in CASES if case.startswith("mmp_")]


def world_of(rooms: np.ndarray):
    """The world of the layout ``rooms`` (colour per cell, -1 void): the paper's world of that layout, else
    the layout itself (the spiral)."""
    for name in WORLD_NAMES:
        world = named_world(name)
        if world.shape == rooms.shape and all(world.colour((r, c)) == rooms[r, c] for r in range(rooms.shape[0])
                                              for c in range(rooms.shape[1]) if rooms[r, c] >= 0) \
                and all(world.is_room((r, c)) == (rooms[r, c] >= 0) for r in range(rooms.shape[0])
                        for c in range(rooms.shape[1])):
            return world
    return parse_layout("\n".join(" ".join("#" if v < 0 else str(v) for v in row) for row in rooms.tolist()))


@cache
def reference_of(case):
    """The fixture's arrays, loaded once per session."""
    return dict(np.load(FIXTURES / case))


def replay(case):
    """Yield ``(t, agent, reference, world, start)`` after each step of the authors' episode replayed through
    PAPER."""
    reference = reference_of(case)
    world = world_of(reference["rooms"])
    inference = "mmp" if case.startswith("mmp_") else "fpi"
    agent = NavigationAgent(replace(PAPER, inference=inference), seed=0)
    start = tuple(int(v) for v in reference["start"]) if "start" in reference else (0, 0)
    cell = start
    actions = reference["actions"]
    for t in range(actions.size + 1):
        agent.step({"colour": world.colour(cell), "doors": world.open_moves(cell)})
        yield t, agent, reference, world, start
        if t < actions.size:
            agent.replace_action(int(actions[t]))
            cell = world.move(cell, int(actions[t]))


@pytest.mark.parametrize("case", CASES)
def test_belief_and_every_learnt_table_equal_the_authors_after_every_step(case):
    for t, agent, reference, _, _ in replay(case):
        model = agent.model
        pB = reference[f"pB_{t}"]
        B = pB / pB.sum(axis=0, keepdims=True)
        assert model.num_states == pB.shape[0], t
        np.testing.assert_allclose(agent.belief, reference[f"q_{t}"], atol=1e-9, err_msg=f"q at step {t}")
        np.testing.assert_allclose(model.transition_tensor()[:, :, :4], B, atol=1e-9, err_msg=f"B at step {t}")
        np.testing.assert_allclose(model.colour_table(), reference[f"A0_{t}"], atol=1e-9, err_msg=f"A_o at step {t}")
        np.testing.assert_allclose(model.pose_tensor(), reference[f"A1_{t}"], atol=1e-9, err_msg=f"A_p at step {t}")
        assert np.array_equal(model.transition_tensor()[:, :, 4], np.eye(model.num_states))


@pytest.mark.parametrize("case", CASES)
def test_policy_scores_equal_the_authors_at_every_step(case):
    policies = np.asarray(corner_policies(PAPER.lookahead))
    tree = PrefixTree.from_policies(policies)
    for t, agent, reference, _, _ in replay(case):
        if f"G_{t}" not in reference:
            continue
        view, states = local_view(agent.model, agent.belief, PAPER.lookahead, agent.score_terms())
        ours = dict(zip(map(tuple, policies.reshape(len(policies), -1).tolist()),
                        policy_neg_efe(view, agent.belief[states], tree)))
        theirs = dict(zip(map(tuple, reference["policies"].tolist()), reference[f"G_{t}"]))
        assert ours.keys() == theirs.keys()
        worst = max(abs(ours[k] - theirs[k]) for k in ours)
        assert worst < 2e-4, (t, worst)


@pytest.mark.parametrize("case", MMP_CASES)
def test_mmp_free_energies_and_policy_posterior_equal_the_authors(case):
    policies = np.asarray(corner_policies(PAPER.lookahead)).reshape(-1, PAPER.lookahead)
    for t, agent, reference, _, _ in replay(case):
        order = {p: i for i, p in enumerate(map(tuple, policies.tolist()))}
        theirs = [order[p] for p in map(tuple, reference["policies"].tolist())]
        np.testing.assert_allclose(agent.policy_free_energy[theirs], reference[f"F_{t}"], atol=1e-9, err_msg=f"F at {t}")
        if f"qpi_{t}" in reference:
            np.testing.assert_allclose(agent.last_plan.policy_posterior[theirs], reference[f"qpi_{t}"], atol=1e-4,
                                       err_msg=f"q(pi) at step {t}")


@pytest.mark.parametrize("case", CASES)
def test_the_structure_is_first_learned_at_the_authors_step(case):
    learned = -1
    for t, agent, reference, world, start in replay(case):
        mapping = cell_to_state(agent, world, start)
        if (mapping >= 0).all() and structure_learned(agent.model.transition_tensor(), mapping, world.successors):
            learned = t
            break
    assert learned == int(reference["steps_structure"])
