"""A small two-factor POMDP: compose it, run a few perception-action steps, check it against pymdp.

The world: a corridor of three cells (factor 0; actions left, stay, right) and a lamp that is off or on
(factor 1; actions wait, toggle; toggling works only in the left cell, so the lamp's transition
depends on the location too). Three modalities: where the agent is (noisy, reads the location), what
the lamp looks like (noisy, reads the lamp), and a reward that comes only in the right cell with the
lamp on (reads both factors). The agent prefers the reward.

Run ``python examples/pomdp_two_factor.py``: it prints the agent's beliefs and actions, then the
largest difference of the policies' ``neg_efe`` to pymdp's JAX and legacy agents on the same step
(rounding-level: the legacy agent is compared under :data:`PYMDP_LEGACY`, which
``POMDP.from_pymdp`` picks for legacy arguments).
"""

import os

os.environ.setdefault("JAX_ENABLE_X64", "1")

import numpy as np  # noqa: E402

from aifgraph.models.pomdp import POMDP, Agent, construct_policies  # noqa: E402

LEFT, STAY, RIGHT = 0, 1, 2
WAIT, TOGGLE = 0, 1


def corridor_lamp() -> POMDP:
    moves = np.zeros((3, 3, 3))  # B[0][next cell, cell, move]
    for cell in range(3):
        for move, step in ((LEFT, -1), (STAY, 0), (RIGHT, 1)):
            moves[min(max(cell + step, 0), 2), cell, move] = 1.0
    lamp = np.zeros((2, 2, 3, 2))  # B[1][next lamp, lamp, cell, action]: toggling works in cell 0
    for state in range(2):
        for cell in range(3):
            lamp[state, state, cell, WAIT] = 1.0
            lamp[1 - state if cell == 0 else state, state, cell, TOGGLE] = 1.0
    where = 0.85 * np.eye(3) + 0.05  # A[0][seen cell, cell]
    looks = np.array([[0.9, 0.2], [0.1, 0.8]])  # A[1][seen lamp, lamp]
    reward = np.zeros((2, 3, 2))  # A[2][reward, cell, lamp]: no reward ...
    reward[0] = 1.0
    reward[:, 2, 1] = [0.0, 1.0]  # ... except in the right cell with the lamp on
    return POMDP(
        A=[where, looks, reward],
        B=[moves, lamp],
        C=[np.zeros(3), np.zeros(2), np.array([0.0, 4.0])],
        D=[np.array([1.0, 0.0, 0.0]), np.array([0.5, 0.5])],
        A_dependencies=[[0], [1], [0, 1]],
        B_dependencies=[[0], [1, 0]],
    )


def run(model: POMDP, steps: int, seed: int) -> None:
    """Act in a world simulated from the model itself; print what the agent believes and does."""
    rng = np.random.default_rng(seed)
    agent = Agent(model, policy_len=3, gamma=16.0, sampling_mode="marginal")
    state = [0, 0]
    for t in range(steps):
        obs = [int(rng.choice(n, p=model.A[m][(slice(None), *[state[f] for f in deps])]))
               for m, (n, deps) in enumerate(zip(model.num_obs, model.A_dependencies))]
        action = agent.step(obs)
        qs = agent.qs
        print(f"t={t} obs={obs} q(cell)={np.round(qs[0], 2)} q(lamp on)={qs[1][1]:.2f} action={action.tolist()}")
        state = [int(rng.choice(3, p=model.B[0][:, state[0], action[0]])),
                 int(rng.choice(2, p=model.B[1][:, state[1], state[0], action[1]]))]


def check_against_pymdp(model: POMDP, obs: list[int]) -> None:
    """One step here and in both pymdp agents built from ``model.to_pymdp()``: compare ``neg_efe`` per policy."""
    from pymdp.agent import Agent
    from pymdp.legacy.agent import Agent as LegacyAgent

    policies = construct_policies(model.num_controls, policy_len=2)
    _, neg_efe = model.infer_policies(model.infer_states(obs), policies)
    jax_agent = Agent(**model.to_pymdp("jax"), policy_len=2, gamma=16.0)
    _, jax_neg_efe = jax_agent.infer_policies(jax_agent.infer_states([np.array([o]) for o in obs], jax_agent.D))
    print(f"largest neg_efe difference to pymdp (JAX): {np.abs(neg_efe - np.asarray(jax_neg_efe)[0]).max():.1e}")
    legacy_agent = LegacyAgent(**model.to_pymdp("legacy"), policy_len=2)
    legacy_agent.infer_states(obs)
    _, legacy_neg_efe = legacy_agent.infer_policies()
    legacy_model = POMDP.from_pymdp(model.to_pymdp("legacy"))  # PYMDP_LEGACY conventions
    _, neg_efe = legacy_model.infer_policies(legacy_model.infer_states(obs), policies)
    print(f"largest neg_efe difference to pymdp.legacy: {np.abs(neg_efe - legacy_neg_efe).max():.1e}")


if __name__ == "__main__":
    model = corridor_lamp()
    run(model, steps=6, seed=0)
    check_against_pymdp(model, obs=[0, 1, 0])
