"""Personas of simulated participants: named presets (deploy/personas.toml) and one's own."""
from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

import msgspec

PRESETS_FILE = Path(__file__).resolve().parent.parent / "deploy" / "personas.toml"


def _share(name: str, value: float) -> None:
    if not 0.0 <= value <= 1.0:
        raise ValueError(f"persona {name} must be within [0, 1], got {value}")


class Persona(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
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
    defer_unsure: float = 0.0  # chance to leave a partially known spot to the robot when a sure one is open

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


def load_presets(path: str | Path, struct: type, what: str = "personas") -> dict[str, Any]:
    """Every [section] of a TOML file of presets as a ``struct`` (its name is the section's)."""
    path = Path(path)
    try:
        raw: dict[str, Any] = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as e:
        raise ValueError(f"cannot read {what} from {path}: {e}") from None
    out = {}
    for name, fields in raw.items():
        try:
            out[name] = msgspec.convert({"name": name, **fields}, struct)
        except (msgspec.ValidationError, ValueError) as e:
            raise ValueError(f"{path}: persona [{name}]: {e}") from None
    return out


def preset(name: str, overrides: dict[str, Any] | None, path: str | Path, struct: type, what: str = "persona"):
    """The preset ``name`` of a presets file, with single fields overridden."""
    presets = load_presets(path, struct)
    if name not in presets:
        raise ValueError(f"unknown {what} {name!r}; presets: {', '.join(presets)}")
    if not overrides:
        return presets[name]
    try:
        return msgspec.convert({**msgspec.structs.asdict(presets[name]), **overrides}, struct)
    except msgspec.ValidationError as e:
        raise ValueError(f"persona {name} overrides: {e}") from None


def load_personas(path: str | Path = PRESETS_FILE) -> dict[str, Persona]:
    return load_presets(path, Persona)


def persona(name: str, overrides: dict[str, Any] | None = None, path: str | Path = PRESETS_FILE) -> Persona:
    return preset(name, overrides, path, Persona)
