"""The human's body: a kinematic capsule walking at 1.3 m/s (Sec. IV.B) along straight segments.

The avatar walks between its standing points (at its tables, at the shared table in front of each workspace, at
the conveyor's end) in straight lines at constant speed, or through one other standing point where the straight
line would cross a table, so a walk lasts exactly path length / speed. Picking up
or putting down a block takes the lab's fixed handling times (``pick_s``, ``place_s``), so a human task lasts

    walking time (round trip shared table -> table -> shared table) + pick_s + place_s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from world.lab import N_WORKSPACES, SPOTS_PER_WORKSPACE, Lab


@dataclass
class Walk:
    """A walk along the polyline ``points`` (straight legs) at constant ``speed``, starting at ``t0``."""

    points: list[tuple[float, float]]
    t0: float
    speed: float

    @property
    def length(self) -> float:
        return sum(math.dist(a, b) for a, b in zip(self.points, self.points[1:]))

    @property
    def duration(self) -> float:
        return self.length / self.speed

    @property
    def goal(self) -> tuple[float, float]:
        return self.points[-1]

    def at(self, t: float) -> tuple[tuple[float, float], float | None]:
        """Position at time ``t`` and the heading of the leg being walked (None once arrived)."""
        s = max(t - self.t0, 0.0) * self.speed
        for a, b in zip(self.points, self.points[1:]):
            d = math.dist(a, b)
            if s <= d and d > 0:
                f = s / d
                return (a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])), math.atan2(b[1] - a[1], b[0] - a[0])
            s -= d
        return self.points[-1], None


def obstacles(lab: Lab) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """(centre, size) of every box the avatar must walk around: tables, the shared table, the conveyor."""
    out = [(t.center, t.size) for t in lab.tables] + [(lab.shared_table.center, lab.shared_table.size)]
    cv = lab.conveyor
    d = cv.direction()
    size = (abs(d[0]) * cv.length() + abs(d[1]) * cv.width, abs(d[1]) * cv.length() + abs(d[0]) * cv.width)
    out.append((cv.center(), size))
    return out


def segment_clear(lab: Lab, a, b, radius: float, samples: int = 60) -> bool:
    """Does a disc of ``radius`` moving straight from ``a`` to ``b`` stay off every obstacle?"""
    obs = obstacles(lab)
    n = max(2, int(math.dist(a, b) / 0.05) + 1, samples)
    for k in range(n + 1):
        f = k / n
        x, y = a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])
        for c, sz in obs:
            dx = max(abs(x - c[0]) - sz[0] / 2, 0.0)
            dy = max(abs(y - c[1]) - sz[1] / 2, 0.0)
            if dx * dx + dy * dy < radius * radius - 1e-12:
                return False
    return True


def waypoints(lab: Lab) -> list[tuple[float, float]]:
    """The human's standing points: at each workspace, at each of its tables, at the conveyor's end."""
    st = lab.shared_table
    pts = [st.human_stand(w * SPOTS_PER_WORKSPACE + 1) for w in range(N_WORKSPACES)]
    pts += [(t.standoff().x, t.standoff().y) for t in lab.tables_of("human")]
    pts.append(tuple(lab.conveyor.human_stand))
    return pts


def plan_path(lab: Lab, a, b) -> list[tuple[float, float]]:
    """Straight from ``a`` to ``b`` when that is clear, else the shortest clear path through one standing point."""
    a, b = (float(a[0]), float(a[1])), (float(b[0]), float(b[1]))
    r = lab.human.radius
    if segment_clear(lab, a, b, r):
        return [a, b]
    best = None
    for w in waypoints(lab):
        if segment_clear(lab, a, w, r) and segment_clear(lab, w, b, r):
            length = math.dist(a, w) + math.dist(w, b)
            if best is None or length < best[0]:
                best = (length, [a, w, b])
    if best is None:
        raise ValueError(f"no clear walking path from {a} to {b}")
    return best[1]


@dataclass
class HumanAvatar:
    """Where the human is (x, y, heading) and the kinematic capsule that stands for it in physics."""

    lab: Lab
    xy: tuple[float, float] = field(init=False)
    heading: float = field(init=False, default=0.0)
    walk: Walk | None = field(init=False, default=None)
    entity: object = field(init=False, default=None)
    _body: object = field(init=False, default=None)

    def __post_init__(self):
        self.xy = tuple(self.lab.human.start)

    @property
    def speed(self) -> float:
        return self.lab.human.speed

    def build(self, scene) -> None:
        """A kinematic capsule (upright) in ``scene``; it pushes blocks it walks into, it is pushed by nothing."""
        import sapien

        h = self.lab.human
        b = scene.create_actor_builder()
        b.add_capsule_collision(sapien.Pose([0, 0, h.height / 2], [math.sqrt(0.5), 0, -math.sqrt(0.5), 0]),
                                radius=h.radius, half_length=max(h.height / 2 - h.radius, 0.01))
        b.set_physx_body_type("kinematic")
        b.set_initial_pose(sapien.Pose([self.xy[0], self.xy[1], 0.0]))
        self.entity = b.build("human_avatar")
        self._body = self.entity.find_component_by_type(sapien.physx.PhysxRigidDynamicComponent)

    def start_walk(self, t: float, goal) -> Walk:
        self.walk = Walk(plan_path(self.lab, self.xy, goal), t, self.speed)
        return self.walk

    def update(self, t: float) -> bool:
        """Advance to time ``t`` (end of the coming physics step); True while walking."""
        if self.walk is None:
            return False
        self.xy, heading = self.walk.at(t)
        if heading is not None:
            self.heading = heading
        if self._body is not None:
            import sapien

            self._body.set_kinematic_target(sapien.Pose([self.xy[0], self.xy[1], 0.0], _yaw_quat(self.heading)))
        if t >= self.walk.t0 + self.walk.duration:
            self.walk = None
            return False
        return True

    def hand_position(self, height: float | None = None) -> tuple[float, float, float]:
        """Where a carried block is: in front of the body at carrying height."""
        r = self.lab.human.radius + 0.1
        z = self.lab.human.carry_height if height is None else height
        return (self.xy[0] + r * math.cos(self.heading), self.xy[1] + r * math.sin(self.heading), z)

    def face(self, xy) -> None:
        if math.dist(xy, self.xy) > 1e-9:
            self.heading = math.atan2(xy[1] - self.xy[1], xy[0] - self.xy[0])


def _yaw_quat(yaw: float):
    return [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]


def path_length(path) -> float:
    return sum(math.dist(a, b) for a, b in zip(path, path[1:]))


def walk_time(lab: Lab, a, b) -> float:
    """Seconds to walk from ``a`` to ``b`` along the planned path at the lab's walking speed."""
    return path_length(plan_path(lab, a, b)) / lab.human.speed


def human_task_durations(lab: Lab) -> dict:
    """The human's nominal placement durations (s) from its near / far table, averaged over the four
    workspaces: round trip from the workspace's standing point to the table's standing point at 1.3 m/s,
    plus the handling time (pick_s + place_s). Also the one-way walking distances."""
    st = lab.shared_table
    out: dict = {}
    for prox in ("near", "far"):
        table = next(t for t in lab.tables_of("human") if t.proximity == prox)
        p = table.standoff()
        dists = [path_length(plan_path(lab, st.human_stand(w * SPOTS_PER_WORKSPACE + 1), (p.x, p.y)))
                 for w in range(N_WORKSPACES)]
        mean = sum(dists) / len(dists)
        out[f"place_{prox}_s"] = 2 * mean / lab.human.speed + lab.human.handling_s
        out[f"walk_{prox}_m"] = mean
    out["handling_s"] = lab.human.handling_s
    out["speed_mps"] = lab.human.speed
    return out
