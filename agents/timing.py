"""Nominal task durations of the kitting lab before the world supplies them
(IV.A.1: each member has a near and a far table; the human walks at 1.3 m/s)."""
from __future__ import annotations

import msgspec

# Table I as the text of IV.A.1 states it (the extracted table has its columns swapped).
NEAR_HUMAN = frozenset({"orange", "green"})
NEAR_ROBOT = frozenset({"pink", "green"})


class HumanTiming(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    walk_speed: float = 1.3  # m/s, the paper's assumption
    near_distance: float = 2.0  # m, shared table to the near table (chosen)
    far_distance: float = 5.0  # m, shared table to the far table (chosen)
    handling: float = 3.0  # s, pick, scan the marker, place (chosen)

    def place(self, color: str) -> float:
        d = self.near_distance if color in NEAR_HUMAN else self.far_distance
        return 2 * d / self.walk_speed + self.handling

    def remove(self) -> float:
        return self.handling


class RobotTiming(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    near: float = 18.0  # s, pick at the near table and place (chosen: Fetch is slower than the human)
    far: float = 30.0  # s, the same from the far table
    return_block: float = 15.0  # s, pick from the shared table, put on the conveyor

    def place(self, color: str) -> float:
        return self.near if color in NEAR_ROBOT else self.far
