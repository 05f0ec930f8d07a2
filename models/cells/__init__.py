"""Cell-level models of an egocentric MiniGrid agent: its map of cells (:class:`CellMap`: the belief over its
pose, each cell's content as Dirichlet counts over MiniGrid's codes (:class:`CellCounts`), visits), that map as
a graph of poses for breadth-first planning (:class:`PoseGraph`), and what a view from any pose would show of it
(`models.cells.visibility`), and the place level: the map cut into places at doorways, recognised over the
steps (:class:`PlaceMap`).

Conventions: `envs.egocentric` (MiniGrid's headings and encoding); poses ``(x, y, heading)`` in the agent's
own frame, the start at ``(0, 0)``.
"""

from aifgraph.envs.egocentric import view_coordinates

from .cell_counts import CellCounts
from .cell_map import CellMap
from .places import PlaceMap
from .pose_graph import MINIGRID_ACTION, POSE_MOVES, PoseGraph, through_doors
from .visibility import revealed, visible

__all__ = ["MINIGRID_ACTION", "POSE_MOVES", "CellCounts", "CellMap", "PlaceMap", "PoseGraph", "revealed", "through_doors",
           "view_coordinates", "visible"]
