"""Computing in float32 by choice: ``POMDP(..., dtype=np.float32)`` agrees with float64 to float32's
tolerance, and really computes in float32 (its tables and results are float32, and its results are not
float64 results rounded afterwards)."""

import sys
from pathlib import Path

import numpy as np
import pytest

from aifgraph.models.pomdp import POMDP, Agent, construct_policies
from aifgraph.models.pomdp.planning_model import POMDPPlanningModel
from aifgraph.planners import SophisticatedPlanner

sys.path.insert(0, str(Path(__file__).parents[1] / "reference"))
from reference_models import CASES, random_beliefs, random_model  # noqa: E402

EPS32 = float(np.finfo(np.float32).eps)


def tolerance(reference: np.ndarray) -> float:
    """float32's tolerance for results of the size of ``reference``: 32 rounding errors of its largest entry."""
    return 32 * EPS32 * max(1.0, float(np.abs(reference).max()))


def ulps(value32: np.ndarray, value64: np.ndarray) -> int:
    """The largest distance in float32 units in the last place between a float32 result and the float64 one
    rounded to float32 (0 when the float32 result is the rounded float64 result)."""
    rounded = np.asarray(value64, dtype=np.float32)
    return int(np.abs(value32.view(np.int32).astype(np.int64) - rounded.view(np.int32).astype(np.int64)).max())


def pair(case: str, seed: int):
    arrays = random_model(case, seed, counts=True)
    qs = random_beliefs(np.random.default_rng(seed), [len(d) for d in arrays["D"]])
    return POMDP(**arrays), POMDP(**arrays, dtype=np.float32), qs


def results(model: POMDP, qs) -> dict[str, np.ndarray]:
    """What the model computes: posteriors (fpi, mmp), predictions, ``neg_efe`` with novelty, ``q(pi)``."""
    obs = [0] * model.num_modalities
    action = np.zeros(model.num_factors, dtype=np.int64)
    policies = construct_policies(model.num_controls, 2)
    window = model.infer_states([[0, 1, 0]] * model.num_modalities, method="mmp",
                                past_actions=np.zeros((2, model.num_factors), dtype=np.int64))
    q_pi, neg_efe = model.infer_policies(qs, policies, gamma=1.0, use_param_info_gain=True)
    return {
        "fpi": np.concatenate(model.infer_states(obs, prior=qs)),
        "mmp": np.concatenate([w.ravel() for w in window]),
        "predict_states": np.concatenate(model.predict_states(qs, action)),
        "predict_obs": np.concatenate(model.predict_obs(qs)),
        "neg_efe": neg_efe,
        "q_pi": q_pi,
    }


@pytest.mark.parametrize("case", sorted(CASES))
def test_float32_agrees_with_float64_to_float32_tolerance(case):
    model64, model32, qs = pair(case, 3)
    ours, reference = results(model32, qs), results(model64, qs)
    for name, value in ours.items():
        assert value.dtype == np.float32, name
        assert reference[name].dtype == np.float64, name
        gap = np.abs(value - reference[name]).max()
        assert gap <= tolerance(reference[name]), (name, gap)


def test_float32_really_computes_in_float32():
    model64, model32, qs = pair("two_factors_coupled", 4)
    model32.infer_policies(qs, construct_policies(model32.num_controls, 1), use_param_info_gain=True)
    observations, transitions = model32._observations(), model32._transitions()
    tables = observations.log_A + [g.outcomes.table for g in observations.groups]
    tables += [t.table for t in transitions.plain] + [t.table for t in transitions.with_novelty]
    tables += list(observations._scoring[key].table for key in observations._scoring)
    assert all(t.dtype == np.float32 for t in tables)
    # a float64 computation rounded at the end would give each result's rounded float64 value exactly
    ours, reference = results(model32, qs), results(model64, qs)
    assert max(ulps(ours[k], reference[k]) for k in ours) > 0
    # and the stored matrices stay float64
    assert all(a.dtype == np.float64 for a in model32.A + model32.B + model32.pA)


def test_the_sophisticated_planner_and_the_agent_run_in_float32():
    model64, model32, qs = pair("two_factors_coupled", 5)
    belief = np.concatenate(qs)
    tree32 = SophisticatedPlanner(horizon=2).search(POMDPPlanningModel(model32), belief)
    tree64 = SophisticatedPlanner(horizon=2).search(POMDPPlanningModel(model64), belief)
    assert tree32.root.policy_posterior.dtype == np.float32 and tree32.root.belief.dtype == np.float32
    assert tree32.num_nodes == tree64.num_nodes
    gap = np.abs(tree32.root.action_values - tree64.root.action_values).max()
    assert gap <= tolerance(tree64.root.action_values), gap
    agents = [Agent(m, policy_len=2) for m in (model64, model32)]
    for obs in ([0, 1, 2], [1, 0, 3], [2, 1, 0], [0, 0, 1]):
        actions = [a.step(obs).tolist() for a in agents]
        assert actions[0] == actions[1]
    assert agents[1].qs[0].dtype == np.float32 and agents[1].q_pi.dtype == np.float32


def test_float32_beliefs_are_accepted_within_float32_rounding():
    _, model32, _ = pair("one_factor", 6)
    belief = np.full(4, 0.25, dtype=np.float32) + np.float32([3e-7, 0, 0, 0])  # off by 3e-7 > 1e-8
    assert model32.predict_obs([belief])[0].dtype == np.float32
    with pytest.raises(ValueError, match="sum to 1"):
        model32.predict_obs([np.float32([0.25, 0.25, 0.25, 0.26])])


def test_the_default_is_float64_and_other_dtypes_are_refused():
    arrays = random_model("one_factor", 0)
    assert POMDP(**arrays).dtype == np.float64
    assert POMDP.from_pymdp(POMDP(**arrays).to_pymdp(), dtype=np.float32).dtype == np.float32
    with pytest.raises(ValueError, match="float64 or numpy.float32"):
        POMDP(**arrays, dtype=np.float16)
    with pytest.raises(TypeError, match="dtype"):
        POMDP(**arrays, dtype="not a dtype")
    ported = Agent.like_pymdp_jax(**{k: arrays[k] for k in ("A", "B", "C", "D")}, dtype=np.float32)
    assert ported.model.dtype == np.float32
    with pytest.raises(ValueError, match="dtype is the POMDP's"):
        Agent.like_pymdp_jax(POMDP(**arrays), dtype=np.float32)
