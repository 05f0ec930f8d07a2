"""The cell-level baselines: nearest-frontier exploration sees every reachable cell and stops only when no
frontier is left; the novelty walker takes the least-visited pose; none enters a goal or lava."""

import numpy as np
import pytest

from aifgraph.envs.egocentric import FORWARD, LEFT, RIGHT, TOGGLE
from aifgraph.envs.minigrid_cells import make_task
from aifgraph.experiments.cell_episode import run_cell_episode
from aifgraph.models.cells import CellMap
from aifgraph.planners.cell_exploration import NearestFrontier, NoveltyWalker, RandomWalk


@pytest.mark.parametrize("spec,seed", [("MiniGrid-MultiRoom-N6-v0", 0), ("MiniGrid-MultiRoom-N6-v0", 7),
                                       ("MiniGrid-FourRooms-v0", 2), ("grid_4x4_alias@5", 1),
                                       ("MiniGrid-LavaGapS7-v0", 0)])
def test_nearest_frontier_sees_every_reachable_cell_and_then_stops(spec, seed):
    episode = run_cell_episode(make_task(spec), "frontier", seed, stop_at_full_coverage=False)
    summary = episode.summary
    assert summary["coverage"] == 1.0 and summary["finished"] and not summary["terminated"]
    assert summary["steps_coverage"] <= summary["steps_run"]
    assert not episode.agent.cell_map.frontier_poses().any()  # it stopped because nothing was left


def test_frontier_goes_by_a_shortest_path_to_the_nearest_frontier():
    """Each move is the first of a shortest path to the nearest frontier pose of the map it was chosen on,
    checked by a plain breadth-first search over poses."""
    task = make_task("MiniGrid-FourRooms-v0")
    obs, _ = task.env.reset(seed=0)
    cell_map = CellMap(obs)
    planner, rng = NearestFrontier(), np.random.default_rng(0)
    checked = 0
    for _ in range(80):
        distances = _distances(cell_map)
        nearest = min(distances[pose] for pose in zip(*np.nonzero(cell_map.frontier_poses())) if pose in distances)
        action = planner.choose(cell_map, rng)
        if action is None:
            break
        i, j, h = cell_map.canvas_pose
        di, dj = VECTORS[h]
        after = {LEFT: (i, j, (h - 1) % 4), RIGHT: (i, j, (h + 1) % 4), FORWARD: (i + di, j + dj, h),
                 TOGGLE: (i + di, j + dj, h)}[action]
        if nearest > 1:
            assert _distances(cell_map, after).get(_nearest_target(cell_map, after), 10**9) == nearest - 1
            checked += 1
        obs, *_ = task.env.step(action)
        cell_map.update(action, obs)
    assert checked > 20


VECTORS = [(1, 0), (0, 1), (-1, 0), (0, -1)]


def _distances(cell_map: CellMap, start=None) -> dict:
    """Moves from ``start`` (default the pose) to every pose reachable on the map's passable cells."""
    passable = cell_map.passable()
    start = cell_map.canvas_pose if start is None else tuple(int(v) for v in start)
    queue, dist = [start], {start: 0}
    while queue:
        i, j, h = queue.pop(0)
        di, dj = VECTORS[h]
        moves = [(i, j, (h - 1) % 4), (i, j, (h + 1) % 4)]
        if 0 <= i + di < passable.shape[0] and 0 <= j + dj < passable.shape[1] and passable[i + di, j + dj]:
            moves.append((i + di, j + dj, h))
        for pose in moves:
            if pose not in dist:
                dist[pose] = dist[(i, j, h)] + 1
                queue.append(pose)
    return dist


def _nearest_target(cell_map: CellMap, start) -> tuple:
    distances = _distances(cell_map, start)
    targets = [p for p in zip(*np.nonzero(cell_map.frontier_poses())) if p in distances]
    return min(targets, key=lambda p: distances[p])


def test_the_novelty_walker_takes_the_least_visited_next_pose():
    task = make_task("MiniGrid-Empty-8x8-v0")
    obs, _ = task.env.reset(seed=0)
    cell_map = CellMap(obs)
    i, j, heading = cell_map.canvas_pose
    cell_map.visits[i, j, (heading - 1) % 4] = 5
    cell_map.visits[i, j, (heading + 1) % 4] = 3
    di, dj = [(1, 0), (0, 1), (-1, 0), (0, -1)][heading]
    cell_map.visits[i + di, j + dj, heading] = 4
    rng = np.random.default_rng(0)
    assert NoveltyWalker().choose(cell_map, rng) == RIGHT
    cell_map.visits[i, j, (heading + 1) % 4] = 9
    assert NoveltyWalker().choose(cell_map, rng) == FORWARD
    cell_map.visits[i + di, j + dj, heading] = 9
    assert NoveltyWalker().choose(cell_map, rng) == LEFT


def test_a_closed_door_ahead_is_opened_not_walked_into():
    task = make_task("MiniGrid-MultiRoom-N2-S4-v0")
    obs, _ = task.env.reset(seed=0)
    cell_map = CellMap(obs)
    rng = np.random.default_rng(0)
    actions = []
    for _ in range(60):
        action = NearestFrontier().choose(cell_map, rng)
        if action is None:
            break
        actions.append(action)
        obs, *_ = task.env.step(action)
        cell_map.update(action, obs)
    assert TOGGLE in actions


@pytest.mark.parametrize("walker", [NoveltyWalker, RandomWalk])
def test_the_walkers_never_end_the_episode_on_lava(walker):
    task = make_task("MiniGrid-LavaGapS7-v0")
    obs, _ = task.env.reset(seed=3)
    cell_map, rng, policy = CellMap(obs), np.random.default_rng(3), walker()
    for _ in range(600):
        action = policy.choose(cell_map, rng)
        obs, _, terminated, _, _ = task.env.step(action)
        assert not terminated
        cell_map.update(action, obs)
