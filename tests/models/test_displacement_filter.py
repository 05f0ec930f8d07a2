"""The displacement filter against brute-force enumeration of its hypotheses, written from its definition.

Every hypothesis ``H(d, t0)`` (an offset ``d`` between the dead-reckoned and the true frame, an onset ``t0``)
is enumerated explicitly here: its prediction at each step from the rooms as they stood, the product of its
likelihood ratios against ``H0``, its prior. The filter sums the onsets by a recursion over a box of
offsets that grows with the map; these tests do neither.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from aifgraph.models.navigation.displacement import DisplacementFilter

WEIGHT, RECENT, EPS, ETA = 1e-3, 2, 0.01, 0.05


def walk(seed: int, steps: int, colours: int = 4):
    """A random walk on a small grid (poses ``(row, col)``), each pose with a fixed colour and doors: what
    the filter is fed, ``[(pose, colour, doors)]``. Now and then the walk jumps (a displacement) without
    the poses showing it: the colours and doors are then those of the true pose."""
    rng = np.random.default_rng(seed)
    world_colour = rng.integers(0, colours, size=(9, 9))
    world_doors = rng.random((9, 9, 4)) < 0.7
    believed, true = (4, 4), (4, 4)
    out = []
    for t in range(steps):
        out.append((believed, int(world_colour[true]), tuple(bool(v) for v in world_doors[true])))
        move = [(0, -1), (0, 1), (-1, 0), (1, 0)][int(rng.integers(4))]
        nb = (believed[0] + move[0], believed[1] + move[1])
        nt = (true[0] + move[0], true[1] + move[1])
        if not (0 <= nt[0] < 9 and 0 <= nt[1] < 9):
            continue
        believed, true = nb, nt
        if t == steps // 2:
            true = (int(rng.integers(9)), int(rng.integers(9)))
    return out


def feed(sequence):
    """A filter fed the sequence: step 0 recorded, every later step observed, then recorded."""
    watch = DisplacementFilter(WEIGHT, RECENT, EPS, ETA)
    for step, (pose, colour, doors) in enumerate(sequence):
        if step:
            watch.observe(step, pose, colour, doors)
        watch.record(pose, colour, doors, step)
    return watch


class Rooms:
    """The rooms by first visit, from the sequence: the definitions of the filter's module docstring."""

    def __init__(self, sequence):
        self.first: dict = {}
        for step, (pose, colour, doors) in enumerate(sequence):
            self.first.setdefault(pose, (step, colour, doors))

    def at(self, pose, before):
        room = self.first.get(pose)
        return room if room is not None and room[0] < before else None

    def colours_before(self, step):
        return {room[1] for room in self.first.values() if room[0] < step}

    def unknown(self, step, colour, doors):
        return 1.0 / len(self.colours_before(step) | {colour})

    def likelihood(self, room, step, colour, doors):
        known = len(self.colours_before(step) | {colour})
        colour_part = (1 - EPS) * (room[1] == colour) + EPS / known
        return colour_part * math.prod(1.0 if a == b else ETA / (1 - ETA) for a, b in zip(doors, room[2]))

    def ratio(self, sequence, step, offset, pre_onset):
        """``LR_step(offset)``; ``pre_onset``: the step before which a room counts as known to ``H(d, .)``."""
        pose, colour, doors = sequence[step]
        home = self.at(pose, step)
        null = self.unknown(step, colour, doors) if home is None else self.likelihood(home, step, colour, doors)
        away = self.at((pose[0] + offset[0], pose[1] + offset[1]), pre_onset)
        if away is not None:
            return self.likelihood(away, step, colour, doors) / null
        if self.at(pose, pre_onset) is not None:
            return self.unknown(step, colour, doors) / null
        return 1.0


@pytest.mark.parametrize("seed", range(6))
def test_the_odds_of_every_offset_are_the_sum_over_onsets_of_prior_times_likelihood_ratios(seed):
    sequence = walk(seed, 24)
    watch, rooms = feed(sequence), Rooms(sequence)
    last = len(sequence) - 1
    poses = {pose for pose, _, _ in sequence}
    offsets = {(a[0] - b[0], a[1] - b[1]) for a in poses for b in poses} | {(7, 7), (-9, 3)}
    for offset in offsets:
        expected = 0.0
        if offset != (0, 0):
            for onset in range(1, last + 1):
                prior = WEIGHT / len([p for p, r in rooms.first.items() if r[0] < onset])
                expected += prior * math.prod(rooms.ratio(sequence, s, offset, s - RECENT)
                                              for s in range(onset, last + 1))
        assert watch.odds(offset) == pytest.approx(expected, rel=1e-9, abs=1e-300), offset


@pytest.mark.parametrize("seed", range(6))
def test_the_onset_maximises_the_exact_likelihood_of_the_displacement(seed):
    sequence = walk(seed, 30)
    watch, rooms = feed(sequence), Rooms(sequence)
    last = len(sequence) - 1
    since = 3
    for offset in [(1, 0), (0, -2), (3, 1), (-2, -2)]:
        likelihood = {onset: math.prod(rooms.ratio(sequence, s, offset, onset) for s in range(onset, last + 1))
                      for onset in range(since, last + 1)}
        total = sum(likelihood.values())
        cumulative = list(itertools.accumulate(likelihood[onset] / total for onset in sorted(likelihood)))
        assert watch.onset(offset, since) == since + next(k for k, c in enumerate(cumulative) if c >= 0.01)


def test_a_displacement_into_known_rooms_wins_and_its_onset_is_found():
    """A 6 x 6 world of 16 colours walked row by row; at step 20 (row 3) the agent is carried three rows up,
    into rooms it knows, while dead reckoning walks on into new ones: within 10 steps the offset is the most
    probable hypothesis by a wide margin, and the onset is placed around step 20."""
    rng = np.random.default_rng(3)
    colour = rng.integers(0, 16, size=(6, 6))
    path = [(r, c if r % 2 == 0 else 5 - c) for r in range(6) for c in range(6)]
    watch = DisplacementFilter(1e-6, 3, 0.0, 0.05)
    doors = (True, True, True, True)
    for step in range(36):
        believed = path[step]
        true = believed if step < 20 else (believed[0] - 3, believed[1])
        if step:
            watch.observe(step, believed, int(colour[true]), doors)
        found = watch.detection()
        if found is not None and found.margin > 0.7:
            break
        assert step < 20 or found is None or found.offset == (-3, 0)
        watch.record(believed, int(colour[true]), doors, step)
    assert found is not None and found.margin > 0.7 and 20 < step < 30
    assert found.offset == (-3, 0)
    assert 15 <= watch.onset((-3, 0), 0) <= 20


def test_without_a_displacement_no_offset_is_more_probable_than_none():
    watch = feed([(pose, colour, doors) for pose, colour, doors in walk(11, 60)[:30]])
    found = watch.detection()
    assert found is None or found.probability < 0.5


def test_forgetting_the_rooms_since_a_step_keeps_the_older_ones_only():
    sequence = walk(2, 20)
    watch = feed(sequence)
    watch.forget_since(10)
    assert watch.rooms and all(room.step < 10 for room in watch.rooms.values())
    assert set(watch.rooms) == {pose for pose, room in Rooms(sequence).first.items() if room[0] < 10}


@pytest.mark.parametrize("arguments, message", [
    ((0.0, 2, 0.0, 0.05), "weight"), ((1.0, 2, 0.0, 0.05), "weight"), ((1e-6, -1, 0.0, 0.05), "recent"),
    ((1e-6, 2.5, 0.0, 0.05), "recent"), ((1e-6, 2, 0.0, 0.5), "door_noise")])
def test_bad_arguments_are_value_errors(arguments, message):
    with pytest.raises(ValueError, match=message):
        DisplacementFilter(*arguments)


def test_offsets_beyond_the_map_share_one_value_until_the_map_reaches_them():
    """Fed a straight walk, the odds of an offset too large for the map at first are those the brute force
    gives once the map has grown to it."""
    sequence = [((0, c), c % 3, (True, True, False, False)) for c in range(12)]
    watch, rooms = feed(sequence), Rooms(sequence)
    last = len(sequence) - 1
    for offset in itertools.product((0, 1), (-11, -6, 6, 11)):
        expected = sum(WEIGHT / len([r for r in rooms.first.values() if r[0] < onset])
                       * math.prod(rooms.ratio(sequence, s, offset, s - RECENT) for s in range(onset, last + 1))
                       for onset in range(1, last + 1))
        assert watch.odds(offset) == pytest.approx(expected, rel=1e-9)


def test_odds_stay_finite_when_dead_reckoning_is_refuted_step_after_step():
    """Lost for hundreds of steps, its dead-reckoned room a known one whose colour it never sees: every
    offset gains on ``H0`` at each step (the odds would pass 1e308); the filter holds them scaled, and its
    posterior stays a finite distribution."""
    watch = DisplacementFilter(1e-6, 2, 0.0, 0.05)
    for c in range(8):
        watch.record((0, c), c, (True, True, True, True), c)
    with np.errstate(all="raise"):
        for step in range(8, 600):
            watch.observe(step, (0, 3), (step * 5) % 8 if step % 8 != 3 else 0, (True, True, True, True))
            found = watch.detection()
            assert found is None or (np.isfinite(found.probability) and 0 <= found.margin <= found.probability <= 1)
    assert all(np.isfinite(watch.odds((0, d))) for d in range(-3, 5))


def test_the_margin_of_a_detection_is_over_the_next_hypothesis_no_displacement_included():
    """Hand-worked: rooms of colours 0 and 1 at (0, 0) and (0, 1), then colour 0 seen at (0, 1) (no door
    sense, ``eps`` the floor 1e-3, ``C`` = 2, every room old). Against ``H0``'s ``eps / C``, offset (0, -1)
    predicts room (0, 0), ``1 - eps + eps / C``; offset (0, 1) an unknown room, ``1 / C``; each with the prior
    ``w / 2``. With ``w`` = 1.5e-3 the odds are about 1.5, 1 (``H0``) and 0.75: the margin is over ``H0``."""
    weight, eps, colours = 1.5e-3, 1e-3, 2
    watch = DisplacementFilter(weight, 0, 0.0, ETA)
    watch.record((0, 0), 0, None, 0)
    watch.record((0, 1), 1, None, 1)
    watch.observe(2, (0, 1), 0, None)
    null = eps / colours
    carried_back = weight / 2 * (1 - eps + eps / colours) / null
    carried_on = weight / 2 * (1 / colours) / null
    assert carried_back > 1 > carried_on
    found = watch.detection()
    total = 1 + carried_back + carried_on
    assert found.offset == (0, -1)
    assert found.probability == pytest.approx(carried_back / total, rel=1e-12)
    assert found.margin == pytest.approx((carried_back - 1) / total, rel=1e-12)
