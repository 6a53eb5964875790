"""The physics scene both labs are built in: CPU PhysX, no renderer (headless), one ground plane."""
from __future__ import annotations

import sapien

FRICTION = (0.8, 0.6)  # static, dynamic: one material for tables, blocks, kits and grippers (our choice)
RESTITUTION = 0.0


def physics_scene(timestep: float) -> tuple[sapien.Scene, sapien.physx.PhysxMaterial]:
    """A scene stepping ``timestep`` seconds, with its ground, and the material every body shares."""
    scene = sapien.Scene([sapien.physx.PhysxCpuSystem()])
    scene.set_timestep(timestep)
    material = scene.create_physical_material(*FRICTION, RESTITUTION)
    scene.add_ground(0, render=False, material=material)
    return scene, material
