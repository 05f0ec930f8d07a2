"""Small dense planning models for the planner tests, and a per-policy reference loop."""

import numpy as np

from aifgraph.models.navigation.planning import DensePlanningModel, ScoreTerms

LEFT, RIGHT, UP, DOWN, STAY = range(5)
REVERSE = {LEFT: RIGHT, RIGHT: LEFT, UP: DOWN, DOWN: UP}


def random_model(seed, m=6, colours=3):
    rng = np.random.default_rng(seed)
    B = rng.dirichlet(np.ones(m) * 0.3, size=(m, 5)).transpose(2, 0, 1)
    B[:, :, STAY] = np.eye(m)
    A_o = rng.dirichlet(np.ones(colours), size=m).T
    A_p = np.eye(m)
    return DensePlanningModel(B, A_o, A_p, ScoreTerms(info_gain=True, preferences=rng.normal(size=colours))), rng


def loop_neg_efe(model, belief, policies):
    """A straightforward per-policy, per-step loop (the authors' way)."""
    out = []
    for policy in policies:
        q, total = belief[None, :], 0.0
        for a in policy:
            q = model.predict_states(q, np.array([a]))
            total += model.score(q, model.predict_outcomes(q))[0]
        out.append(total)
    return np.array(out)
