"""The causes of the fetch/build study's assembly direction (#30; deploy/studies/fetchbuild_causes.py), on the
planner's loop alone: the objective decides the robot's allocation's assembly time, and a participant faster than
planned gains most where it holds the most work (its own allocation)."""
from __future__ import annotations

import pytest

from agents.fetchbuild.persona import load_fetchbuild_personas
from deploy.studies.fetchbuild_causes import PERSONA_PACE, run_loop
from deploy.team.paths import data_path


@pytest.fixture(scope="module")
def average():
    return load_fetchbuild_personas(data_path("deploy/fetchbuild-personas.toml"))["average"]


def test_eq12s_allocation_is_slower_than_the_makespans_and_not_faster_than_the_participants(average):
    workload = run_loop("autonomous", "max_workload", average, 1)
    makespan = run_loop("autonomous", "makespan", average, 1)
    manual = run_loop("manual", "max_workload", average, 2)
    # eq. 12: the least largest workload, at a longer plan than the makespan optimum's (825 s on this problem)
    assert workload["planned_max_workload"] < makespan["planned_max_workload"]
    assert makespan["assembly_time"] < workload["assembly_time"]
    assert manual["assembly_time"] <= workload["assembly_time"]  # the persona's allocation (seed 2) is as fast


def test_a_participant_faster_than_planned_shortens_its_own_allocation_most(average):
    gain = {c: run_loop(c, "max_workload", average, 2)["assembly_time"]
            - run_loop(c, "max_workload", average, 2, PERSONA_PACE)["assembly_time"] for c in ("manual", "autonomous")}
    assert gain["manual"] > gain["autonomous"] > 0
