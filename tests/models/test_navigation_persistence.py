"""Saving and loading a learnt map: exact round trips, refusal of every kind of bad file, and a loaded map in use."""

import json
from dataclasses import asdict, replace

import numpy as np
import pytest

from aifgraph.envs import RoomsEnv, named_world
from aifgraph.experiments.episode import run_episode
from aifgraph.models.navigation.agent import NavigationAgent
from aifgraph.experiments.agents import run_goal
from aifgraph.models.navigation.config import EXPLORER, MAP_SWITCHES
from aifgraph.models.navigation.model import STAY
from aifgraph.models.navigation.persistence import FORMAT, VERSION, load_map, save_map


@pytest.fixture(scope="module")
def explored():
    """The explorer after learning grid_3x3 from (0, 0), and the world."""
    world = named_world("grid_3x3")
    agent = NavigationAgent(replace(EXPLORER, goal_preference=2.5), seed=0)
    trace = run_episode(RoomsEnv(world), agent, max_steps=100, start=(0, 0))
    assert trace.success
    return agent, world


@pytest.fixture
def saved(explored, tmp_path):
    path = tmp_path / "map.npz"
    save_map(path, explored[0].model)
    return path


def write_raw(path, header, arrays):
    """A file laid out as the module docstring says, from any header and arrays (to craft bad files)."""
    encoded = np.frombuffer(json.dumps(header).encode("utf-8"), dtype=np.uint8)
    with open(path, "wb") as file:
        np.savez(file, header=encoded, **arrays)


def good_header(model):
    return {"format": FORMAT, "version": VERSION, "config": asdict(model.config), "num_states": model.num_states,
            "num_colours": model.num_colours, "num_poses": len(model.poses)}


def test_save_then_load_gives_back_every_count_pose_colour_and_the_config(explored, saved):
    model = explored[0].model
    loaded, config = load_map(saved)
    assert config == model.config == loaded.config
    assert loaded.poses == model.poses and loaded.colours == model.colours
    original, restored = model.to_arrays(), loaded.to_arrays()
    assert set(original) == set(restored)
    for name in original:
        assert original[name].dtype == restored[name].dtype and np.array_equal(original[name], restored[name]), name
    assert np.array_equal(loaded.A_o.table, model.A_o.table)
    assert np.array_equal(loaded.B.probs, model.B.probs)
    assert np.array_equal(loaded.pose_tensor(), model.pose_tensor())


def test_a_loaded_map_runs_exactly_as_the_original(explored, saved):
    """Two agents with the same seed at the same pose, one on the original map (a copy), one on the loaded
    file: the same actions and the same counts afterwards."""
    agent, world = explored
    cell = (1, 1)
    pose = (cell[0], cell[1])  # the explorer started at (0, 0): agent frame = world frame
    runs = []
    for model in (type(agent.model).from_arrays(agent.config, agent.model.to_arrays()), load_map(saved)[0]):
        twin = NavigationAgent(agent.config, seed=5, model=model, pose=pose)
        runs.append((run_episode(RoomsEnv(world), twin, max_steps=15, start=cell, stop_when_learned=False,
                                 score_structure=False).actions, twin.model.to_arrays()))
    assert runs[0][0] == runs[1][0]
    for name in runs[0][1]:
        assert np.array_equal(runs[0][1][name], runs[1][1][name]), name


@pytest.mark.parametrize("start", [(0, 0), (2, 0), (1, 2)])
def test_a_loaded_agent_placed_anywhere_localises_and_goes_straight_to_the_goal(saved, explored, start):
    """Loaded with no pose, it re-localises from what it sees, then takes a shortest path to the goal colour
    and stays."""
    _, world = explored
    model, config = load_map(saved)
    agent = NavigationAgent(replace(config, goal_colour=8), seed=1, model=model)
    trace = run_episode(RoomsEnv(world), agent, max_steps=20, start=start, score_structure=False)
    goal = (2, 2)
    assert agent.done and trace.poses[-1] == goal and trace.actions[-1] == STAY
    assert len(trace.actions) - 1 == abs(goal[0] - start[0]) + abs(goal[1] - start[1])


@pytest.mark.parametrize("switch", MAP_SWITCHES)
def test_a_map_is_refused_under_other_rules_for_its_tables(saved, switch):
    """A map made with ``IMPROVED``'s table rules cannot be read under ``PAPER``'s: the error names the switch."""
    model, config = load_map(saved)
    other = replace(config, **{switch: not getattr(config, switch)},
                    displacement_filter=config.displacement_filter and switch != "certain_pose")  # it needs it
    with pytest.raises(ValueError, match=switch):
        NavigationAgent(other, seed=0, model=model)


def test_a_goal_run_on_a_saved_map_reads_it_with_its_own_rules(saved, explored):
    _, world = explored
    model, config = load_map(saved)
    outcome = run_goal(world, 8, seed=0, start=(0, 0), map_model=model)
    assert outcome.summary["success"] and outcome.summary["from_map"]


def test_a_missing_file_is_a_file_not_found_error(tmp_path):
    with pytest.raises(FileNotFoundError):
        load_map(tmp_path / "nothing.npz")


def test_a_corrupt_file_is_refused(tmp_path):
    path = tmp_path / "noise.npz"
    path.write_bytes(np.random.default_rng(0).bytes(2000))
    with pytest.raises(ValueError, match="not a readable map file"):
        load_map(path)


def test_a_npy_file_named_npz_is_refused_with_a_value_error(tmp_path):
    path = tmp_path / "map.npz"
    with open(path, "wb") as file:
        np.save(file, np.arange(4))
    with pytest.raises(ValueError, match="one array"):
        load_map(path)


def test_a_truncated_file_is_refused(saved):
    data = saved.read_bytes()
    saved.write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match="not a readable map file"):
        load_map(saved)


def test_a_pickled_array_is_refused_not_unpickled(explored, tmp_path):
    model = explored[0].model
    arrays = model.to_arrays()
    arrays["colours"] = np.array([object()] * model.num_colours, dtype=object)
    path = tmp_path / "pickled.npz"
    write_raw(path, good_header(model), arrays)
    with pytest.raises(ValueError, match="not a readable map file"):
        load_map(path)


@pytest.mark.parametrize("change, match", [
    ({"version": VERSION + 1}, "version"),
    ({"format": "something-else"}, "format"),
    ({"num_states": 3}, "num_states"),
])
def test_a_wrong_header_is_refused(explored, tmp_path, change, match):
    model = explored[0].model
    path = tmp_path / "bad.npz"
    write_raw(path, {**good_header(model), **change}, model.to_arrays())
    with pytest.raises(ValueError, match=match):
        load_map(path)


def test_an_unknown_config_field_is_refused(explored, tmp_path):
    model = explored[0].model
    header = good_header(model)
    header["config"]["warp_speed"] = 9
    path = tmp_path / "bad.npz"
    write_raw(path, header, model.to_arrays())
    with pytest.raises(ValueError, match="warp_speed"):
        load_map(path)


@pytest.mark.parametrize("name", ["transition_counts", "visited"])
def test_a_missing_array_is_refused_naming_it(explored, tmp_path, name):
    model = explored[0].model
    arrays = model.to_arrays()
    del arrays[name]
    path = tmp_path / "bad.npz"
    write_raw(path, good_header(model), arrays)
    with pytest.raises(ValueError, match=f"missing \\['{name}'\\]"):
        load_map(path)


def test_an_extra_array_is_refused(explored, tmp_path):
    model = explored[0].model
    path = tmp_path / "bad.npz"
    write_raw(path, good_header(model), {**model.to_arrays(), "secret": np.zeros(3)})
    with pytest.raises(ValueError, match="unexpected \\['secret'\\]"):
        load_map(path)


@pytest.mark.parametrize("name, make_bad, match", [
    ("colour_counts", lambda a: a[:, :-1], "colour_counts"),
    ("imagined", lambda a: a[:, :2], "imagined"),
    ("transition_rows", lambda a: a[:, :4], "transition_rows"),
    ("transition_rows", lambda a: np.where(a == 0, 99, a), "rows must be in"),
    ("transition_counts", lambda a: -a, "non-negative"),
    ("state_pose", lambda a: np.zeros_like(a), "its own pose"),
])
def test_arrays_that_do_not_fit_together_are_refused(explored, tmp_path, name, make_bad, match):
    model = explored[0].model
    arrays = model.to_arrays()
    arrays[name] = make_bad(arrays[name])
    path = tmp_path / "bad.npz"
    write_raw(path, good_header(model), arrays)
    with pytest.raises(ValueError, match=match):
        load_map(path)


def test_a_map_with_no_visited_state_is_refused(explored, tmp_path):
    model = explored[0].model
    arrays = model.to_arrays()
    arrays["visited"] = np.zeros_like(arrays["visited"])
    path = tmp_path / "bad.npz"
    write_raw(path, good_header(model), arrays)
    with pytest.raises(ValueError, match="visited"):
        load_map(path)


def test_a_save_killed_halfway_leaves_the_old_map_whole_and_no_temporary(explored, saved, tmp_path, monkeypatch):
    """A library caller's ``save_map`` replaces the file whole: a failure inside the write (standing for a kill)
    leaves the old bytes and no ``.NAME.PID.HEX.tmp`` beside them."""
    from aifgraph.models.navigation import persistence

    path = saved
    old = path.read_bytes()

    def killed_halfway(file, **arrays):
        file.write(b"PK half a map")
        raise KeyboardInterrupt

    monkeypatch.setattr(persistence.np, "savez_compressed", killed_halfway)
    with pytest.raises(KeyboardInterrupt):
        save_map(path, explored[0].model)
    assert path.read_bytes() == old
    assert [p.name for p in tmp_path.iterdir()] == ["map.npz"]


def test_a_large_map_is_read_in_memory_linear_in_its_states():
    """``from_arrays`` sums ``min(c_i, c_j)`` over ``i`` for each state without an ``n x n`` table: on 20,000
    states (a table would be 3.2 GB) it traces far less than one, and the sums are the brute-force ones on a
    slice small enough to tabulate."""
    import tracemalloc

    from aifgraph.models.navigation.model import _sums_of_minima

    rng = np.random.default_rng(0)
    small = np.repeat(rng.random(40), 3)
    np.testing.assert_allclose(_sums_of_minima(small), np.minimum(small[:, None], small[None, :]).sum(axis=0),
                               rtol=1e-12)
    large = 1.0 / np.arange(1, 20_001)
    tracemalloc.start()
    _sums_of_minima(large)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 20 * large.nbytes
