"""factorgraph: discrete factor graphs that grow, with one semiring-parameterised message-passing kernel.

Nothing here knows about navigation, POMDPs or clone-structured graphs.

Time series use the chain kernel, :mod:`factorgraph.chain` (forward, backward, smooth, pairwise marginals,
expected transition counts, Viterbi; dense or block-sparse steps; transitions indexed by an action per step).
Model files (UAI, libDAI ``.fg``) are read and written by :mod:`factorgraph.io`.
"""

from . import chain, io

from .bp import LoopyBPConfig
from .elimination import CliqueTree, EliminationConfig
from .exact import ExactConfig
from .factor import AxisFills, ConditionalFactor, Factor, normalise_columns
from .graph import FactorGraph
from .inference import METHODS
from .kernel import contract
from .layout import FlatLayout
from .meanfield import MeanFieldConfig
from .result import InferenceResult
from .semiring import MAX, SUM, Semiring, as_semiring
from .sparse import SparseConditionalFactor
from .storage import GrowableArray
from .transition_blocks import TransitionBlocks
from .variable import Variable

__all__ = [
    "AxisFills",
    "chain",
    "CliqueTree",
    "ConditionalFactor",
    "EliminationConfig",
    "ExactConfig",
    "Factor",
    "FactorGraph",
    "FlatLayout",
    "GrowableArray",
    "InferenceResult",
    "io",
    "LoopyBPConfig",
    "MAX",
    "METHODS",
    "MeanFieldConfig",
    "SUM",
    "Semiring",
    "SparseConditionalFactor",
    "TransitionBlocks",
    "Variable",
    "as_semiring",
    "contract",
    "normalise_columns",
]
