"""The hierarchical agent: its cognitive map is the room-level agent, fed by the places what the room-level
environment would give it, and it explores MiniGrid worlds with a correct map of places."""

import numpy as np
import pytest

from aifgraph.envs import RoomsEnv, named_world
from aifgraph.envs.minigrid_cells import make_task
from aifgraph.experiments.cell_episode import make_agent, run_cell_episode
from aifgraph.experiments.hierarchical import HierarchicalAgent
from aifgraph.models.navigation import IMPROVED, NavigationAgent, NavigationConfig


class Recorder:
    """Stands in for the cognitive map's agent: passes every step on and keeps the observation and action."""

    def __init__(self, agent):
        self.agent, self.steps = agent, []

    @property
    def pose(self):
        return self.agent.pose

    def step(self, observation):
        action = self.agent.step(observation)
        self.steps.append(({k: np.array(v) if k == "doors" else v for k, v in observation.items()}, action))
        return action


@pytest.mark.parametrize("name,seed", [("grid_3x3", 0), ("grid_3x3_alias", 3), ("grid_4x4_alias", 1),
                                       ("grid_t_maze", 2), ("grid_donut", 5)])
def test_given_the_true_places_the_top_level_takes_the_room_level_agents_actions(name, seed):
    """On a paper world built tile by tile, each observation the cognitive map gets is the room-level one of
    the true room the agent is in (its colour relabelled by first sight, its doors, moved), and so its actions
    are those of the same agent run in the room-level environment from the same room, step for step, until it
    first names no exit (STAY)."""
    task = make_task(f"{name}@5")
    obs, _ = task.env.reset(seed=seed)
    world = named_world(name)
    agent = make_agent("hierarchical", obs, seed)
    agent.top = Recorder(agent.top)
    rooms = []
    for _ in range(2000):
        action = agent.act()
        if action is None:
            break
        if len(agent.top.steps) > len(rooms):  # the top level just stepped: which true room is the agent in?
            rooms.append(task._sim.room_at(task.pose[:2]))
        obs, *_ = task.env.step(action)
        agent.observe(action, obs)
        if agent.top.steps and agent.top.steps[-1][1] == 4:  # STAY: the comparison ends there
            break
    steps = agent.top.steps
    assert len(steps) >= world.n_rooms - 1 and None not in rooms
    env = RoomsEnv(world)
    room_obs, _ = env.reset(seed=0, options={"start": rooms[0]})
    reference = NavigationAgent(IMPROVED, seed=[seed, 1])
    relabel: dict[int, int] = {}
    compared = 0
    for (observation, action), room in zip(steps, rooms):
        assert tuple(env.unwrapped._pose()) == room
        colour = relabel.setdefault(int(room_obs["colour"]), len(relabel))
        assert observation["colour"] == colour
        assert (observation["doors"] == room_obs["doors"]).all()
        expected = reference.step({**room_obs, "moved": observation["moved"]})
        assert action == expected
        compared += 1
        if action == 4:  # STAY: from here on the motion level roams, the room level would stay
            break
        room_obs, _, _, _, info = env.step(action)
        assert info["moved"]
    assert compared >= 5


@pytest.mark.parametrize("spec,seed", [("MiniGrid-MultiRoom-N6-v0", 4), ("MiniGrid-FourRooms-v0", 1),
                                       ("grid_4x4_alias@5", 0)])
def test_the_hierarchical_agent_sees_everything_and_maps_each_room_once(spec, seed):
    episode = run_cell_episode(make_task(spec), "hierarchical", seed, stop_at_full_coverage=False)
    summary = episode.summary
    assert summary["coverage"] == 1.0 and summary["map_correct"] and summary["rooms_mapped_twice"] == 0
    assert summary["finished"] and summary["steps_run"] < summary["max_steps"]  # it knows when it is done
    assert episode.agent.top_steps >= 2 and episode.agent.exits_taken >= 1


def test_a_cognitive_map_without_door_sense_is_refused():
    task = make_task("grid_3x3@3")
    obs, _ = task.env.reset(seed=0)
    with pytest.raises(ValueError, match="door_sense"):
        HierarchicalAgent(obs, 0, config=NavigationConfig(door_sense=False))
