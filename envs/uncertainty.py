"""What makes a world uncertain for the agent: slipping moves, noisy senses, random kidnappings, doors that
change. Every room-level environment (`envs.room_level`) takes these options; all draws use the
environment's seeded ``np_random``, and with every option at its default nothing is drawn, so a noiseless
run is the run without them.

- ``slip``: with this probability a move (not STAY) is replaced by another action drawn uniformly among STAY
  and the other open moves of the room: the move fails, or the agent goes through another door. ``info
  ["moved"]`` (proprioception) says only whether the room changed; ``info["slipped"]`` (for analysis, not
  for the agent) whether the action was replaced.
- ``colour_noise``: with this probability the colour seen is another colour of the world, drawn uniformly.
- ``door_noise``: each door of the door sense is read wrongly (open for shut, shut for open) with this
  probability, independently.
- ``kidnap_rate``: with this probability, after each step, the agent is carried to another room drawn
  uniformly (``info["kidnapped"]`` is True), besides any scheduled kidnapping.
- ``changes``: doors that close or open at given steps, ``[{"step": t, "close": ((r, c), (r2, c2))}, {"step":
  t, "open": ...}]``: from the ``t``-th step on (1-based, after that step's move) the world has that wall
  added (``close``) or removed (``open``); every intermediate world must keep all rooms connected.
"""

from __future__ import annotations

from dataclasses import dataclass

from aifgraph.envs.world import World, _normalised_wall, wall_problem

NOISE_OPTIONS = ("slip", "colour_noise", "door_noise", "kidnap_rate")
"""The probabilities of :class:`Uncertainty`, in the order the CLI and the summaries list them."""


@dataclass(frozen=True)
class Uncertainty:
    """The uncertainty options of an environment (module docstring).

    Raises:
        ValueError: a probability outside ``[0, 1)``, or a malformed or impossible ``changes`` schedule.
    """

    slip: float = 0.0
    colour_noise: float = 0.0
    door_noise: float = 0.0
    kidnap_rate: float = 0.0
    changes: tuple = ()

    def __post_init__(self) -> None:
        for name in NOISE_OPTIONS:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 <= value < 1:
                raise ValueError(f"{name} must be a probability in [0, 1), got {value!r}")
            object.__setattr__(self, name, float(value))
        if self.changes is None:
            object.__setattr__(self, "changes", ())
        if not isinstance(self.changes, (list, tuple)):
            raise TypeError(f"changes must be a list of dicts, got {type(self.changes).__name__}")
        object.__setattr__(self, "changes", tuple(self.changes))


def scheduled_step(event: dict, schedule: dict, option: str) -> int:
    """The ``"step"`` of one event of a schedule option (``kidnap``, ``changes``): an int >= 1, not already in
    ``schedule``; ValueError naming ``option`` otherwise."""
    step = event["step"]
    if isinstance(step, bool) or not isinstance(step, int) or step < 1:
        raise ValueError(f"{option}: 'step' must be an int >= 1 (1 = the first step after reset), got {step!r}")
    if step in schedule:
        raise ValueError(f"{option}: two events at step {step}")
    return step


def change_schedule(changes, world: World) -> dict[int, World]:
    """``{step: the world from that step on}`` for a ``changes`` schedule (module docstring), each world
    checked (a wall must separate two adjacent rooms, every room must stay reachable)."""
    schedule: dict[int, World] = {}
    current = world
    events = sorted(changes, key=lambda event: event.get("step", 0) if isinstance(event, dict) else 0)
    for event in events:
        if not isinstance(event, dict) or set(event) not in ({"step", "close"}, {"step", "open"}):
            raise ValueError(f"changes: each event must be a dict with 'step' and 'close' or 'open', got {event!r}")
        step = scheduled_step(event, schedule, "changes")
        kind = "close" if "close" in event else "open"
        wall = _normalised_wall(event[kind])
        problem = wall_problem(current.colours, *wall)
        if problem is not None:
            raise ValueError(f"changes at step {step}: {kind} {wall}: {problem}")
        if kind == "close" and wall in current.walls:
            raise ValueError(f"changes at step {step}: the door between {wall[0]} and {wall[1]} is already shut")
        if kind == "open" and wall not in current.walls:
            raise ValueError(f"changes at step {step}: there is no wall between {wall[0]} and {wall[1]} to open")
        walls = current.walls | {wall} if kind == "close" else current.walls - {wall}
        try:
            current = World(current.colours, walls=walls, name=world.name)
        except ValueError as error:
            raise ValueError(f"changes at step {step}: {kind} {wall}: {error}") from None
        schedule[step] = current
    return schedule
