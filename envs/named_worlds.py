"""The eight worlds of the paper and its authors' code (docs/paper_agent.md, section 1), by name."""

from __future__ import annotations

from aifgraph.envs.generate import random_world_of_spec
from aifgraph.envs.layout import parse_layout
from aifgraph.envs.world import World

_LAYOUTS = {
    "grid_3x3": """
        0 1 2
        5 4 3
        6 7 8
    """,
    "grid_3x3_alias": """
        0 0 1
        2 0 4
        3 3 3
    """,
    "grid_4x4": """
         0  1  2  3
         7  6  5  4
         8  9 10 11
        12 13 14 15
    """,
    "grid_4x4_alias": """
        0 0 1 4
        2 1 1 3
        3 5 3 0
        1 0 4 0
    """,
    "grid_t_maze": """
        0 1 2 3 7
        # # 4 # #
        # # 5 # #
        # # 6 # #
    """,
    "grid_t_maze_alias": """
        0 1 2 1 0
        # # 3 # #
        # # 3 # #
        # # 3 # #
    """,
    "grid_donut": """
        0 1 2  3 4
        5 # #  # 13
        6 # #  # 12
        7 8 9 10 0
    """,
    "grid_tolman_maze": """
        ; 7 rows x 6 cols, in the authors' code, not in the paper's results
        # # 0  # #  #
        # # 11 3 1  4
        # # 2  # #  4
        4 1 5  # #  13
        6 # 10 # #  12
        3 # 14 # #  11
        7 8 9  10 5 11
    """,
}

WORLD_NAMES: tuple[str, ...] = tuple(_LAYOUTS)
"""Names accepted by `named_world`, in the paper's order."""


def named_world(name: str) -> World:
    """The built-in world called ``name`` (one of `WORLD_NAMES`); ValueError for any other name."""
    if name not in _LAYOUTS:
        raise ValueError(f"unknown world name {name!r}; known names: {', '.join(WORLD_NAMES)}")
    return parse_layout(_LAYOUTS[name], name=name)



def resolve_world(world: World | str | None = None, layout: str | None = None) -> World:
    """The world an environment is asked for: ``world`` (a `World`, a name in `WORLD_NAMES` or a random world's
    spec ``random:ROWSxCOLS:COLOURS:SEED``, `envs.generate.random_world_of_spec`) or ``layout`` (layout text for
    `parse_layout`), exactly one of the two."""
    if (world is None) == (layout is None):
        raise ValueError(
            "give exactly one of world (a World or one of the names " + ", ".join(WORLD_NAMES) + ") "
            "and layout (layout text)"
        )
    if layout is not None:
        return parse_layout(layout)
    if isinstance(world, World):
        return world
    if isinstance(world, str):
        return random_world_of_spec(world) if world.startswith("random:") else named_world(world)
    raise TypeError(f"world must be a World or a world name, got {type(world).__name__}")
