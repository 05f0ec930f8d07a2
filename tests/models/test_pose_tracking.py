"""The pose tracker (`models.navigation.pose_tracking`) against brute-force enumeration, and the agent on it.

The brute force enumerates every pose trajectory the generative model allows (the module docstring's
pose model, written out here again), and for each one enumerates each unknown of the map: the true colour
of every pose and whether every door is open, multiplying the probability of every sighting and every door
reading. Nothing of the tracker's incremental scoring is used.
"""

from __future__ import annotations

import numpy as np
import pytest

from aifgraph.envs import RoomsEnv, Uncertainty, World
from aifgraph.experiments.agents import AgentOptions, load_world, run
from aifgraph.experiments.summary import PAPER_WORLDS
from aifgraph.models.navigation.agent import NavigationAgent
from aifgraph.models.navigation.config import IMPROVED, ROBUST
from aifgraph.models.navigation.model import MOVES, STAY, moved
from aifgraph.models.navigation.pose_tracking import NoiseBeliefs, PoseRecord, PoseTracker, WindowStep, edge

CORRIDOR = World(np.array([[0, 1, 0]]), name="corridor")
"""Three rooms in a row, the two ends of one colour."""
BELIEFS = NoiseBeliefs(slip=0.2, colour_noise=0.1, door_noise=0.1, max_slips=99)
N_COLOURS = 2


def corridor_steps(seed: int, n: int) -> tuple[tuple, list[WindowStep]]:
    """``n`` steps of a random walk (open moves and STAY) in the noisy corridor: the start's door sense and
    colour, and the steps."""
    env = RoomsEnv(CORRIDOR, uncertainty=Uncertainty(slip=0.2, colour_noise=0.1, door_noise=0.1))
    rng = np.random.default_rng(seed)
    observation, _ = env.reset(seed=seed, options={"start": (0, 1)})
    first = (observation["colour"], tuple(bool(d) for d in observation["doors"]))
    steps = []
    for _ in range(n):
        options = [m for m in MOVES if observation["doors"][m]] + [STAY]
        action = int(rng.choice(options))
        observation, _, _, _, info = env.step(action)
        steps.append(WindowStep(action, bool(info["moved"]), int(observation["colour"]),
                                tuple(bool(d) for d in observation["doors"])))
    return first, steps


def brute_force(anchor, anchor_sight, steps) -> dict:
    """``{trajectory: posterior probability}`` by enumeration (module docstring)."""
    eps_c, eps_d, rho, slip = BELIEFS.colour_noise, BELIEFS.door_noise, BELIEFS.door_prior, BELIEFS.slip
    trajectories = {(): 1.0}
    for k, step in enumerate(steps):
        doors = anchor_sight[1] if k == 0 else steps[k - 1].doors
        grown = {}
        for poses, p in trajectories.items():
            here = poses[-1] if poses else anchor
            if step.action == STAY or not step.moved:
                grown[poses + (here,)] = p
                continue
            n_open = sum(doors)
            for carried in MOVES:
                if carried == step.action:
                    weight = 1 - slip
                elif doors[carried]:
                    weight = slip / n_open
                else:
                    continue
                grown[poses + (moved(here, carried),)] = p * weight
        trajectories = grown
    joint = {}
    for poses, prior in trajectories.items():
        sightings, readings, crossed = {}, {}, set()
        everything = [(anchor, anchor_sight[0], anchor_sight[1])] + [(x, s.colour, s.doors) for x, s in zip(poses, steps)]
        for x, colour, doors in everything:
            sightings.setdefault(x, []).append(colour)
            for m in MOVES:
                readings.setdefault(edge(x, m), []).append(doors[m])
        for a, b in zip((anchor,) + poses[:-1], poses):
            if a != b:
                crossed.add(tuple(sorted((a, b))))
        likelihood = 1.0
        for seen in sightings.values():
            likelihood *= sum(np.prod([1 - eps_c if c == z else eps_c / (N_COLOURS - 1) for c in seen]) / N_COLOURS
                              for z in range(N_COLOURS))
        for key, read in readings.items():
            total = 0.0
            for is_open in (True, False):
                if key in crossed and not is_open:
                    continue
                total += (rho if is_open else 1 - rho) * np.prod([1 - eps_d if r == is_open else eps_d for r in read])
            likelihood *= total
        for key in crossed - set(readings):
            likelihood *= rho
        joint[poses] = prior * likelihood
    total = sum(joint.values())
    return {poses: p / total for poses, p in joint.items()}


def exact_tracker(anchor, anchor_sight) -> PoseTracker:
    record = PoseRecord()
    first = WindowStep(STAY, False, anchor_sight[0], anchor_sight[1])
    record.add(anchor, first, None)
    return PoseTracker(anchor, anchor_sight[1], BELIEFS, record, max_window=10**6,
                       max_hypotheses=10**6, prune_ratio=0.0)


@pytest.mark.parametrize("seed", range(12))
def test_tracker_posterior_equals_brute_force_on_a_noisy_corridor(seed):
    anchor_sight, steps = corridor_steps(seed, 6)
    tracker = exact_tracker((0, 0), anchor_sight)
    committed = []
    for k, step in enumerate(steps):
        tracker.add(step, N_COLOURS)
        committed += [pose for _, pose in tracker.commit()]
        expected = brute_force((0, 0), anchor_sight, steps[:k + 1])
        got = {tuple(committed) + h.poses: p for h, p in zip(tracker.hypotheses, tracker.probabilities())}
        assert set(got) == {poses for poses, p in expected.items() if p > 0}
        for poses, p in got.items():
            assert p == pytest.approx(expected[poses], rel=1e-9, abs=1e-15)
        # the pose belief at the last step is the marginal of the trajectory posterior
        marginal = {}
        for poses, p in expected.items():
            marginal[poses[-1]] = marginal.get(poses[-1], 0.0) + p
        belief = tracker.pose_belief()
        assert set(belief) <= set(marginal)
        for pose, p in marginal.items():
            assert belief.get(pose, 0.0) == pytest.approx(p, rel=1e-9, abs=1e-15)


def test_commit_keeps_the_steps_every_trajectory_agrees_on():
    """A move from an end room can only go one way: committed at once; one from the middle cannot be."""
    sight = (0, (False, True, False, False))  # the left end: only RIGHT is open
    tracker = exact_tracker((0, 0), sight)
    tracker.add(WindowStep(1, True, 1, (True, True, False, False)), N_COLOURS)
    assert [pose for _, pose in tracker.commit()] == [(0, 1)]
    tracker.add(WindowStep(1, True, 0, (True, False, False, False)), N_COLOURS)
    assert tracker.commit() == []  # from the middle a slip could have gone LEFT
    assert tracker.pose_belief()[(0, 2)] > 0.5
    assert set(tracker.pose_belief()) == {(0, 2), (0, 0)}


def noisy_run(config, seed: int, steps: int = 25):
    env = RoomsEnv(CORRIDOR, uncertainty=Uncertainty(slip=0.2, colour_noise=0.1))
    agent = NavigationAgent(config, seed=seed)
    observation, info = env.reset(seed=seed, options={"start": (0, 1)})
    out = []
    for _ in range(steps):
        action = agent.step({**observation, "moved": info["moved"]})
        out.append((action, agent.pose, agent.status, agent.model.num_states))
        observation, _, _, _, info = env.step(action)
    return agent, out


def test_seeded_noisy_runs_are_bit_identical():
    first, second = noisy_run(ROBUST, 3), noisy_run(ROBUST, 3)
    assert first[1] == second[1]
    assert np.array_equal(first[0].model.transition_tensor(), second[0].model.transition_tensor())


@pytest.mark.parametrize("world", PAPER_WORLDS)
def test_noiseless_robust_agent_keeps_the_improved_agents_run(world):
    """In a world without noise the tracked pose is the dead-reckoned one and no door contradicts the map:
    ROBUST takes IMPROVED's actions and learns its map, step for step, until the structure is learned."""
    runs = []
    for agent in ("ours", "ours_robust"):
        outcome = run(load_world(world), agent, seed=2)
        runs.append(([step["action"] for step in outcome.steps], outcome.summary["steps_structure"],
                     outcome.agent.model.transition_tensor()))
    assert runs[0][1] is not None
    assert runs[0][0] == runs[1][0] and runs[0][1] == runs[1][1]
    assert np.array_equal(runs[0][2], runs[1][2])


def test_a_slip_into_staying_teaches_no_wall():
    """The move felt not to move (a slip): IMPROVED learns a wall at an open door, ROBUST does not."""
    for config, wall_learnt in ((IMPROVED, True), (ROBUST, False)):
        agent = NavigationAgent(config, seed=0)
        doors = (True, True, False, False)
        agent.step({"colour": 1, "doors": doors, "moved": False})
        agent.replace_action(1)
        agent.step({"colour": 1, "doors": doors, "moved": False})  # RIGHT, but still in the same room
        state = agent.model.state_at((0, 0))
        assert agent.pose == (0, 0)
        assert (agent.model.transition_tensor()[state, state, 1] > 0.5) == wall_learnt


def walk(agent, script):
    """Feed ``agent`` the corridor's observations along ``script``: ``[(action taken before, room col, doors)]``."""
    for action, col, doors in script:
        if action is not None:
            agent.replace_action(action)
        agent.step({"colour": int(CORRIDOR.colours[0, col]), "doors": doors, "moved": action not in (None, STAY)})


def test_a_door_that_closes_is_forgotten_at_once_with_door_forgetting():
    """Walk the corridor back and forth, then the door between the middle and the right room is shut: with
    ``door_forgetting`` (ROBUST) the first sight of it shut makes the move a wall (>= 0.6, the scoring's
    threshold); without (IMPROVED) the walks' counts keep the edge."""
    left, middle, right = (False, True, False, False), (True, True, False, False), (True, False, False, False)
    back_and_forth = [(None, 0, left)] + [(1, 1, middle), (1, 2, right), (0, 1, middle), (0, 0, left)] * 3
    for config, forgotten in ((IMPROVED, False), (ROBUST, True)):
        agent = NavigationAgent(config, seed=0)
        walk(agent, back_and_forth + [(1, 1, (True, False, False, False))])  # the door to the right is shut
        state = agent.model.state_at((0, 1))
        assert agent.pose == (0, 1)
        assert (agent.model.transition_tensor()[state, state, 1] >= 0.6) == forgotten


def test_a_door_that_opens_is_imagined_again_with_door_forgetting():
    """The reverse: a wall seen for a while, then the door open: ROBUST expects the move to lead through
    (IMPROVED's wall counts still outweigh the imagined room)."""
    left, middle_shut = (False, True, False, False), (True, False, False, False)
    script = [(None, 0, left), (1, 1, middle_shut), (0, 0, left), (1, 1, middle_shut), (0, 0, left),
              (1, 1, (True, True, False, False))]
    for config, through in ((IMPROVED, False), (ROBUST, True)):
        agent = NavigationAgent(config, seed=0)
        walk(agent, script)
        B, model = agent.model.transition_tensor(), agent.model
        assert (B[model.state_at((0, 2)), model.state_at((0, 1)), 1] >= 0.6) == through


def test_revised_states_stay_states_of_the_model():
    """Every step's believed state, revised or not, is a state of the final model (a revision that stops
    tracking mid-window once left states of the rolled-back model in the record)."""
    for world, seed in (("grid_4x4", 0), ("grid_4x4_alias", 3)):
        outcome = run(load_world(world), "ours_robust", seed=seed, options=AgentOptions(slip=0.2, colour_noise=0.05))
        agent = outcome.agent
        assert len(agent.believed_states) == outcome.summary["steps_run"] + 1
        assert max(agent.believed_states) < agent.model.num_states


def test_without_the_door_sense_a_bump_still_teaches_the_wall():
    from dataclasses import replace
    agent = NavigationAgent(replace(ROBUST, door_sense=False), seed=0)
    agent.step({"colour": 1, "moved": False})
    agent.replace_action(1)
    agent.step({"colour": 1, "moved": False})
    state = agent.model.state_at((0, 0))
    assert agent.model.transition_tensor()[state, state, 1] > 0.5
