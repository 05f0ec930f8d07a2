"""The clone-structured cognitive graph (CSCG) on the engine, and the paper's CSCG baseline agents."""

from .model import CSCG
from .planning import CSCGGraph

__all__ = ["CSCG", "CSCGGraph"]
