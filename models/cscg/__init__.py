"""The clone-structured cognitive graph (CSCG) on the engine (its baseline agents are in ``experiments.cscg_baseline``)."""

from .model import CSCG
from .planning import CSCGGraph

__all__ = ["CSCG", "CSCGGraph"]
