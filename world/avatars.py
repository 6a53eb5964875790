"""The humans' bodies: kinematic capsules that walk polylines at a constant speed.

``Walk`` is one walk (straight legs, constant speed, so it lasts length / speed). ``HumanAvatar`` is the kitting
lab's participant (000 IV.B: 1.3 m/s), ``Avatar`` a fetch/build lab's human (001 section 3.1); each lab plans
its own paths (``world.kitting.walking``, ``world.fetchbuild.durations.plan_walk``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from world.geometry import yaw_quat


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


@dataclass
class HumanAvatar:
    """Where the human is (x, y, heading) and the kinematic capsule that stands for it in physics."""

    params: object  # the lab's human: start, speed, radius, height, carry_height
    xy: tuple[float, float] = field(init=False)
    heading: float = field(init=False, default=0.0)
    walk: Walk | None = field(init=False, default=None)
    entity: object = field(init=False, default=None)
    _body: object = field(init=False, default=None)

    def __post_init__(self):
        self.xy = tuple(self.params.start)

    @property
    def speed(self) -> float:
        return self.params.speed

    def build(self, scene) -> None:
        """A kinematic capsule (upright) in ``scene``; it pushes blocks it walks into, it is pushed by nothing."""
        import sapien

        h = self.params
        b = scene.create_actor_builder()
        b.add_capsule_collision(sapien.Pose([0, 0, h.height / 2], [math.sqrt(0.5), 0, -math.sqrt(0.5), 0]),
                                radius=h.radius, half_length=max(h.height / 2 - h.radius, 0.01))
        b.set_physx_body_type("kinematic")
        b.set_initial_pose(sapien.Pose([self.xy[0], self.xy[1], 0.0]))
        self.entity = b.build("human_avatar")
        self._body = self.entity.find_component_by_type(sapien.physx.PhysxRigidDynamicComponent)

    def start_walk(self, t: float, path) -> Walk:
        """Walk the polyline ``path`` (from where it stands) from time ``t``."""
        self.walk = Walk(list(path), t, self.speed)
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

            self._body.set_kinematic_target(sapien.Pose([self.xy[0], self.xy[1], 0.0], yaw_quat(self.heading)))
        if t >= self.walk.t0 + self.walk.duration:
            self.walk = None
            return False
        return True

    def hand_position(self, height: float | None = None) -> tuple[float, float, float]:
        """Where a carried block is: in front of the body at carrying height."""
        r = self.params.radius + 0.1
        z = self.params.carry_height if height is None else height
        return (self.xy[0] + r * math.cos(self.heading), self.xy[1] + r * math.sin(self.heading), z)

    def face(self, xy) -> None:
        if math.dist(xy, self.xy) > 1e-9:
            self.heading = math.atan2(xy[1] - self.xy[1], xy[0] - self.xy[0])




@dataclass
class Avatar:
    """A fetch/build human's body: a kinematic capsule walking straight legs at the lab's speed (``Walk``)."""

    name: str
    xy: tuple[float, float]
    speed: float
    heading: float = 0.0
    walk: Walk | None = None
    body: object = None
    carrying: object = None  # the kit it carries
    waited_total: float = 0.0  # s spent giving way to others on the current walk
    waiting: bool = False  # giving way now: others walk round

    def update(self, t: float) -> None:
        if self.walk is None:
            return
        import sapien

        self.xy, heading = self.walk.at(t)
        if heading is not None:
            self.heading = heading
        if t >= self.walk.t0 + self.walk.duration - 1e-9:
            self.xy = self.walk.goal
            self.walk = None
        self.body.set_kinematic_target(sapien.Pose([self.xy[0], self.xy[1], 0.0], yaw_quat(self.heading)))

    def face(self, xy) -> None:
        if math.dist(xy, self.xy) > 1e-9:
            self.heading = math.atan2(xy[1] - self.xy[1], xy[0] - self.xy[0])
