"""Record one free exploration episode of the authors' agent as a reference fixture (see README.md).

Run with the authors' repository (``my-name-is-D/high_level_nav_planning``) as the working directory, in an
environment with numpy 1.26 and what their modules import (scipy, pandas, seaborn, matplotlib, igraph,
imageio)::

    cd path/to/high_level_nav_planning && MPLBACKEND=Agg python path/to/record.py grid_t_maze 0,0 0 VANILLA out.npz

Arguments: a world of theirs (``envs/minigrid.py::setup_grid``) or one of :data:`EXTRA_LAYOUTS`; the start
``row,col``; the seed given to ``np.random.seed`` before their agent is built; ``VANILLA`` or ``MMP``; the
output file. Their agent is built and driven as their ``navigation_testbench.py`` and
``minigrid_navigation.minigrid_exploration`` do (``Ours_V4_2``, lookahead 6, marginal sampling, exploration
settings), in their own ``GridWorldEnv``, and the run stops where theirs stops: at the first step at which
their ``transition_explo_reached`` holds, or after ``MAX_STEPS``. Nothing of their code is changed; this file
only reads their agent's attributes after each step. The keys written are the README's.
"""

import contextlib
import importlib
import io
import sys

import numpy as np

EXTRA_LAYOUTS = {
    "spiral": [[0, 1, 2, 3],
               [-1, -1, -1, 4],
               [10, 11, -1, 5],
               [9, 8, 7, 6]],
}
"""Layouts that are not among theirs (colour per cell, -1 void), set as their environment's ``rooms``."""

MAX_STEPS = 100
ACTIONS = {"LEFT": 0, "RIGHT": 1, "UP": 2, "DOWN": 3, "STAY": 4}


def record(world, start, seed, inference):
    """The arrays of one episode (README.md's keys), their agent run freely from ``start``."""
    # their repository's own top-level modules (its envs/ is theirs, not this project's old top-level name)
    GridWorldEnv = importlib.import_module("envs.minigrid").GridWorldEnv
    from minigrid_navigation import transition_explo_reached
    from ours.V4_2 import Ours_V4_2

    env = GridWorldEnv(world if world not in EXTRA_LAYOUTS else "grid_3x3", dict(ACTIONS))
    if world in EXTRA_LAYOUTS:
        env.rooms = np.array(EXTRA_LAYOUTS[world])
    perfect_B, desired_state_mapping = env.define_perfect_B()
    (colour, pose), _ = env.reset(start)
    np.random.seed(seed)
    model = Ours_V4_2(num_obs=2, num_states=2, observations=[colour], learning_rate_pB=3.0,
                      actions=dict(ACTIONS), lookahead=6, inference_algo=inference)
    model.test_display_policy_imagination = True
    model.sampling_mode = "marginal"
    model.lookahead_distance = False
    model.explo_oriented_navigation(inference_algo=inference)
    out = {"rooms": env.rooms.copy(), "start": np.array(start),
           "policies": np.array([p[:, 0] for p in model.policies])}
    real_pose_dict = {model.current_pose: pose}

    def snapshot(t):
        out[f"q_{t}"] = np.array(model.get_belief_over_states()[0], dtype=np.float64)
        out[f"pB_{t}"] = np.array(model.pB[0][:, :, :4], dtype=np.float64)
        out[f"A0_{t}"] = np.array(model.A[0], dtype=np.float64)
        out[f"A1_{t}"] = np.array(model.A[1], dtype=np.float64)
        if inference == "MMP":
            out[f"F_{t}"] = np.array(model.F, dtype=np.float64)

    snapshot(0)
    possible = env.get_next_possible_motions(pose, no_stay=False)
    actions, learned = [], -1
    for t in range(1, MAX_STEPS + 1):
        action, info = model.infer_action(next_possible_actions=possible)
        out[f"G_{t - 1}"] = np.array(info["efe"], dtype=np.float64)
        if inference == "MMP":
            out[f"qpi_{t - 1}"] = np.array(info["qpi"], dtype=np.float64)
        model.initialise_current_pose([colour])
        model.infer_pose(action, possible)
        (colour, pose), _, _, _ = env.step(action, pose)
        possible = env.get_next_possible_motions(pose, no_stay=False)
        model.agent_step_update(action, [colour], possible)
        real_pose_dict[model.current_pose] = pose
        actions.append(action)
        snapshot(t)
        if transition_explo_reached(model, perfect_B, desired_state_mapping, env.possible_actions,
                                    tolerance_margin=0.4, real_pose_dict=real_pose_dict):
            learned = t
            break
    out["actions"] = np.array(actions, dtype=np.int64)
    out["steps_structure"] = np.array(learned)
    return out


def main(argv):
    world, start, seed, inference, path = argv
    start = tuple(int(v) for v in start.split(","))
    with contextlib.redirect_stdout(io.StringIO()):  # their code prints every step
        arrays = record(world, start, int(seed), inference)
    np.savez_compressed(path, **arrays)
    print(path, "actions", arrays["actions"].tolist(), "structure at", int(arrays["steps_structure"]))


if __name__ == "__main__":
    sys.path.insert(0, ".")
    main(sys.argv[1:])
