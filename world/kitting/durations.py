"""The kitting task durations the planner assumes, measured from the world's own motions: the Fetch's Ruckig
trajectories and the avatar's walks (not constants). No SAPIEN; the launcher puts them in the members' params."""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from protocols.kitting import FAR, NEAR, KittingTiming
from world.kitting.lab import Lab, load_lab
from world.kitting.motions import robot_task_durations
from world.kitting.walking import human_task_durations


def kitting_timing(lab: str | Path | Lab, assign_s: float = 1.0) -> KittingTiming:
    """The timing of the kitting task graph in ``lab`` (a Lab, or its scenario file)."""
    return _timing(lab if isinstance(lab, Lab) else load_lab(lab), assign_s)


@lru_cache(maxsize=4)
def _timing(lab: Lab, assign_s: float) -> KittingTiming:
    robot = robot_task_durations(lab)
    human = human_task_durations(lab)
    return KittingTiming(
        human_speed_mps=human["speed_mps"],
        human_distance_m={NEAR: 2 * human["walk_near_m"], FAR: 2 * human["walk_far_m"]},  # there and back
        human_handling_s=human["handling_s"],
        robot_duration_s={NEAR: robot["pick_place_near_s"], FAR: robot["pick_place_far_s"]},
        assign_s=assign_s,
        fix_s=robot["return_s"],
    )
