"""Was I carried? The hypothesis of a past displacement, carried over the steps, on the poses of the map.

Beyond the authors' code (``config.displacement_filter``). `models.navigation.localisation` weighs, at each
step alone, a displacement to a visited room against dead reckoning; it notices being carried only when the
dead-reckoned room is a visited one whose colour or doors the agent does not see. While the agent explores,
its dead-reckoned room is usually one it has never seen, which predicts nothing: carried into rooms it knows,
it would learn them a second time at the wrong poses. This filter keeps the evidence of every step since.

Without slips, a displacement changes the agent's frame by a constant: if it was carried at step ``t0``, its
true pose at every later step ``t`` is its dead-reckoned pose ``p_t`` plus one offset ``d``. The hypotheses are
``H0`` (never carried) and ``H(d, t0)`` for every offset ``d != 0`` and onset ``t0``. What each predicts at
step ``t`` (the rooms are the poses the agent has recorded, each with the colour and doors seen at its first
visit):

- ``H0``: the room recorded at ``p_t`` (any time before ``t``), or an unknown room;
- ``H(d, t0)``: the room recorded at ``p_t + d`` before ``t0``. A room recorded within the last ``recent``
  steps counts as recorded after the onset (the agent does not know ``t0``; a room seen in the last few steps
  is treated as learnt in the displaced frame, as it would be if the onset were older). When ``p_t + d``
  holds no such room, the room is unknown if ``p_t`` is an old room (one ``H0`` knows from before the
  onset), and otherwise whatever ``H0`` predicts (both frames then walk rooms learnt since the onset).

Likelihoods: a known room of colour ``c`` and door mask ``m`` gives ``((1 - eps)[o = c] + eps / C)
(eta / (1 - eta))^k``, with ``k`` the doors seen otherwise than ``m``; an unknown room ``1 / C``. ``C`` is the
number of colours seen, ``eps`` the assumed colour misreading (never 0: one misread does not end a
hypothesis), ``eta`` the door noise. The doors only count against a hypothesis: a proper model of an unknown
room's doors would have to know that walls run on (walking along the world's edge, every room has the same
wall), and one that does not (each door open with the share of open doors seen) makes every hypothesis that
puts the agent along a known wall gain on ``H0`` at every step, which raised false alarms. As it is, under
``H0`` the expected ratio of a step is at most 1 (the colours of unknown rooms are as likely as ``1 / C``
says), so the odds are a supermartingale and a false alarm at odds ``A`` comes about once in ``A / weight``
steps.

The onset is summed over (the Shiryaev-Roberts statistic): with ``LR_t(d) = P_d(o_t) / P_0(o_t)`` and a
prior ``w`` per step and offset (``weight`` divided by the number of rooms recorded),
``R_t(d) = (R_t-1(d) + w) LR_t(d)`` is the posterior odds of ``H(d, .)`` against ``H0``; the posterior of
``d`` is ``R(d) / (1 + sum R)`` (held as weights, ``R`` times that of ``H0``, rescaled before they
overflow). The offsets are those that put some pose of the map on another (a box of ``(2H - 1) x (2W - 1)``
for an ``H x W`` map), held densely: a step costs one compiled pass over that box.
The offsets outside it share one value (every pose they give is off the map), which a new part of the box
takes when the map grows.
``onset(d, since)`` computes, for one offset and exactly, the first logged step by which the displacement
may have happened (what an agent undoes back to).

Everything here is in the agent's own frame (``(row, col)`` poses); the filter knows nothing of the model.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np
from numba import njit

from .model import Pose

COLOUR_FLOOR = 1e-3
"""The least colour misreading assumed (``eps``), so that no hypothesis is ever given probability 0."""

RESCALE = 1e100
"""The largest weight held before every weight is divided by it."""

POSSIBLE = 0.01
"""The posterior that the displacement had happened by a step above which what was learnt then is undone."""

UNKNOWN = 0
"""Code of a pose with no (old enough) room."""
DOOR_PATTERNS = 17
"""Door masks of a room: 16 patterns of the four doors, and one for a room seen without the door sense."""
NO_DOORS = 16
_DIFFERING = np.array([[bin(a ^ b).count("1") for b in range(NO_DOORS)] for a in range(NO_DOORS)])
"""``_DIFFERING[a, b]``: the doors in which masks ``a`` and ``b`` differ."""


@dataclass(frozen=True)
class Room:
    """A room as first seen: its colour, its doors (``(4,)`` bools LEFT, RIGHT, UP, DOWN, or None without
    the door sense) and the step of that first visit."""

    colour: int
    doors: tuple[bool, ...] | None
    step: int


@dataclass(frozen=True)
class Seen:
    """A step as the filter saw it: the dead-reckoned ``pose``, the ``colour`` and ``doors`` seen, and
    ``colours``, the number of colours known then (this one included): ``C``."""

    step: int
    pose: Pose
    colour: int
    doors: tuple[bool, ...] | None
    colours: int

    def unknown_likelihood(self) -> float:
        """``1 / C``."""
        return 1.0 / self.colours

    def room_likelihood(self, room: Room, eps: float, eta: float) -> float:
        """``((1 - eps)[o = c] + eps / C) (eta / (1 - eta))^k``, ``k`` the doors seen otherwise."""
        likelihood = (1.0 - eps) * (room.colour == self.colour) + eps / self.colours
        if self.doors is not None and room.doors is not None:
            likelihood *= (eta / (1.0 - eta)) ** sum(a != b for a, b in zip(self.doors, room.doors))
        return likelihood


@dataclass(frozen=True)
class Detection:
    """The displacement the filter believes in: the ``offset`` (true pose = dead-reckoned pose + offset),
    its posterior ``probability`` and the ``margin`` over the next most probable hypothesis (``H0``
    included)."""

    offset: Pose
    probability: float
    margin: float


def door_mask(doors) -> int:
    """The 4-bit pattern of a door observation (bit ``k`` set when door ``k`` is open), NO_DOORS for None."""
    if doors is None:
        return NO_DOORS
    return int(sum(1 << k for k, is_open in enumerate(doors) if is_open))


class DisplacementFilter:
    """The posterior odds of every displacement offset against none (module docstring).

    Args:
        weight: prior probability, each step, of being carried (``mu``).
        recent: steps after its first visit before a room counts as recorded before any onset.
        colour_noise: the colour misreading assumed (at least :data:`COLOUR_FLOOR`).
        door_noise: the door misreading assumed, in (0, 0.5).
    """

    def __init__(self, weight: float, recent: int, colour_noise: float, door_noise: float):
        if not 0 < weight < 1:
            raise ValueError(f"weight must be in (0, 1), got {weight!r}")
        if isinstance(recent, bool) or not isinstance(recent, int) or recent < 0:
            raise ValueError(f"recent must be an int >= 0, got {recent!r}")
        if not 0 < door_noise < 0.5:
            raise ValueError(f"door_noise must be in (0, 0.5), got {door_noise!r}")
        self.weight = float(weight)
        self.recent = recent
        self.colour_noise = max(float(colour_noise), COLOUR_FLOOR)
        self.door_noise = float(door_noise)
        self.rooms: dict[Pose, Room] = {}
        self._colour_index: dict[int, int] = {}
        self._young: deque[Pose] = deque()  # rooms not yet old, in order of first visit
        self._origin = (0, 0)  # the pose of the grid's first cell
        self._codes = np.zeros((0, 0), dtype=np.int32)  # padded grid of old rooms' codes (see _place)
        # the odds are held scaled, as the weights of the hypotheses: R(d) = weight(d) / weight(H0), so that
        # they neither overflow (H0 refuted step after step) nor underflow
        self._odds = np.zeros((0, 0))  # weights of the offsets, (2H - 1, 2W - 1), offset 0 at (H - 1, W - 1)
        self._shape = (0, 0)  # H, W
        self._outside = 0.0  # weight of an offset outside the box: its poses all fell outside the map, so far
        self._null = 1.0  # weight of H0
        self._best = (0.0, 0)  # the largest weight after the last update, and its flat index in the box
        self.log: list[Seen] = []
        """The steps observed since the last :meth:`reset`."""

    # --- what the filter holds -----------------------------------------------------------------------

    def reset(self) -> None:
        """Forget the odds and the log (after a re-localisation: a new frame, no displacement yet)."""
        self._restart()
        self.log.clear()

    def _restart(self) -> None:
        self._odds[:] = 0.0
        self._outside = 0.0
        self._null = 1.0
        self._best = (0.0, 0)

    def forget_since(self, step: int) -> None:
        """Drop the rooms first visited at ``step`` or later (learnt in a frame now known to be wrong)."""
        self.rooms = {pose: room for pose, room in self.rooms.items() if room.step < step}
        self._young = deque(pose for pose in self._young if pose in self.rooms)
        self._codes[:] = UNKNOWN
        for pose, room in self.rooms.items():
            if pose not in self._young:
                self._place(pose, room)

    def record(self, pose: Pose, colour: int, doors, step: int) -> None:
        """The room at ``pose`` as the agent saw it at ``step``, if it is its first visit."""
        if pose in self.rooms:
            return
        doors = None if doors is None else tuple(bool(v) for v in doors)
        self.rooms[pose] = Room(int(colour), doors, int(step))
        self._colour_of(int(colour))
        self._cover(pose)
        self._young.append(pose)

    # --- one step ------------------------------------------------------------------------------------

    def observe(self, step: int, pose: Pose, colour: int, doors) -> None:
        """Update the odds with what is seen at ``step`` from the dead-reckoned ``pose`` (before the room
        there is recorded)."""
        doors = None if doors is None else tuple(bool(v) for v in doors)
        seen = Seen(int(step), pose, int(colour), doors,
                    len(self._colour_index) + (int(colour) not in self._colour_index))
        self.log.append(seen)
        while self._young and self.rooms[self._young[0]].step < step - self.recent:
            old = self._young.popleft()
            self._place(old, self.rooms[old])
        if not self.rooms:
            return
        self._cover(pose)
        ratio = self._ratio_table(seen)
        row, col = pose[0] - self._origin[0], pose[1] - self._origin[1]
        prior = self._null * self.weight / len(self.rooms)
        self._best = _update_odds(self._odds, self._codes, row, col, ratio, prior)
        self._outside = (self._outside + prior) * ratio[UNKNOWN]
        best = self._best[0]
        if best > RESCALE:
            self._odds /= best
            self._outside /= best
            self._null /= best
            self._best = (1.0, self._best[1])
            if self._null < 1.0 / RESCALE ** 2:  # H0 out of the question, and no offset stands out: start again
                self._restart()

    def detection(self) -> Detection | None:
        """The most probable offset, or None while no offset is more probable than ``H0``."""
        odds, null = self._odds, self._null
        best, top = self._best
        if not odds.size or best <= null:
            return None
        total = null + float(odds.sum())
        second = max(null, float(np.partition(odds.ravel(), odds.size - 2)[-2]) if odds.size > 1 else 0.0)
        H, W = self._shape
        offset = (top // (2 * W - 1) - (H - 1), top % (2 * W - 1) - (W - 1))
        return Detection(offset, best / total, (best - second) / total)

    def odds(self, offset: Pose) -> float:
        """``R(offset)`` (0 for offset 0, which is ``H0``)."""
        H, W = self._shape
        i, j = offset[0] + H - 1, offset[1] + W - 1
        if offset == (0, 0):
            return 0.0
        if not (0 <= i < 2 * H - 1 and 0 <= j < 2 * W - 1):
            return self._outside / self._null
        return float(self._odds[i, j]) / self._null

    def onset(self, offset: Pose, since: int) -> int:
        """The first logged step ``t >= since`` by which the displacement by ``offset`` may have happened: at
        which the posterior ``P(onset <= t)`` reaches :data:`POSSIBLE`. The posterior of an onset ``t0`` is
        proportional to ``prod_{t >= t0} LR_t(offset; t0)`` (the prior is all but flat over a few hundred
        steps).

        Unlike the odds, this is exact in the onset: ``H(offset, t0)`` predicts from the rooms recorded
        before ``t0`` (not from those older than ``recent`` steps), so a room learnt in the displaced frame
        never counts against its own onset. Where the evidence cannot tell when the agent was carried (a
        walk through rooms neither frame knew, a colour that matched by chance), the onset may be much
        earlier than the displacement."""
        entries = [seen for seen in self.log if seen.step >= since]
        if not entries:
            raise ValueError(f"no step logged since {since}")
        steps = np.array([seen.step for seen in entries])
        never = np.iinfo(np.int64).max
        eps, eta = self.colour_noise, self.door_noise
        here, there, null, known, unknown = [], [], [], [], []
        for seen in entries:
            home = self.rooms.get(seen.pose)
            away = self.rooms.get((seen.pose[0] + offset[0], seen.pose[1] + offset[1]))
            blank = seen.unknown_likelihood()
            here.append(home.step if home is not None and home.step < seen.step else never)
            null.append(seen.room_likelihood(home, eps, eta) if here[-1] < seen.step else blank)
            there.append(away.step if away is not None else never)
            known.append(seen.room_likelihood(away, eps, eta) if away is not None else 1.0)
            unknown.append(blank)
        here, there = np.array(here), np.array(there)
        null, known, unknown = np.array(null), np.array(known), np.array(unknown)
        log_known, log_unknown = np.log(known / null), np.log(unknown / null)
        totals = np.empty(steps.size)
        for k, t0 in enumerate(steps):
            ratio = np.where(there[k:] < t0, log_known[k:], np.where(here[k:] < t0, log_unknown[k:], 0.0))
            totals[k] = ratio.sum()
        posterior = np.exp(totals - totals.max())
        cumulative = np.cumsum(posterior / posterior.sum())
        return int(steps[min(int(np.searchsorted(cumulative, POSSIBLE)), steps.size - 1)])

    # --- likelihoods ---------------------------------------------------------------------------------

    def _colour_of(self, colour: int) -> int:
        if colour not in self._colour_index:
            self._colour_index[colour] = len(self._colour_index)
        return self._colour_index[colour]

    def _ratio_table(self, seen: Seen) -> np.ndarray:
        """``LR`` of every code at this step (index :data:`UNKNOWN` and ``1 + colour * 17 + mask``)."""
        here = self.rooms.get(seen.pose)
        eps, eta = self.colour_noise, self.door_noise
        null = seen.unknown_likelihood() if here is None else seen.room_likelihood(here, eps, eta)
        colour_part = np.full(len(self._colour_index), eps / seen.colours)
        if seen.colour in self._colour_index:
            colour_part[self._colour_index[seen.colour]] += 1.0 - eps
        door_part = np.ones(DOOR_PATTERNS)
        if seen.doors is not None:
            door_part[:NO_DOORS] = (eta / (1.0 - eta)) ** _DIFFERING[door_mask(seen.doors)]
        table = np.empty(1 + colour_part.size * DOOR_PATTERNS)
        table[1:] = (colour_part[:, None] * door_part[None, :]).ravel() / null
        old_here = here is not None and here.step < seen.step - self.recent
        table[UNKNOWN] = seen.unknown_likelihood() / null if old_here else 1.0
        return table

    # --- the grid ------------------------------------------------------------------------------------

    def _code(self, room: Room) -> int:
        return 1 + self._colour_index[room.colour] * DOOR_PATTERNS + door_mask(room.doors)

    def _place(self, pose: Pose, room: Room) -> None:
        """Write an old room's code in the padded grid (the map at ``(H - 1, W - 1)`` of it)."""
        H, W = self._shape
        self._codes[pose[0] - self._origin[0] + H - 1, pose[1] - self._origin[1] + W - 1] = self._code(room)

    def _cover(self, pose: Pose) -> None:
        """Grow the grid so that it covers ``pose`` (each axis that grows by at least a quarter, towards the
        pose); the odds keep their offsets."""
        H, W = self._shape
        if H and 0 <= pose[0] - self._origin[0] < H and 0 <= pose[1] - self._origin[1] < W:
            return
        if H:
            (r0, Hn), (c0, Wn) = (_grown(self._origin[k], (H, W)[k], pose[k]) for k in (0, 1))
        else:
            (r0, Hn), (c0, Wn) = (pose[0], 1), (pose[1], 1)
        odds = np.full((2 * Hn - 1, 2 * Wn - 1), self._outside)
        odds[Hn - 1, Wn - 1] = 0.0
        if H:
            odds[Hn - H:Hn + H - 1, Wn - W:Wn + W - 1] = self._odds
        self._odds = odds
        self._origin, self._shape = (r0, c0), (Hn, Wn)
        self._codes = np.zeros((3 * Hn - 2, 3 * Wn - 2), dtype=np.int32)
        for where, room in self.rooms.items():
            if where not in self._young:
                self._place(where, room)


def _grown(low: int, size: int, value: int) -> tuple[int, int]:
    """``(low, size)`` of an axis covering ``[low, low + size)`` grown to cover ``value``: unchanged if it
    does, else grown by at least a quarter (so that the box, four times the map's area, wastes little while
    its copies on growth stay amortised), the new part on the side of ``value``."""
    if low <= value < low + size:
        return low, size
    grown = size + size // 4 + 1
    if value < low:
        new_size = max(grown, low + size - value)
        return low + size - new_size, new_size
    return low, max(grown, value - low + 1)


@njit(cache=True)
def _update_odds(odds, codes, row, col, ratio, prior):
    """``odds[i, j] = (odds[i, j] + prior) * ratio[codes[row + i, col + j]]`` over the box, the centre (offset
    0, ``H0``) kept at 0, in one pass; returns the largest value and its flat index."""
    rows, cols = odds.shape
    centre_i, centre_j = rows // 2, cols // 2
    best, best_at = 0.0, 0
    for i in range(rows):
        line = codes[row + i]
        for j in range(cols):
            value = (odds[i, j] + prior) * ratio[line[col + j]]
            if i == centre_i and j == centre_j:
                value = 0.0
            odds[i, j] = value
            if value > best:
                best, best_at = value, i * cols + j
    return best, best_at
