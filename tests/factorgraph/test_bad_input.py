"""Bad input is refused where it enters, with the argument named and what was expected.

One table: each row is an action on a fresh tree (``x`` with 3 states, ``y`` and ``z`` with 2, a
factor ``f(x,y)`` and a conditional ``P(z|y)``), the exception it must raise, and a fragment of its
message.
"""

import numpy as np
import pytest

from aifgraph.factorgraph import FactorGraph


def small_graph() -> FactorGraph:
    graph = FactorGraph()
    x, y, z = graph.add_variable("x", 3), graph.add_variable("y", 2), graph.add_variable("z", 2)
    graph.add_factor((x, y), np.ones((3, 2)))
    graph.add_conditional(z, (y,), np.full((2, 2), 0.5))
    return graph


def cycle_graph(graph: FactorGraph) -> FactorGraph:
    graph.add_factor(("x", "y"), np.ones((3, 2)), name="second edge")
    return graph


def stranger():
    """A variable ``x`` of another graph."""
    return small_graph().variable("x")


CASES = [
    ("table shape", lambda g: g.add_factor(("x", "y"), np.ones((2, 3))), ValueError, "shape (2, 3), expected (3, 2)"),
    ("negative table", lambda g: g.add_factor(("y",), np.array([1.0, -1.0])), ValueError, "negative"),
    ("NaN table", lambda g: g.add_factor(("y",), np.array([1.0, np.nan])), ValueError, "NaN"),
    ("infinite table", lambda g: g.add_factor(("y",), np.array([1.0, np.inf])), ValueError, "infinite"),
    ("table type", lambda g: g.add_factor(("y",), "ab"), TypeError, "numpy array"),
    ("unnormalised conditional", lambda g: g.add_conditional("y", ("x",), np.ones((2, 3))), ValueError, "sum to 1"),
    ("conditional without table", lambda g: g.add_conditional("y", ("x",)), ValueError, "give a table, counts"),
    ("variable of another graph", lambda g: g.add_factor((stranger(),), np.ones(3)), ValueError, "not a variable of this"),
    ("unknown variable name", lambda g: g.add_factor(("w",), np.ones(3)), ValueError, "no variable named 'w'"),
    ("variables not a sequence", lambda g: g.add_factor("x", np.ones(3)), TypeError, "variables must be"),
    ("variable of wrong type", lambda g: g.add_factor((3,), np.ones(3)), TypeError, "variables must be a Variable"),
    ("parents not a sequence", lambda g: g.add_conditional("y", "x", np.ones((2, 3))), TypeError, "parents must be"),
    ("duplicate variable", lambda g: g.add_variable("x", 2), ValueError, "'x' already exists"),
    ("duplicate factor", lambda g: g.add_factor(("y",), np.ones(2), name="f(x,y)"), ValueError, "'f(x,y)' already"),
    ("zero states", lambda g: g.add_variable("w", 0), ValueError, "num_states must be >= 1"),
    ("fractional states", lambda g: g.add_variable("w", 2.5), TypeError, "num_states must be an integer"),
    ("empty name", lambda g: g.add_variable("", 2), TypeError, "name must be a non-empty string"),
    ("unknown variable lookup", lambda g: g.variable("w"), ValueError, "no variable named 'w'"),
    ("unknown factor lookup", lambda g: g.factor("g"), ValueError, "no factor named 'g'"),
    ("clamp out of range", lambda g: g.observe("x", 3), ValueError, "out of range [0, 3)"),
    ("negative clamp", lambda g: g.observe("x", -1), ValueError, "out of range"),
    ("bool evidence", lambda g: g.observe("x", True), TypeError, "got a bool"),
    ("likelihood length", lambda g: g.observe("x", np.ones(2)), ValueError, "shape (2,), expected (3,)"),
    ("negative likelihood", lambda g: g.observe("x", np.array([1.0, -0.1, 1.0])), ValueError, "negative"),
    ("NaN likelihood", lambda g: g.observe("x", np.array([1.0, np.nan, 1.0])), ValueError, "NaN"),
    ("all-zero likelihood", lambda g: g.observe("x", np.zeros(3)), ValueError, "all zero"),
    ("evidence on unknown variable", lambda g: g.observe("w", 0), ValueError, "no variable named 'w'"),
    ("grow by zero", lambda g: g.grow("x", 0), ValueError, "k must be >= 1"),
    ("grow by negative", lambda g: g.grow("x", -2), ValueError, "k must be >= 1"),
    ("grow by fraction", lambda g: g.grow("x", 1.5), TypeError, "k must be an integer"),
    ("unknown fill", lambda g: g.grow("x", 1, fill="ones"), ValueError, "fill for f(x,y) must be one of"),
    ("fill of wrong shape", lambda g: g.grow("x", 1, fill=np.ones(4)), ValueError, "must broadcast to the new slab"),
    ("negative fill", lambda g: g.grow("x", 1, fill=-1.0), ValueError, "finite and non-negative"),
    ("fill for unknown factor", lambda g: g.grow("x", 1, fill={"g": "zero"}), ValueError, "do not touch x"),
    ("unknown method", lambda g: g.infer("gibbs"), ValueError, "method must be one of"),
    ("unknown semiring", lambda g: g.infer("bp", semiring="min"), ValueError, "semiring must be one of"),
    ("unknown schedule", lambda g: g.infer("bp", schedule="random"), ValueError, "schedule must be one of"),
    ("damping of one", lambda g: g.infer("bp", damping=1.0), ValueError, "damping must be a number in [0, 1)"),
    ("negative damping", lambda g: g.infer("bp", damping=-0.1), ValueError, "damping must be a number in [0, 1)"),
    ("zero iterations", lambda g: g.infer("bp", max_iters=0), ValueError, "max_iters must be an integer >= 1"),
    ("negative tolerance", lambda g: g.infer("bp", tol=-1.0), ValueError, "tol must be a finite number >= 0"),
    ("unknown option", lambda g: g.infer("exact", damping=0.5), TypeError, "unknown ['damping']"),
    ("semiring for mean field", lambda g: g.infer("meanfield", semiring="max"), TypeError, "unknown ['semiring']"),
    ("log floor of zero", lambda g: g.infer("meanfield", log_floor=0.0), ValueError, "log_floor must be"),
    ("tree is no method", lambda g: g.infer("tree"), ValueError, "method must be one of"),
    ("conditioning too long", lambda g: cycle_graph(g).infer("exact", max_clique_entries=4, max_conditioned_entries=1),
     ValueError, "clique table of 6 entries"),
    ("zero conditioned entries", lambda g: g.infer("exact", max_conditioned_entries=0), ValueError,
     "max_conditioned_entries must"),
    ("progress not callable", lambda g: g.infer("exact", progress=True), TypeError, "progress must be a callable"),
    ("a variable above the limit", lambda g: cycle_graph(g).infer("exact", max_clique_entries=1), ValueError,
     "above max_clique_entries=1"),
    ("zero clique entries", lambda g: g.infer("exact", max_clique_entries=0), ValueError, "max_clique_entries must"),
    ("map state under sum", lambda g: g.infer("exact").map_state(), ValueError, "map_state needs semiring='max'"),
    ("marginal of unknown variable", lambda g: g.infer("bp").marginal("w"), ValueError, "no variable named 'w'"),
    ("unknown factor marginal", lambda g: g.infer("bp").factor_marginal("g"), ValueError, "no factor named 'g'"),
    ("table edited to NaN", lambda g: edited(g, np.nan).infer("bp"), ValueError, "table of f(x,y) holds NaN"),
    ("table edited negative", lambda g: edited(g, -1.0).infer("exact"), ValueError, "f(x,y) holds negative entries"),
    ("impossible evidence", lambda g: impossible(g).infer("exact").marginal("x"), ValueError, "probability zero"),
]


def edited(graph: FactorGraph, value: float) -> FactorGraph:
    graph.factor("f(x,y)").table[1, 0] = value
    return graph


def impossible(graph: FactorGraph) -> FactorGraph:
    graph.add_factor(("y",), np.array([1.0, 0.0]), name="forbids y=1")
    graph.observe("y", 1)
    return graph


@pytest.mark.parametrize("action, error, fragment", [case[1:] for case in CASES], ids=[case[0] for case in CASES])
def test_bad_input_raises_a_clear_error(action, error, fragment):
    with pytest.raises(error) as raised:
        action(small_graph())
    assert fragment in str(raised.value)
