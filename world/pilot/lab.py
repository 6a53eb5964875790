"""The pilot lab (004 section IV.A) as frozen msgspec Structs loaded from a TOML scenario (the world peer's ``lab``,
e.g. deploy/scenarios/pilot-lab.toml), and the geometry derived from it: where each part bin lies, where members
stand to take it, to drop it at a bench and to build there, the lanes between, and the zones of 004 eqs. 6-7.

Bins are numbered by kit and step: bin ``10 * kit + step`` (bin 13: kit 1, step 3); the subtasks are ``fetch13``
(bring bin 13 to its kit's bench) and ``build13`` (build step 3 of kit 1 at bench1). Nothing here touches SAPIEN.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Annotated

import msgspec

from world.dispatch.lab import ArmParams, LabError, NonNegative, PartSpec, PersonParams, Positive, load_lab, named
from world.geometry import Pose2, Vec2, Vec3
from world.robots.youbot import YouBot

KITS = (1, 2)
STEPS = tuple(range(1, 8))  # seven steps a kit (004 IV.A)
_SUBTASK = re.compile(r"^(fetch|build)([12])([1-7])$")


def parse_subtask(subtask) -> tuple[str, int, int]:
    """ "fetch13" -> ("fetch", 1, 3); ValueError on anything else."""
    m = _SUBTASK.match(subtask) if isinstance(subtask, str) else None
    if m is None:
        raise ValueError(f"a pilot subtask is 'fetch<kit><step>' or 'build<kit><step>' (kit 1-2, step 1-7, "
                         f"e.g. 'fetch13'), got {subtask!r}")
    return m.group(1), int(m.group(2)), int(m.group(3))


def bin_id(kit: int, step: int) -> int:
    return 10 * kit + step


BinSpec = PartSpec
__all__ = ["PilotLab", "LabError", "load_pilot_lab", "parse_subtask", "bin_id"]


class Separation(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    robot_human: NonNegative
    robot_robot: NonNegative


class Shelf(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    center: Vec2
    size: tuple[Positive, Positive]
    height: Positive
    front_y: float
    bin_depth: Positive
    bin_spacing: Positive
    zone_depth: Positive
    inspection_s: NonNegative


class Bench(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    name: str
    kit: int
    center: Vec2
    size: tuple[Positive, Positive]
    height: Positive
    outer: int  # -1: the drop is at the west end, +1: at the east end


class Drop(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    inset: Positive
    spacing: Positive
    zone: Positive


class RobotParams(ArmParams, frozen=True, forbid_unknown_fields=True, kw_only=True):
    build_strokes: Annotated[int, msgspec.Meta(ge=1)]
    names: tuple[str, str]  # the fetcher, the builder (004: Kooka, Burra)
    homes: tuple[Vec3, Vec3]


class HumanParams(PersonParams, frozen=True, forbid_unknown_fields=True, kw_only=True):
    name: str
    start: Vec2


class PilotLab(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    name: str
    room_min: Vec2
    room_max: Vec2
    lane_top_y: float
    parking: tuple[Vec3, Vec3]
    bin: BinSpec
    separation: Separation
    shelf: Shelf
    benches: tuple[Bench, Bench]
    drop: Drop
    robot: RobotParams
    human: HumanParams

    # ---- bins -------------------------------------------------------------------------------------------------
    @property
    def part(self) -> PartSpec:
        return self.bin

    @property
    def bins(self) -> tuple[int, ...]:
        return tuple(bin_id(k, s) for k in KITS for s in STEPS)

    def bin_home(self, b: int) -> Vec3:
        """The bin's centre on the shelf (kit 1's bins west of kit 2's, steps west to east)."""
        i = self.bins.index(b)
        x = self.shelf.center[0] + (i - (len(self.bins) - 1) / 2) * self.shelf.bin_spacing
        return (x, self.shelf.front_y + self.shelf.bin_depth, self.shelf.height + self.bin.size[2] / 2)

    def bench(self, kit: int) -> Bench:
        return next(b for b in self.benches if b.kit == kit)

    def bench_named(self, name: str) -> Bench:
        return named(self.benches, name, "bench", self.name)

    def drop_place(self, b: int) -> Vec3:
        """Where bin ``b`` goes at its kit's bench: the bench's outer end, odd steps north, even south."""
        kit, step = divmod(b, 10)
        be = self.bench(kit)
        x = be.center[0] + be.outer * (be.size[0] / 2 - self.drop.inset)
        y = be.center[1] + (self.drop.spacing / 2 if step % 2 else -self.drop.spacing / 2)
        return (x, y, be.height + self.bin.size[2] / 2)

    def empties_place(self, b: int) -> Vec3:
        """Where an emptied bin is set aside: the bench's inner end."""
        kit, step = divmod(b, 10)
        be = self.bench(kit)
        x = be.center[0] - be.outer * (be.size[0] / 2 - self.drop.inset)
        y = be.center[1] + (step - 4) * 0.06
        return (x, y, be.height + self.bin.size[2] / 2 + 0.01 * step)

    # ---- standing points --------------------------------------------------------------------------------------
    def lane_x(self, kit: int) -> float:
        be = self.bench(kit)
        return be.center[0] + be.outer * (be.size[0] / 2 + self.robot.clearance + YouBot.base_half)

    def robot_shelf_stand(self, b: int) -> Pose2:
        x = self.bin_home(b)[0]
        return Pose2(x, self.shelf.front_y - self.robot.clearance - YouBot.base_half, math.pi / 2)

    def human_shelf_stand(self, b: int) -> Vec2:
        return (self.bin_home(b)[0], self.shelf.front_y - self.human.clearance)

    def robot_drop_stand(self, kit: int, b: int | None = None) -> Pose2:
        """Where a youBot stands to put bin ``b`` down (in line with its place; the drop's centre without ``b``)."""
        be = self.bench(kit)
        y = self.drop_place(b)[1] if b is not None else be.center[1]
        return Pose2(self.lane_x(kit), y, math.pi if be.outer > 0 else 0.0)

    def robot_home(self, member_index: int) -> Pose2:
        return Pose2(*self.robot.homes[member_index])

    def human_drop_stand(self, kit: int) -> Vec2:
        return (self.lane_x(kit), self.bench(kit).center[1])

    def robot_build_stand(self, kit: int) -> Pose2:
        be = self.bench(kit)
        return Pose2(be.center[0], be.center[1] - be.size[1] / 2 - self.robot.clearance - YouBot.base_half, math.pi / 2)

    def human_build_stand(self, kit: int) -> Vec2:
        be = self.bench(kit)
        return (be.center[0], be.center[1] - be.size[1] / 2 - self.human.clearance)

    def route(self, a: Vec2, b: Vec2) -> list[Vec2]:
        """The way from ``a`` to ``b`` (the points after ``a``): straight on the open floor and along the benches'
        south side; into and out of the benches' band along the lane beside the bench's outer end."""
        top = self.lane_top_y

        def south(p):
            return p[1] < top - 1e-6

        def lane(p):
            return self.lane_x(1 if p[0] < 0 else 2)

        below = min(be.center[1] - be.size[1] / 2 for be in self.benches) - self.human.radius - 0.1
        pts: list[Vec2] = []
        if a[1] <= below and b[1] <= below:  # both south of the benches: straight along their south side
            pass
        elif south(a) and south(b) and (a[0] < 0) == (b[0] < 0):
            pts += [(lane(a), a[1]), (lane(a), b[1])]
        else:
            if south(a):
                pts += [(lane(a), a[1]), (lane(a), top)]
            if south(b):
                pts += [(lane(b), top), (lane(b), b[1])]
        pts.append(tuple(b))
        out: list[Vec2] = []
        prev = tuple(a)
        for p in pts:
            if math.dist(p, prev) > 1e-6:
                out.append(p)
                prev = p
        return out

    def tables(self) -> list[tuple[str, Vec2, tuple[float, float], float]]:
        out = [("shelf", self.shelf.center, self.shelf.size, self.shelf.height)]
        return out + [(b.name, b.center, b.size, b.height) for b in self.benches]

    def zones(self) -> dict[str, tuple[Vec3, Vec3]]:
        """The floor zones one member at a time (004 eqs. 6-7): the shelf's front, each drop, each builder's place."""
        s = self.shelf
        z = {"shelf": ((s.center[0] - s.size[0] / 2, s.front_y - s.zone_depth, 0.0),
                       (s.center[0] + s.size[0] / 2, s.front_y, 2.0))}
        h = self.drop.zone / 2
        for be in self.benches:
            d = self.robot_drop_stand(be.kit)
            z[f"drop{be.kit}"] = ((d.x - h, d.y - h, 0.0), (d.x + h, d.y + h, 2.0))
            y0 = be.center[1] - be.size[1] / 2
            z[be.name] = ((be.center[0] - be.size[0] / 2, y0 - 0.8, 0.0), (be.center[0] + be.size[0] / 2, y0, 2.0))
        return z

    def validate(self) -> "PilotLab":
        if sorted(b.kit for b in self.benches) != list(KITS):
            raise LabError("benches: one bench for each kit (1 and 2)")
        if any(b.outer not in (-1, 1) for b in self.benches):
            raise LabError("benches[].outer: -1 (drop at the west end) or 1 (east end)")
        half = (len(self.bins) - 1) / 2 * self.shelf.bin_spacing + self.bin.size[1] / 2
        if half > self.shelf.size[0] / 2 + 1e-9:
            raise LabError(f"shelf.bin_spacing: 14 bins {self.shelf.bin_spacing} m apart do not fit the shelf")
        for name, (x, y) in (("human.start", self.human.start),):
            if not (self.room_min[0] <= x <= self.room_max[0] and self.room_min[1] <= y <= self.room_max[1]):
                raise LabError(f"{name}: {(x, y)} is outside the room")
        if len(set(self.robot.names)) != 2 or self.human.name in self.robot.names:
            raise LabError("robot.names / human.name: three distinct member names")
        return self


def load_pilot_lab(path: str | Path) -> PilotLab:
    """Load and validate a pilot lab scenario (TOML). Errors name the file and the field."""
    return load_lab(path, PilotLab)
