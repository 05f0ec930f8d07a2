"""The CSCG paper's introduction experiment: a 6x8 room with 4 observation values, learnt from a random walk.

Slow (several minutes): 50,000 steps, 280 clones, EM to convergence then Viterbi training. The reference
implementation reaches 0.0033 bits per step by EM (after about 985 iterations) and 0.00016 after Viterbi
training; the thresholds below leave room for a different seed, not for a different algorithm.
"""

import numpy as np
import pytest

from aifgraph.envs.world import World
from aifgraph.experiments.scoring import most_frequent_state, structure_learned
from aifgraph.models.cscg import CSCG
from aifgraph.experiments.cscg_baseline import CSCGBaseline
from aifgraph.models.cscg.walks import ROOM_6X8, random_walk


@pytest.mark.slow
def test_em_then_viterbi_training_learns_the_room_with_one_clone_per_cell():
    world = World(ROOM_6X8)
    walk = random_walk(world, 50_000, np.random.default_rng(0))
    model = CSCG(np.full(4, 70), 4, pseudocount=2e-3, rng=np.random.default_rng(1), dense_init=True)  # the reference's start
    em = model.learn_em(walk.x, walk.a, n_iter=1000)
    assert em[-1] < 0.01
    model.pseudocount = 0.0
    viterbi = model.learn_viterbi(walk.x, walk.a, n_iter=100)
    assert viterbi[-1] < 0.001
    path = model.decode(walk.x, walk.a)
    assert np.unique(path).size == world.n_rooms
    cell_to_state = most_frequent_state(walk.rooms, path, world.n_rooms)
    assert structure_learned(CSCGBaseline.scoring_tensor(model), cell_to_state, world.successors)
