"""The many-pose visibility against MiniGrid's own ``process_vis``, and what a view would reveal."""

import gymnasium
import numpy as np
import pytest

from aifgraph.envs.egocentric import UNSEEN, check_observation
from aifgraph.envs.minigrid_cells import make_task
from aifgraph.models.cells import CellMap, revealed, view_coordinates, visible


@pytest.mark.parametrize("env_id", ["MiniGrid-FourRooms-v0", "MiniGrid-MultiRoom-N6-v0"])
def test_visible_equals_minigrid_on_the_true_grid(env_id):
    """From the true grid's transparency (walls and closed doors opaque), the cells :func:`visible` marks are
    exactly those MiniGrid's observation shows, pose after pose."""
    sim = gymnasium.make(env_id, disable_env_checker=True).unwrapped
    obs, _ = sim.reset(seed=3)
    rng = np.random.default_rng(3)
    size = sim.agent_view_size
    for _ in range(120):
        grid = sim.grid.encode()
        pose = np.array([[*sim.agent_pos, sim.agent_dir]])
        xs, ys = view_coordinates(pose, size)
        inside = (xs >= 0) & (xs < sim.width) & (ys >= 0) & (ys < sim.height)
        code = grid[np.clip(xs, 0, sim.width - 1), np.clip(ys, 0, sim.height - 1)]
        opaque = ~inside | (code[..., 0] == 2) | ((code[..., 0] == 4) & (code[..., 2] != 0))
        image, _ = check_observation(obs, size)
        assert (visible(~opaque)[0] == (image[..., 0] != UNSEEN)).all()
        obs, _, terminated, _, _ = sim.step(int(rng.choice([0, 1, 2, 2, 2, 5])))
        if terminated:
            obs, _ = sim.reset(seed=4)


def test_the_pose_just_seen_reveals_nothing_and_a_turn_reveals_what_is_beside():
    task = make_task("MiniGrid-Empty-16x16-v0")
    obs, _ = task.env.reset(seed=0)
    cell_map = CellMap(obs)
    i, j, heading = cell_map.canvas_pose
    counts = revealed(cell_map, np.array([[i, j, heading], [i, j, (heading + 1) % 4], [i, j, (heading + 2) % 4]]))
    assert counts[0] == 0 and counts[1] > 0 and counts[2] > counts[1]
    with pytest.raises(ValueError, match="P, V, V"):
        visible(np.ones((7, 7), dtype=bool))
