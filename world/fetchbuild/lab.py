"""The fetch/build lab (001 section 3.1 and Fig. 2; 003 III): frozen msgspec Structs loaded from a TOML scenario
(the world peer's ``lab``, e.g. deploy/scenarios/fetchbuild-lab.toml).

Only geometry and fixed times live here: the two fetching stations with their kits and reserved floor zones, the
build area with one slot a kit, the build stations, where the PR2 and the humans stand and start. Nothing here
touches SAPIEN, so the planner can load a lab and compute durations without physics.

Every table is axis-aligned (its members face along a world axis); a member works at a table from its front
edge, facing ``front_yaw``. Kit ``k`` lies at its fetching station until fetched, then on build-area slot ``k``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import msgspec

from world.dispatch.lab import ArmParams, LabError, NonNegative, PartSpec, PersonParams, Positive, load_lab, named
from world.geometry import Pose2, Vec2, Vec3

KitId = Annotated[int, msgspec.Meta(ge=1)]
KitSpec = PartSpec
__all__ = ["FetchBuildLab", "LabError", "load_fetchbuild_lab"]


def _axes(yaw: float) -> tuple[Vec2, Vec2]:
    """(forward, left) unit vectors of a heading."""
    f = (math.cos(yaw), math.sin(yaw))
    return f, (-f[1], f[0])


class _Table(msgspec.Struct, frozen=True):
    """Mixin geometry of an axis-aligned table worked from its front edge."""

    def _front(self) -> tuple[Vec2, Vec2, Vec2, float, float]:
        """(front edge centre, forward, left, depth along forward, width along left)."""
        f, l = _axes(self.front_yaw)
        depth = abs(f[0]) * self.size[0] + abs(f[1]) * self.size[1]
        width = abs(l[0]) * self.size[0] + abs(l[1]) * self.size[1]
        e = (self.center[0] - f[0] * depth / 2, self.center[1] - f[1] * depth / 2)
        return e, f, l, depth, width

    def on_front(self, lateral: float, depth: float, z: float = 0.0) -> Vec3:
        """The point ``depth`` into the table from its front edge, ``lateral`` to the worker's left."""
        e, f, l, _, _ = self._front()
        return (e[0] + f[0] * depth + l[0] * lateral, e[1] + f[1] * depth + l[1] * lateral, z)

    def stand_at(self, lateral: float, clearance: float) -> Pose2:
        """Where a member stands (body / base centre) ``clearance`` before the front edge, facing the table."""
        x, y, _ = self.on_front(lateral, -clearance)
        return Pose2(x, y, self.front_yaw)

    def zone_box(self) -> tuple[Vec3, Vec3]:
        """The reserved floor in front of the table: (min corner, max corner), axis-aligned."""
        e, f, l, _, _ = self._front()
        corners = [(e[0] - f[0] * d + l[0] * w, e[1] - f[1] * d + l[1] * w)
                   for d in (0.0, self.zone_depth) for w in (-self.zone_width / 2, self.zone_width / 2)]
        xs, ys = [c[0] for c in corners], [c[1] for c in corners]
        return (min(xs), min(ys), 0.0), (max(xs), max(ys), self.zone_height)

    def contains_xy(self, x: float, y: float, margin: float = 0.0) -> bool:
        return (abs(x - self.center[0]) <= self.size[0] / 2 + margin
                and abs(y - self.center[1]) <= self.size[1] / 2 + margin)


class Separation(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    robot_human: NonNegative  # least distance (m) between the PR2's shapes and a human body
    human_human: NonNegative


class FetchStation(_Table, frozen=True, forbid_unknown_fields=True):
    name: str
    kits: tuple[KitId, ...]
    center: Vec2
    size: tuple[Positive, Positive]
    height: Positive
    front_yaw: float
    kit_depth: Positive
    kit_spacing: Positive
    zone_depth: Positive
    zone_width: Positive
    zone_height: Positive
    queue: Vec2
    inspection_s: NonNegative  # the PR2's inspection of a kit here

    def lateral_of(self, kit: int) -> float:
        """The kit's offset along the front edge (to the worker's left); kits run right to left."""
        i = self.kits.index(kit)
        return (i - (len(self.kits) - 1) / 2) * self.kit_spacing

    def kit_center(self, kit: int, kit_height: float) -> Vec3:
        return self.on_front(self.lateral_of(kit), self.kit_depth, self.height + kit_height / 2)

    def stand(self, kit: int, clearance: float) -> Pose2:
        return self.stand_at(self.lateral_of(kit), clearance)


class BuildArea(_Table, frozen=True, forbid_unknown_fields=True):
    center: Vec2
    size: tuple[Positive, Positive]
    height: Positive
    robot_yaw: float  # the PR2 faces this way from its side; the humans face the other way
    slot_spacing: Positive

    @property
    def front_yaw(self) -> float:  # the robot's side is the front, for the geometry mixin
        return self.robot_yaw

    def slot_center(self, kit: int, n_kits: int, kit_height: float) -> Vec3:
        """Slot ``kit`` on the table's centre line; slots 1..n run from the PR2's left to its right."""
        _, _, _, depth, _ = self._front()
        lat = ((n_kits - 1) / 2 - (kit - 1)) * self.slot_spacing
        x, y, _ = self.on_front(lat, depth / 2)
        return (x, y, self.height + kit_height / 2)

    def robot_stand(self, kit: int, n_kits: int, clearance: float) -> Pose2:
        x, y, _ = self.slot_center(kit, n_kits, 0.0)
        f, _ = _axes(self.robot_yaw)
        _, _, _, depth, _ = self._front()
        d = depth / 2 + clearance
        return Pose2(x - f[0] * d, y - f[1] * d, self.robot_yaw)

    def human_stand(self, kit: int, n_kits: int, clearance: float) -> Pose2:
        x, y, _ = self.slot_center(kit, n_kits, 0.0)
        f, _ = _axes(self.robot_yaw)
        _, _, _, depth, _ = self._front()
        d = depth / 2 + clearance
        return Pose2(x + f[0] * d, y + f[1] * d, self.robot_yaw + math.pi)


class BuildStation(_Table, frozen=True, forbid_unknown_fields=True):
    name: str
    center: Vec2
    size: tuple[Positive, Positive]
    height: Positive
    front_yaw: float
    places: tuple[Vec2, ...]  # kit places: offsets from the centre along world x, y
    zone_depth: Positive
    zone_width: Positive
    zone_height: Positive

    def stand(self, clearance: float) -> Pose2:
        return self.stand_at(0.0, clearance)

    def place_center(self, i: int, kit_height: float) -> Vec3:
        dx, dy = self.places[i]
        return (self.center[0] + dx, self.center[1] + dy, self.height + kit_height / 2)


class RobotParams(ArmParams, frozen=True, forbid_unknown_fields=True, kw_only=True):
    name: str
    home: Vec3  # x, y, yaw: every fetch starts and ends here

    def home_pose(self) -> Pose2:
        return Pose2(*self.home)


class HumanParams(PersonParams, frozen=True, forbid_unknown_fields=True, kw_only=True):
    inspection_s: NonNegative


class HumanSpec(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    name: str
    start: Vec2
    build_station: str


class FetchBuildLab(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    name: str
    room_min: Vec2
    room_max: Vec2
    deadline_s: Positive
    prefetched: tuple[KitId, ...]
    kit: KitSpec
    separation: Separation
    fetch_stations: tuple[FetchStation, ...]
    build_area: BuildArea
    build_stations: tuple[BuildStation, ...]
    robot: RobotParams
    human: HumanParams
    waypoints: tuple[Vec2, ...]
    humans: tuple[HumanSpec, ...]

    # ---- lookups ------------------------------------------------------------------------------------------
    @property
    def part(self) -> PartSpec:
        return self.kit

    @property
    def kits(self) -> tuple[int, ...]:
        return tuple(sorted(k for s in self.fetch_stations for k in s.kits))

    def station_of(self, kit: int) -> FetchStation:
        for s in self.fetch_stations:
            if kit in s.kits:
                return s
        raise KeyError(f"no kit {kit!r} in lab {self.name!r} (kits {', '.join(map(str, self.kits))})")

    def fetch_station(self, name: str) -> FetchStation:
        return named(self.fetch_stations, name, "fetching station", self.name)

    def build_station(self, name: str) -> BuildStation:
        return named(self.build_stations, name, "build station", self.name)

    def human_spec(self, name: str) -> HumanSpec:
        return named(self.humans, name, "human", self.name)

    def kit_home(self, kit: int) -> Vec3:
        """The kit's centre at its fetching station."""
        return self.station_of(kit).kit_center(kit, self.kit.size[2])

    def slot_center(self, kit: int) -> Vec3:
        """The kit's centre on its build-area slot."""
        return self.build_area.slot_center(kit, len(self.kits), self.kit.size[2])

    def robot_station_stand(self, kit: int) -> Pose2:
        return self.station_of(kit).stand(kit, self.robot.clearance)

    def robot_slot_stand(self, kit: int) -> Pose2:
        return self.build_area.robot_stand(kit, len(self.kits), self.robot.clearance)

    def human_station_stand(self, kit: int) -> Pose2:
        return self.station_of(kit).stand(kit, self.human.clearance)

    def human_slot_stand(self, kit: int) -> Pose2:
        return self.build_area.human_stand(kit, len(self.kits), self.human.clearance)

    def tables(self) -> list[tuple[str, Vec2, tuple[float, float], float]]:
        """(name, centre, size, height) of every table: the obstacles of the room."""
        out = [(s.name, s.center, s.size, s.height) for s in self.fetch_stations]
        out += [(s.name, s.center, s.size, s.height) for s in self.build_stations]
        out.append(("build_area", self.build_area.center, self.build_area.size, self.build_area.height))
        return out

    def zones(self) -> dict[str, tuple[Vec3, Vec3]]:
        """Every station's reserved floor zone (fetching and build stations), by station name."""
        return {s.name: s.zone_box() for s in (*self.fetch_stations, *self.build_stations)}

    # ---- validation -----------------------------------------------------------------------------------------
    def validate(self) -> "FetchBuildLab":
        """Raise LabError (naming the field) on a layout that breaks the lab's rules."""
        def fail(field: str, msg: str):
            raise LabError(f"{field}: {msg}")

        def axis_aligned(field: str, yaw: float):
            q = yaw / (math.pi / 2)
            if abs(q - round(q)) > 1e-6:
                fail(field, f"tables are axis-aligned: the heading must be a multiple of pi/2, got {yaw!r}")

        def in_room(field: str, xy):
            if not (self.room_min[0] <= xy[0] <= self.room_max[0] and self.room_min[1] <= xy[1] <= self.room_max[1]):
                fail(field, f"{tuple(xy)} is outside the room {self.room_min}..{self.room_max}")

        if not self.fetch_stations:
            fail("fetch_stations", "the lab needs at least one fetching station")
        seen: dict[int, str] = {}
        names: set[str] = set()
        for i, s in enumerate(self.fetch_stations):
            f = f"fetch_stations[{i}]"
            if s.name in names:
                fail(f"{f}.name", f"station name {s.name!r} is used twice")
            names.add(s.name)
            axis_aligned(f"{f}.front_yaw", s.front_yaw)
            in_room(f"{f}.center", s.center)
            in_room(f"{f}.queue", s.queue)
            if not s.kits:
                fail(f"{f}.kits", "a fetching station holds at least one kit")
            for k in s.kits:
                if k in seen:
                    fail(f"{f}.kits", f"kit {k} is also at {seen[k]}")
                seen[k] = s.name
            _, _, _, depth, width = s._front()
            half_row = (len(s.kits) - 1) / 2 * s.kit_spacing + self.kit.size[1] / 2
            if half_row > width / 2 + 1e-9:
                fail(f"{f}.kit_spacing", f"{len(s.kits)} kits {s.kit_spacing} m apart do not fit the {width} m front")
            if s.kit_depth + self.kit.size[0] / 2 > depth + 1e-9:
                fail(f"{f}.kit_depth", f"a kit at {s.kit_depth} m does not fit the {depth} m deep table")
            lo, hi = s.zone_box()
            r = self.human.radius
            if lo[0] - r < s.queue[0] < hi[0] + r and lo[1] - r < s.queue[1] < hi[1] + r:
                fail(f"{f}.queue", f"the queue point {s.queue} must lie outside the station's zone {lo[:2]}..{hi[:2]}")
        kits = sorted(seen)
        if kits != list(range(1, len(kits) + 1)):
            fail("fetch_stations", f"kits must be numbered 1..n, got {kits}")
        if len(set(self.prefetched)) != len(self.prefetched) or not set(self.prefetched) <= set(kits):
            fail("prefetched", f"prefetched kits must be distinct kits of the lab, got {list(self.prefetched)}")
        ba = self.build_area
        axis_aligned("build_area.robot_yaw", ba.robot_yaw)
        _, _, _, _, width = ba._front()
        if (len(kits) - 1) * ba.slot_spacing + self.kit.size[1] > width + 1e-9:
            fail("build_area.slot_spacing", f"{len(kits)} slots {ba.slot_spacing} m apart do not fit the {width} m table")
        if not self.build_stations:
            fail("build_stations", "the lab needs at least one build station")
        for i, s in enumerate(self.build_stations):
            f = f"build_stations[{i}]"
            if s.name in names:
                fail(f"{f}.name", f"station name {s.name!r} is used twice")
            names.add(s.name)
            axis_aligned(f"{f}.front_yaw", s.front_yaw)
            in_room(f"{f}.center", s.center)
            for j, (dx, dy) in enumerate(s.places):
                if not s.contains_xy(s.center[0] + dx, s.center[1] + dy, -min(self.kit.size[:2]) / 2 + 1e-9):
                    fail(f"{f}.places[{j}]", f"({dx}, {dy}) is not on the {s.size} table")
            if not s.places:
                fail(f"{f}.places", "a build station needs at least one kit place")
        in_room("robot.home", self.robot.home[:2])
        if not self.humans:
            fail("humans", "the lab needs at least one human")
        hnames: set[str] = set()
        for i, h in enumerate(self.humans):
            if h.name in hnames or h.name == self.robot.name:
                fail(f"humans[{i}].name", f"member name {h.name!r} is used twice")
            hnames.add(h.name)
            in_room(f"humans[{i}].start", h.start)
            if h.build_station not in {s.name for s in self.build_stations}:
                fail(f"humans[{i}].build_station", f"no build station {h.build_station!r}")
        for i, w in enumerate(self.waypoints):
            in_room(f"waypoints[{i}]", w)
        return self


def load_fetchbuild_lab(path: str | Path) -> FetchBuildLab:
    """Load and validate a fetch/build lab scenario (TOML). Errors name the file and the field."""
    return load_lab(path, FetchBuildLab)
