"""``POMDP.infer_states_batch``: the fixed-point iteration of ``N`` independent steps at once equals ``N``
calls of ``infer_states``."""

import sys
from pathlib import Path

import numpy as np
import pytest

from aifgraph.models.pomdp import POMDP

sys.path.insert(0, str(Path(__file__).parents[1] / "reference"))
from reference_models import CASES, random_beliefs, random_model  # noqa: E402


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_batch_equals_one_call_per_row(case):
    model = POMDP(**random_model(case, 1))
    rng = np.random.default_rng(2)
    priors = [np.stack([random_beliefs(rng, [n])[0] for _ in range(6)]) for n in model.num_states]
    obs = np.stack([rng.integers(o, size=6) for o in model.num_obs], axis=1)
    batch = model.infer_states_batch(obs, priors, num_iter=7)
    for i in range(6):
        row = model.infer_states(obs[i].tolist(), prior=[p[i] for p in priors], num_iter=7)
        for f in range(model.num_factors):
            np.testing.assert_allclose(batch[f][i], row[f], rtol=0, atol=1e-15)


def test_bad_batches_are_refused():
    model = POMDP(**random_model("two_factors_coupled", 1))
    priors = [np.full((2, n), 1.0 / n) for n in model.num_states]
    with pytest.raises(ValueError, match="obs must be"):
        model.infer_states_batch(np.zeros((3, model.num_modalities), dtype=int), priors)
    with pytest.raises(ValueError, match="out of range"):
        model.infer_states_batch(np.full((2, model.num_modalities), 9), priors)
