"""Presets files of simulated participants: named personas in TOML, each a section, and one's own overrides.

The files live in deploy/ (``personas.toml`` for the kitting team, ``fetchbuild-personas.toml`` for the
fetch/build team); the launcher passes their path in a member's params, so nothing here knows where they are."""
from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any, TypeVar

import msgspec

P = TypeVar("P", bound=msgspec.Struct)


def load_presets(path: str | Path, struct: type[P], what: str = "personas") -> dict[str, P]:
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


def preset(name: str, overrides: dict[str, Any] | None, path: str | Path, struct: type[P],
           what: str = "persona") -> P:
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
