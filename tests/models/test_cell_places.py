"""The place level and its score: places cut at doorways and kept by position, scored against the truth; a
corrupted map is scored as such."""

import numpy as np
import pytest

from aifgraph.envs.egocentric import DOOR
from aifgraph.envs.minigrid_cells import make_task
from aifgraph.experiments.cell_episode import make_agent, run_cell_episode
from aifgraph.experiments.cell_scoring import place_map_errors
from aifgraph.models.cells import PlaceMap
from aifgraph.models.cells.places import _appearances


@pytest.mark.parametrize("spec,seed", [("MiniGrid-FourRooms-v0", 0), ("grid_3x3_alias@5", 2),
                                       ("MiniGrid-MultiRoom-N6-v0", 1)])
def test_after_full_coverage_the_places_are_the_rooms_and_the_exits_the_doors(spec, seed):
    task = make_task(spec)
    episode = run_cell_episode(task, "hierarchical", seed)
    summary = episode.summary
    assert summary["coverage"] == 1.0
    assert summary["map_correct"] and summary["places"] == task.truth.n_rooms
    assert summary["rooms_mapped_twice"] == 0 and summary["false_edges"] == 0
    places = episode.agent.place_map
    assert len(places.exits()) == len(task.truth.room_edges) and places.conflicts == 0


def test_identities_are_kept_as_the_map_grows():
    task = make_task("grid_3x3_alias@5")
    obs, _ = task.env.reset(seed=2)
    agent = make_agent("hierarchical", obs, 2)
    first_place = None
    for _ in range(40):
        action = agent.act()
        obs, *_ = task.env.step(action)
        agent.observe(action, obs)
        i, j = agent.cell_map.canvas_cell(0, 0)  # the start cell keeps its place
        if first_place is None:
            first_place = agent.place_map.place_at(i, j)
        assert agent.place_map.place_at(i, j) == first_place
    assert len(agent.place_map.places) > 1 and sorted(agent.place_map.places)[0] == 0


def test_a_room_split_in_two_and_a_false_exit_are_scored():
    task = make_task("MiniGrid-FourRooms-v0")
    episode = run_cell_episode(task, "hierarchical", 3)
    agent, truth = episode.agent, task.truth
    assert place_map_errors(agent.place_map, agent.cell_map, truth)["map_correct"]
    split = agent.place_map
    cells = np.argwhere(split.cell_place == 0)
    half = cells[: len(cells) // 2]
    split.cell_place[half[:, 0], half[:, 1]] = 99
    errors = place_map_errors(split, agent.cell_map, truth)
    assert errors["rooms_mapped_twice"] == 1 and not errors["map_correct"] and errors["places"] == 5
    split.cell_place[half[:, 0], half[:, 1]] = 0
    others = sorted(split.places)
    non_edges = [(a, b) for a in others for b in others if a < b and (a, b) not in split.exits()]
    split._edges = split.exits() | {non_edges[0]}
    errors = place_map_errors(split, agent.cell_map, truth)
    assert errors["false_edges"] == 1 and errors["rooms_mapped_twice"] == 0 and not errors["map_correct"]


def test_an_empty_place_map_maps_nothing():
    task = make_task("grid_3x3@3")
    episode = run_cell_episode(task, "hierarchical", 0, max_steps=1)
    errors = place_map_errors(PlaceMap(), episode.agent.cell_map, task.truth)
    assert errors["places"] == 0 and errors["rooms_without_place"] == task.truth.n_rooms and not errors["map_correct"]


@pytest.mark.parametrize("seed", range(20))
def test_each_places_appearance_is_the_code_most_of_its_cells_show_smallest_first(seed):
    """Brute force, place by place: of the codes (type * 256 + colour) of its cells that are not doors, the
    most frequent, the smallest of equally frequent ones."""
    rng = np.random.default_rng(seed)
    place = rng.integers(-1, 5, (9, 7))
    code = np.stack([rng.choice([1, 3, DOOR, 8], (9, 7)), rng.integers(0, 3, (9, 7)), np.zeros((9, 7), int)],
                    axis=2).astype(np.uint8)
    identity = rng.permutation(10)[:5]
    expected = {}
    for p in range(5):
        cells = (place == p) & (code[..., 0] != DOOR)
        codes = sorted(int(c[0]) * 256 + int(c[1]) for c in code[cells])
        if codes:
            best = max(set(codes), key=lambda c: (codes.count(c), -c))
            expected[int(identity[p])] = best
    assert _appearances(place, code, identity) == expected
