"""A dispatch lab's scene in SAPIEN (001 Fig. 2, 004 section IV.A): CPU PhysX, collision shapes only, no rendering.

``DispatchScene`` is the part of a ``DispatchWorld`` that builds what every lab of this kind has: the lab's tables
(static boxes), its parts (dynamic boxes where the scenario puts them, jittered by the seed), and the people's
avatars (kinematic upright capsules); and reads it back (is a part at rest where it should be). ``Part`` is a kit
(001) or a bin (004) and what the world knows of it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import sapien

from world.avatars import Avatar
from world.geometry import yaw_quat
from world.physics import physics_scene

REST_TOL = 0.01  # m: a part rests on a surface when its centre is this close to surface + half height
SLOT_TOL = 0.05  # m: a part lies on its slot / place when its centre is this close to it


@dataclass
class Part:
    id: int
    entity: object
    body: object
    state: str = ""  # the lab's states (a kit: at_station | carried | fetched | building | built)
    reserved_by: str | None = None  # the member whose skill is about to move it
    moving: bool = False  # hands are moving it (take / put), not the walk

    @property
    def pose(self):
        return self.entity.pose


def rests_at(part: Part, center, tol: float = SLOT_TOL) -> bool:
    """Is ``part`` at rest on ``center`` (within ``tol`` across, ``REST_TOL`` in height)?"""
    p = part.pose.p
    return math.hypot(p[0] - center[0], p[1] - center[1]) < tol and abs(p[2] - center[2]) < REST_TOL


class DispatchScene:
    """Builds a lab's scene (a part of ``DispatchWorld``: it needs ``lab`` with ``tables()`` and ``part``, ``h``,
    ``_rng``)."""

    def _new_scene(self) -> None:
        """The physics scene with the lab's tables: static boxes standing on the floor."""
        self.scene, self.material = physics_scene(self.h)
        for name, c, s, height in self.lab.tables():
            b = self.scene.create_actor_builder()
            b.add_box_collision(half_size=[s[0] / 2, s[1] / 2, height / 2], material=self.material)
            b.set_physx_body_type("static")
            b.set_initial_pose(sapien.Pose([c[0], c[1], height / 2]))
            b.build(name)

    def _add_part(self, name: str, xyz, yaw: float) -> tuple[object, object]:
        """A part's box centred near ``xyz`` with heading near ``yaw`` (the seed jitters both): (entity, body)."""
        spec = self.lab.part
        x, y, z = xyz
        jx, jy = self._rng.uniform(-0.002, 0.002, 2)  # the seed jitters where the parts lie
        yaw += float(self._rng.uniform(-0.02, 0.02))
        b = self.scene.create_actor_builder()
        b.add_box_collision(half_size=[v / 2 for v in spec.size], material=self.material, density=spec.density)
        b.set_physx_body_type("dynamic")
        b.set_initial_pose(sapien.Pose([x + jx, y + jy, z], yaw_quat(yaw)))
        ent = b.build(name)
        return ent, ent.find_component_by_type(sapien.physx.PhysxRigidDynamicComponent)

    def _add_avatar(self, name: str, start, heading: float) -> Avatar:
        """A person's avatar standing at ``start``, facing ``heading``: a kinematic upright capsule."""
        hp = self.lab.human
        av = Avatar(name, tuple(start), hp.speed, heading=heading)
        b = self.scene.create_actor_builder()
        b.add_capsule_collision(sapien.Pose([0, 0, hp.height / 2], [math.sqrt(0.5), 0, -math.sqrt(0.5), 0]),
                                radius=hp.radius, half_length=max(hp.height / 2 - hp.radius, 0.01))
        b.set_physx_body_type("kinematic")
        b.set_initial_pose(sapien.Pose([av.xy[0], av.xy[1], 0.0], yaw_quat(av.heading)))
        ent = b.build(f"avatar_{name}")
        av.body = ent.find_component_by_type(sapien.physx.PhysxRigidDynamicComponent)
        return av
