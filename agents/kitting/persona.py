"""How a simulated kitting participant behaves (000): its following preference, memory and slips.

These describe behaviour, never an outcome of the study: the planner's estimate of the following preference
and error-proneness (000 eqs. 24-27) and the study's figures come out of what the persona does."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import msgspec

from ..personas import load_presets, preset


def _share(name: str, value: float) -> None:
    if not 0.0 <= value <= 1.0:
        raise ValueError(f"persona {name} must be within [0, 1], got {value}")


class KittingPersona(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    name: str = "custom"
    description: str = ""
    follow: float = 0.8
    assign: float = 0.1
    wait_for_robot: float = 0.3
    recall: float = 0.85
    slip: float = 0.02
    fatigue_follow: float = 0.0  # per simulated minute
    late_drop_at: float = 1.0
    late_recall: float = 0.85
    defer_unsure: float = 0.0  # chance, drawn once per partially known spot, to leave it to the robot (and do it when assigned)

    def __post_init__(self) -> None:
        for name in ("follow", "assign", "wait_for_robot", "recall", "slip", "late_drop_at", "late_recall", "defer_unsure"):
            _share(name, getattr(self, name))
        if self.fatigue_follow < 0:
            raise ValueError("persona fatigue_follow must be >= 0")

    def following(self, minutes: float) -> float:
        """The persona's true following preference after ``minutes`` of work."""
        return min(1.0, self.follow + self.fatigue_follow * minutes)

    def waiting(self, minutes: float) -> float:
        return min(1.0, self.wait_for_robot + self.fatigue_follow * minutes)

    def recall_now(self, placed_share: float) -> float:
        return self.late_recall if placed_share >= self.late_drop_at else self.recall


def load_kitting_personas(path: str | Path) -> dict[str, KittingPersona]:
    return load_presets(path, KittingPersona)


def kitting_persona(name: str, overrides: dict[str, Any] | None, path: str | Path) -> KittingPersona:
    return preset(name, overrides, path, KittingPersona)
