"""The kitting task durations the planner assumes, measured from the world's own
motions: the Fetch's Ruckig trajectories and the avatar's walks (not constants)."""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from protocols.kitting import FAR, NEAR, KittingTiming

from .avatar import human_task_durations
from .lab import DEFAULT_SCENARIO, load_lab
from .motion import robot_task_durations


@lru_cache(maxsize=4)
def kitting_timing(lab_path: str | Path = DEFAULT_SCENARIO, assign_s: float = 1.0) -> KittingTiming:
    lab = load_lab(lab_path)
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
