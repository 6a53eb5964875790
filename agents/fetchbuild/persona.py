"""How a simulated member of the fetch/build team behaves (001, 003): its pace, when it reacts, what it
prefers, how it allocates and decides, what it recalls for the SAGAT probe (001 section 3.1.3)."""
from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

import msgspec

from ..personas import load_presets, preset

AUTONOMY_LEVEL = {"manual": 0, "semi": 1, "autonomous": 2}


class FetchBuildPersona(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    name: str = "custom"
    description: str = ""
    role: Literal["participant", "assistant"] = "participant"
    pace: float = 0.5
    pace_sd: float = 0.2
    reaction_s: float = 0.0
    prefers: Literal["fetch", "build"] = "build"
    manual_decision_s: float = 300.0
    manual_decision_sd: float = 150.0
    semi_decision_s: float = 110.0
    semi_decision_sd: float = 60.0
    preference_decision_s: float = 5.0
    allocation_noise: float = 0.5
    couple: float = 0.5
    semi_share: float = 0.4
    recall: float = 0.9
    autonomy_recall_drop: float = 0.1
    false_alarm: float = 0.1
    overrun: float = 0.0
    overrun_factor: float = 1.4

    def __post_init__(self) -> None:
        for f in ("pace", "allocation_noise", "couple", "semi_share", "recall", "false_alarm", "overrun"):
            v = getattr(self, f)
            if not 0.0 <= v <= 1.0:
                raise ValueError(f"persona {self.name}: {f} must be within [0, 1], got {v}")
        for f in ("pace_sd", "reaction_s", "manual_decision_s", "manual_decision_sd", "semi_decision_s",
                  "semi_decision_sd", "preference_decision_s", "autonomy_recall_drop"):
            if getattr(self, f) < 0:
                raise ValueError(f"persona {self.name}: {f} must be >= 0")
        if self.overrun_factor < 1.0:
            raise ValueError(f"persona {self.name}: overrun_factor must be >= 1")

    def recall_under(self, mode: str) -> float:
        return max(0.0, min(1.0, self.recall - self.autonomy_recall_drop * AUTONOMY_LEVEL.get(mode, 2)))


def load_fetchbuild_personas(path: str | Path) -> dict[str, FetchBuildPersona]:
    return load_presets(path, FetchBuildPersona, "fetch/build personas")


def fetchbuild_persona(name: str, overrides: dict[str, Any] | None, path: str | Path) -> FetchBuildPersona:
    return preset(name, overrides, path, FetchBuildPersona, "fetch/build persona")
