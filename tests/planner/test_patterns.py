"""The study's patterns (Fig. 5, IV.A.1): the paper's counts of partially known spots, and B, C and D told
apart by nothing else the team's problem depends on."""
from __future__ import annotations

from collections import Counter

import pytest

from protocols.patterns import PARTIAL_SPOTS, PATTERNS, pattern


def _chains(colors):
    return sorted(tuple(colors[w * 5:(w + 1) * 5]) for w in range(4))


def test_every_pattern_has_five_blocks_of_each_color_and_the_papers_partial_spots():
    for name, p in PATTERNS.items():
        assert set(Counter(p.colors).values()) == {5}
        assert len(p.decoys) == PARTIAL_SPOTS[name]
        assert all(p.decoys[s] != p.colors[s - 1] and len(p.choices(s)) == 2 for s in p.decoys)
    assert (len(PATTERNS["B"].decoys), len(PATTERNS["D"].decoys), len(PATTERNS["C"].decoys)) == (12, 9, 6)


def test_the_three_tasks_share_one_layout_in_another_workspace_order():
    b, c, d = (PATTERNS[k] for k in "BCD")
    assert _chains(b.colors) == _chains(c.colors) == _chains(d.colors)
    assert len({b.colors, c.colors, d.colors}) == 3  # the sheets still look different
    assert _chains(PATTERNS["A"].colors) != _chains(b.colors)


def test_an_unknown_pattern_is_refused_with_the_known_ones():
    assert pattern("b") is PATTERNS["B"]
    with pytest.raises(ValueError, match="patterns are A, B, C, D"):
        pattern("E")
