"""Discrete variables whose number of states can grow."""

from __future__ import annotations


class Variable:
    """A handle on a discrete variable of a :class:`~factorgraph.graph.FactorGraph`.

    Attributes:
        name: unique within its graph.
        num_states: current number of states; changes only through ``FactorGraph.grow``.
        index: position in the graph's variable list.
    """

    __slots__ = ("name", "num_states", "index")

    def __init__(self, name: str, num_states: int, index: int):
        self.name = name
        self.num_states = num_states
        self.index = index

    def __repr__(self) -> str:
        return f"Variable({self.name!r}, num_states={self.num_states})"
