"""The lab as a 3D viewer sees it, read from the SAPIEN scene (``protocols.view``).

``ViewSampler(scene, lab, every)`` walks the scene once for the model: every entity with a collision shape is a
body (a robot's link is ``<articulation>/<link>``), each shape with its size and local pose. During stepping the
world calls ``due(t)`` after each physics step and ``sample(...)`` when it is due: a frame holds only what moved
since the last frame, read cheaply (a sleeping body is not read at all; a robot's links only when its joint
values changed), and every ``key_every`` seconds a keyframe holds every body that can move; the model goes out
at the start and again with a keyframe every ``model_every`` seconds, for a viewer that joins late.

A world gives the sampler what physics cannot say: whose body each is (``member_of``), the zones and their
state, the light and the paths ahead (``protocols.view``'s ``ViewZone``, ``ZoneState``, ``ViewPath``).
"""
from __future__ import annotations

import math
from typing import Callable

import numpy as np
import sapien

from protocols.view import (BodyPose, ViewBody, ViewFrame, ViewJoints, ViewModel, ViewPath, ViewRobot, ViewShape,
                            ViewZone, ZoneState)

MOVED = 5e-4  # m (and quaternion component): a body that moved less than this since its last frame is not sent
JOINT_MOVED = 1e-4  # rad or m

# How a viewer colours a body, by the first word of its name (blocks and parts by their colour name).
COLORS = {
    "red": "#d62728", "green": "#2ca02c", "blue": "#1f77b4", "yellow": "#e6c619", "pink": "#f49ac1",
    "orange": "#ff7f0e", "purple": "#9467bd", "white": "#f0f0f0",
    "ground": "#dedbd2", "table": "#b08c5a", "shelf": "#8c6d46", "bench": "#a0805a", "station": "#c9b899",
    "build": "#c9c28f", "conveyor": "#55595f", "light": "#777777", "kit": "#5b8fd6", "bin": "#3d8f6a",
    "avatar": "#e0a96d", "robot": "#9aa3ad", "gripper": "#4a4f55", "finger": "#4a4f55",
}
STATIC_DEFAULT = "#b08c5a"
MOVING_DEFAULT = "#7f8c99"


def color_of(name: str, static: bool) -> str:
    base = name.rsplit("/", 1)[-1]
    word = base.replace("-", "_").split("_")[0].rstrip("0123456789")
    if "/" in name:  # a robot link
        for w in ("finger", "gripper"):
            if w in base:
                return COLORS[w]
        return COLORS["robot"]
    if "avatar" in base:  # avatar_<member> (fetch/build, pilot) or human_avatar (kitting)
        return COLORS["avatar"]
    if "table" in base or base.endswith(("_near", "_far")):  # robot_near is a table, not the robot
        return COLORS["table"]
    return COLORS.get(word) or COLORS.get(base.rstrip("0123456789")) or (STATIC_DEFAULT if static else MOVING_DEFAULT)


def view_pose(p: sapien.Pose) -> tuple[float, ...]:
    """[x, y, z, qw, qx, qy, qz] as Python floats (PhysX's single precision; no rounding: it cost 7 us a pose)."""
    return (*p.p.tolist(), *p.q.tolist())


def _moved(p: tuple[float, ...], last: tuple[float, ...]) -> bool:
    for a, b in zip(p, last):
        if a - b > MOVED or b - a > MOVED:
            return True
    return False


def _shape(body: str, s, color: str) -> ViewShape | None:
    local = view_pose(s.local_pose)
    if isinstance(s, sapien.physx.PhysxCollisionShapeBox):
        size = tuple(round(float(v), 5) for v in s.half_size)
        kind = "box"
    elif isinstance(s, sapien.physx.PhysxCollisionShapeCapsule):
        size, kind = (round(float(s.radius), 5), round(float(s.half_length), 5)), "capsule"
    elif isinstance(s, sapien.physx.PhysxCollisionShapeCylinder):
        size, kind = (round(float(s.radius), 5), round(float(s.half_length), 5)), "cylinder"
    elif isinstance(s, sapien.physx.PhysxCollisionShapeSphere):
        size, kind = (round(float(s.radius), 5),), "sphere"
    else:  # planes (the ground is drawn by the viewer), meshes: not in these labs
        return None
    return ViewShape(body=body, kind=kind, size=size, pose=local, color=color)


class ViewSampler:
    """The model of a scene and its frames; ``every`` simulated seconds between frames (0: never)."""

    def __init__(self, scene: sapien.Scene, lab: str, every: float = 0.2, key_every: float = 5.0,
                 model_every: float = 30.0, member_of: Callable[[str], str] = lambda name: "",
                 zones: tuple[ViewZone, ...] = ()):
        if not (every >= 0 and math.isfinite(every)) or not (key_every > 0 and math.isfinite(key_every)):
            raise ValueError(f"view_every must be >= 0 and key_every > 0, got {every!r}, {key_every!r}")
        self.lab, self.every, self.key_every, self.model_every = lab, float(every), float(key_every), float(model_every)
        self._member_of = member_of
        self._zones = tuple(zones)
        self.bodies: list[ViewBody] = []
        self.shapes: list[ViewShape] = []
        self._moving: list[tuple[str, object, object]] = []  # (name, entity, rigid body or None)
        self._robots: list[tuple[ViewRobot, object, list[tuple[str, object]]]] = []  # (robot, articulation, links)
        self._walk(scene)
        self._last: dict[str, tuple[float, ...]] = {}
        self._last_q: dict[str, np.ndarray] = {}
        self._next = 0.0
        self._next_key = 0.0
        self._next_model = 0.0
        self.frames: list[ViewFrame] = []
        self.model_due = True  # publish the model (at the start, then with a keyframe every model_every s)

    def _walk(self, scene) -> None:
        arts: dict[str, tuple[object, list]] = {}
        for e in scene.entities:
            link = e.find_component_by_type(sapien.physx.PhysxArticulationLinkComponent)
            rigid = link or e.find_component_by_type(sapien.physx.PhysxRigidBaseComponent)
            if rigid is None:
                continue
            name = f"{link.articulation.name}/{e.name}" if link else e.name
            static = isinstance(rigid, sapien.physx.PhysxRigidStaticComponent)
            color = color_of(name, static)
            shapes = [v for v in (_shape(name, s, color) for s in rigid.collision_shapes) if v is not None]
            if not shapes:
                continue
            member = self._member_of(link.articulation.name if link else e.name)
            self.bodies.append(ViewBody(name=name, member=member, static=static, pose=view_pose(e.pose)))
            self.shapes.extend(shapes)
            if link:
                arts.setdefault(link.articulation.name, (link.articulation, []))[1].append((name, e))
            elif not static:
                self._moving.append((name, e, rigid))
        for aname, (art, links) in arts.items():
            robot = ViewRobot(name=aname, member=self._member_of(aname),
                              joints=tuple(j.name for j in art.active_joints))
            self._robots.append((robot, art, links))

    def model(self, t: float) -> ViewModel:
        self.model_due = False
        self._next_model = t + self.model_every
        return ViewModel(lab=self.lab, t=t, bodies=tuple(self.bodies), shapes=tuple(self.shapes),
                         robots=tuple(r for r, _, _ in self._robots), zones=self._zones)

    def due(self, t: float) -> bool:
        return self.every > 0 and t >= self._next - 1e-9

    def sample(self, t: float, zones: tuple[ZoneState, ...] = (), light: bool | None = None,
               paths: tuple[ViewPath, ...] = ()) -> None:
        """Take a frame at ``t`` (the world calls it when ``due``)."""
        self._next = t + self.every
        key = t >= self._next_key - 1e-9
        if key:
            self._next_key = t + self.key_every
            if t >= self._next_model - 1e-9:  # a viewer that joined late draws the lab from here on
                self._next_model = t + self.model_every
                self.model_due = True
        poses: list[BodyPose] = []
        for name, e, rigid in self._moving:
            if not key and isinstance(rigid, sapien.physx.PhysxRigidDynamicComponent) and rigid.is_sleeping:
                continue
            self._add(poses, name, view_pose(e.pose), key)
        joints: list[ViewJoints] = []
        for robot, art, links in self._robots:
            q = np.asarray(art.get_qpos(), float)
            last = self._last_q.get(robot.name)
            if key or last is None or float(np.max(np.abs(q - last))) > JOINT_MOVED:
                self._last_q[robot.name] = q
                joints.append(ViewJoints(robot=robot.name, values=tuple(round(float(v), 5) for v in q)))
                for name, e in links:
                    self._add(poses, name, view_pose(e.pose), key)
        self.frames.append(ViewFrame(t=round(t, 6), poses=tuple(poses), joints=tuple(joints), zones=zones,
                                     light=light, paths=paths, key=key))

    def _add(self, out: list, name: str, p: tuple[float, ...], key: bool) -> None:
        last = self._last.get(name)
        if key or last is None or _moved(p, last):
            self._last[name] = p
            out.append(BodyPose(name=name, pose=p))

    def take(self) -> list[ViewFrame]:
        """The frames sampled since the last call."""
        out, self.frames = self.frames, []
        return out


# ---- paths ahead --------------------------------------------------------------------------------------------------
PATH_POINTS = 12


def segment_ahead(seg, k: int, z: float = 0.02) -> tuple[tuple[float, float, float], ...]:
    """The base's path over the rest of a Ruckig segment (``world.motion.Segment``) from sample ``k``; () when
    the segment does not move the base."""
    if 0 not in seg.indices and 1 not in seg.indices:
        return ()
    q = seg.q[min(max(k, 0), len(seg.q) - 1):]
    step = max(1, len(q) // PATH_POINTS)
    pts = [*q[::step, :2], q[-1, :2]]
    return tuple((round(float(x), 3), round(float(y), 3), z) for x, y in pts)


def walk_ahead(walk, t: float, z: float = 0.02) -> tuple[tuple[float, float, float], ...]:
    """A walk's (``world.avatars.Walk``) rest: from where it is at ``t`` through its remaining waypoints."""
    if walk is None:
        return ()
    here, _ = walk.at(t)
    s = max(t - walk.t0, 0.0) * walk.speed
    rest, run = [], 0.0
    for a, b in zip(walk.points, walk.points[1:]):
        run += math.dist(a, b)
        if run > s:
            rest.append(b)
    return tuple((round(float(x), 3), round(float(y), 3), z) for x, y in [here, *rest])


class ViewedWorld:
    """What a world does for a viewer (a part of each lab's world): ``enable_view`` builds the sampler once the
    scene exists, ``_view_step`` runs after each physics step, ``view_model()`` and ``view_frames()`` give what
    to publish. A lab's world gives ``VIEW_LAB``, ``_view_member``, ``_view_zones``, ``_view_zone_states``,
    ``_view_light`` and ``_view_paths``."""

    VIEW_LAB = ""
    view: ViewSampler | None = None

    def enable_view(self, every: float = 0.2, key_every: float = 5.0) -> None:
        """Sample the view every ``every`` simulated seconds (0: no view)."""
        if not (every >= 0 and math.isfinite(every)):
            raise ValueError(f"view_every must be a number of seconds >= 0 (0: no 3D view), got {every!r}")
        self.view = ViewSampler(self.scene, self.VIEW_LAB, every, key_every, member_of=self._view_member,
                                zones=self._view_zones()) if every > 0 else None

    def _view_step(self) -> None:
        view = self.view
        if view is not None and view.due(self.t):
            view.sample(self.t, self._view_zone_states(), self._view_light(), self._view_paths())

    def view_model(self) -> ViewModel | None:
        """The model when it is due (at the start and with each keyframe), else None."""
        view = self.view
        return view.model(self.t) if view is not None and view.model_due else None

    def view_frames(self) -> list[ViewFrame]:
        return self.view.take() if self.view is not None else []

    # ---- the lab's own ---------------------------------------------------------------------------------------
    def _view_member(self, name: str) -> str:
        """The member whose body the entity (or articulation) ``name`` is ("" for none)."""
        return ""

    def _view_zones(self) -> tuple[ViewZone, ...]:
        return ()

    def _view_zone_states(self) -> tuple[ZoneState, ...]:
        return ()

    def _view_light(self) -> bool | None:
        return None

    def _view_paths(self) -> tuple[ViewPath, ...]:
        return ()
