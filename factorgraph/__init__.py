"""factorgraph: discrete factor graphs that grow, with one semiring-parameterised message-passing kernel.

Nothing here knows about navigation, POMDPs or clone-structured graphs.
"""

from .bp import ExactConfig, LoopyBPConfig
from .factor import ConditionalFactor, Factor, normalise_columns
from .graph import FactorGraph
from .inference import METHODS
from .kernel import contract
from .layout import FlatLayout
from .meanfield import MeanFieldConfig
from .result import InferenceResult
from .semiring import MAX, SUM, Semiring, as_semiring
from .sparse import SparseConditionalFactor
from .storage import GrowableArray
from .variable import Variable

__all__ = [
    "ConditionalFactor",
    "ExactConfig",
    "Factor",
    "FactorGraph",
    "FlatLayout",
    "GrowableArray",
    "InferenceResult",
    "LoopyBPConfig",
    "MAX",
    "METHODS",
    "MeanFieldConfig",
    "SUM",
    "Semiring",
    "SparseConditionalFactor",
    "Variable",
    "as_semiring",
    "contract",
    "normalise_columns",
]
