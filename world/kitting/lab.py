"""The kitting lab layout (000 IV.A.1): frozen msgspec Structs loaded from a TOML scenario (the world peer's ``lab``).

Only geometry lives here: tables and their block slots, the shared table with its 20 spots, the conveyor, the
light, the two separation zones, the robot's base stand-off poses and the human's standing points. Nothing
here touches SAPIEN, so the planner side can load a lab and compute durations without physics.

Spot numbering: spot ``i`` in 1..20 is spot ``(i - 1) % 5 + 1`` of workspace ``(i - 1) // 5 + 1``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Literal

import msgspec

from protocols.actions import COLORS
from world.geometry import Pose2, Vec2, Vec3

N_WORKSPACES = 4
SPOTS_PER_WORKSPACE = 5
N_SPOTS = N_WORKSPACES * SPOTS_PER_WORKSPACE


class Table(msgspec.Struct, frozen=True):
    name: str
    owner: Literal["human", "robot"]
    proximity: Literal["near", "far"]
    center: Vec2
    size: Vec2  # along world x, y (tables are axis-aligned)
    height: float
    front_yaw: float  # the heading of a member working at the table
    colors: tuple[str, ...]  # colors[k] lies on row k
    blocks_per_color: int
    row_depths: tuple[float, ...]
    slot_spacing: float
    clearance: float  # member centre to the table's front edge

    def half_extent_along(self, direction: Vec2) -> float:
        return abs(direction[0]) * self.size[0] / 2 + abs(direction[1]) * self.size[1] / 2

    def front_edge_center(self) -> Vec2:
        fx, fy = math.cos(self.front_yaw), math.sin(self.front_yaw)
        h = self.half_extent_along((fx, fy))
        return (self.center[0] - fx * h, self.center[1] - fy * h)

    def standoff(self) -> Pose2:
        """Where the member stands (its base / body centre) in front of the table's centre, facing it."""
        fx, fy = math.cos(self.front_yaw), math.sin(self.front_yaw)
        ex, ey = self.front_edge_center()
        return Pose2(ex - fx * self.clearance, ey - fy * self.clearance, self.front_yaw)

    def slots(self) -> list[tuple[str, int, Vec3]]:
        """(colour, index 1.., block centre) for every initial block on this table."""
        fx, fy = math.cos(self.front_yaw), math.sin(self.front_yaw)
        lx, ly = -fy, fx
        ex, ey = self.front_edge_center()
        out: list[tuple[str, int, Vec3]] = []
        for row, color in enumerate(self.colors):
            depth = self.row_depths[row]
            n = self.blocks_per_color
            for k in range(n):
                off = (k - (n - 1) / 2) * self.slot_spacing
                out.append((color, k + 1, (ex + fx * depth + lx * off, ey + fy * depth + ly * off, self.height)))
        return out

    def put_away_slots(self) -> list[Vec3]:
        """Block positions on the back row (0.1 m from the far edge), for blocks brought back to the table."""
        fx, fy = math.cos(self.front_yaw), math.sin(self.front_yaw)
        lx, ly = -fy, fx
        ex, ey = self.front_edge_center()
        depth = 2 * self.half_extent_along((fx, fy)) - 0.1
        n = max(1, int(2 * self.half_extent_along((lx, ly)) / self.slot_spacing) - 1)
        return [(ex + fx * depth + lx * (k - (n - 1) / 2) * self.slot_spacing,
                 ey + fy * depth + ly * (k - (n - 1) / 2) * self.slot_spacing, self.height) for k in range(n)]

    def contains_xy(self, x: float, y: float, margin: float = 0.0) -> bool:
        return (abs(x - self.center[0]) <= self.size[0] / 2 + margin
                and abs(y - self.center[1]) <= self.size[1] / 2 + margin)


class SharedTable(msgspec.Struct, frozen=True):
    center: Vec2
    size: Vec2
    height: float
    spot_line_y: float
    workspace_x: tuple[float, ...]
    spot_spacing: float
    spot_footprint: float
    robot_clearance: float
    human_clearance: float

    def spot_position(self, spot: int) -> Vec3:
        """Centre of spot 1..20 on the table top (z = table height)."""
        w, k = workspace_and_index(spot)
        x = self.workspace_x[w - 1] + (k - (SPOTS_PER_WORKSPACE + 1) / 2) * self.spot_spacing
        return (x, self.spot_line_y, self.height)

    def robot_standoff(self, spot: int | None = None) -> Pose2:
        """The robot's base pose facing the table (north) from the south edge, in line with ``spot``
        (the table's centre when None)."""
        x = self.center[0] if spot is None else self.spot_position(spot)[0]
        return Pose2(x, self.center[1] - self.size[1] / 2 - self.robot_clearance, math.pi / 2)

    def human_stand(self, spot: int | None = None) -> Vec2:
        """The human's standing point at the north edge, in front of the spot's workspace."""
        x = self.center[0] if spot is None else self.workspace_x[workspace_and_index(spot)[0] - 1]
        return (x, self.center[1] + self.size[1] / 2 + self.human_clearance)

    def contains_xy(self, x: float, y: float, margin: float = 0.0) -> bool:
        return (abs(x - self.center[0]) <= self.size[0] / 2 + margin
                and abs(y - self.center[1]) <= self.size[1] / 2 + margin)


class Conveyor(msgspec.Struct, frozen=True):
    start: Vec2
    end: Vec2
    width: float
    height: float
    speed: float
    drop_point: Vec2
    robot_standoff: Vec3  # x, y, yaw
    human_stand: Vec2

    def direction(self) -> Vec2:
        dx, dy = self.end[0] - self.start[0], self.end[1] - self.start[1]
        n = math.hypot(dx, dy)
        return (dx / n, dy / n)

    def length(self) -> float:
        return math.dist(self.start, self.end)

    def center(self) -> Vec2:
        return ((self.start[0] + self.end[0]) / 2, (self.start[1] + self.end[1]) / 2)

    def yaw(self) -> float:
        d = self.direction()
        return math.atan2(d[1], d[0])

    def robot_pose(self) -> Pose2:
        return Pose2(*self.robot_standoff)

    def ride_time(self, block_size: float) -> float:
        """Belt time from the drop point to the end stop."""
        d = self.direction()
        along = (self.end[0] - self.drop_point[0]) * d[0] + (self.end[1] - self.drop_point[1]) * d[1]
        return (along - block_size / 2) / self.speed


class Light(msgspec.Struct, frozen=True):
    position: Vec2
    radius: float
    height: float


class Zones(msgspec.Struct, frozen=True):
    human_area_min: Vec3
    human_area_max: Vec3
    robot_area_min: Vec3
    robot_area_max: Vec3


class HumanParams(msgspec.Struct, frozen=True):
    speed: float
    pick_s: float
    place_s: float
    radius: float
    height: float
    start: Vec2
    carry_height: float

    @property
    def handling_s(self) -> float:
        return self.pick_s + self.place_s


class RobotParams(msgspec.Struct, frozen=True):
    start: Vec3
    work_torso: float
    carry_forward: float
    carry_height: float
    approach_height: float
    grasp_offset: float
    place_drop: float
    close_s: float
    open_s: float
    settle_s: float


class Lab(msgspec.Struct, frozen=True):
    name: str
    room_min: Vec2
    room_max: Vec2
    block_size: float
    block_density: float
    shared_table: SharedTable
    tables: tuple[Table, ...]
    conveyor: Conveyor
    light: Light
    zones: Zones
    human: HumanParams
    robot: RobotParams

    def table(self, name: str) -> Table:
        for t in self.tables:
            if t.name == name:
                return t
        raise KeyError(f"no table {name!r} in lab {self.name!r}")

    def table_of(self, owner: str, color: str) -> Table:
        """The table of ``owner`` ("human" / "robot") that holds ``color``."""
        for t in self.tables:
            if t.owner == owner and color in t.colors:
                return t
        raise KeyError(f"{owner} has no table with {color!r} blocks")

    def tables_of(self, owner: str) -> tuple[Table, ...]:
        return tuple(t for t in self.tables if t.owner == owner)

    def spot_position(self, spot: int) -> Vec3:
        return self.shared_table.spot_position(spot)

    def validate(self) -> "Lab":
        """Raise ValueError on a layout that breaks the study's constraints."""
        for owner, n in (("human", None), ("robot", None)):
            near = [t for t in self.tables_of(owner) if t.proximity == "near"]
            far = [t for t in self.tables_of(owner) if t.proximity == "far"]
            if len(near) != 1 or len(far) != 1:
                raise ValueError(f"{owner} needs one near and one far table")
            colors = sorted(near[0].colors + far[0].colors)
            if colors != sorted(COLORS):
                raise ValueError(f"{owner}'s tables must hold each colour once, got {colors}")
        for t in self.tables:
            if len(t.row_depths) < len(t.colors):
                raise ValueError(f"table {t.name}: one row depth a colour")
        if len(self.shared_table.workspace_x) != N_WORKSPACES:
            raise ValueError("the shared table has four workspaces")
        return self


def workspace_and_index(spot: int) -> tuple[int, int]:
    """(workspace 1..4, spot-in-workspace 1..5) of spot 1..20."""
    if not (1 <= int(spot) <= N_SPOTS):
        raise ValueError(f"spot must be in 1..{N_SPOTS}, got {spot!r}")
    return ((spot - 1) // SPOTS_PER_WORKSPACE + 1, (spot - 1) % SPOTS_PER_WORKSPACE + 1)


def load_lab(path: str | Path) -> Lab:
    """Load and validate a lab scenario (TOML), e.g. deploy/scenarios/kitting-lab.toml."""
    data = Path(path).read_bytes()
    return msgspec.toml.decode(data, type=Lab).validate()
