"""The color patterns of the kitting study (Fig. 5 of 000).

Each pattern fills 4 workspaces x 5 spots with five blocks of each color. Its
partially known version marks some spots with two colors, only one of them right:
A, B, C and D have 9, 12, 6 and 9 such spots (IV.A.1). Fig. 5 is an image, so the
colors here are ours, drawn once from a fixed seed and frozen; only the counts are
the paper's.

B, C and D are the study's three tasks, and the paper varies their number of partially
known spots on purpose, "to introduce distinct difficulty levels" (IV.A.1). So that
nothing else tells them apart for the team, they share one layout up to the order of
the workspaces: the same colors in each workspace's chain, hence the same allocation
and scheduling problem for the robot (the colors decide the tables, the chains the
precedence). Independent random layouts did not: with the same simulated participants,
one of them (D) got the most robot assignments for its layout alone, whatever the
participants' difficulty. A, the practice pattern, has a layout of its own."""
from __future__ import annotations

import random

import msgspec

from protocols.actions import COLORS, Color

PARTIAL_SPOTS = {"A": 9, "B": 12, "C": 6, "D": 9}


class Pattern(msgspec.Struct, frozen=True):
    name: str
    colors: tuple[Color, ...]  # the right color of spot i at index i - 1
    decoys: dict[int, Color]  # partially known spots: the wrong one of their two colors

    def choices(self, spot: int) -> tuple[Color, ...]:
        """What the partially known sheet shows for a spot: one color, or two (one right)."""
        right = self.colors[spot - 1]
        if spot not in self.decoys:
            return (right,)
        return tuple(sorted((right, self.decoys[spot])))


def make_pattern(name: str, partial: int, seed: int, spots: int = 20) -> Pattern:
    rng = random.Random(seed)
    colors = [COLORS[i % len(COLORS)] for i in range(spots)]
    rng.shuffle(colors)
    return with_partial_spots(name, tuple(colors), partial, rng)


def with_partial_spots(name: str, colors: tuple[Color, ...], partial: int, rng: random.Random) -> Pattern:
    """The pattern ``colors`` with ``partial`` spots, drawn by ``rng``, shown with a second (wrong) color."""
    unsure = sorted(rng.sample(range(1, len(colors) + 1), partial))
    decoys = {s: rng.choice([c for c in COLORS if c != colors[s - 1]]) for s in unsure}
    return Pattern(name, colors, decoys)


def reorder_workspaces(colors: tuple[Color, ...], order: tuple[int, ...], per_workspace: int = 5) -> tuple[Color, ...]:
    """The same layout with its workspaces (chains of ``per_workspace`` spots) in another ``order``."""
    return tuple(c for w in order for c in colors[w * per_workspace:(w + 1) * per_workspace])


def _study_patterns(base_seed: int = 1001) -> dict[str, Pattern]:
    base = make_pattern("B", PARTIAL_SPOTS["B"], seed=base_seed)
    out = {"B": base}
    for k, name in enumerate(("C", "D"), start=1):
        rng = random.Random(base_seed + k)
        order = list(range(4))
        while order == list(range(4)):  # another order than B's: the sheets look different
            rng.shuffle(order)
        out[name] = with_partial_spots(name, reorder_workspaces(base.colors, tuple(order)), PARTIAL_SPOTS[name], rng)
    return out


PATTERNS: dict[str, Pattern] = {"A": make_pattern("A", PARTIAL_SPOTS["A"], seed=1000), **_study_patterns()}


def pattern(name: str) -> Pattern:
    try:
        return PATTERNS[name.upper()]
    except KeyError:
        raise ValueError(f"unknown pattern {name!r}; the study's patterns are {', '.join(PATTERNS)}") from None
