"""A seeded random walk in a cell-level MiniGrid task, shared by the cell map's tests."""

import numpy as np


def random_walk(task, seed: int, actions: list[int], steps: int):
    """Step ``task.env`` (already reset) with actions drawn from ``actions`` by ``default_rng(seed)``; yield
    ``(action, obs)`` after each step, until ``steps`` were taken or the episode ended (that step not
    yielded)."""
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        action = int(rng.choice(actions))
        obs, _, terminated, _, _ = task.env.step(action)
        if terminated:
            return
        yield action, obs
