"""The cell-level MiniGrid interface: the view's geometry against MiniGrid's own, nothing of the simulator
handed to the agent, the task's errors."""

import gymnasium
import numpy as np
import pytest
from minigrid.minigrid_env import MiniGridEnv

from aifgraph.envs.egocentric import (EXPLORING_ACTIONS, FORWARD, UNSEEN, check_observation, view_offsets,
                                      view_to_world)
from aifgraph.envs.minigrid_cells import NO_STEP_LIMIT, EgocentricMiniGrid, MiniGridTask, make_task


@pytest.mark.parametrize("env_id", ["MiniGrid-FourRooms-v0", "MiniGrid-MultiRoom-N6-v0", "MiniGrid-LavaGapS7-v0"])
def test_each_visible_view_cell_shows_the_world_cell_view_to_world_names(env_id):
    sim = gymnasium.make(env_id, disable_env_checker=True).unwrapped
    obs, _ = sim.reset(seed=1)
    rng = np.random.default_rng(0)
    size = sim.agent_view_size
    checked = 0
    for _ in range(150):
        x, y = sim.agent_pos
        xs, ys = view_to_world(int(x), int(y), int(sim.agent_dir), size)
        image, direction = check_observation(obs, size)
        assert direction == sim.agent_dir
        grid = sim.grid.encode()
        for i in range(size):
            for j in range(size):
                if (i, j) == (size // 2, size - 1) or image[i, j, 0] == UNSEEN:
                    continue
                inside = 0 <= xs[i, j] < sim.width and 0 <= ys[i, j] < sim.height
                assert inside
                assert tuple(image[i, j]) == tuple(grid[xs[i, j], ys[i, j]])
                checked += 1
        obs, _, terminated, _, _ = sim.step(int(rng.choice([0, 1, 2, 2, 5])))
        if terminated:
            obs, _ = sim.reset(seed=2)
    assert checked > 1000


def test_view_offsets_put_the_agent_at_the_bottom_middle():
    ahead, right = view_offsets(7)
    assert ahead[3, 6] == 0 and right[3, 6] == 0
    assert ahead[3, 0] == 6 and right[0, 6] == -3 and right[6, 6] == 3


def _reachable_objects(root, depth=4):
    """Everything reached from ``root`` through instance attributes and bound methods' ``__self__``."""
    seen, frontier = {id(root)}, [root]
    for _ in range(depth):
        found = []
        for obj in frontier:
            children = list(vars(obj).values()) if hasattr(obj, "__dict__") else []
            if hasattr(obj, "__self__"):
                children.append(obj.__self__)
            if isinstance(obj, (list, tuple, dict)):
                children.extend(obj.values() if isinstance(obj, dict) else obj)
            for child in children:
                if id(child) not in seen:
                    seen.add(id(child))
                    found.append(child)
        frontier = found
        yield from found


def test_the_agent_side_holds_no_simulator_and_sees_only_image_and_direction():
    task = make_task("MiniGrid-MultiRoom-N6-v0")
    env = task.env
    assert isinstance(env, EgocentricMiniGrid) and env.unwrapped is env
    for obj in _reachable_objects(env):
        assert not isinstance(obj, (MiniGridEnv, MiniGridTask)), type(obj)
    obs, info = env.reset(seed=0)
    assert set(obs) == {"image", "direction"} and info == {}
    assert not obs["image"].flags.writeable
    for action in EXPLORING_ACTIONS:
        obs, reward, terminated, truncated, info = env.step(action)
        assert set(obs) == {"image", "direction"} and info == {} and truncated is False
        assert env.observation_space.contains(obs)


def test_minigrid_step_limit_is_lifted():
    task = make_task("MiniGrid-Empty-5x5-v0")
    task.env.reset(seed=0)
    assert task._sim.max_steps == NO_STEP_LIMIT
    for _ in range(500):
        _, _, terminated, truncated, _ = task.env.step(0)
        assert not terminated and not truncated


def test_seen_cells_are_those_in_view():
    task = make_task("grid_3x3@5")
    obs, _ = task.env.reset(seed=4)
    xs, ys = task.seen()
    assert xs.size == int((obs["image"][..., 0] != UNSEEN).sum())
    assert (task.pose[0], task.pose[1]) in set(zip(xs.tolist(), ys.tolist()))


def test_bad_input_is_refused_clearly():
    with pytest.raises(ValueError, match="unknown environment id"):
        MiniGridTask("MiniGrid-NoSuchWorld-v0")
    with pytest.raises(ValueError, match="exactly one"):
        MiniGridTask()
    with pytest.raises(ValueError, match="room_size"):
        MiniGridTask("MiniGrid-FourRooms-v0", room_size=5)
    with pytest.raises(ValueError, match="not a MiniGrid environment"):
        MiniGridTask("CartPole-v1")
    with pytest.raises(ValueError, match="room size"):
        make_task("grid_3x3@x")
    with pytest.raises(ValueError, match="odd"):
        make_task("grid_3x3@4")
    task = make_task("grid_3x3@3")
    with pytest.raises(RuntimeError, match="reset"):
        task.env.step(FORWARD)
    task.env.reset(seed=0)
    for bad in (True, -1, 7, 2.0):
        with pytest.raises(ValueError, match="action"):
            task.env.step(bad)
    with pytest.raises(TypeError, match="mapping"):
        check_observation(np.zeros((7, 7, 3), dtype=np.uint8))
    with pytest.raises(TypeError, match="integers"):
        check_observation({"image": np.zeros((7, 7, 3)), "direction": 0})
    with pytest.raises(ValueError, match="V odd"):
        check_observation({"image": np.zeros((6, 6, 3), dtype=np.uint8), "direction": 0})
    with pytest.raises(ValueError, match="outside"):
        check_observation({"image": np.full((7, 7, 3), 99, dtype=np.uint8), "direction": 0})
    with pytest.raises(ValueError, match="direction"):
        check_observation({"image": np.zeros((7, 7, 3), dtype=np.uint8), "direction": 4})


def test_a_random_world_is_built_tile_by_tile_from_its_spec():
    from aifgraph.envs.generate import random_world

    task = make_task("random:3x4:5:2@3")
    assert task.name == "random:3x4:5:2@3"
    task.env.reset(seed=0)
    world = random_world(3, 4, 5, seed=2)
    assert task.truth.n_rooms == world.n_rooms == 12
    with pytest.raises(ValueError, match="random world"):
        make_task("random:3x4@3")
