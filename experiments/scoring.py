"""How a run is scored (docs/paper_agent.md section 5): when the structure is learned, when every room was seen.

Plain arrays in, plain answers out, so every agent is scored by the same code, in time and memory linear in
the rooms and the model's states (never an ``n x n`` table):

- the world's truth is ``successors[cell, action]``, the cell each action reaches from each cell (``World.
  successors``, ``(n_cells, n_actions)``: blocked moves and STAY stay in the cell);
- the model is read through :class:`BelievedTransitions`, the entries of its ``B[next, prev, action]`` that
  reach ``ScoringConfig.threshold``: :func:`believed_transitions` takes them from a dense array (a CSCG's
  tensor, a test's hand-made model) or from a model's ``transition_entries(min_probability)`` (the
  navigation model's sparse export), every column of ``B`` a distribution over ``next`` (linear space);
- ``cell_to_state[cell]``: the agent's state for each true cell (``-1``: no state for that cell yet).
  For a clone-structured graph it is the clone decoded most often in that cell
  (:func:`most_frequent_state`); for the pose-state-observation agent it is its state for the cell's pose.

**Structure learned** (the paper's criterion, :func:`structure_learned`) when every cell has a state, distinct
cells have distinct states, and every true transition (open moves, wall self-loops, STAY, at every cell) has
probability at least the threshold between the cells' states. Requiring distinct states is our reading of "map
each true cell to the agent's state for it": a model that merges two rooms into one state has not learned the
structure, even if the merged state's transitions happen to look right.

**Rooms discovered**: the first step at which every room has been visited.

**Map errors** (:func:`map_errors`), what an honest score under noise also counts: each state stands for
the true room the agent was in most often while it believed that state (``states[t]``, its most probable
state at step ``t``); *rooms mapped twice* is the number of rooms that two or more states stand for, and a
*false edge* is a transition the model believes (probability at least the threshold) from a state to
another whose rooms are not joined that way in the world.

**Clean map** (:func:`clean_map`), the criterion an honest score under noise adds to the paper's: every room
has exactly one state standing for it (no room unmapped, no room mapped twice) and the model believes no false
edge. The paper's criterion reads the model only at the states ``cell_to_state`` names, one per room, so a map
that also holds second states for its rooms, and false edges between them, can pass it; a clean map cannot
hold them. States that stand for no room (never the most probable one, such as the states an agent without the
door sense keeps beyond a wall) are not counted against it.

Steps count actions: step ``t`` is the moment after the ``t``-th action (step 0 is the start).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

UNMAPPED = -1
"""Value of ``cell_to_state`` for a cell the agent has no state for."""
N_MODEL_ACTIONS = 5
"""Actions of a model read through ``transition_entries`` (``LEFT, RIGHT, UP, DOWN, STAY``)."""


@dataclass(frozen=True)
class ScoringConfig:
    """Parameters of the structure-learned criterion.

    Attributes:
        threshold: the least probability the model must give every true transition (the paper's 0.6).
    """

    threshold: float = 0.6


@dataclass(frozen=True)
class BelievedTransitions:
    """The transitions a model believes: the entries ``(next, prev, action)`` of its ``B[next, prev, action]``
    with probability at least ``threshold``.

    Attributes:
        next, prev, action: ``(K,)`` int64, one entry each (no repeats).
        n_states, n_actions: the shape of ``B`` (``(n_states, n_states, n_actions)``).
        threshold: the probability every listed entry reaches.
    """

    next: np.ndarray
    prev: np.ndarray
    action: np.ndarray
    n_states: int
    n_actions: int
    threshold: float

    def contains(self, nxt: np.ndarray, prev: np.ndarray, action: np.ndarray) -> np.ndarray:
        """Whether each entry ``(nxt[k], prev[k], action[k])`` is believed, as bools of their broadcast shape."""
        listed = np.sort(self._keys(self.next, self.prev, self.action))
        wanted = self._keys(*np.broadcast_arrays(nxt, prev, action))
        at = np.minimum(np.searchsorted(listed, wanted), max(listed.size - 1, 0))
        return listed[at] == wanted if listed.size else np.zeros(wanted.shape, dtype=bool)

    def _keys(self, nxt, prev, action) -> np.ndarray:
        prev, action, nxt = (np.asarray(v, dtype=np.int64) for v in (prev, action, nxt))
        return (prev * self.n_actions + action) * self.n_states + nxt


def believed_transitions(model, threshold: float = ScoringConfig.threshold) -> BelievedTransitions:
    """The transitions ``model`` believes (:class:`BelievedTransitions`).

    Args:
        model: a :class:`BelievedTransitions` (returned as it is, if its threshold is ``threshold``); a dense
            ``B[next, prev, action]`` array ``(n_states, n_states, n_actions)``; or a model with
            ``transition_entries(min_probability) -> (next, prev, action, probability)`` and ``num_states``
            (the navigation model's sparse export, 5 actions); or one with ``transition_tensor()`` (dense).
        threshold: the least probability of a believed entry, in (0, 1].
    """
    if not (isinstance(threshold, (int, float)) and 0.0 < threshold <= 1.0):
        raise ValueError(f"threshold must be a number in (0, 1], got {threshold!r}")
    if isinstance(model, BelievedTransitions):
        if model.threshold != threshold:
            raise ValueError(f"the believed transitions were read at threshold {model.threshold}, not {threshold}")
        return model
    if hasattr(model, "transition_entries"):
        nxt, prev, action, _ = model.transition_entries(threshold)
        return BelievedTransitions(*(np.asarray(v, dtype=np.int64) for v in (nxt, prev, action)),
                                   n_states=int(model.num_states), n_actions=N_MODEL_ACTIONS,
                                   threshold=float(threshold))
    B = model.transition_tensor() if hasattr(model, "transition_tensor") else model
    B = np.asarray(B, dtype=np.float64)
    if B.ndim != 3 or B.shape[0] != B.shape[1]:
        raise ValueError(f"B_model must have shape (n_states, n_states, n_actions), got {B.shape}")
    if np.isnan(B).any() or (B < 0).any():
        raise ValueError("B_model must be non-negative and not NaN")
    nxt, prev, action = np.nonzero(B >= threshold)
    return BelievedTransitions(nxt, prev, action, n_states=B.shape[0], n_actions=B.shape[2],
                               threshold=float(threshold))


def _check_successors(successors, n_actions: int) -> np.ndarray:
    table = np.asarray(successors)
    if table.ndim != 2 or not np.issubdtype(table.dtype, np.integer):
        raise ValueError(f"successors must be (n_cells, n_actions) integers, got {table.dtype} {table.shape}")
    if table.shape[1] != n_actions:
        raise ValueError(f"successors has {table.shape[1]} actions, the model has {n_actions}")
    if table.size and (table.min() < 0 or table.max() >= table.shape[0]):
        raise ValueError(f"successors must hold cells in [0, {table.shape[0]}), got {table.min()}..{table.max()}")
    return table.astype(np.int64)


def _check_map(cell_to_state, n_cells: int, n_states: int) -> np.ndarray:
    mapping = np.asarray(cell_to_state)
    if mapping.shape != (n_cells,) or not np.issubdtype(mapping.dtype, np.integer):
        raise ValueError(f"cell_to_state must be ({n_cells},) integers, got {mapping.dtype} {mapping.shape}")
    if ((mapping < UNMAPPED) | (mapping >= n_states)).any():
        raise ValueError(f"cell_to_state entries must be in [-1, {n_states}), got {mapping.min()}..{mapping.max()}")
    return mapping.astype(np.int64)


def true_transitions_believed(model, cell_to_state, successors,
                              config: ScoringConfig = ScoringConfig()) -> np.ndarray:
    """Whether the model believes each true transition: ``out[cell, action]`` (bools, ``(n_cells, n_actions)``).

    ``out[c, a]``: ``B[state(c'), state(c), a] >= threshold``, where ``c' = successors[c, a]``; False where
    ``c`` or ``c'`` has no state. ``model``: anything :func:`believed_transitions` reads.
    """
    believed = believed_transitions(model, config.threshold)
    table = _check_successors(successors, believed.n_actions)
    mapping = _check_map(cell_to_state, table.shape[0], believed.n_states)
    prev = mapping[:, None]
    nxt = mapping[table]
    known = (prev != UNMAPPED) & (nxt != UNMAPPED)
    return known & believed.contains(nxt, prev, np.arange(believed.n_actions)[None, :])


def structure_learned(model, cell_to_state, successors, config: ScoringConfig = ScoringConfig()) -> bool:
    """True when every cell has its own state and every true transition has probability >= threshold."""
    believed = believed_transitions(model, config.threshold)
    table = _check_successors(successors, believed.n_actions)
    mapping = _check_map(cell_to_state, table.shape[0], believed.n_states)
    if (mapping == UNMAPPED).any() or np.unique(mapping).size != mapping.size:
        return False
    return bool(true_transitions_believed(believed, mapping, table, config).all())


def map_errors(model, cells, states, successors, config: ScoringConfig = ScoringConfig()) -> dict[str, int]:
    """``rooms_mapped_twice``, ``false_edges`` and ``states_placed`` (states that stand for a room) of a map.

    Args:
        model: the agent's ``B[next, prev, action]``, anything :func:`believed_transitions` reads.
        cells: ``(T,)`` the true cell index at each step.
        states: ``(T,)`` the agent's most probable state at each step, or ``UNMAPPED`` at a step it now
            places in no state of its map (an agent that undid a displacement, in a room it has not mapped).
        successors: the world's ``(n_cells, n_actions)`` successor table (as it stands at the end).
    """
    believed = believed_transitions(model, config.threshold)
    table = _check_successors(successors, believed.n_actions)
    cells, states = np.asarray(cells), np.asarray(states)
    if cells.ndim != 1 or cells.shape != states.shape:
        raise ValueError(f"cells and states must be 1-D of the same length, got {cells.shape} and {states.shape}")
    if states.size and (states.min() < UNMAPPED or states.max() >= believed.n_states):
        raise ValueError(f"states must be in [0, {believed.n_states}) or {UNMAPPED}, got "
                         f"{states.min()}..{states.max()}")
    mapped = states != UNMAPPED
    room = most_frequent_state(states[mapped], cells[mapped], believed.n_states)  # state -> the cell it stands for
    placed = room != UNMAPPED
    twice = int((np.bincount(room[placed], minlength=table.shape[0]) >= 2).sum())
    edge = placed[believed.next] & placed[believed.prev]
    nxt, prev, action = believed.next[edge], believed.prev[edge], believed.action[edge]
    false_edges = int((room[nxt] != table[room[prev], action]).sum())
    return {"rooms_mapped_twice": twice, "false_edges": false_edges, "states_placed": int(placed.sum())}


def clean_map(errors: dict[str, int], n_rooms: int) -> bool:
    """True when the map that :func:`map_errors` scored as ``errors`` has one state per room and no false edge.

    Every one of the ``n_rooms`` rooms has a state standing for it and none has two (``states_placed ==
    n_rooms`` and ``rooms_mapped_twice == 0``: each state placed stands for one room), and ``false_edges == 0``.
    """
    if isinstance(n_rooms, bool) or not isinstance(n_rooms, (int, np.integer)) or n_rooms < 1:
        raise ValueError(f"n_rooms must be an int >= 1, got {n_rooms!r}")
    missing = [name for name in ("rooms_mapped_twice", "false_edges", "states_placed") if name not in errors]
    if missing:
        raise ValueError(f"errors must be map_errors' counts, got one without {', '.join(missing)}")
    return (errors["rooms_mapped_twice"] == 0 and errors["false_edges"] == 0
            and errors["states_placed"] == n_rooms)


def most_frequent_state(cells, states, n_cells: int) -> np.ndarray:
    """For each cell, the state seen most often in it (ties: the lowest state index); -1 if never visited.

    Args:
        cells: ``(T,)`` the true cell index at each step.
        states: ``(T,)`` the agent's state at each step (e.g. a decoded clone path).
        n_cells: number of true cells.

    Memory is linear in ``T`` (the distinct (cell, state) pairs are counted, not a cells x states table).
    """
    cells = np.asarray(cells)
    states = np.asarray(states)
    if cells.ndim != 1 or cells.shape != states.shape:
        raise ValueError(f"cells and states must be 1-D of the same length, got {cells.shape} and {states.shape}")
    if cells.size and (cells.min() < 0 or cells.max() >= n_cells):
        raise ValueError(f"cells must be in [0, {n_cells}), got {cells.min()}..{cells.max()}")
    if states.size and states.min() < 0:
        raise ValueError(f"states must be >= 0, got {states.min()}")
    mapping = np.full(n_cells, UNMAPPED, dtype=np.int64)
    if not cells.size:
        return mapping
    pairs, counts = np.unique(np.stack([cells, states]).astype(np.int64), axis=1, return_counts=True)
    order = np.lexsort((pairs[1], -counts, pairs[0]))  # by cell, then most seen, then lowest state
    pair_cells, pair_states = pairs[0][order], pairs[1][order]
    first = np.concatenate(([True], pair_cells[1:] != pair_cells[:-1]))
    mapping[pair_cells[first]] = pair_states[first]
    return mapping


def first_step_all_visited(cells, n_cells: int) -> int | None:
    """The first step ``t`` at which ``cells[:t + 1]`` contains every cell ``0 .. n_cells - 1``; None if never."""
    cells = np.asarray(cells)
    if cells.ndim != 1:
        raise ValueError(f"cells must be 1-D, got shape {cells.shape}")
    if cells.size and (cells.min() < 0 or cells.max() >= n_cells):
        raise ValueError(f"cells must be in [0, {n_cells}), got {cells.min()}..{cells.max()}")
    first_visit = np.full(n_cells, -1, dtype=np.int64)
    visited, first_index = np.unique(cells, return_index=True)
    first_visit[visited] = first_index
    if (first_visit < 0).any():
        return None
    return int(first_visit.max())
