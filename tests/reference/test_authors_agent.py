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
step theirs did. The starts in a dead end (out, back, out, out) are the episodes where ``B`` at step 4 rests on
two float details of their code: the log floor on the joint likelihood of colour and pose, and which entries
of ``B`` equal ``1/(n - 1)`` exactly when the map grows.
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
"""Every recorded episode: the authors' free runs (``WORLD_RC_seedS.npz`` from row ``R``, column ``C``;
``WORLD_seed0.npz`` from (0, 0)), and ``mmp_grid_t_maze_alias_seed7_replayed``: the first 50 actions of one of
our ``PAPER`` MMP runs that fails (seed 7 from (3, 2)), replayed through their code: theirs does not learn the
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


@cache
def replayed(case):
    """What PAPER holds after each step of ``case`` (one replay per session, read by every test): ``(t,
    record)`` with ``num_states``, ``belief``, ``B`` (``transition_tensor``), ``A_o``, ``A_p``, ``neg_efe``
    (policy -> score, where the authors planned), ``F`` and ``q_pi`` (MMP; ``q_pi`` where they planned) and
    ``learned`` (the structure check holds)."""
    policies = np.asarray(corner_policies(PAPER.lookahead))
    tree = PrefixTree.from_policies(policies)
    keys = list(map(tuple, policies.reshape(len(policies), -1).tolist()))
    records = []
    for t, agent, reference, world, start in replay(case):
        model = agent.model
        record = {"num_states": model.num_states, "belief": agent.belief.copy(),
                  "B": np.array(model.transition_tensor()), "A_o": model.colour_table().copy(),
                  "A_p": model.pose_tensor().copy()}
        if f"G_{t}" in reference:
            view, states = local_view(model, agent.belief, PAPER.lookahead, agent.score_terms())
            record["neg_efe"] = dict(zip(keys, policy_neg_efe(view, agent.belief[states], tree)))
        if case in MMP_CASES:
            record["F"] = agent.policy_free_energy.copy()
            if f"qpi_{t}" in reference:
                record["q_pi"] = agent.last_plan.policy_posterior.copy()
        mapping = cell_to_state(agent, world, start)
        record["learned"] = bool((mapping >= 0).all()
                                 and structure_learned(model.transition_tensor(), mapping, world.successors))
        records.append((t, record))
    return records


def test_the_episodes_cover_every_paper_world_dead_end_starts_and_mmp():
    worlds = {case: world_of(reference_of(case)["rooms"]) for case in CASES}
    assert {world.name for world in worlds.values()} >= set(WORLD_NAMES) - {"grid_tolman_maze"}
    dead_ends = [case for case, world in worlds.items()
                 if sum(world.open_moves(tuple(int(v) for v in reference_of(case).get("start", (0, 0))))) == 1]
    assert len(dead_ends) >= 8 and len(MMP_CASES) >= 5 and len(CASES) >= 25


@pytest.mark.parametrize("case", CASES)
def test_belief_and_every_learnt_table_equal_the_authors_after_every_step(case):
    reference = reference_of(case)
    for t, ours in replayed(case):
        pB = reference[f"pB_{t}"]
        B = pB / pB.sum(axis=0, keepdims=True)
        assert ours["num_states"] == pB.shape[0], t
        np.testing.assert_allclose(ours["belief"], reference[f"q_{t}"], atol=1e-9, err_msg=f"q at step {t}")
        np.testing.assert_allclose(ours["B"][:, :, :4], B, atol=1e-9, err_msg=f"B at step {t}")
        np.testing.assert_allclose(ours["A_o"], reference[f"A0_{t}"], atol=1e-9, err_msg=f"A_o at step {t}")
        np.testing.assert_allclose(ours["A_p"], reference[f"A1_{t}"], atol=1e-9, err_msg=f"A_p at step {t}")
        assert np.array_equal(ours["B"][:, :, 4], np.eye(ours["num_states"]))


@pytest.mark.parametrize("case", CASES)
def test_belief_equals_the_authors_relatively_even_in_its_tiny_entries(case):
    """Entries of 1e-18 included, to 1e-12 relative (measured: 7e-15, the same arithmetic rounded in another
    order): they decide whether what is learnt from them moves an entry of ``pB`` by an ulp, and so which
    entries growth lowers (the floor on each modality's likelihood instead of the joint one halves them)."""
    reference = reference_of(case)
    for t, ours in replayed(case):
        np.testing.assert_allclose(ours["belief"], reference[f"q_{t}"], rtol=1e-12, atol=0, err_msg=f"q at step {t}")


@pytest.mark.parametrize("case", CASES)
def test_policy_scores_equal_the_authors_at_every_step(case):
    reference = reference_of(case)
    for t, ours in replayed(case):
        if f"G_{t}" not in reference:
            continue
        theirs = dict(zip(map(tuple, reference["policies"].tolist()), reference[f"G_{t}"]))
        assert ours["neg_efe"].keys() == theirs.keys()
        worst = max(abs(ours["neg_efe"][k] - theirs[k]) for k in theirs)
        assert worst < 2e-4, (t, worst)


@pytest.mark.parametrize("case", MMP_CASES)
def test_mmp_free_energies_and_policy_posterior_equal_the_authors(case):
    reference = reference_of(case)
    policies = np.asarray(corner_policies(PAPER.lookahead)).reshape(-1, PAPER.lookahead)
    order = {p: i for i, p in enumerate(map(tuple, policies.tolist()))}
    theirs = [order[p] for p in map(tuple, reference["policies"].tolist())]
    for t, ours in replayed(case):
        np.testing.assert_allclose(ours["F"][theirs], reference[f"F_{t}"], atol=1e-9, err_msg=f"F at step {t}")
        if f"qpi_{t}" in reference:
            np.testing.assert_allclose(ours["q_pi"][theirs], reference[f"qpi_{t}"], atol=1e-4,
                                       err_msg=f"q(pi) at step {t}")


@pytest.mark.parametrize("case", CASES)
def test_the_structure_is_first_learned_at_the_authors_step(case):
    learned = next((t for t, ours in replayed(case) if ours["learned"]), -1)
    assert learned == int(reference_of(case)["steps_structure"])
