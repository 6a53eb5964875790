"""What every dispatch lab's scenario has (001 section 3.1, 004 section IV.A): frozen msgspec Structs a lab's own
Struct is made of, and the loading of a scenario file (TOML) with errors that name the file and the field.

Nothing here touches SAPIEN, so the planner can load a lab and compute durations without physics.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, TypeVar

import msgspec

Positive = Annotated[float, msgspec.Meta(gt=0.0)]
NonNegative = Annotated[float, msgspec.Meta(ge=0.0)]


class LabError(ValueError):
    """A scenario that breaks the lab's rules; the message names the file and the field."""


class PartSpec(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """A part a member fetches and builds (a kit of 001, a bin of 004): a box."""

    size: tuple[Positive, Positive, Positive]  # depth (away from the member), width, height
    density: Positive


class ArmParams(msgspec.Struct, frozen=True, forbid_unknown_fields=True, kw_only=True):
    """How a lift-and-reach robot works a part (``world.dispatch.motions``)."""

    clearance: Positive  # m between the base and a table's edge where it stands
    grasp_clearance: NonNegative  # m between the pad and the part's top while it holds it
    approach: Positive  # m above the grasp the pad comes in and leaves
    place_drop: NonNegative  # m above its rest the part is let go
    settle_s: NonNegative  # wait after a release before the arm leaves


class PersonParams(msgspec.Struct, frozen=True, forbid_unknown_fields=True, kw_only=True):
    """A person's body in the lab: an upright capsule that walks and carries a part in its hands."""

    speed: Positive
    radius: Positive
    height: Positive
    clearance: Positive
    take_s: NonNegative
    put_s: NonNegative
    carry_height: Positive


L = TypeVar("L")
N = TypeVar("N")


def named(items: tuple[N, ...], name: str, what: str, lab: str) -> N:
    """The item of ``items`` called ``name`` (KeyError naming ``what`` and the lab if none is)."""
    for item in items:
        if item.name == name:
            return item
    raise KeyError(f"no {what} {name!r} in lab {lab!r}")


def load_lab(path: str | Path, lab_type: type[L]) -> L:
    """Load a lab scenario (TOML) as ``lab_type`` and validate it (its ``validate()``). Errors name the file and
    the field."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as e:
        raise LabError(f"{path}: cannot read the lab scenario: {e.strerror}") from None
    try:
        lab = msgspec.toml.decode(data, type=lab_type)
    except msgspec.DecodeError as e:  # ValidationError included: its message names the field ($.kit.size)
        raise LabError(f"{path}: {e}") from None
    try:
        return lab.validate()
    except LabError as e:
        raise LabError(f"{path}: {e}") from None
