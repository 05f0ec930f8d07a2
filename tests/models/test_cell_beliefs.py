"""The motion level's beliefs: where the agent stands and what each cell holds, equal to brute-force enumeration.

The brute force follows the model as `models.cells.cell_map` and `models.cells.cell_counts` state it, written
out with dictionaries: every path of positions the moves allow is kept apart (no merging, no pruning), weighed
by its moves and by each view's probability under the counts of its time, and the counts grow by each view at
each position in the share of the paths that end there.
"""

import math

import numpy as np
import pytest
from cell_walks import random_walk

from aifgraph.envs.egocentric import FORWARD, HEADING_VECTORS, LEFT, RIGHT, TOGGLE, UNSEEN, standable
from aifgraph.envs.minigrid_cells import make_task
from aifgraph.models.cells import CellCounts, CellMap
from aifgraph.models.cells.cell_counts import CODES
from aifgraph.models.cells.cell_map import ACTS_AHEAD


class BruteForce:
    """The model of the module docstring, path by path."""

    def __init__(self, obs, slip: float, alpha: float) -> None:
        self.slip, self.alpha = slip, alpha
        self.view = obs["image"].shape[0]
        self.counts: dict[tuple[int, int], dict[tuple, float]] = {}
        self.paths = [((0, 0), 1.0)]  # (the last position of a path, the path's weight): paths are never merged
        self.heading = obs["direction"]
        self.image = obs["image"]
        self._take_in(obs)

    def _cells(self, position, image):
        for i in range(self.view):
            for j in range(self.view):
                if image[i, j, 0] == UNSEEN or (i, j) == (self.view // 2, self.view - 1):
                    continue
                ahead, right = self.view - 1 - j, i - self.view // 2
                forward, side = HEADING_VECTORS[self.heading], HEADING_VECTORS[(self.heading + 1) % 4]
                yield ((position[0] + ahead * forward[0] + right * side[0],
                        position[1] + ahead * forward[1] + right * side[1]), tuple(int(v) for v in image[i, j]))

    def _probability(self, cell, code, everywhere, total) -> float:
        base = (everywhere.get(code, 0.0) + 1 / CODES) / (total + 1)
        held = self.counts.get(cell, {})
        return (held.get(code, 0.0) + self.alpha * base) / (sum(held.values()) + self.alpha)

    def marginal(self) -> dict[tuple[int, int], float]:
        total = sum(weight for _, weight in self.paths)
        out: dict[tuple[int, int], float] = {}
        for position, weight in self.paths:
            out[position] = out.get(position, 0.0) + weight / total
        return out

    def step(self, action: int, obs) -> None:
        forward = HEADING_VECTORS[self.heading]
        if action == FORWARD and standable(self.image[self.view // 2, self.view - 2]):
            self.paths = [path for position, weight in self.paths for path in (
                ((position[0] + forward[0], position[1] + forward[1]), weight * (1 - self.slip)),
                (position, weight * self.slip))]
        elif action in ACTS_AHEAD:
            for position, share in self.marginal().items():
                held = self.counts.get((position[0] + forward[0], position[1] + forward[1]), {})
                for code in held:
                    held[code] *= 1 - share
        self.heading, self.image = obs["direction"], obs["image"]
        self._take_in(obs)

    def _take_in(self, obs) -> None:
        everywhere: dict[tuple, float] = {}
        for held in self.counts.values():
            for code, count in held.items():
                everywhere[code] = everywhere.get(code, 0.0) + count
        total = sum(everywhere.values())
        self.paths = [(position, weight * math.prod(self._probability(cell, code, everywhere, total)
                                                    for cell, code in self._cells(position, obs["image"])))
                      for position, weight in self.paths]
        total = sum(weight for _, weight in self.paths)
        self.paths = [(position, weight / total) for position, weight in self.paths]  # no underflow over steps
        for position, share in self.marginal().items():
            for cell, code in self._cells(position, obs["image"]):
                held = self.counts.setdefault(cell, {})
                held[code] = held.get(code, 0.0) + share


def _compare(cell_map: CellMap, brute: BruteForce) -> None:
    expected = brute.marginal()
    believed = {tuple(int(v) for v in p): float(b) for p, b in zip(cell_map.positions, cell_map.belief)}
    for position, probability in expected.items():
        assert believed.get(position, 0.0) == pytest.approx(probability, abs=1e-7)
    assert sum(believed.values()) == pytest.approx(1.0)
    best = max(expected.values())
    assert expected[cell_map.pose[:2]] == pytest.approx(best, abs=1e-7)
    counts = cell_map.counts
    codes = [tuple(int(v) for v in code) for code in counts.codes]
    for (x, y), held in brute.counts.items():
        i, j = cell_map.canvas_cell(x, y)
        for code, count in held.items():
            assert counts.counts[i, j, codes.index(code)] == pytest.approx(count, abs=1e-7)
        assert counts.totals[i, j] == pytest.approx(sum(held.values()), abs=1e-7)
        ranked = sorted(held.values(), reverse=True)
        if ranked[0] >= 0.5 and (len(ranked) == 1 or ranked[0] - ranked[1] > 1e-6):
            assert tuple(int(v) for v in cell_map.code[i, j]) == max(held, key=held.get)
    assert counts.totals.sum() == pytest.approx(sum(sum(h.values()) for h in brute.counts.values()), abs=1e-6)


@pytest.mark.parametrize("spec,seed", [("MiniGrid-Empty-5x5-v0", 0), ("grid_t_maze@3", 1), ("grid_3x3_alias@3", 2),
                                       ("MiniGrid-MultiRoom-N2-S4-v0", 3)])
def test_pose_and_cell_beliefs_equal_brute_force_enumeration(spec, seed):
    # a weak prior and many failed moves, so that the views leave the belief spread
    task = make_task(spec, slip=0.4)
    obs, _ = task.env.reset(seed=seed)
    cell_map, brute = CellMap(obs, slip=0.4, concentration=50.0), BruteForce(obs, slip=0.4, alpha=50.0)
    rng = np.random.default_rng(seed)
    spread, forwards = 0, 0
    while forwards < 8:
        action = int(rng.choice([LEFT, RIGHT, FORWARD, FORWARD, FORWARD, TOGGLE]))
        obs, _, terminated, _, _ = task.env.step(action)
        if terminated:
            break
        forwards += action == FORWARD and standable(cell_map.ahead())
        cell_map.update(action, obs)
        brute.step(action, obs)
        _compare(cell_map, brute)
        spread += int((cell_map.belief > 1e-3).sum() > 1)
    assert spread >= 3  # the belief was spread at several steps: the case is not dead reckoning


def test_without_slip_the_pose_is_dead_reckoning_and_each_view_counts_once():
    task = make_task("MiniGrid-FourRooms-v0")
    obs, _ = task.env.reset(seed=4)
    cell_map = CellMap(obs)
    sx, sy, _ = task.pose
    for action, obs in random_walk(task, 4, [LEFT, RIGHT, FORWARD, FORWARD], 150):
        cell_map.update(action, obs)
        assert len(cell_map.positions) == 1 and cell_map.belief[0] == 1.0
        x, y, heading = task.pose
        assert cell_map.pose == (x - sx, y - sy, heading)
    totals = cell_map.counts.totals
    assert (totals == np.round(totals)).all() and totals.max() > 10
    # each cell seen holds one code only, the one MiniGrid shows there
    assert ((cell_map.counts.counts > 0).sum(axis=2) <= 1).all()


@pytest.mark.parametrize("spec", ["MiniGrid-MultiRoom-N6-v0", "MiniGrid-FourRooms-v0", "grid_t_maze@5"])
def test_a_world_whose_moves_fail_is_mapped_by_the_pose_belief_and_not_by_dead_reckoning(spec):
    right = {}
    for slip in (0.0, 0.2):
        task = make_task(spec, slip=0.2)
        obs, _ = task.env.reset(seed=7)
        sx, sy, _ = task.pose
        cell_map = CellMap(obs, slip=slip)
        hits = steps = 0
        for action, obs in random_walk(task, 7, [LEFT, RIGHT, FORWARD, FORWARD, FORWARD], 300):
            cell_map.update(action, obs)
            x, y, heading = task.pose
            hits += cell_map.pose == (x - sx, y - sy, heading)
            steps += 1
        grid = task.grid_codes()
        i, j = np.nonzero(cell_map.code[..., 0] != UNSEEN)
        x, y = i - cell_map.origin[0] + sx, j - cell_map.origin[1] + sy
        inside = (x >= 0) & (y >= 0) & (x < grid.shape[0]) & (y < grid.shape[1])
        agree = (cell_map.code[i, j] == np.where(inside[:, None], grid[np.clip(x, 0, grid.shape[0] - 1),
                                                                      np.clip(y, 0, grid.shape[1] - 1)], 255))
        right[slip] = (hits / steps, agree.all(axis=1).mean(), cell_map.conflicts)
    assert right[0.2][0] >= 0.97 and right[0.2][1] >= 0.99, right
    assert right[0.0][0] < 0.5 and right[0.0][2] > 10, right  # dead reckoning loses itself


def test_the_predictive_is_a_distribution_over_every_code():
    counts = CellCounts(0.7, shape=(3, 2))
    codes = np.array([[2, 5, 0], [1, 0, 0], [4, 3, 1], [2, 5, 0]])
    counts.add(np.array([0, 0, 1, 2]), np.array([0, 0, 1, 1]), codes, np.array([1.0, 0.25, 2.0, 0.5]))
    every = np.array([(kind, colour, state) for kind in range(1, 11) for colour in range(256) for state in range(3)])
    assert len(every) == CODES
    for i, j in [(0, 0), (1, 1), (2, 0)]:
        probabilities = np.exp(counts.log_predictive(np.full(len(every), i), np.full(len(every), j), every))
        assert probabilities.sum() == pytest.approx(1.0)
    assert (counts.most_likely(np.array([0, 1, 2, 2]), np.array([0, 1, 1, 0])) ==
            np.array([[2, 5, 0], [4, 3, 1], [2, 5, 0], [0, 0, 0]])).all()
    counts.keep(np.array([1]), np.array([1]), np.array([0.2]))
    assert counts.totals[1, 1] == pytest.approx(0.4)
    assert (counts.most_likely(np.array([1]), np.array([1])) == 0).all()  # below SEEN once mostly forgotten
    assert counts.code_totals.sum() == pytest.approx(counts.totals.sum())


def test_bad_parameters_are_refused():
    task = make_task("MiniGrid-Empty-5x5-v0")
    obs, _ = task.env.reset(seed=0)
    for slip in (-0.1, 1.0, float("nan"), True, "0.1"):
        with pytest.raises(ValueError, match="slip"):
            CellMap(obs, slip=slip)
        with pytest.raises(ValueError, match="slip"):
            make_task("MiniGrid-Empty-5x5-v0", slip=slip)
    for alpha in (0, -1.0, float("inf")):
        with pytest.raises(ValueError, match="alpha"):
            CellMap(obs, concentration=alpha)


def test_a_world_whose_moves_fail_is_seeded():
    runs = []
    for _ in range(2):
        task = make_task("MiniGrid-Empty-8x8-v0", slip=0.4)
        task.env.reset(seed=11)
        poses = []
        for _ in range(40):
            task.env.step(FORWARD if len(poses) % 5 else RIGHT)
            poses.append(task.pose)
        runs.append(poses)
    assert runs[0] == runs[1]
    moves = sum(a[:2] != b[:2] for a, b in zip(runs[0], runs[0][1:]))
    assert 0 < moves < 32  # some forwards moved, some did not
