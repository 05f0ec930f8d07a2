"""The hierarchical agent: its cognitive map is the room-level agent, fed by the places what the room-level
environment would give it, and it explores MiniGrid worlds with a correct map of places."""

import numpy as np
import pytest

from aifgraph.envs import RoomsEnv, named_world
from aifgraph.envs.minigrid_cells import make_task
from aifgraph.experiments.cell_episode import run_cell_episode
from aifgraph.experiments.hierarchical import HierarchicalAgent
from aifgraph.models.navigation import IMPROVED, NavigationAgent, NavigationConfig


class Recorder:
    """Stands in for the cognitive map's agent: passes every step on and keeps the observation, the exit costs
    and the action."""

    def __init__(self, agent):
        self.agent, self.steps = agent, []

    @property
    def pose(self):
        return self.agent.pose

    def replace_action(self, action):
        self.agent.replace_action(action)

    def step(self, observation, move_costs=None):
        action = self.agent.step(observation, move_costs)
        self.steps.append(({k: np.array(v) if k == "doors" else v for k, v in observation.items()}, move_costs,
                           action))
        return action


@pytest.mark.parametrize("name,seed", [("grid_3x3", 0), ("grid_3x3_alias", 3), ("grid_4x4_alias", 1),
                                       ("grid_t_maze", 2), ("grid_donut", 5)])
def test_given_the_true_places_the_top_level_takes_the_room_level_agents_actions(name, seed):
    """On a paper world built tile by tile, each observation the cognitive map gets is the room-level one of
    the true room the agent is in (its colour relabelled by first sight, its doors, moved), and so its actions
    are those of the same agent run in the room-level environment from the same room (given the same exit
    costs), step for step, until it first names no exit (STAY). Dead ends are walked into here
    (``dead_ends_by_sight=False``), so that every observation is of the room the agent stands in."""
    task = make_task(f"{name}@5")
    obs, _ = task.env.reset(seed=seed)
    world = named_world(name)
    agent = HierarchicalAgent(obs, seed, dead_ends_by_sight=False)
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
        if agent.top.steps and agent.top.steps[-1][2] == 4:  # STAY: the comparison ends there
            break
    steps = agent.top.steps
    assert len(steps) >= world.n_rooms - 1 and None not in rooms
    env = RoomsEnv(world)
    room_obs, _ = env.reset(seed=0, options={"start": rooms[0]})
    reference = NavigationAgent(IMPROVED, seed=[seed, 1])
    relabel: dict[int, int] = {}
    compared = 0
    for (observation, costs, action), room in zip(steps, rooms):
        assert tuple(env.unwrapped._pose()) == room
        colour = relabel.setdefault(int(room_obs["colour"]), len(relabel))
        assert observation["colour"] == colour
        assert (observation["doors"] == room_obs["doors"]).all()
        assert np.isfinite(costs).tolist() == room_obs["doors"].astype(bool).tolist()
        expected = reference.step({**room_obs, "moved": observation["moved"]}, costs)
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


def fewest_moves(passable, pose, targets):
    """Brute force: the fewest turns and steps forward from canvas ``pose`` to a pose of ``targets``
    ``(W, H, 4)`` over the ``passable`` cells ``(W, H)`` (breadth-first over every pose), or inf."""
    width, height = passable.shape
    step = {0: (1, 0), 1: (0, 1), 2: (-1, 0), 3: (0, -1)}  # MiniGrid's headings: east, south, west, north
    frontier, seen, moves = [tuple(pose)], {tuple(pose)}, 0
    while frontier:
        if any(targets[p] for p in frontier):
            return moves
        nxt = []
        for i, j, h in frontier:
            di, dj = step[h]
            options = [(i, j, (h - 1) % 4), (i, j, (h + 1) % 4)]
            if 0 <= i + di < width and 0 <= j + dj < height and passable[i + di, j + dj]:
                options.append((i + di, j + dj, h))
            for option in options:
                if option not in seen:
                    seen.add(option)
                    nxt.append(option)
        frontier, moves = nxt, moves + 1
    return np.inf


@pytest.mark.parametrize("spec,seed", [("MiniGrid-MultiRoom-N6-v0", 2), ("grid_3x3@5", 1), ("grid_donut@5", 0),
                                       ("grid_t_maze@5", 18)])
def test_the_exit_costs_given_to_the_cognitive_map_are_the_fewest_moves_beyond_each_doorway(spec, seed):
    """Each time the cognitive map is told of a place (the one the agent stands in, or a dead end taken in by
    sight, as on grid_t_maze), the costs it gets are a brute-force search's from the agent's pose."""
    expected = []

    def build(obs, agent_seed):
        agent = HierarchicalAgent(obs, agent_seed)
        ask = agent._ask

        def brute_force_then_ask(here):
            exits = agent.place_map.exits_of(here)
            passable = agent.cell_map.passable()
            expected.append([fewest_moves(passable, agent.cell_map.canvas_pose, agent._through(move, here))
                             if move in exits else np.inf for move in range(4)])
            return ask(here)

        agent._ask = brute_force_then_ask
        agent.top = Recorder(agent.top)
        return agent

    episode = run_cell_episode(make_task(spec), "hierarchical", seed, max_steps=600, stop_at_full_coverage=False,
                               build=build)
    asked = [costs for _, costs, _ in episode.agent.top.steps]
    assert len(asked) >= 4 and len(asked) == len(expected)
    assert sum(np.isfinite(c).sum() for c in asked) >= 4
    if spec.startswith("grid_t_maze"):
        assert episode.agent.dead_ends_seen
    for costs, want in zip(asked, expected):
        assert np.array_equal(costs, want)


def test_a_dead_end_seen_whole_is_taken_in_by_the_cognitive_map_without_being_walked_into():
    """grid_t_maze, 5-cell rooms, from the foot of the stem: the end of the arm explored first is seen whole
    from its doorway; with the switch the agent turns back there, and the cognitive map still has it (a pose
    for it), with fewer steps to full coverage than without."""
    task = make_task("grid_t_maze@5")
    steps = {}
    for switch in (True, False):
        episode = run_cell_episode(task, "hierarchical", 18, stop_at_full_coverage=False,
                                   build=lambda obs, seed, on=switch: HierarchicalAgent(obs, seed,
                                                                                         dead_ends_by_sight=on))
        agent, summary = episode.agent, episode.summary
        assert summary["coverage"] == 1.0 and summary["map_correct"]
        steps[switch] = summary["steps_coverage"]
        stood = agent.cell_map.visits.sum(axis=2) > 0
        taken = set(agent.dead_ends_seen)
        if switch:
            assert taken
            for place in taken:
                assert not (stood & (agent.place_map.cell_place == place)).any()
                assert place in agent._place_pose
        else:
            assert not taken
    assert steps[True] < steps[False]
