"""The agent names behind the command line: what each runs, labels, starts, step limits, a run's summary."""

import numpy as np
import pytest

from aifgraph.envs import named_world, parse_layout
from aifgraph.experiments.agents import (AGENTS, CSCG_CONFIGS, OURS_CONFIGS, RUN_FIELDS, AgentOptions, check_agent,
                                         goal_distance, label, navigation_config, run, run_goal, run_spec,
                                         snapshot_plan, start_room, step_limit, steps_lost)
from aifgraph.experiments.sweep import RunSpec
from aifgraph.models.navigation.config import IMPROVED, PAPER

SQUARE = parse_layout("0 1\n2 3\n", name="square")


def test_every_agent_name_is_ours_or_a_cscg_baseline():
    assert set(AGENTS) == set(OURS_CONFIGS) | set(CSCG_CONFIGS)


def test_ours_is_the_improved_config_and_ours_paper_the_papers_agent():
    assert navigation_config("ours") == IMPROVED
    assert navigation_config("ours_paper") == PAPER


def test_options_reach_the_config():
    config = navigation_config("ours_paper", AgentOptions(inference="mmp", planner="tree", door_sense=False))
    assert (config.inference, config.planner, config.door_sense) == ("mmp", "tree", False)


def test_labels_name_the_inference_of_ours_and_only_non_default_options():
    assert label("ours") == "ours (fixed-point)"
    assert label("ours_paper", AgentOptions(inference="mmp", door_sense=False)) == "ours_paper (mmp, no door sense)"
    assert label("cscg") == "cscg"


def test_a_cscg_baseline_refuses_options_of_ours():
    with pytest.raises(ValueError, match="takes only env"):
        check_agent("cscg_random", AgentOptions(planner="tree"))


def test_a_cscg_baseline_takes_the_env_option_and_names_it():
    check_agent("cscg", AgentOptions(env="minigrid"))
    assert label("cscg", AgentOptions(env="minigrid")) == "cscg (minigrid)"


def test_a_cscg_run_reports_every_step_and_keeps_its_learnt_transitions():
    reported = []
    outcome = run(SQUARE, "cscg", seed=0, max_steps=12, options=AgentOptions(env="minigrid"),
                  on_step=lambda step, limit: reported.append((step, limit)))
    assert reported == [(t, 12) for t in range(outcome.summary["steps_run"] + 1)]
    states = outcome.cscg.map_states()
    B = outcome.cscg.model.transition_tensor()
    assert B.shape[2] == 5 and set(states.values()) <= set(range(B.shape[0]))
    assert (0, 0) in states  # the start room has a clone


def test_an_unknown_agent_is_refused():
    with pytest.raises(ValueError, match="known agents"):
        check_agent("oracle")


@pytest.mark.parametrize("field, value", [("inference", "exact"), ("planner", "greedy"), ("env", "atari")])
def test_an_unknown_option_is_refused(field, value):
    with pytest.raises(ValueError, match=field):
        AgentOptions(**{field: value})


def test_the_papers_step_limits_are_400_for_the_3x3_worlds_and_600_for_the_others():
    assert step_limit(named_world("grid_3x3")) == step_limit(named_world("grid_3x3_alias")) == 400
    assert step_limit(named_world("grid_t_maze")) == 600  # 8 rooms, but not a 3x3 world
    assert step_limit(named_world("grid_donut")) == 600


def test_the_start_of_a_seed_is_the_same_for_every_agent():
    world = named_world("grid_4x4")
    starts = {run(world, agent, seed=7, max_steps=0).summary["start"][0] for agent in ("ours", "cscg_random")}
    assert starts == {start_room(world, 7)[0]}


def test_a_run_summary_reports_the_oracle_and_the_steps_run():
    summary = run(SQUARE, "ours_paper", seed=0, start=(0, 0)).summary
    assert summary["oracle"] == 3 and summary["oracle_exact"]
    assert summary["steps_run"] == summary["steps_structure"]  # the episode stops when the structure is learned


def test_a_cscg_run_has_ten_clones_per_symbol():
    summary = run(SQUARE, "cscg_random", seed=0, max_steps=10).summary
    assert summary["n_states"] == 10 * 4 and summary["steps_run"] <= 10


def test_a_run_summary_has_every_run_field():
    for agent in ("ours", "cscg_random"):
        summary = run(SQUARE, agent, seed=0, max_steps=10).summary
        assert set(RUN_FIELDS) <= set(summary), agent


def test_a_run_summary_reports_the_papers_criterion_and_the_clean_map_apart():
    """``ours`` at slip 0.2 and colour noise 0.1 on grid_3x3_alias, seed 1 from (0, 0): learnt by the paper's
    criterion, with 3 rooms mapped twice; the robust agent in the same world maps it cleanly."""
    options = AgentOptions(slip=0.2, colour_noise=0.1)
    world = named_world("grid_3x3_alias")
    ours = run(world, "ours", seed=1, start=(0, 0), options=options).summary
    assert ours["success"] is True and ours["rooms_mapped_twice"] == 3
    assert ours["clean_map"] is False and ours["success_clean"] is False
    robust = run(world, "ours_robust", seed=1, start=(0, 0), options=options).summary
    assert robust["success"] is True and robust["clean_map"] is True and robust["success_clean"] is True


def test_a_cscg_run_does_not_score_its_map_room_by_room():
    summary = run(SQUARE, "cscg_random", seed=0, max_steps=10).summary
    assert summary["clean_map"] is None and summary["success_clean"] is None


def test_a_run_spec_runs_the_named_world_with_its_options():
    summary = run_spec(RunSpec("grid_t_maze", "ours", 1, 50, (("inference", "mmp"),)))
    assert summary["world"] == "grid_t_maze" and summary["label"] == "ours (mmp)" and summary["max_steps"] == 50


def test_a_plan_snapshot_starts_every_imagined_path_at_the_agent():
    outcome = run(SQUARE, "ours", seed=0, start=(0, 0), record_plans=True)
    first = outcome.plans[0]
    assert first.step == 0 and first.pose == (0, 0)
    assert (first.imagined[:, 0] == (0, 0)).all()
    assert first.neg_efe.shape == (first.policies.shape[0],) == (145,)


def test_once_the_structure_is_learnt_every_imagined_path_is_the_true_walk():
    outcome = run(SQUARE, "ours", seed=0, start=(0, 0), record_plans=True)
    assert outcome.summary["success"]
    plan = outcome.plans[-1]
    here = tuple(int(v) for v in np.add(plan.pose, outcome.start))
    for policy, imagined in zip(plan.policies, plan.imagined + np.asarray(outcome.start)):
        walk = [here]
        for action in policy:
            walk.append(SQUARE.move(walk[-1], int(action)))
        assert [tuple(cell) for cell in imagined] == walk, policy


def test_a_plan_snapshot_scores_the_plan_the_agent_made():
    outcome = run(SQUARE, "ours_paper", seed=3, start=(1, 1), record_plans=True)
    again = snapshot_plan(outcome.agent, outcome.plans[-1].step)
    recorded = outcome.agent.last_plan.first_action_neg_efe  # nan for the actions the agent could not take
    for action in np.flatnonzero(np.isfinite(recorded)):
        assert again.neg_efe[again.policies[:, 0] == action].max() == pytest.approx(recorded[action])


def test_the_goal_distance_is_the_shortest_path_to_a_room_of_the_colour():
    assert goal_distance(SQUARE, (0, 0), 3) == 2
    assert goal_distance(SQUARE, (0, 0), 0) == 0


def test_a_goal_run_stops_in_a_room_of_the_goal_colour():
    outcome = run_goal(SQUARE, 3, seed=0, start=(0, 0))
    assert outcome.summary["success"]
    assert SQUARE.colour(outcome.poses[-1]) == 3


def test_a_goal_run_takes_only_our_agents():
    with pytest.raises(ValueError, match="agent must be one of ours, ours_paper, ours_robust, got 'cscg'"):
        run_goal(SQUARE, 3, seed=0, agent="cscg")


def test_steps_lost_counts_the_steps_before_the_first_that_is_not_lost():
    assert steps_lost(["lost", "lost", "tracking", "lost"]) == 2
    assert steps_lost(["relocalised", "tracking"]) == 0
    assert steps_lost(["lost", "lost"]) == 1  # never re-localised: every action (one, between the two steps)


def test_a_goal_run_can_set_a_switch_back_to_the_papers_rule():
    outcome = run_goal(SQUARE, 3, seed=0, start=(0, 0), agent="ours", paper_rules=["settle_on_goal"])
    assert not outcome.agent.config.settle_on_goal and outcome.agent.config.goal_search
    assert outcome.summary["label"] == "ours (fixed-point), paper's settle_on_goal, goal"
    with pytest.raises(ValueError, match="paper_rules must be a sequence of names of SWITCHES"):
        run_goal(SQUARE, 3, seed=0, agent="ours", paper_rules=["settle"])
    with pytest.raises(ValueError, match="improved_rules must be a sequence"):
        run_goal(SQUARE, 3, seed=0, improved_rules="settle_on_goal")  # a name, not a sequence of names
    paper = run_goal(SQUARE, 3, seed=0, start=(0, 0), improved_rules=["settle_on_goal"])
    assert paper.agent.config.settle_on_goal and not paper.agent.config.goal_search
    assert paper.summary["label"] == "ours_paper (fixed-point), with settle_on_goal, goal"
