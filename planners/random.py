"""The baseline planner: a uniformly random allowed action."""

from __future__ import annotations

import numpy as np

from .protocol import Plan, PlanningModel, check_plan_inputs


class RandomPlanner:
    """Draws an allowed action uniformly, ignoring the model's predictions."""

    def plan(self, model: PlanningModel, belief: np.ndarray, allowed: np.ndarray,
             rng: np.random.Generator) -> Plan:
        belief, allowed = check_plan_inputs(model, belief, allowed)
        probabilities = allowed / allowed.sum()
        action = int(rng.choice(allowed.size, p=probabilities))
        nan = np.full(allowed.size, np.nan)
        return Plan(action, probabilities, probabilities.copy(), nan, 0, 0)
