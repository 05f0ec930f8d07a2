"""The cell map: its dead-reckoned pose and its cells equal the truth over random episodes, and it grows."""

import numpy as np
import pytest
from cell_walks import random_walk

from aifgraph.envs.egocentric import LEFT, RIGHT, TOGGLE, FORWARD, UNSEEN
from aifgraph.envs.minigrid_cells import make_task
from aifgraph.models.cells import CellMap, PoseGraph


@pytest.mark.parametrize("spec,seed", [("MiniGrid-MultiRoom-N6-v0", 0), ("MiniGrid-FourRooms-v0", 1),
                                       ("grid_t_maze@3", 2), ("MiniGrid-DoorKey-8x8-v0", 3)])
def test_pose_and_cells_equal_the_truth_over_a_random_walk(spec, seed):
    task = make_task(spec)
    obs, _ = task.env.reset(seed=seed)
    sx, sy, _ = task.pose
    cell_map = CellMap(obs)
    for action, obs in random_walk(task, seed, [LEFT, RIGHT, FORWARD, FORWARD, TOGGLE], 400):
        cell_map.update(action, obs)
        x, y, heading = task.pose
        assert cell_map.pose == (x - sx, y - sy, heading)
    assert cell_map.conflicts == 0
    grid = task._sim.grid.encode()
    ox, oy = cell_map.origin
    i, j = np.nonzero(cell_map.code[..., 0] != UNSEEN)
    assert i.size > 30
    truth = grid[i - ox + sx, j - oy + sy]
    agent_cell = (i - ox + sx == task.pose[0]) & (j - oy + sy == task.pose[1])
    assert (cell_map.code[i, j][~agent_cell] == truth[~agent_cell]).all()
    # every passable cell it knows is one the agent can stand on or open
    pi, pj = np.nonzero(cell_map.passable())
    assert task.truth.reachable[pi - ox + sx, pj - oy + sy].all()


def test_a_wrong_turn_count_is_a_conflict():
    task = make_task("grid_3x3@3")
    obs, _ = task.env.reset(seed=0)
    cell_map = CellMap(obs)
    obs, *_ = task.env.step(LEFT)
    cell_map.update(RIGHT, obs)  # told the wrong action
    assert cell_map.conflicts == 1


def test_the_canvas_grows_and_keeps_what_it_held():
    task = make_task("MiniGrid-MultiRoom-N6-v0")
    obs, _ = task.env.reset(seed=5)
    cell_map = CellMap(obs)
    first = cell_map.shape
    seen_before = cell_map.seen().sum()
    for action in [FORWARD] * 3 + [LEFT] + [FORWARD] * 3 + [LEFT, LEFT] + [FORWARD] * 6:
        obs, *_ = task.env.step(action)
        cell_map.update(action, obs)
    assert cell_map.shape != first
    assert cell_map.seen().sum() >= seen_before
    i, j, heading = cell_map.canvas_pose
    assert cell_map.visits[i, j, heading] >= 1


def test_the_pose_graph_joins_poses_by_turns_and_forward_moves():
    task = make_task("grid_3x3@3")
    obs, _ = task.env.reset(seed=0)
    cell_map = CellMap(obs)
    graph = PoseGraph(cell_map, np.zeros((*cell_map.shape, 4), dtype=bool))
    i, j, heading = cell_map.canvas_pose
    state = graph.state(i, j, heading)
    assert graph.pose(state) == (i, j, heading)
    left, right, forward = graph.successors(np.array([state]))[0]
    assert graph.pose(left) == (i, j, (heading - 1) % 4) and graph.pose(right) == (i, j, (heading + 1) % 4)
    ahead_passable = cell_map.passable()[i + [1, 0, -1, 0][heading], j + [0, 1, 0, -1][heading]]
    assert (forward >= 0) == bool(ahead_passable)
    with pytest.raises(ValueError, match="targets"):
        PoseGraph(cell_map, np.zeros((2, 2, 4), dtype=bool))


def test_observations_of_another_size_are_refused():
    task = make_task("grid_3x3@3")
    obs, _ = task.env.reset(seed=0)
    cell_map = CellMap(obs)
    with pytest.raises(ValueError, match="first view"):
        cell_map.update(FORWARD, {"image": np.zeros((5, 5, 3), dtype=np.uint8), "direction": 0})
