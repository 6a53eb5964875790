"""How long the pilot team's subtasks take, from the world's own motions and walks, without SAPIEN (for the launcher
to give the planner and the members, ``deploy/team/resolve.py``).

- a youBot's fetch of a bin: from its home to the shelf, to the bin's drop and home (``YouBotPlanner.fetch``); its
  build of a step: from its home (``YouBotPlanner.build``);
- a human's fetch: walking the lab's route at the lab's speed from its build stand at the kit's bench to the shelf,
  to the drop and back, with the take and put times and the shelf's inspection; a human's build of a step is its
  own pace (the persona's), from the build stand.
"""

from __future__ import annotations

import math

from world.geometry import Pose2
from world.pilot.lab import KITS, PilotLab, bin_id
from world.pilot.motions import YouBotPlanner, phases_duration

STEPS = range(1, 8)


def _walk(lab: PilotLab, a, b) -> float:
    pts = [tuple(a)] + lab.route(a, b)
    return sum(math.dist(p, q) for p, q in zip(pts, pts[1:]))


def robot_seconds(lab: PilotLab) -> dict[str, dict[str, float]]:
    """youBot -> "fetchKS" / "buildKS" -> its seconds: a fetch from its home and back, a build from its home."""
    plan = YouBotPlanner(lab, sample=False)
    out: dict[str, dict[str, float]] = {}
    for i, name in enumerate(lab.robot.names):
        home = lab.robot_home(i)
        q = plan.ready_q(home)
        mine = out[name] = {}
        for kit in KITS:
            for s in STEPS:
                mine[f"fetch{kit}{s}"] = phases_duration(plan.fetch(q, bin_id(kit, s), home))
                mine[f"build{kit}{s}"] = phases_duration(plan.build(q, kit))
    return out


def human_fetch_seconds(lab: PilotLab) -> dict[str, float]:
    """"fetchKS" -> the least a human needs to fetch bin KS from its build stand at bench K and come back."""
    h = lab.human
    out = {}
    for kit in KITS:
        stand = lab.human_build_stand(kit)
        drop = lab.human_drop_stand(kit)
        for s in STEPS:
            shelf = lab.human_shelf_stand(bin_id(kit, s))
            walk = _walk(lab, stand, shelf) + _walk(lab, shelf, drop) + _walk(lab, drop, stand)
            out[f"fetch{kit}{s}"] = walk / h.speed + h.take_s + h.put_s + lab.shelf.inspection_s
    return out


def human_walk_seconds(lab: PilotLab, kit_from: int, kit_to: int) -> float:
    """A human's walk between the build stands of two benches."""
    return _walk(lab, lab.human_build_stand(kit_from), lab.human_build_stand(kit_to)) / lab.human.speed


__all__ = ["robot_seconds", "human_fetch_seconds", "human_walk_seconds", "Pose2"]
