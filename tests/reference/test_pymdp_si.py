"""The sophisticated-inference planner against pymdp's ``pymdp.planning.si.si_policy_search`` (pymdp 1.0.4).

Both trees are walked from the root and every node is keyed by its path (action, joint outcome, action,
...): the two trees must hold the same nodes, and every node's ``neg_efe`` (an observation node's
recursive value, a policy node's one-step ``G``) and the root's policy posterior must agree to 1e-8.

pymdp's ``si`` does not run with JAX in float64 (``JAX_ENABLE_X64``): two ``lax.cond`` branches return
float32 and float64 (its prune penalty is ``jnp.asarray(..., dtype=jnp.float32)``), and int32 and int64
(the horizon); :func:`test_pymdp_si_does_not_run_under_x64` shows it. So the float64 comparisons run
pymdp's own code with its module's ``jnp`` replaced by a view of ``jax.numpy`` whose ``float32`` and
``int32`` are ``float64`` and ``int64`` (nothing else changes; that also keeps its ``children_probs`` in
float64). Without that, pymdp runs in float32 only: :func:`test_float32_pymdp_si_is_within_float32_rounding`
runs it unmodified in a float32 subprocess and bounds the gap.
"""

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from aifgraph.models.pomdp import POMDP
from aifgraph.models.pomdp.planning_model import POMDPPlanningModel
from aifgraph.planners import SophisticatedPlanner

from reference_models import random_beliefs, random_model

HERE = Path(__file__).parent

# (case, seed, horizon, node_budget, entropy_stop_threshold): 1 and 2 factors, 1 to 3 modalities, horizon
# 1 to 3; the entropy stop off (-1) except in one case; one budget that stops the tree at depth 1. JAX
# compiles pymdp's search anew for each case (10 to 30 s); two of them are marked slow.
CASES = [
    ("one_factor", 3, 1, 2000, -1.0),
    pytest.param("one_factor", 3, 3, 2000, -1.0, marks=pytest.mark.slow),
    ("one_factor", 5, 3, 2000, 0.5),
    ("one_factor_two_modalities", 3, 2, 2000, -1.0),
    ("two_factors_coupled", 3, 2, 2000, -1.0),
    ("two_factors_coupled", 5, 3, 150, -1.0),
    pytest.param("two_factors_full", 3, 2, 2000, -1.0, marks=pytest.mark.slow),
]


def _case_id(case) -> str:
    values = case.values if hasattr(case, "values") else case
    return f"{values[0]}-seed{values[1]}-h{values[2]}-n{values[3]}"


class _Float64Numpy:
    """``jax.numpy`` with ``float32`` read as ``float64`` and ``int32`` as ``int64`` (module docstring)."""

    def __init__(self, jnp):
        self._jnp = jnp
        self.float32 = jnp.float64
        self.int32 = jnp.int64

    def __getattr__(self, name):
        return getattr(self._jnp, name)


@pytest.fixture(scope="module")
def si64(pymdp_jax):
    """pymdp's ``si`` module running in float64 (module docstring); restored afterwards."""
    pytest.importorskip("pymdp.planning.si")
    import pymdp.planning.si as si

    patch = pytest.MonkeyPatch()
    patch.setattr(si, "jnp", _Float64Numpy(pymdp_jax.jnp))
    yield si
    patch.undo()


def _model(case: str, seed: int):
    model = POMDP(**random_model(case, seed))
    qs = random_beliefs(np.random.default_rng(seed + 100), model.num_states)
    return model, qs


def _pymdp_tree(jax, jnp, si, model, qs, horizon, max_nodes, max_branching, entropy_stop):
    """pymdp's search from ``qs``: ``(q_pi (P,), tree with the batch axis dropped)``."""
    arrays = {k: ([jnp.asarray(x)[None] for x in v] if k in ("A", "B", "C", "D") else v)
              for k, v in model.to_pymdp("jax").items()}
    from pymdp.agent import Agent

    agent = Agent(**arrays, policy_len=1)
    search = si.si_policy_search(horizon=horizon, max_nodes=max_nodes, max_branching=max_branching,
                                 entropy_stop_threshold=entropy_stop)
    q_pi, info = search(agent, [jnp.asarray(q)[None, None] for q in qs], jax.random.PRNGKey(0))
    tree = jax.tree_util.tree_map(lambda x: np.asarray(x[0]), info["tree"])
    return np.asarray(q_pi[0]), tree


def walk_pymdp(tree, view) -> tuple[dict, int]:
    """Every node of pymdp's tree by its path from the root -> its ``neg_efe``; and the nodes used."""
    used = tree.used[:, 0]
    root = np.flatnonzero(used & (tree.horizon[:, 0] == 0) & ~np.all(tree.observation == -1, axis=-1))
    values = {}

    def visit(index, path):
        values[path] = float(tree.neg_efe[index, 0])
        for p in tree.children_indices[index]:
            if p < 0:
                continue
            action = (view.action_index(tree.policy[p]),)
            values[path + action] = float(tree.neg_efe[p, 0])
            for o in tree.children_indices[p]:
                if o >= 0:
                    visit(int(o), path + action + (tuple(int(x) for x in tree.observation[o]),))

    visit(int(root[0]), ())
    return values, int(used.sum())


def walk_ours(root) -> dict:
    """Every node of a :class:`~planners.sophisticated.SearchTree` by its path -> its ``neg_efe``."""
    values = {}

    def visit(node, path):
        values[path] = node.neg_efe
        for policy in node.children:
            if policy is not None:
                values[path + (policy.action,)] = policy.neg_efe
                for child in policy.children:
                    visit(child, path + (policy.action, child.observation))

    visit(root, ())
    return values


def test_pymdp_si_does_not_run_under_x64(pymdp_jax):
    pytest.importorskip("pymdp.planning.si")
    import pymdp.planning.si as si

    model, qs = _model("one_factor", 3)
    with pytest.raises(TypeError, match="cond branches must have equal output types"):
        _pymdp_tree(pymdp_jax.jax, pymdp_jax.jnp, si, model, qs, 1, 100, 10, -1.0)


@pytest.mark.parametrize("case, seed, horizon, budget, entropy_stop", CASES, ids=[_case_id(c) for c in CASES])
def test_tree_equals_pymdp_si_to_1e8(pymdp_jax, si64, case, seed, horizon, budget, entropy_stop):
    model, qs = _model(case, seed)
    view = POMDPPlanningModel(model)
    branching = max(10, view.num_actions)
    q_pi, tree = _pymdp_tree(pymdp_jax.jax, pymdp_jax.jnp, si64, model, qs, horizon, budget + 2, branching, entropy_stop)
    theirs, used = walk_pymdp(tree, view)
    planner = SophisticatedPlanner(horizon=horizon, node_budget=budget, max_branching=branching,
                                   entropy_stop_threshold=entropy_stop)
    ours = planner.search(view, np.concatenate(qs))
    values = walk_ours(ours.root)
    assert set(values) == set(theirs)
    assert ours.num_nodes == used
    assert len(values) > 1 + view.num_actions  # observation nodes below the root's actions
    gap = max(abs(values[k] - theirs[k]) for k in theirs)
    assert gap < 1e-8, gap
    np.testing.assert_allclose(ours.root.policy_posterior, q_pi[: view.num_actions], atol=1e-8, rtol=0)


def test_the_budget_case_stops_before_its_horizon(pymdp_jax, si64):
    """The budgeted case really is cut by its budget (so its equality above tests the budget rule)."""
    model, qs = _model("two_factors_coupled", 5)
    view = POMDPPlanningModel(model)
    free = SophisticatedPlanner(horizon=3, node_budget=2000, entropy_stop_threshold=-1.0).search(view, np.concatenate(qs))
    cut = SophisticatedPlanner(horizon=3, node_budget=150, entropy_stop_threshold=-1.0).search(view, np.concatenate(qs))
    assert cut.depth < free.depth and cut.num_nodes <= 150 < free.num_nodes


FLOAT32_SCRIPT = textwrap.dedent("""
    import json, sys
    import numpy as np
    import jax, jax.numpy as jnp
    sys.path.insert(0, {here!r})
    import test_pymdp_si as t
    from pymdp.planning import si
    from aifgraph.models.pomdp.planning_model import POMDPPlanningModel
    assert jnp.zeros(1).dtype == jnp.float32
    model, qs = t._model({case!r}, {seed})
    view = POMDPPlanningModel(model)
    q_pi, tree = t._pymdp_tree(jax, jnp, si, model, qs, {horizon}, {budget} + 2, 10, -1.0)
    values, used = t.walk_pymdp(tree, view)
    print(json.dumps({{"values": [[repr(k), v] for k, v in values.items()], "used": used,
                      "q_pi": np.asarray(q_pi, dtype=float).tolist()}}))
""")


def test_float32_pymdp_si_is_within_float32_rounding(pymdp_jax):
    """Unmodified pymdp (float32, its only working precision) against the planner in float64 and in float32
    (a float32 POMDP): the same tree, and values within float32 rounding of each other."""
    pytest.importorskip("pymdp.planning.si")
    case, seed, horizon, budget = "two_factors_coupled", 3, 2, 2000
    env = {**os.environ, "JAX_ENABLE_X64": "0", "JAX_PLATFORMS": "cpu"}
    script = FLOAT32_SCRIPT.format(here=str(HERE), case=case, seed=seed, horizon=horizon, budget=budget)
    done = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    result = json.loads(done.stdout.strip().splitlines()[-1])
    theirs = {eval(k): v for k, v in result["values"]}  # noqa: S307 (keys are our own tuples' reprs)
    model, qs = _model(case, seed)
    planner = SophisticatedPlanner(horizon=horizon, node_budget=budget, entropy_stop_threshold=-1.0)
    for dtype in (np.float64, np.float32):
        view = POMDPPlanningModel(POMDP(**random_model(case, seed), dtype=dtype))
        ours = planner.search(view, np.concatenate(qs))
        values = walk_ours(ours.root)
        assert set(values) == set(theirs) and ours.num_nodes == result["used"]
        gap = max(abs(float(values[k]) - theirs[k]) for k in theirs)
        scale = max(abs(float(v)) for v in values.values())
        assert 0 < gap < 50 * np.finfo(np.float32).eps * max(scale, 1.0), (dtype, gap)
