"""CPU time of one step of the pose-state-observation agent, against the authors' way of scoring policies, and
its memory as the map grows.

1. grid_3x3, the paper's agent (145 policies of length 6; fixed-point inference, then MMP), 10 seeded runs
   to the step the structure is learned. At every step of the fixed-point runs the same decision is scored
   again by a baseline written here the way the authors' code does it: for each of the 145 policies, roll
   the dense belief over all states forward step by step with the dense ``B`` and score the joint
   colour-and-pose mutual information with dense matrices (the likelihood of every (colour, pose) outcome,
   zero rows dropped). The baseline times only that EFE loop; ours is the whole step (inference, learning,
   growth, planning, action), so the ratio is conservative. The two must give the same best ``neg_efe``
   per first action (checked, the largest gap reported). A second same-run baseline is the authors' actual
   code path: pymdp legacy's ``control.update_posterior_policies`` on the same dense model and belief.
   Both baselines score the model's own ``B_s`` (``PAPER``'s, the authors' uniform prior included), the
   ``B`` the planner scores too.
2. A seeded random 30x30 world (``envs.random_world(30, 30, 16, seed=0)``, 900 rooms), the explorer
   configuration until the structure is learned: median step time overall and by map size, the bytes of
   ``B_s``, ``A_o`` and ``A_p`` when the map reaches 100, 400 and 900 states (linear in the states: the
   bytes per state stay put), beside what a dense ``B`` would take; and the baseline's time at those sizes.

Targets: at most 5 ms per step on grid_3x3 (the authors' agent: about 0.46 CPU s per step there), at most
50 ms on the 30x30 world. Times are CPU seconds (``time.process_time``) on a shared machine.

Run ``python benchmarks/agent_step.py``; prints the figures and writes ``benchmarks/results/agent_step.json``.
"""

from __future__ import annotations

import os
import platform
import time
from dataclasses import asdict, dataclass, replace

import numpy as np
from pymdp.legacy import control, utils
from scipy.special import entr

from aifgraph.envs import RoomsEnv, named_world, random_world
from aifgraph.experiments.agents import start_room
from aifgraph.experiments.episode import run_episode
from aifgraph.models.navigation.agent import NavigationAgent
from aifgraph.models.navigation.config import EXPLORER, PAPER
from aifgraph.planners import corner_policies
from results_file import write_results



@dataclass(frozen=True)
class BenchmarkConfig:
    """What is measured.

    Attributes:
        small_world: the world of part 1.
        small_seeds: seeded runs in it (start room and actions from the seed, as ``agent_sweep.py``).
        small_max_steps: step limit there.
        large_size: side of the random world of part 2.
        large_colours: its number of colours.
        large_seed: its seed (world and agent).
        large_max_steps: step limit there.
        memory_sizes: map sizes (states) at which memory and the baseline are measured.
        size_bin: width (states) of the map-size bins of the step times.
    """

    small_world: str = "grid_3x3"
    small_seeds: int = 10
    small_max_steps: int = 400
    large_size: int = 30
    large_colours: int = 16
    large_seed: int = 0
    large_max_steps: int = 4000
    memory_sizes: tuple[int, ...] = (100, 400, 900)
    size_bin: int = 100


def per_policy_loop_neg_efe(model, belief: np.ndarray, policies: np.ndarray) -> np.ndarray:
    """The authors' way: ``neg_efe`` of each policy by rolling the dense belief and scoring dense matrices.

    Args:
        model: the agent's ``PoseStateModel`` (exported dense over all its states).
        belief: ``(num_states,)``.
        policies: ``(P, L)``.
    """
    B = model.transition_tensor()
    transitions = [np.ascontiguousarray(B[:, :, a]) for a in range(B.shape[2])]
    A_o, A_p = model.A_o.table, model.pose_tensor()
    joint = (A_o[:, None, :] * A_p[None, :, :]).reshape(-1, belief.size)
    joint = joint[joint.any(axis=1)]
    ambiguity = entr(joint).sum(axis=0)
    out = np.empty(len(policies))
    for k, policy in enumerate(policies):
        q, total = belief, 0.0
        for action in policy:
            q = transitions[action] @ q
            total += entr(joint @ q).sum() - ambiguity @ q
        out[k] = total
    return out


def pymdp_legacy_neg_efe(model, belief: np.ndarray, policies: np.ndarray) -> np.ndarray:
    """``neg_efe`` of each policy by pymdp legacy (state information gain only, as exploration scores)."""
    A = [model.A_o.table.copy(), model.pose_tensor()]
    _, neg_efe = control.update_posterior_policies(
        utils.obj_array_from_list([belief]), utils.obj_array_from_list(A),
        utils.obj_array_from_list([model.transition_tensor()]),
        utils.obj_array_from_list([np.zeros(a.shape[0]) for a in A]), list(policies[:, :, None]),
        use_utility=False, use_states_info_gain=True)
    return neg_efe


class TimedAgent(NavigationAgent):
    """The navigation agent, recording the CPU time and map size of each step."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.cpu_seconds, self.map_sizes = [], []

    def step(self, observation):
        began = time.process_time()
        action = super().step(observation)
        self.cpu_seconds.append(time.process_time() - began)
        self.map_sizes.append(self.model.num_states)
        return action


class BaselineCheckedAgent(TimedAgent):
    """Also times the baseline on every decision and records its gap to the planner's scores."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.policies = corner_policies(self.config.lookahead)
        self.baseline_seconds, self.gaps, self.legacy_seconds, self.legacy_gaps = [], [], [], []

    def step(self, observation):
        action = super().step(observation)
        for score, seconds, gaps in ((per_policy_loop_neg_efe, self.baseline_seconds, self.gaps),
                                     (pymdp_legacy_neg_efe, self.legacy_seconds, self.legacy_gaps)):
            began = time.process_time()
            neg_efe = score(self.model, self.belief, self.policies)
            seconds.append(time.process_time() - began)
            best = np.full(5, -np.inf)
            np.maximum.at(best, self.policies[:, 0], neg_efe)
            ours = self.last_plan.first_action_neg_efe
            scored = np.isfinite(ours)
            gaps.append(float(np.abs(best[scored] - ours[scored]).max()))
        return action


def small_world(config: BenchmarkConfig) -> dict:
    world = named_world(config.small_world)
    rows, baseline, gaps, legacy, legacy_gaps = {}, [], [], [], []
    paper = PAPER
    for name, agent_config, agent_class in (("paper (fixed point)", paper, BaselineCheckedAgent),
                                            ("paper (MMP)", replace(paper, inference="mmp"), TimedAgent)):
        ours, steps = [], 0
        for seed in range(config.small_seeds):
            agent = agent_class(agent_config, seed=seed)
            trace = run_episode(RoomsEnv(world), agent, max_steps=config.small_max_steps, start=start_room(world, seed))
            steps += len(trace.actions)
            ours += agent.cpu_seconds
            if agent_class is BaselineCheckedAgent:
                baseline += agent.baseline_seconds
                gaps += agent.gaps
                legacy += agent.legacy_seconds
                legacy_gaps += agent.legacy_gaps
        rows[name] = {"steps": steps, "ours_ms_median": 1e3 * float(np.median(ours)),
                      "ours_ms_p90": 1e3 * float(np.percentile(ours, 90))}
    reference = rows["paper (fixed point)"]
    reference["baseline_ms_median"] = 1e3 * float(np.median(baseline))
    reference["baseline_over_ours"] = reference["baseline_ms_median"] / reference["ours_ms_median"]
    reference["largest_neg_efe_gap"] = max(gaps)
    reference["legacy_ms_median"] = 1e3 * float(np.median(legacy))
    reference["largest_legacy_neg_efe_gap"] = max(legacy_gaps)
    for row in rows.values():
        row["baseline_over_ours"] = reference["baseline_ms_median"] / row["ours_ms_median"]
        row["legacy_over_ours"] = reference["legacy_ms_median"] / row["ours_ms_median"]
    return rows


class LargeWorldAgent(TimedAgent):
    """Records memory, and times the baseline once, when the map first reaches each of ``sizes``."""

    def __init__(self, *args, sizes, **kwargs):
        super().__init__(*args, **kwargs)
        self.sizes = list(sizes)
        self.at_size = []
        self.policies = corner_policies(self.config.lookahead)

    def step(self, observation):
        action = super().step(observation)
        model = self.model
        if self.sizes and model.num_states >= self.sizes[0]:
            self.sizes.pop(0)
            began = time.process_time()
            per_policy_loop_neg_efe(model, self.belief, self.policies)
            baseline = time.process_time() - began
            n = model.num_states
            self.at_size.append({
                "num_states": n,
                "step_ms": 1e3 * self.cpu_seconds[-1],
                "baseline_ms": 1e3 * baseline,
                "B_bytes": model.B.nbytes,
                "A_o_bytes": model.A_o.counts.nbytes + model.A_o.table.nbytes,
                "A_p_bytes": model.A_p.nbytes,
                "dense_B_bytes": n * n * 5 * 8,
            })
            row = self.at_size[-1]
            row["model_bytes_per_state"] = (row["B_bytes"] + row["A_o_bytes"] + row["A_p_bytes"]) / n
        return action


def large_world(config: BenchmarkConfig) -> dict:
    world = random_world(config.large_size, config.large_size, config.large_colours, seed=config.large_seed)
    agent = LargeWorldAgent(EXPLORER, seed=config.large_seed, sizes=config.memory_sizes)
    trace = run_episode(RoomsEnv(world), agent, max_steps=config.large_max_steps, start=world.rooms[0])
    seconds, sizes = np.array(agent.cpu_seconds), np.array(agent.map_sizes)
    bins = []
    for low in range(0, int(sizes.max()) + 1, config.size_bin):
        inside = (sizes >= low) & (sizes < low + config.size_bin)
        if inside.any():
            bins.append({"states": f"{low}-{low + config.size_bin - 1}", "steps": int(inside.sum()),
                         "ms_median": 1e3 * float(np.median(seconds[inside]))})
    return {"rooms": world.n_rooms, "steps_discovery": trace.steps_discovery,
            "steps_structure": trace.steps_structure, "steps": len(trace.actions),
            "ms_median": 1e3 * float(np.median(seconds)), "ms_p90": 1e3 * float(np.percentile(seconds, 90)),
            "ms_max": 1e3 * float(seconds.max()), "by_map_size": bins, "at_size": agent.at_size}


def main(config: BenchmarkConfig = BenchmarkConfig()) -> dict:
    small = small_world(config)
    large = large_world(config)
    result = {"benchmark": "agent_step", "config": asdict(config),
              "machine": {"python": platform.python_version(), "processor": platform.processor(),
                          "cpus": os.cpu_count()},
              "small_world": small, "large_world": large}
    print(f"## {config.small_world}, CPU ms per step (145 policies of length 6)")
    reference = small["paper (fixed point)"]
    print(f"baselines (the same decisions): dense per-policy loop {reference['baseline_ms_median']:.2f} ms, "
          f"pymdp legacy {reference['legacy_ms_median']:.1f} ms")
    print(f"{'agent':<22}{'steps':>6}{'median':>9}{'p90':>8}{'loop/ours':>11}{'legacy/ours':>13}")
    for name, row in small.items():
        print(f"{name:<22}{row['steps']:>6}{row['ours_ms_median']:>9.2f}{row['ours_ms_p90']:>8.2f}"
              f"{row['baseline_over_ours']:>11.1f}{row['legacy_over_ours']:>13.1f}")
    print(f"largest gap to our best neg_efe per first action: loop {reference['largest_neg_efe_gap']:.1e}, "
          f"pymdp legacy {reference['largest_legacy_neg_efe_gap']:.1e} (its exp(-16) floors)")
    print(f"\n## random {config.large_size}x{config.large_size} world ({large['rooms']} rooms), explorer")
    print(f"discovery at step {large['steps_discovery']}, structure learned at step {large['steps_structure']}; "
          f"CPU ms per step: median {large['ms_median']:.2f}, p90 {large['ms_p90']:.2f}, max {large['ms_max']:.2f}")
    print(f"{'map states':<12}{'steps':>6}{'median ms':>11}")
    for row in large["by_map_size"]:
        print(f"{row['states']:<12}{row['steps']:>6}{row['ms_median']:>11.2f}")
    print(f"{'states':>7}{'step ms':>9}{'baseline ms':>13}{'B bytes':>10}{'A_o bytes':>11}{'A_p bytes':>11}"
          f"{'bytes/state':>13}{'dense B bytes':>15}")
    for row in large["at_size"]:
        print(f"{row['num_states']:>7}{row['step_ms']:>9.2f}{row['baseline_ms']:>13.1f}{row['B_bytes']:>10}"
              f"{row['A_o_bytes']:>11}{row['A_p_bytes']:>11}{row['model_bytes_per_state']:>13.0f}"
              f"{row['dense_B_bytes']:>15}")
    print(f"wrote {write_results('agent_step', result)}")
    return result


if __name__ == "__main__":
    main()
