"""One perception-action step of a grid-world POMDP: ours against pymdp legacy and pymdp JAX, in one process.

A step is what an agent does per observation: predict the prior from the last belief and action,
infer the states (one factor: exact), score every policy (expected utility plus state information
gain), take the policy posterior and pick the action (deterministic, marginal over first actions).
All three implementations see the same observation sequence and float64 arithmetic (JAX with
``JAX_ENABLE_X64``); JAX's step is one ``jax.jit`` function, timed after its first call, whose
duration is reported as the compile time.

The world: a ``side x side`` grid, one state per cell, five actions (up, right, down, left, stay; a move
into the wall stays), a noisy location sensor (``A = 0.8 I + 0.2 / n``) and a preference for the far
corner. Sizes: 25 states with 25 policies (length 2) — the reference size — and 125 policies
(length 3), then 400 states with both.

Then pymdp's T-maze and cue chaining (``envs.TMaze``, ``envs.CueChaining``: several factors, modalities that
read two or three of them, so that fixed-point inference runs its 16 iterations), ours against the jitted
JAX step alone, on one random observation sequence per task (``tasks`` in the result).

Run ``python benchmarks/pomdp_step.py``; prints a table and writes ``benchmarks/results/pomdp_step.json``.
"""

from __future__ import annotations

import os

os.environ.setdefault("JAX_ENABLE_X64", "1")

import platform  # noqa: E402
import time  # noqa: E402
from dataclasses import asdict, dataclass  # noqa: E402

import numpy as np  # noqa: E402

from aifgraph.models.pomdp import POMDP, PYMDP_JAX, PYMDP_LEGACY, construct_policies  # noqa: E402
from results_file import write_results  # noqa: E402



@dataclass(frozen=True)
class Size:
    """One benchmarked size: the grid's side and the policy length (5 ** policy_len policies)."""

    side: int
    policy_len: int
    steps: int
    legacy_steps: int


@dataclass(frozen=True)
class BenchmarkConfig:
    """What is measured.

    Attributes:
        sizes: the sizes, reference size first.
        repeats: rounds; each round times one run of every implementation, and the median over
            rounds is reported (with the median of the per-round ratios).
        sensor_accuracy: weight of the true cell in the location sensor ``A``.
        goal_preference: log-preference ``C`` of the far corner's observation (0 elsewhere).
        gamma: policy precision.
        seed: seed of the observation sequence.
        task_steps: steps per timed run on the T-maze and cue chaining.
        task_policy_len: policy length there.
    """

    sizes: tuple[Size, ...] = (
        Size(side=5, policy_len=2, steps=200, legacy_steps=100),
        Size(side=5, policy_len=3, steps=100, legacy_steps=20),
        Size(side=20, policy_len=2, steps=20, legacy_steps=3),
        Size(side=20, policy_len=3, steps=5, legacy_steps=1),
    )
    repeats: int = 9
    task_steps: int = 200
    task_policy_len: int = 2
    sensor_accuracy: float = 0.8
    goal_preference: float = 3.0
    gamma: float = 16.0
    seed: int = 0


def grid_world(side: int, config: BenchmarkConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``A (n, n)``, ``B (n, n, 5)``, ``C (n,)``, ``D (n,)`` of the grid world."""
    n = side * side
    B = np.zeros((n, n, 5))
    for s in range(n):
        r, c = divmod(s, side)
        for a, (rr, cc) in enumerate([(r - 1, c), (r, c + 1), (r + 1, c), (r, c - 1), (r, c)]):
            target = rr * side + cc if 0 <= rr < side and 0 <= cc < side else s
            B[target, s, a] = 1.0
    A = config.sensor_accuracy * np.eye(n) + (1.0 - config.sensor_accuracy) / n
    C = np.zeros(n)
    C[-1] = config.goal_preference
    return A, B, C, np.full(n, 1.0 / n)


def time_per_step_ms(run, steps: int) -> float:
    """Mean wall time per step of one run of ``steps`` steps, in ms."""
    start = time.perf_counter()
    run(steps)
    return (time.perf_counter() - start) / steps * 1e3


def ours(matrices, policy_len, observations, config, conventions=PYMDP_JAX):
    """A run function of our model, the first step's ``neg_efe`` per policy, and that first step's wall time.

    The first step of a process includes loading the engine's compiled (numba, cached on disk)
    contraction kernel; later models and sizes reuse it.
    """
    A, B, C, D = matrices
    model = POMDP([A], [B], C=[C], D=[D], conventions=conventions)
    policies = construct_policies(model.num_controls, policy_len)
    stay = np.array([4])

    def run(count):
        qs, action = model.D, stay
        for t in range(count):
            prior = model.predict_states(qs, action)
            qs = model.infer_states([observations[t]], prior=prior)
            q_pi, neg_efe = model.infer_policies(qs, policies, gamma=config.gamma)
            action = model.sample_action(q_pi, policies)
        return neg_efe

    start = time.perf_counter()
    first = run(1)
    return run, first, time.perf_counter() - start


def legacy(matrices, policy_len, observations, config):
    """A run function of a pymdp legacy Agent, and the first step's ``neg_efe`` (legacy's ``G``)."""
    from pymdp.legacy.agent import Agent

    A, B, C, D = matrices
    kwargs = POMDP([A], [B], C=[C], D=[D], conventions=PYMDP_LEGACY).to_pymdp("legacy")

    agent = Agent(**kwargs, policy_len=policy_len, gamma=config.gamma)

    def run(count):
        agent.reset()
        agent.action = None  # reset() keeps the last action; the first step's prior is D
        for t in range(count):
            agent.infer_states([observations[t]])
            _, neg_efe = agent.infer_policies()
            agent.sample_action()
        return neg_efe

    return run, run(1)


def jax_jitted(matrices, policy_len, observations, config):
    """A run function of a pymdp JAX Agent's jitted step, the first step's ``neg_efe``, and the compile time."""
    import jax
    import jax.numpy as jnp
    from pymdp.agent import Agent

    A, B, C, D = matrices
    agent = Agent(
        A=[jnp.asarray(A)], B=[jnp.asarray(B)], C=[jnp.asarray(C)], D=[jnp.asarray(D)],
        policy_len=policy_len, gamma=config.gamma, action_selection="deterministic", sampling_mode="marginal",
    )

    @jax.jit
    def step(agent, qs, action, obs):
        prior = agent.update_empirical_prior(action, qs)
        qs = agent.infer_states([obs], prior)
        q_pi, neg_efe = agent.infer_policies(qs)
        return qs, agent.sample_action(q_pi), neg_efe

    initial = [agent.D[0][:, None, :]]
    stay = jnp.array([[4]])
    obs = [jnp.array([o]) for o in observations]
    start = time.perf_counter()
    _, _, first = jax.block_until_ready(step(agent, initial, stay, obs[0]))
    compile_s = time.perf_counter() - start

    def run(count):
        qs, action = initial, stay
        for t in range(count):
            qs, action, neg_efe = step(agent, qs, action, obs[t])
        jax.block_until_ready(neg_efe)

    return run, np.asarray(first)[0], compile_s


def task_rows(config: BenchmarkConfig) -> list[dict]:
    """Ours against pymdp JAX's jitted step on the T-maze and cue chaining (the tasks' own ``A, B, C, D``)."""
    import jax
    import jax.numpy as jnp
    from pymdp.agent import Agent

    from aifgraph.envs import CueChaining, TMaze

    rng = np.random.default_rng(config.seed)
    rows = []
    for name, env in [("tmaze", TMaze()), ("cue_chaining", CueChaining())]:
        t = env.tables()
        model = POMDP(t["A"], t["B"], C=t["C"], D=t["D"], A_dependencies=t["A_dependencies"],
                      B_dependencies=t["B_dependencies"], conventions=PYMDP_JAX)
        policies = construct_policies(model.num_controls, config.task_policy_len)
        observations = [[int(rng.integers(0, n)) for n in model.num_obs] for _ in range(config.task_steps)]
        start = np.zeros(model.num_factors, dtype=np.int64)

        def ours_run(count, model=model, policies=policies, observations=observations, start=start):
            qs, action = model.D, start
            for k in range(count):
                prior = model.predict_states(qs, action)
                qs = model.infer_states(observations[k], prior=prior, num_iter=16)
                q_pi, neg_efe = model.infer_policies(qs, policies, gamma=config.gamma)
                action = model.sample_action(q_pi, policies)
            return neg_efe

        began = time.perf_counter()
        ours_first = ours_run(1)
        ours_first_s = time.perf_counter() - began
        agent = Agent(
            A=[jnp.asarray(a) for a in t["A"]], B=[jnp.asarray(b) for b in t["B"]],
            C=[jnp.asarray(c) for c in t["C"]], D=[jnp.asarray(d) for d in t["D"]],
            A_dependencies=t["A_dependencies"], B_dependencies=t["B_dependencies"],
            policy_len=config.task_policy_len, gamma=config.gamma,
            action_selection="deterministic", sampling_mode="marginal",
        )

        @jax.jit
        def step(agent, qs, action, obs):
            prior = agent.update_empirical_prior(action, qs)
            qs = agent.infer_states(obs, prior)
            q_pi, neg_efe = agent.infer_policies(qs)
            return qs, agent.sample_action(q_pi), neg_efe

        initial = [d[:, None, :] for d in agent.D]
        first_action = jnp.asarray(start[None])
        obs = [[jnp.array([o]) for o in step_obs] for step_obs in observations]
        began = time.perf_counter()
        _, _, jax_first = jax.block_until_ready(step(agent, initial, first_action, obs[0]))
        compile_s = time.perf_counter() - began

        def jax_run(count, agent=agent, initial=initial, first_action=first_action, obs=obs, step=step):
            qs, action = initial, first_action
            for k in range(count):
                qs, action, neg_efe = step(agent, qs, action, obs[k])
            jax.block_until_ready(neg_efe)

        times = {"ours": [], "jax": []}
        for _ in range(config.repeats):
            times["ours"].append(time_per_step_ms(ours_run, config.task_steps))
            times["jax"].append(time_per_step_ms(jax_run, config.task_steps))
        rows.append(
            dict(
                task=name,
                num_states=model.num_states,
                num_policies=len(policies),
                ours_ms=float(np.median(times["ours"])),
                jax_jit_ms=float(np.median(times["jax"])),
                ours_over_jax=float(np.median(np.divide(times["ours"], times["jax"]))),
                jax_compile_s=compile_s,
                ours_first_step_s=ours_first_s,
                first_neg_efe_gap_jax=float(np.abs(ours_first - np.asarray(jax_first)[0]).max()),
            )
        )
    return rows


def main(config: BenchmarkConfig = BenchmarkConfig()) -> dict:
    rng = np.random.default_rng(config.seed)
    rows = []
    for size in config.sizes:
        n = size.side * size.side
        matrices = grid_world(size.side, config)
        observations = [int(o) for o in rng.integers(0, n, size=max(size.steps, size.legacy_steps))]
        ours_run, ours_first, ours_first_s = ours(matrices, size.policy_len, observations, config)
        legacy_run, legacy_first = legacy(matrices, size.policy_len, observations, config)
        _, ours_legacy_first, _ = ours(matrices, size.policy_len, observations, config, PYMDP_LEGACY)
        jax_run, jax_first, jax_compile_s = jax_jitted(matrices, size.policy_len, observations, config)
        # Rounds interleave the three so that a change of machine load hits all of them alike.
        times = {"ours": [], "legacy": [], "jax": []}
        for _ in range(config.repeats):
            times["ours"].append(time_per_step_ms(ours_run, size.steps))
            times["legacy"].append(time_per_step_ms(legacy_run, size.legacy_steps))
            times["jax"].append(time_per_step_ms(jax_run, size.steps))
        ours_ms, legacy_ms, jax_ms = (float(np.median(times[k])) for k in ("ours", "legacy", "jax"))
        ratio_legacy = float(np.median(np.divide(times["ours"], times["legacy"])))
        ratio_jax = float(np.median(np.divide(times["ours"], times["jax"])))
        rows.append(
            dict(
                num_states=n,
                num_policies=5**size.policy_len,
                policy_len=size.policy_len,
                ours_ms=ours_ms,
                legacy_ms=legacy_ms,
                jax_jit_ms=jax_ms,
                jax_compile_s=jax_compile_s,
                ours_first_step_s=ours_first_s,
                ours_over_legacy=ratio_legacy,
                ours_over_jax=ratio_jax,
                # Sanity check that the three solve the same problem: the first step's neg_efe per
                # policy, against legacy under PYMDP_LEGACY and against JAX under PYMDP_JAX.
                first_neg_efe_gap_legacy=float(np.abs(ours_legacy_first - legacy_first).max()),
                first_neg_efe_gap_jax=float(np.abs(ours_first - jax_first).max()),
            )
        )
    reference = rows[0]
    for row in rows:
        row["ours_growth"] = row["ours_ms"] / reference["ours_ms"]
        row["jax_growth"] = row["jax_jit_ms"] / reference["jax_jit_ms"]
        row["legacy_growth"] = row["legacy_ms"] / reference["legacy_ms"]
    result = dict(
        benchmark="pomdp_step",
        config=asdict(config),
        machine=dict(python=platform.python_version(), processor=platform.processor(), cpus=os.cpu_count()),
        rows=rows,
    )
    header = (
        f"{'states':>6} {'policies':>8} {'ours ms':>9} {'legacy ms':>10} {'jax jit ms':>10} {'/legacy':>8} {'/jax':>6}"
        f" {'ours 1st s':>10} {'jax compile s':>13}"
    )
    print(header)
    for row in rows:
        print(
            f"{row['num_states']:>6} {row['num_policies']:>8} {row['ours_ms']:>9.3f} {row['legacy_ms']:>10.2f} "
            f"{row['jax_jit_ms']:>10.3f} {row['ours_over_legacy']:>8.3f} {row['ours_over_jax']:>6.2f}"
            f" {row['ours_first_step_s']:>10.3f} {row['jax_compile_s']:>13.2f}"
        )
    load = os.getloadavg()
    result["tasks"] = task_rows(config)
    result["load_average"] = dict(grid_end=list(load), tasks_end=list(os.getloadavg()))
    print(f"{'task':>12} {'policies':>8} {'ours ms':>9} {'jax jit ms':>10} {'/jax':>6} {'jax compile s':>13}")
    for row in result["tasks"]:
        print(
            f"{row['task']:>12} {row['num_policies']:>8} {row['ours_ms']:>9.3f} {row['jax_jit_ms']:>10.3f}"
            f" {row['ours_over_jax']:>6.2f} {row['jax_compile_s']:>13.2f}"
        )
    print(f"load average (1, 5, 15 min): {result['load_average']}")
    print(f"wrote {write_results('pomdp_step', result)}")
    return result


if __name__ == "__main__":
    main()
