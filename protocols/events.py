"""The physical facts a world reports on ``world/event``: one tagged Struct per event, for both labs.

A world (the SAPIEN lab, or a real robot's driver) publishes these; members match on the type. ``member`` is
the team member whose body did it (a world that simulates bodies names them by their members); ``t`` is
the simulation time the fact happened at, which can lie inside the tick the envelope's ``time`` closes.
Every event is part of the ``Body`` union and of ``messages.schema.json``.
"""
from __future__ import annotations

from typing import Union

from .base import Name, Seconds, SubtaskRef, _Body



class _Event(_Body, frozen=True, kw_only=True):
    t: Seconds = 0.0


# --- both labs -------------------------------------------------------------------------------------------------
class SkillDone(_Event, frozen=True, tag="skill_done"):
    """A skill a member asked for (``skill/<member>``) ended as it should."""

    member: str
    skill: str
    subtask: SubtaskRef | None = None  # the spot (kitting) or the subtask id (fetch/build)
    color: str | None = None
    duration: Seconds = 0.0  # from the skill's start to its end
    note: str = ""  # what the skill reports about itself (fetch/build: where it built)
    request: int | None = None  # the SkillRequest.id it answers (None: a skill the world started itself)


class SkillFailed(_Event, frozen=True, tag="skill_failed"):
    """A skill ended without doing its job; ``reason`` says why (a refusal by the world comes as one too)."""

    member: str
    skill: str
    reason: str
    subtask: SubtaskRef | None = None
    color: str | None = None
    duration: Seconds = 0.0
    request: int | None = None  # the SkillRequest.id it answers


class ZoneViolation(_Event, frozen=True, tag="zone_violation"):
    """A body was inside a separation zone it must keep out of (FCL, 000 IV.B; 004 eqs. 6-7)."""

    member: str
    zone: str  # kitting: "human_area" | "robot_area"; fetch/build: the zone's name
    depth: float  # how far inside (m), > 0
    part: str = ""  # kitting: a robot link, "held_block" or "avatar"
    other: str = ""  # fetch/build: the member it came too close to


# --- the kitting lab (000) -------------------------------------------------------------------------------------
class BlockPicked(_Event, frozen=True, tag="block_picked"):
    member: str
    block: str
    color: str
    source: str  # a table name, "spot:<n>" or "conveyor"


class BlockPlaced(_Event, frozen=True, tag="block_placed"):
    """A block came to rest on a spot (checked in physics after the release)."""

    member: str
    spot: int
    color: str
    block: str


class BlockStored(_Event, frozen=True, tag="block_stored"):
    """A block was put down on a table (the human putting a removed block away)."""

    member: str
    block: str
    color: str
    table: str


class BlockOnConveyor(_Event, frozen=True, tag="block_on_conveyor"):
    block: str
    color: str
    spot: int  # the spot it was taken from


class BlockDelivered(_Event, frozen=True, tag="block_delivered"):
    """A block on the belt reached the end stop on the human's side."""

    block: str
    color: str


class LightChanged(_Event, frozen=True, tag="light_changed"):
    """The red warning light (on while the robot works in the shared area)."""

    on: bool


# --- the fetch/build lab (001, 003) ----------------------------------------------------------------------------
class StationEntered(_Event, frozen=True, tag="station_entered"):
    member: str
    station: str


class StationLeft(_Event, frozen=True, tag="station_left"):
    member: str
    station: str


class StationQueued(_Event, frozen=True, tag="station_queued"):
    """A member reached a station another member holds, and waits at its edge (003 eqs. 10-11)."""

    member: str
    station: str


class KitFetched(_Event, frozen=True, tag="kit_fetched"):
    member: str
    kit: int


class KitBuilt(_Event, frozen=True, tag="kit_built"):
    member: str
    kit: int
    station: str


WorldEvent = Union[SkillDone, SkillFailed, ZoneViolation, BlockPicked, BlockPlaced, BlockStored, BlockOnConveyor,
                   BlockDelivered, LightChanged, StationEntered, StationLeft, StationQueued, KitFetched, KitBuilt]
WORLD_EVENT_TYPES: tuple[type, ...] = WorldEvent.__args__  # type: ignore[attr-defined]
SkillEnd = (SkillDone, SkillFailed)  # isinstance(ev, SkillEnd): a skill ended, either way

__all__ = ["WorldEvent", "WORLD_EVENT_TYPES", "SkillEnd", "SkillDone", "SkillFailed", "ZoneViolation", "BlockPicked",
           "BlockPlaced", "BlockStored", "BlockOnConveyor", "BlockDelivered", "LightChanged", "StationEntered",
           "StationLeft", "StationQueued", "KitFetched", "KitBuilt"]
