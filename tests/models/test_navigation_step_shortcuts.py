"""The tracking step's shortcuts against the dense computations they stand for: the self-loops kept from the
columns learning changes, the door evidence read from them, the one-state posterior, the belief margin."""

from dataclasses import replace

import numpy as np
import pytest

from aifgraph.envs import RoomsEnv
from aifgraph.envs.generate import random_world
from aifgraph.envs.layout import parse_layout
from aifgraph.models.navigation.agent import NavigationAgent
from aifgraph.models.navigation.config import IMPROVED
from aifgraph.models.navigation.localisation import (LOG, belief_margin, confidently_at_pose, evidence,
                                                     one_state_posterior, posterior, tracking_prior, UNKNOWN_DOOR)
from aifgraph.models.navigation.model import MOVES, STAY, one_hot
from aifgraph.models.pomdp.maths import softmax


def episode(steps=120, seed=0):
    """An IMPROVED agent on a random 6x6 world: yields (agent, observation) before each step."""
    world = random_world(6, 6, 4, seed=seed)
    agent = NavigationAgent(IMPROVED, seed=seed)
    cell = world.rooms[0]
    for _ in range(steps):
        observation = {"colour": world.colour(cell), "doors": np.asarray(world.open_moves(cell))}
        yield agent, observation
        cell = world.move(cell, agent.step(observation))


def test_self_loops_kept_up_to_date_are_the_diagonal_of_the_dense_transitions():
    checked = 0
    for agent, _ in episode():
        if agent.model is None:
            continue
        model = agent.model
        B = model.transition_tensor()
        every = np.arange(model.num_states)
        expected = B[every, every][:, list(MOVES)]
        np.testing.assert_array_equal(model.blocked_probabilities(), expected)
        checked += 1
    assert checked > 100


def test_door_evidence_is_the_product_over_doors_read_from_the_dense_transitions():
    noise = IMPROVED.door_noise
    for agent, observation in episode(60, seed=1):
        if agent.model is None:
            continue
        model = agent.model
        B = model.transition_tensor()
        every = np.arange(model.num_states)
        open_probability = np.where(model.visited[:, None], 1.0 - B[every, every][:, list(MOVES)], UNKNOWN_DOOR)
        read_open = noise + (1 - 2 * noise) * open_probability
        doors = observation["doors"].astype(bool)
        expected = model.likelihood_of_colour(observation["colour"]) * np.prod(
            np.where(doors, read_open, 1 - read_open), axis=1)
        np.testing.assert_allclose(evidence(model, observation["colour"], doors, IMPROVED), expected,
                                   rtol=1e-14, atol=0)


def dense_tracking_posterior(model, colour_likelihood, prior, pose, floor):
    """``softmax(ln A_o[o] + ln A_p[pose] + ln prior)`` with the dense ``A_p``, pruned and renormalised."""
    pose_row = model.pose_tensor()[model.pose_index(pose)]
    belief = softmax(LOG.log(prior) + LOG.log(colour_likelihood) + LOG.log(pose_row))
    belief = np.where(belief >= floor, belief, 0.0)
    return belief / belief.sum()


def test_one_state_posterior_is_exactly_the_dense_posterior_when_it_answers():
    answered = 0
    for agent, _ in episode(80, seed=2):
        if agent.model is None or agent.pose is None:
            continue
        model = agent.model
        state = model.state_at(agent.pose)
        for action in range(5):
            prior = model.predict(agent.belief, action)
            for colour in model.colours:
                likelihood = model.likelihood_of_colour(colour)
                shortcut = one_state_posterior(model, likelihood, prior, agent.pose, IMPROVED)
                dense = dense_tracking_posterior(model, likelihood, prior, agent.pose, IMPROVED.support_floor)
                if shortcut is not None:
                    answered += 1
                    np.testing.assert_array_equal(shortcut, dense)
                    assert np.array_equal(shortcut, one_hot(state, model.num_states))
    assert answered > 100


def test_one_state_posterior_declines_when_the_prior_leaves_the_state_at_the_pose():
    agents = [agent for agent, _ in episode(30, seed=3)]
    agent = agents[-1]
    model = agent.model
    state = model.state_at(agent.pose)
    other = (state + 1) % model.num_states
    prior = one_hot(other, model.num_states)  # nothing predicted at the pose: the floors decide
    likelihood = model.likelihood_of_colour(model.colours[0])
    assert one_state_posterior(model, likelihood, prior, agent.pose, IMPROVED) is None


@pytest.mark.parametrize("belief", [np.array([0.2, 0.5, 0.3]), np.array([0.4, 0.4, 0.2]), np.array([0.0, 1.0]),
                                    np.array([1.0, 0.0, 0.0, 0.0]), np.array([0.1, 0.2, 0.3, 0.4])])
def test_belief_margin_is_the_largest_minus_the_second_largest(belief):
    ordered = np.sort(belief)
    assert belief_margin(belief) == ordered[-1] - ordered[-2]


@pytest.mark.parametrize("config_name", ["IMPROVED", "ROBUST"])
def test_a_step_proved_confident_at_its_pose_is_one_the_dense_posterior_tracks(config_name):
    """Wherever ``confidently_at_pose`` answers True, the dense posterior of ``_localise`` is confident with its
    largest entry on the pose's state; it answers True on most tracking steps (it is not vacuous); a
    kidnapping (to the room farthest away, at step 60) gives steps where it must not."""
    from aifgraph.models.navigation import config as configs

    config = getattr(configs, config_name)
    checks = {"proved": 0, "tracking": 0}

    class Checked(NavigationAgent):
        def _localise(self, previous, colour, open_moves, action, did_move):
            if self.pose is not None and self.model.pose_index(self.pose) is not None:
                model = self.model
                belief = posterior(evidence(model, colour, open_moves, config),
                                   tracking_prior(model, previous, action, self.pose, config), config)
                state = int(np.argmax(belief))
                dense = belief_margin(belief) >= config.confidence_margin and state == model.state_at(self.pose)
                proved = confidently_at_pose(model, previous, colour, open_moves, action, self.pose, config)
                assert dense or not proved
                checks["proved"] += proved
                checks["tracking"] += dense
            super()._localise(previous, colour, open_moves, action, did_move)

    world = random_world(8, 8, 16, seed=2)
    start = world.rooms[0]
    env = RoomsEnv(world, kidnap={"step": 60, "to": world.rooms[-1]})
    observation, info = env.reset(options={"start": start})
    agent = Checked(config, seed=2)
    for _ in range(150):
        observation, _, _, _, info = env.step(agent.step({**observation, "moved": info["moved"]}))
    assert checks["proved"] >= 0.9 * checks["tracking"] > 50



def test_the_bound_of_a_confident_step_puts_the_displacement_prior_on_the_visited_rooms_only():
    """``confidently_at_pose`` bounds the dense tracking posterior with the displacement prior as it is,
    ``kappa / n_v`` on each of the ``n_v`` visited rooms and nothing on the imagined ones (here more than
    twice as many). Hand-worked case: one colour everywhere and no door sense, so that every room's evidence
    is the same and the dense posterior is the prior, ``1 - kappa + kappa / n_v`` on the pose's room and
    ``kappa / n_v`` on each other visited room: margin ``1 - kappa``. Swept across the ``kappa`` at which that
    margin falls below ``confidence_margin``, the bound never answers True where the dense posterior is not
    confident. Spread over every state, the prior would leave too little on the rival rooms and it would."""
    env = RoomsEnv(parse_layout("0 0 0 0\n0 0 0 0\n0 0 0 0\n0 0 0 0"))
    observation, info = env.reset(options={"start": (1, 1)})
    agent = NavigationAgent(IMPROVED, seed=0)
    for _ in range(4):
        observation, _, _, _, info = env.step(agent.step({**observation, "moved": info["moved"]}))
    model, pose = agent.model, agent.pose
    state = model.state_at(pose)
    assert agent.status == "tracking" and model.num_states > 2 * np.count_nonzero(model.visited)
    previous = one_hot(state, model.num_states)
    answers = set()
    for kappa in np.linspace(0.01, 0.6, 60):
        config = replace(IMPROVED, door_sense=False, displacement_weight=float(kappa))
        belief = posterior(evidence(model, 0, None, config), tracking_prior(model, previous, STAY, pose, config),
                           config)
        assert int(np.argmax(belief)) == state
        assert belief_margin(belief) == pytest.approx(1.0 - kappa, abs=1e-12)  # floors of 1e-16, well below
        dense = belief_margin(belief) >= config.confidence_margin
        proved = confidently_at_pose(model, previous, 0, None, STAY, pose, config)
        assert dense or not proved, kappa
        answers.add((dense, proved))
    assert {(True, True), (False, False)} <= answers  # the sweep crosses the boundary, the bound not vacuous
