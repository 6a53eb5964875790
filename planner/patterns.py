"""The color patterns of the kitting study (Fig. 5 of 000_e3b834a61fe2d239.txt).

Each pattern fills 4 workspaces x 5 spots with five blocks of each color. Its
partially known version marks some spots with two colors, only one of them right:
A, B, C and D have 9, 12, 6 and 9 such spots (IV.A.1). Fig. 5 is an image, so the
colors here are ours, drawn once from a fixed seed per pattern and frozen; only the
counts are the paper's."""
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
    unsure = sorted(rng.sample(range(1, spots + 1), partial))
    decoys = {s: rng.choice([c for c in COLORS if c != colors[s - 1]]) for s in unsure}
    return Pattern(name, tuple(colors), decoys)


PATTERNS: dict[str, Pattern] = {
    name: make_pattern(name, n, seed=1000 + i) for i, (name, n) in enumerate(PARTIAL_SPOTS.items())
}


def pattern(name: str) -> Pattern:
    try:
        return PATTERNS[name.upper()]
    except KeyError:
        raise ValueError(f"unknown pattern {name!r}; the study's patterns are {', '.join(PATTERNS)}") from None
