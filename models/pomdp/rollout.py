"""The perception-action loop of an :class:`~models.pomdp.agent.Agent` in a gymnasium environment.

:func:`rollout` is pymdp JAX's ``rollout`` without the batch and the compile: it resets the agent and the
environment, then at each step hands the agent the observation, records what the agent believed, scored and
chose, and steps the environment with the action. pymdp's ``rollout(agent, env, num_timesteps=T)`` takes
``T + 1`` steps (its loop runs over ``T + 1`` observations); ``rollout(agent, env, T + 1)`` is the same loop.

The environment needs gymnasium's ``reset(seed=)`` and ``step(action)`` (the five-tuple) and observations
the agent reads (one outcome index per modality, such as :mod:`envs.pomdp_tasks` gives); the agent's own
draws (stochastic selection, planners) come from its ``rng``, not from ``seed``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .agent import Agent


@dataclass(frozen=True)
class Rollout:
    """What :func:`rollout` recorded, one row per step ``t`` (``T`` steps; fewer if the episode ended).

    Attributes:
        observations: ``(T, num_modalities)`` int64, the outcome the agent saw at step ``t``.
        qs: one ``(T, num_states[f])`` array per factor, the posterior after observation ``t`` (the
            agent's :attr:`~models.pomdp.agent.Agent.qs`; pymdp's ``info["qs"]``).
        q_pi: ``(T, num_policies)``, the policy posterior of step ``t`` (pymdp's ``info["qpi"]``); None
            for an agent with a planner, which has no policy posterior.
        neg_efe: ``(T, num_policies)``, the policies' negative expected free energies; None with a planner.
        actions: ``(T, num_factors)`` int64, the action taken at step ``t``.
        rewards: ``(T,)``, the environment's reward for the action of step ``t``.
        infos: the environment's ``info`` that came with observation ``t`` (reset's for ``t = 0``).
        terminated, truncated: the environment's flags after the last step (either ends the loop early).
    """

    observations: np.ndarray
    qs: list[np.ndarray]
    q_pi: np.ndarray | None
    neg_efe: np.ndarray | None
    actions: np.ndarray
    rewards: np.ndarray
    infos: list[dict]
    terminated: bool
    truncated: bool

    def __len__(self) -> int:
        return len(self.actions)


def rollout(agent: Agent, env, steps: int, seed: int | None = None) -> Rollout:
    """Run ``agent`` in ``env`` for ``steps`` steps from a new trial and a reset (module docstring).

    Args:
        agent: an :class:`~models.pomdp.agent.Agent`; it is reset first, and learns as it is set to.
        env: a gymnasium environment whose observations are one outcome index per modality.
        steps: the number of actions to take (stops earlier when the environment terminates or truncates).
        seed: the environment's ``reset(seed=)``.
    """
    if not isinstance(agent, Agent):
        raise TypeError(f"agent must be an aifgraph.models.pomdp.Agent, got {type(agent).__name__}")
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1:
        raise ValueError(f"steps must be an int >= 1, got {steps!r}")
    if not (callable(getattr(env, "reset", None)) and callable(getattr(env, "step", None))):
        raise TypeError(f"env must be a gymnasium environment (reset and step), got {type(env).__name__}")
    agent.reset()
    observation, info = env.reset(seed=seed)
    observations, beliefs, q_pi, neg_efe, actions, rewards, infos = [], [], [], [], [], [], []
    terminated = truncated = False
    for _ in range(int(steps)):
        action = agent.step(observation)
        observations.append(np.asarray(observation, dtype=np.int64))
        beliefs.append(agent.qs)
        q_pi.append(agent.q_pi)
        neg_efe.append(agent.neg_efe)
        actions.append(action)
        infos.append(info)
        observation, reward, terminated, truncated, info = env.step(action)
        rewards.append(float(reward))
        if terminated or truncated:
            break
    planned = agent.planner is not None
    return Rollout(
        observations=np.stack(observations),
        qs=[np.stack([q[f] for q in beliefs]) for f in range(len(beliefs[0]))],
        q_pi=None if planned else np.stack(q_pi),
        neg_efe=None if planned else np.stack(neg_efe),
        actions=np.stack(actions).astype(np.int64),
        rewards=np.array(rewards),
        infos=infos,
        terminated=bool(terminated),
        truncated=bool(truncated),
    )
