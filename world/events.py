"""Physical facts the world reports, as tagged msgspec Structs (one MessagePack-encodable union).

``KittingWorld.events()`` returns (and clears) a list of these, in simulation-time order. ``by`` is "robot" or
"human"; ``t`` is the simulation time in seconds.
"""

from __future__ import annotations

from typing import Union

import msgspec


class BlockPicked(msgspec.Struct, frozen=True, tag="block_picked"):
    t: float
    block: str
    color: str
    by: str
    source: str  # a table name, "spot:<n>" or "conveyor"


class BlockPlaced(msgspec.Struct, frozen=True, tag="block_placed"):
    """A block came to rest on a spot (checked in physics after the release)."""

    t: float
    spot: int
    color: str
    block: str
    by: str


class BlockStored(msgspec.Struct, frozen=True, tag="block_stored"):
    """A block was put down on a table (the human putting a removed block away)."""

    t: float
    block: str
    color: str
    by: str
    table: str


class BlockOnConveyor(msgspec.Struct, frozen=True, tag="block_on_conveyor"):
    t: float
    block: str
    color: str
    from_spot: int


class BlockDelivered(msgspec.Struct, frozen=True, tag="block_delivered"):
    """A block on the belt reached the end stop on the human's side."""

    t: float
    block: str
    color: str


class LightChanged(msgspec.Struct, frozen=True, tag="light"):
    t: float
    on: bool


class ZoneViolation(msgspec.Struct, frozen=True, tag="zone_violation"):
    t: float
    member: str  # "robot" | "human"
    part: str  # a robot link, "held_block" or "avatar"
    zone: str  # "human_area" | "robot_area"
    depth: float  # how far inside (m), > 0


class SkillResult(msgspec.Struct, frozen=True, tag="skill_result"):
    """How a skill ended. ``ok`` False comes with a ``reason``; ``detail`` holds skill-specific facts
    (block id, spot, planned duration, ...)."""

    t: float
    skill_id: int
    skill: str
    member: str
    ok: bool
    reason: str
    t_start: float
    duration: float
    detail: dict[str, Union[str, int, float, bool]] = {}


WorldEvent = Union[BlockPicked, BlockPlaced, BlockStored, BlockOnConveyor, BlockDelivered, LightChanged,
                   ZoneViolation, SkillResult]
