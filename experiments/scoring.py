"""How a run is scored (docs/paper_agent.md, section 5): when the structure is learned, when every room was seen.

Plain arrays in, plain answers out, so every agent is scored by the same code:

- ``B_model[next, prev, action]``: the agent's transition tensor over its own states, each column
  ``B_model[:, prev, action]`` a distribution over ``next`` (linear space).
- ``cell_to_state[cell]``: the agent's state for each true cell (``-1``: no state for that cell yet).
  For a clone-structured graph it is the clone decoded most often in that cell
  (:func:`most_frequent_state`); for the pose-state-observation agent it is its state for the cell's pose.
- ``B_true[next, cell, action]``: the world's deterministic transitions over true cells
  (``envs.true_transitions``), one 1 per column.

**Structure learned** when every cell has a state, distinct cells have distinct states, and every true
transition (open moves, wall self-loops, STAY, at every cell) has probability at least
``ScoringConfig.threshold`` in ``B_model`` reordered into the true cell order. Requiring distinct states
is our reading of "map each true cell to the agent's state for it": a model that merges two rooms into one
state has not learned the structure, even if the merged state's transitions happen to look right.

**Rooms discovered**: the first step at which every room has been visited.

**Map errors** (:func:`map_errors`), what an honest score under noise also counts: each state stands for
the true room the agent was in most often while it believed that state (``states[t]``, its most probable
state at step ``t``); *rooms mapped twice* is the number of rooms that two or more states stand for, and a
*false edge* is a transition the model believes (probability at least the threshold) from a state to
another whose rooms are not joined that way in the world.

Steps count actions: step ``t`` is the moment after the ``t``-th action (step 0 is the start).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

UNMAPPED = -1
"""Value of ``cell_to_state`` for a cell the agent has no state for."""


@dataclass(frozen=True)
class ScoringConfig:
    """Parameters of the structure-learned criterion.

    Attributes:
        threshold: the least probability the model must give every true transition (the paper's 0.6).
    """

    threshold: float = 0.6


def _check_true_transitions(B_true) -> np.ndarray:
    B_true = np.asarray(B_true, dtype=np.float64)
    if B_true.ndim != 3 or B_true.shape[0] != B_true.shape[1]:
        raise ValueError(f"B_true must have shape (n_cells, n_cells, n_actions), got {B_true.shape}")
    if not np.all((B_true == 0.0) | (B_true == 1.0)) or not np.all(B_true.sum(axis=0) == 1.0):
        raise ValueError("B_true must be deterministic: each column B_true[:, cell, action] one-hot")
    return B_true


def _check_model(B_model, n_actions: int) -> np.ndarray:
    B_model = np.asarray(B_model, dtype=np.float64)
    if B_model.ndim != 3 or B_model.shape[0] != B_model.shape[1]:
        raise ValueError(f"B_model must have shape (n_states, n_states, n_actions), got {B_model.shape}")
    if B_model.shape[2] != n_actions:
        raise ValueError(f"B_model has {B_model.shape[2]} actions, B_true has {n_actions}")
    if np.isnan(B_model).any() or (B_model < 0).any():
        raise ValueError("B_model must be non-negative and not NaN")
    return B_model


def _check_map(cell_to_state, n_cells: int, n_states: int) -> np.ndarray:
    mapping = np.asarray(cell_to_state)
    if mapping.shape != (n_cells,) or not np.issubdtype(mapping.dtype, np.integer):
        raise ValueError(f"cell_to_state must be ({n_cells},) integers, got {mapping.dtype} {mapping.shape}")
    if ((mapping < UNMAPPED) | (mapping >= n_states)).any():
        raise ValueError(f"cell_to_state entries must be in [-1, {n_states}), got {mapping.min()}..{mapping.max()}")
    return mapping.astype(np.int64)


def reorder_to_cells(B_model, cell_to_state) -> np.ndarray:
    """``B_model`` restricted to the states of the cells, in cell order: ``out[next_cell, cell, action]``.

    Args:
        B_model: ``(n_states, n_states, n_actions)``, ``[next, prev, action]``.
        cell_to_state: ``(n_cells,)`` state index of each cell; every cell must be mapped.
    """
    B_model = np.asarray(B_model, dtype=np.float64)
    mapping = _check_map(cell_to_state, len(np.asarray(cell_to_state)), B_model.shape[0])
    if (mapping == UNMAPPED).any():
        raise ValueError(f"cell_to_state: cells {np.flatnonzero(mapping == UNMAPPED).tolist()} have no state")
    return B_model[np.ix_(mapping, mapping, np.arange(B_model.shape[2]))]


def true_transition_probabilities(B_model, cell_to_state, B_true) -> np.ndarray:
    """Probability the model gives each true transition: ``out[cell, action]``.

    ``out[c, a] = B_model[state(c'), state(c), a]`` where ``c'`` is the cell ``B_true`` reaches from ``c``
    by ``a``; 0 where ``c`` or ``c'`` has no state.
    """
    B_true = _check_true_transitions(B_true)
    n_cells, _, n_actions = B_true.shape
    B_model = _check_model(B_model, n_actions)
    mapping = _check_map(cell_to_state, n_cells, B_model.shape[0])
    successor = B_true.argmax(axis=0)  # (n_cells, n_actions)
    prev = mapping[:, None].repeat(n_actions, axis=1)
    nxt = mapping[successor]
    actions = np.arange(n_actions)[None, :].repeat(n_cells, axis=0)
    known = (prev != UNMAPPED) & (nxt != UNMAPPED)
    return np.where(known, B_model[np.where(known, nxt, 0), np.where(known, prev, 0), actions], 0.0)


def structure_learned(B_model, cell_to_state, B_true, config: ScoringConfig = ScoringConfig()) -> bool:
    """True when every cell has its own state and every true transition has probability >= threshold."""
    mapping = _check_map(cell_to_state, np.asarray(B_true).shape[0], np.asarray(B_model).shape[0])
    if (mapping == UNMAPPED).any() or np.unique(mapping).size != mapping.size:
        return False
    return bool((true_transition_probabilities(B_model, mapping, B_true) >= config.threshold).all())


def map_errors(B_model, cells, states, B_true, config: ScoringConfig = ScoringConfig()) -> dict[str, int]:
    """``rooms_mapped_twice``, ``false_edges`` and ``states_placed`` (states that stand for a room) of a map.

    Args:
        B_model: ``(n_states, n_states, n_actions)`` the agent's ``B[next, prev, action]``.
        cells: ``(T,)`` the true cell index at each step.
        states: ``(T,)`` the agent's most probable state at each step.
        B_true: the world's transitions over cells (as it stands at the end).
    """
    B_true = _check_true_transitions(B_true)
    n_cells, _, n_actions = B_true.shape
    B_model = _check_model(B_model, n_actions)
    cells, states = np.asarray(cells), np.asarray(states)
    if cells.ndim != 1 or cells.shape != states.shape:
        raise ValueError(f"cells and states must be 1-D of the same length, got {cells.shape} and {states.shape}")
    if states.size and (states.min() < 0 or states.max() >= B_model.shape[0]):
        raise ValueError(f"states must be in [0, {B_model.shape[0]}), got {states.min()}..{states.max()}")
    room = most_frequent_state(states, cells, B_model.shape[0])  # state -> the cell it stands for
    placed = np.flatnonzero(room != UNMAPPED)
    twice = int((np.bincount(room[placed], minlength=n_cells) >= 2).sum())
    successor = B_true.argmax(axis=0)  # (n_cells, n_actions): the true cell each action reaches
    believed = B_model[np.ix_(placed, placed, np.arange(n_actions))] >= config.threshold  # [next, prev, action]
    nxt, prev, action = np.nonzero(believed)
    false_edges = int((room[placed[nxt]] != successor[room[placed[prev]], action]).sum())
    return {"rooms_mapped_twice": twice, "false_edges": false_edges, "states_placed": int(placed.size)}


def most_frequent_state(cells, states, n_cells: int) -> np.ndarray:
    """For each cell, the state seen most often in it (ties: the lowest state index); -1 if never visited.

    Args:
        cells: ``(T,)`` the true cell index at each step.
        states: ``(T,)`` the agent's state at each step (e.g. a decoded clone path).
        n_cells: number of true cells.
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
    n_states = int(states.max()) + 1
    tally = np.zeros((n_cells, n_states), dtype=np.int64)
    np.add.at(tally, (cells, states), 1)
    visited = tally.sum(axis=1) > 0
    mapping[visited] = tally[visited].argmax(axis=1)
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
