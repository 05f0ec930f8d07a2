"""The engine in one page: a two-step hidden-state model, four inference methods, then growth.

Hidden room s0 -> s1 (3 rooms), each seen as a colour o0, o1 (2 colours); pymdp's axis order
(A[obs, state], B[next, prev]). Exact inference, loopy BP and mean field give the posterior over rooms,
max-product the most likely room sequence; then the room variable s1 gains a state and we rerun.
Run: python examples/engine_quickstart.py
"""

import numpy as np

from aifgraph.factorgraph import FactorGraph

np.set_printoptions(precision=3, suppress=True)

graph = FactorGraph()
s0, s1 = graph.add_variable("s0", 3), graph.add_variable("s1", 3)
o0, o1 = graph.add_variable("o0", 2), graph.add_variable("o1", 2)
A = np.array([[0.9, 0.2, 0.5],  # P(colour | room): room 0 is mostly red, room 1 mostly green
              [0.1, 0.8, 0.5]])
B = np.array([[0.1, 0.6, 0.0],  # P(next room | previous room)
              [0.8, 0.2, 0.5],
              [0.1, 0.2, 0.5]])
graph.add_factor((s0,), np.array([0.5, 0.3, 0.2]), name="D")
graph.add_conditional(o0, (s0,), A, name="A0")
graph.add_conditional(o1, (s1,), A, name="A1")
graph.add_conditional(s1, (s0,), B, name="B")
graph.observe(o0, 0)  # saw red, then green
graph.observe(o1, 1)

exact = graph.infer("exact")
loopy = graph.infer("bp", schedule="parallel", damping=0.0)
meanfield = graph.infer("meanfield")
print(f"{'method':<12}{'q(s0)':<24}{'q(s1)':<24}log Z")
for name, result in (("exact", exact), ("loopy BP", loopy), ("mean field", meanfield)):
    print(f"{name:<12}{result.marginal(s0)!s:<24}{result.marginal(s1)!s:<24}{result.log_z:.4f}")
print(f"mean field is a bound: -F = {-meanfield.free_energy:.4f} <= log Z = {exact.log_z:.4f}")
print(f"loopy BP on this tree: converged={loopy.converged} after {loopy.iterations} sweeps")

best = graph.infer("exact", semiring="max")
print(f"most likely rooms: {best.map_state()}, probability {np.exp(best.log_z - exact.log_z):.3f}")
print(f"joint posterior over (s1, s0):\n{exact.factor_marginal('B')}")

# An imagined room: its colour is unknown (uniform column of A1), nothing leads to it yet (B row 0).
graph.grow(s1, 1, fill={"A1": "uniform"})
grown = graph.infer("exact")
print(f"s1 grown to {s1.num_states} states: q(s1) = {grown.marginal(s1)}, "
      f"log Z unchanged: {np.isclose(grown.log_z, exact.log_z)}")
# A room s0 can start in that leads there; tables are read at every infer, so edits count.
graph.grow(s0, 1, fill={"B": np.array([[0.0], [0.0], [0.0], [1.0]]), "A0": "uniform"})
graph.factor("D").table[-1] = 0.2
regrown = graph.infer("exact")
print(f"with a reachable new room: q(s0) = {regrown.marginal(s0)}, q(s1) = {regrown.marginal(s1)}")
