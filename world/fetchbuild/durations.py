"""How long fetches and builds take in the fetch/build lab, from the world's own motions, without SAPIEN.

- ``robot_fetch_seconds(lab)``: the PR2's fetch of each kit, from home to home
  (``world.fetchbuild.motions.PR2Planner``: the same Ruckig segments the world's PR2 tracks, plus the station's
  inspection time).
- ``walking_seconds(lab, member, subtask)``: the least time a human needs for a fetch or a build: walking at the
  lab's speed along ``plan_walk`` plus the fixed times to take the kit up and put it down. A human who means to
  take longer spends the rest inspecting (a fetch) or building (a build).
- ``plan_walk(lab, a, b)``: a human's path: straight when clear of every table, else through one or two of the
  lab's waypoints (the shortest such path), as ``world.kitting.walking`` plans in the kitting lab.
"""

from __future__ import annotations

import math
import re
from functools import lru_cache

from world.fetchbuild.lab import FetchBuildLab
from world.fetchbuild.motions import PR2Planner, phases_duration
from world.geometry import Vec2

_SUBTASK = re.compile(r"^(fetch|build)([1-9][0-9]*)$")


def parse_subtask(subtask) -> tuple[str, int]:
    """ "fetch3" -> ("fetch", 3); ValueError on anything else."""
    m = _SUBTASK.match(subtask) if isinstance(subtask, str) else None
    if m is None:
        raise ValueError(f"a subtask id is 'fetch<k>' or 'build<k>' (e.g. 'fetch3'), got {subtask!r}")
    return m.group(1), int(m.group(2))


# ---- walking --------------------------------------------------------------------------------------------------
def _disc_hits_box(x: float, y: float, r: float, center, size) -> bool:
    dx = max(abs(x - center[0]) - size[0] / 2, 0.0)
    dy = max(abs(y - center[1]) - size[1] / 2, 0.0)
    return dx * dx + dy * dy < r * r - 1e-12


def segment_clear(lab: FetchBuildLab, a, b, avoid: tuple = ()) -> bool:
    """Does a human body moving straight from ``a`` to ``b`` stay off every table and every disc in ``avoid``
    ((x, y, radius): members standing in the way)?"""
    r = lab.human.radius
    n = max(2, int(math.dist(a, b) / 0.03) + 1)
    tables = [(c, s) for _, c, s, _ in lab.tables()]
    for k in range(n + 1):
        f = k / n
        x, y = a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])
        if any(_disc_hits_box(x, y, r, c, s) for c, s in tables):
            return False
        if any(math.hypot(x - ox, y - oy) < r + orad for ox, oy, orad in avoid):
            return False
    return True


def path_length(path) -> float:
    return sum(math.dist(p, q) for p, q in zip(path, path[1:]))


@lru_cache(maxsize=4096)
def _plan(lab: FetchBuildLab, a: Vec2, b: Vec2, avoid: tuple, via: tuple) -> tuple[Vec2, ...] | None:
    if segment_clear(lab, a, b, avoid):
        return (a, b)
    best = None
    wps = tuple(lab.waypoints) + via
    cands = [(w,) for w in wps] + [(w, v) for w in wps for v in wps if w != v]
    for via in cands:
        path = (a, *via, b)
        length = path_length(path)
        if best is not None and length >= best[0]:
            continue
        if all(segment_clear(lab, p, q, avoid) for p, q in zip(path, path[1:])):
            best = (length, path)
    return None if best is None else best[1]


def plan_walk(lab: FetchBuildLab, a, b, avoid=(), via=()) -> list[Vec2]:
    """A human's path from ``a`` to ``b``. ``avoid`` lists (x, y, radius) of members standing in the way, ``via``
    extra waypoints (say, a point behind the goal to come in from); when no path avoids the members, the path
    avoids the tables only (the world then reports the near miss)."""
    a, b = (float(a[0]), float(a[1])), (float(b[0]), float(b[1]))
    avoid = tuple((float(x), float(y), float(r)) for x, y, r in avoid)
    via = tuple((float(x), float(y)) for x, y in via)
    path = _plan(lab, a, b, avoid, via) if avoid else None
    if path is None:
        path = _plan(lab, a, b, (), ())
    if path is None:
        raise ValueError(f"no clear walking path from {a} to {b} in lab {lab.name!r}")
    return list(path)


def walk_seconds(lab: FetchBuildLab, a, b) -> float:
    return path_length(plan_walk(lab, a, b)) / lab.human.speed


def human_route(lab: FetchBuildLab, member: str, kind: str, kit: int) -> tuple[Vec2, Vec2]:
    """(where the kit is taken up, where it is put down) for a human's fetch or build of ``kit``."""
    if kind == "fetch":
        s, d = lab.human_station_stand(kit), lab.human_slot_stand(kit)
    else:
        s = lab.human_slot_stand(kit)
        d = lab.build_station(lab.human_spec(member).build_station).stand(lab.human.clearance)
    return (s.x, s.y), (d.x, d.y)


def walking_seconds(lab: FetchBuildLab, member: str, subtask: str, start=None) -> float:
    """The least time human ``member`` needs for ``subtask`` ("fetch3", "build3") from ``start`` (default: the
    member's start in the lab): walk to where the kit is, take it, walk to where it goes, put it down. A build
    is done at the member's own build station."""
    kind, kit = parse_subtask(subtask)
    lab.station_of(kit)  # KeyError for a kit the lab does not have
    try:
        spec = lab.human_spec(member)
    except KeyError:
        raise ValueError(f"{member!r} is not a human of lab {lab.name!r}; the robot's fetch times come from "
                         f"robot_fetch_seconds(lab)") from None
    a = tuple(spec.start) if start is None else (float(start[0]), float(start[1]))
    take, put = human_route(lab, member, kind, kit)
    h = lab.human
    return walk_seconds(lab, a, take) + h.take_s + walk_seconds(lab, take, put) + h.put_s


# ---- the PR2 --------------------------------------------------------------------------------------------------
@lru_cache(maxsize=8)
def _robot_cached(lab: FetchBuildLab) -> tuple[tuple[str, float], ...]:
    planner = PR2Planner(lab, sample=False)
    home = planner.ready_q(lab.robot.home_pose())
    return tuple((f"fetch{k}", phases_duration(planner.fetch(home, k))) for k in lab.kits)


def robot_fetch_seconds(lab: FetchBuildLab) -> dict[str, float]:
    """The PR2's fetch of each kit ("fetch1" -> s): from home (torso at carrying height, arm in) to the kit's
    station in line with the kit, the station's inspection time, the pick, to the kit's build-area slot, the
    place, back home. Computed from the Ruckig segments the world's PR2 tracks."""
    return dict(_robot_cached(lab))
