"""Worlds of coloured rooms: layouts, named and random worlds, ground truth, the oracle, and environments;
and pymdp's tasks (`envs.pomdp_tasks`: `TMaze`, `CueChaining`, `GridWorld`).

Independent of the agents. Importing this package registers gymnasium environments::

    gymnasium.make("aifgraph/Rooms-v0", world="grid_3x3")          # or layout="0 1\\n2 3"
    gymnasium.make("aifgraph/MiniGridRooms-v0", world="grid_3x3")
    gymnasium.make("aifgraph/TMaze-v0", cue_validity=0.95)         # also CueChaining-v0, GridWorld-v0

Conventions (cells, actions, room indices) are in `envs.world`; the environments' interface in
`envs.room_level`.
"""

from gymnasium.envs.registration import register, registry

from aifgraph.envs.generate import RANDOM_SPEC, parse_random_spec, random_world, random_world_of_spec
from aifgraph.envs.layout import LayoutError, format_layout, parse_layout
from aifgraph.envs.minigrid_rooms import MiniGridRooms
from aifgraph.envs.minigrid_world import RoomFloor, RoomWorldMiniGrid
from aifgraph.envs.named_worlds import WORLD_NAMES, named_world, resolve_world
from aifgraph.envs.oracle import EXACT_ROOM_LIMIT, OracleResult, oracle
from aifgraph.envs.pomdp_tasks import CueChaining, GridWorld, TableEnv, TMaze
from aifgraph.envs.palette import COLOUR_NAMES, colour_name, colour_rgb, palette
from aifgraph.envs.rooms_env import RoomsEnv
from aifgraph.envs.truth import room_graph, true_transitions
from aifgraph.envs.uncertainty import NOISE_OPTIONS, Uncertainty
from aifgraph.envs.world import ACTION_NAMES, DOWN, LEFT, MOVES, N_ACTIONS, RIGHT, STAY, UP, VOID, World

ROOMS_ENV_ID = "aifgraph/Rooms-v0"
MINIGRID_ROOMS_ENV_ID = "aifgraph/MiniGridRooms-v0"
POMDP_TASK_ENV_IDS = ("aifgraph/TMaze-v0", "aifgraph/CueChaining-v0", "aifgraph/GridWorld-v0")



def _register_environments() -> None:
    for env_id, entry_point in (
        (ROOMS_ENV_ID, "aifgraph.envs.rooms_env:RoomsEnv"),
        (MINIGRID_ROOMS_ENV_ID, "aifgraph.envs.minigrid_rooms:MiniGridRooms"),
        *((env_id, f"aifgraph.envs.pomdp_tasks:{env_id[9:-3]}") for env_id in POMDP_TASK_ENV_IDS),
    ):
        if env_id not in registry:  # importlib.reload must not register twice
            register(id=env_id, entry_point=entry_point)


_register_environments()

__all__ = [
    "ACTION_NAMES",
    "COLOUR_NAMES",
    "CueChaining",
    "DOWN",
    "EXACT_ROOM_LIMIT",
    "GridWorld",
    "LEFT",
    "MINIGRID_ROOMS_ENV_ID",
    "MOVES",
    "NOISE_OPTIONS",
    "POMDP_TASK_ENV_IDS",
    "RANDOM_SPEC",
    "N_ACTIONS",
    "RIGHT",
    "ROOMS_ENV_ID",
    "STAY",
    "TMaze",
    "TableEnv",
    "UP",
    "VOID",
    "WORLD_NAMES",
    "LayoutError",
    "MiniGridRooms",
    "OracleResult",
    "RoomFloor",
    "RoomWorldMiniGrid",
    "RoomsEnv",
    "Uncertainty",
    "World",
    "colour_name",
    "colour_rgb",
    "format_layout",
    "named_world",
    "oracle",
    "palette",
    "parse_layout",
    "parse_random_spec",
    "random_world",
    "random_world_of_spec",
    "resolve_world",
    "room_graph",
    "true_transitions",
]
