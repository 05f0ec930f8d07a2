"""``PAPER``, the authors' agent: its first steps worked by hand, and each rule of ``docs/paper_agent.md``
section 2 against a dense re-derivation.

The seeded episode: ``NavigationAgent(PAPER, seed=2)`` on grid_3x3 from (0, 0) (colours ``0 1 2 / 5 4 3 /
6 7 8``) goes RIGHT, DOWN, DOWN: (0, 0) -> (0, 1) -> (1, 1) -> (2, 1).

Step 0, by hand. Colour 0 gives ``max(2, 0 + 1) = 2`` colour rows. State 0 is certain on colour 0 and pose 0,
state 1 is blank: ``A_o = A_p = [[1, 1/2], [0, 1/2]]``; every ``pB`` entry is 1/2. The belief is
``softmax(ln A_o[0] + ln A_p[0] + ln [1/2, 1/2]) = normalise([1/2, 1/8]) = [0.8, 0.2]``. Nothing is learnt.

Step 1, RIGHT to (0, 1), colour 1, which takes the blank state's pose row 1 (no row is added):

- prior ``B[:, :, RIGHT] q0 = [1/2, 1/2]``; ``A_o[1] = [0, 1/2]``, ``A_p[1] = [0, 1/2]``: the posterior is
  state 1 (state 0 gets only the ``1e-16`` log floors: ``q = [~3e-17, 1]``);
- the move: ``pB[:, :, RIGHT] += 10 q (x) q0``: column 0 ``[1/2, 1/2 + 8]``, column 1 ``[1/2, 1/2 + 2]``; the
  state changed, so the reverse ``pB[:, :, LEFT] += 7 q0 (x) q``: column 1 ``[1/2 + 5.6, 1/2 + 1.4]``;
- the posterior again (still state 1); ``A_o`` and ``A_p`` column 1 become ``normalise([1/2, 1/2] + 2 [0, 1])
  = [1/6, 5/6]``;
- the surroundings of (0, 1), in action order. LEFT: (0, 0) has an index, nothing. RIGHT: (0, 2) is new,
  state 2 (``c = 1/3``: every new ``pB`` entry 1/3); pose row 2 gives states 0 and 1 ``1/(2 * 3) = 1/6``.
  Its posterior from the pose alone, prior ``B[:, :, RIGHT] q = [1/6, 5/6]`` (column 1 normalised) and
  ``1/3`` for the new state: ``normalise([1/6 * 1/6, 1/6 * 5/6, 1 * 1/3]) = [1/18, 5/18, 12/18]``. Learnt
  ``pB[:, 1, RIGHT] += 5 [1/18, 5/18, 12/18]`` -> ``[0.5 + 5/18, 2.5 + 25/18, 1/3 + 60/18]`` and the
  reverse ``pB[1, :, LEFT] += 3 [1/18, 5/18, 12/18]`` -> ``pB[1, 1, LEFT] = 1.9 + 15/18``. UP: a wall,
  ``pB[1, 1, UP] += 10``. DOWN: (1, 1) is new, state 3 (``c = 1/4``), pose row 3 gives the others ``1/8``;
  prior ``B[:, 1, RIGHT]`` = column ``[0.5 + 5/18, 2.5 + 25/18, 1/3 + 60/18] / (25/3)`` and 1/4 for the
  new state; its posterior ``normalise([1/8 * 0.09333, 1/8 * 0.46667, 1/8 * 0.44, 1/4])``; ``pB[:, 1, DOWN]
  += 5 x`` that, ``pB[1, :, UP] += 3 x`` it (so ``pB[1, 1, UP] = 10.5 + 3 * 0.15556``).

Steps 2 and 3 follow the same rules; they are checked against :class:`DenseRules`, the rules of
``docs/paper_agent.md`` section 2 written out densely and independently of the model's implicit prior.
"""

import numpy as np

from aifgraph.envs import named_world
from aifgraph.models.navigation.agent import NavigationAgent
from aifgraph.models.navigation.config import PAPER
from aifgraph.models.navigation.model import DOWN, LEFT, MOVES, REVERSE, RIGHT, STAY, UP, moved

FLOOR = 1e-16


def softmax_log(*terms):
    log = sum(np.log(t + FLOOR) for t in terms)
    q = np.exp(log - log.max())
    return q / q.sum()


class DenseRules:
    """The authors' rules on dense arrays: ``pB (n, n, 5)``, ``A0 (rows, n)``, ``A1 (poses, n)``, the
    authors' ``A`` tables as their code holds them."""

    def __init__(self, colour):
        rows = max(2, colour + 1)
        self.pB = np.full((2, 2, 5), 0.5)
        self.pB[:, :, STAY] = np.eye(2)
        self.A0 = np.full((rows, 2), 1 / rows)
        self.A0[:, 0] = 0
        self.A0[colour, 0] = 1
        self.A1 = np.array([[1, 0.5], [0, 0.5]])
        self.poses = [(0, 0)]
        self.pose = (0, 0)
        self.q = softmax_log(self.A0[colour] * self.A1[0], np.full(2, 0.5))

    def B(self):
        B = self.pB / self.pB.sum(axis=0, keepdims=True)
        B[:, :, STAY] = np.eye(self.n)
        return B

    @property
    def n(self):
        return self.pB.shape[0]

    def grow_state(self):
        n = self.n + 1
        pB = np.full((n, n, 5), 1 / n)
        pB[:-1, :-1] = self.pB
        self.pB = pB
        self.A0 = np.hstack([self.A0, np.full((self.A0.shape[0], 1), 1 / self.A0.shape[0])])
        self.A1 = np.hstack([self.A1, np.zeros((self.A1.shape[0], 1))])
        self.q = np.append(self.q, 0)

    def index_pose(self, pose):
        if pose in self.poses:
            return self.poses.index(pose)
        self.poses.append(pose)
        if len(self.poses) > self.A1.shape[0]:
            rows = self.A1.shape[0] + 1
            self.A1 = np.vstack([self.A1, np.full((1, self.n), 1 / (2 * rows))])
        return len(self.poses) - 1

    def learn(self, next_belief, prev_belief, action, lr):
        self.pB[:, :, action] += lr * np.outer(next_belief, prev_belief)

    def step(self, colour, doors, action):
        previous = self.q.copy()
        self.pose = moved(self.pose, action)
        if colour >= self.A0.shape[0]:
            rows = colour + 1
            self.A0 = np.vstack([self.A0, np.full((rows - self.A0.shape[0], self.n), 1 / (2 * rows))])
        p = self.index_pose(self.pose)
        first = softmax_log(self.A0[colour] * self.A1[p], self.B()[:, :, action] @ previous)
        self.learn(first, previous, action, 10)
        if first.argmax() != previous.argmax():
            self.learn(previous, first, REVERSE[action], 7)
        q = softmax_log(self.A0[colour] * self.A1[p], self.B()[:, :, action] @ previous)
        for A, o in ((self.A0, colour), (self.A1, p)):
            A[o] += 2 * q * (A[o] > 0)
            A /= A.sum(axis=0, keepdims=True)
        self.q = q
        for move in MOVES:
            if not doors[move]:
                self.learn(self.q, self.q, move, 10)
                continue
            target = moved(self.pose, move)
            if target in self.poses:
                continue
            n_old = self.n
            B_old = self.B()
            self.index_pose(target)
            self.grow_state()
            self.A1[-1, -1] = 1
            # B as it stands right after growing: the new row 1/n everywhere; entries exactly 1/n_old lowered
            B_grown = np.full((self.n, self.n, 5), 1 / self.n)
            B_grown[:-1, :-1] = np.where(B_old == 1 / n_old, 1 / self.n - 0.9 / self.n, B_old)
            prior = B_grown[:, :, action] @ self.q
            imagined = softmax_log(self.A1[-1], prior)
            self.learn(imagined, self.q, move, 5)
            self.learn(self.q, imagined, REVERSE[move], 3)
        return self


def drive(seed=2, steps=3):
    """The seeded episode of the module docstring; yields ``(t, agent)`` after each step."""
    world = named_world("grid_3x3")
    agent = NavigationAgent(PAPER, seed=seed)
    cell = (0, 0)
    for t in range(steps + 1):
        action = agent.step({"colour": world.colour(cell), "doors": world.open_moves(cell)})
        yield t, agent, world, cell
        cell = world.move(cell, action)


def pB_of(model):
    """The model's ``pB`` for the four moves: the implicit prior ``c[max(i, j)]`` plus the learnt counts."""
    c = model.entry_prior
    prior = np.minimum(c[:, None], c[None, :])
    B = model.transition_tensor()
    totals = prior.sum(axis=0)[:, None] + model.B.counts[:, :4].sum(axis=-1)
    return B[:, :, :4] * totals[None, :, :]


def test_the_seeded_episode_goes_right_down_down():
    actions = [agent.last_action for _, agent, _, _ in drive()]
    assert actions[:3] == [RIGHT, DOWN, DOWN]


def test_step_zero_worked_by_hand():
    _, agent, _, _ = next(drive(steps=0))
    model = agent.model
    np.testing.assert_allclose(agent.belief, [0.8, 0.2], atol=1e-15)
    np.testing.assert_allclose(model.colour_table(), [[1, 0.5], [0, 0.5]])
    np.testing.assert_allclose(model.pose_tensor(), [[1, 0.5], [0, 0.5]])
    np.testing.assert_allclose(pB_of(model), np.full((2, 2, 4), 0.5))


def test_step_one_worked_by_hand():
    _, agent, _, _ = list(drive(steps=1))[1]
    model = agent.model
    pB = pB_of(model)
    assert model.num_states == 4 and model.poses == [(0, 0), (0, 1), (0, 2), (1, 1)]
    np.testing.assert_allclose(agent.belief, [0, 1, 0, 0], atol=1e-15)
    np.testing.assert_allclose(pB[:, 0, RIGHT], [0.5, 8.5, 1 / 3, 1 / 4])
    np.testing.assert_allclose(pB[:3, 1, RIGHT], [0.5 + 5 / 18, 2.5 + 25 / 18, 1 / 3 + 60 / 18])
    np.testing.assert_allclose(pB[:2, 1, LEFT], [0.5 + 5.6, 1.9 + 15 / 18])
    column = np.array([0.5 + 5 / 18, 2.5 + 25 / 18, 1 / 3 + 60 / 18]) / (25 / 3)
    down = np.append(column / 8, 1 / 4)
    down /= down.sum()
    np.testing.assert_allclose(pB[:, 1, DOWN], [0.5, 0.5, 1 / 3, 1 / 4] + 5 * down)
    np.testing.assert_allclose(pB[1, 1, UP], 10.5 + 3 * down[1])
    np.testing.assert_allclose(model.colour_table()[:, :2], [[1, 1 / 6], [0, 5 / 6]])
    np.testing.assert_allclose(model.pose_tensor(), [[1, 1 / 6, 0, 0], [0, 5 / 6, 0, 0], [1 / 6, 1 / 6, 1, 0],
                                                     [1 / 8, 1 / 8, 1 / 8, 1]])


def test_the_first_three_steps_equal_the_rules_written_out_densely():
    dense = None
    for t, agent, world, cell in drive(steps=3):
        if t == 0:
            dense = DenseRules(world.colour(cell))
        else:
            dense.step(world.colour(cell), world.open_moves(cell), previous_action)
        previous_action = agent.last_action
        model = agent.model
        np.testing.assert_allclose(agent.belief, dense.q, atol=1e-12, err_msg=f"step {t}")
        np.testing.assert_allclose(pB_of(model), dense.pB[:, :, :4], atol=1e-12, err_msg=f"step {t}")
        np.testing.assert_allclose(model.colour_table(), dense.A0, atol=1e-12, err_msg=f"step {t}")
        np.testing.assert_allclose(model.pose_tensor(), dense.A1, atol=1e-12, err_msg=f"step {t}")


def test_a_door_never_imagined_from_that_side_is_learnt_by_walking_it():
    """In grid_3x3 from (0, 0): RIGHT, DOWN, LEFT reaches (1, 0), which was imagined from (1, 1); the door
    up from (1, 0) to (0, 0) was never imagined (both poses had an index when the agent first stood at
    (1, 0)). Walking UP through it keeps the destination probable (the uniform prior), the belief lands on
    the start state, and the move is learnt."""
    world = named_world("grid_3x3")
    agent = NavigationAgent(PAPER, seed=0)
    cell = (0, 0)
    for action in (RIGHT, DOWN, LEFT, UP):
        agent.step({"colour": world.colour(cell), "doors": world.open_moves(cell)})
        agent.replace_action(action)
        if action == UP:
            source = int(np.argmax(agent.belief))
            assert agent.model.state_at((1, 0)) == source
            before = agent.model.transition_tensor()[0, source, UP]
            assert 0 < before < 0.2
        cell = world.move(cell, action)
    agent.step({"colour": world.colour(cell), "doors": world.open_moves(cell)})
    assert int(np.argmax(agent.belief)) == 0 and agent.belief[0] > 0.9
    assert agent.model.transition_tensor()[0, source, UP] > 0.6

