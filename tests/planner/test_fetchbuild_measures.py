"""The measures of 003 (assembly, rescheduling and idle time, FIWA, utilization) on hand-made records."""
from __future__ import annotations

import pytest

from planner.engine import read_problem
from planner.fetchbuild.measures import (assembly_time, fiwa, idle_time, replanning, rescheduling_time,
                                         station_overlaps, utilization, window_violations)
from tests.conftest import REPO

RECORD = [
    {"subtask": "fetch1", "member": "subject", "start": 10, "finish": 70},
    {"subtask": "build1", "member": "subject", "start": 70, "finish": 200},
    {"subtask": "fetch2", "member": "robot", "start": 70, "finish": 190},
    {"subtask": "build2", "member": "assistant", "start": 190, "finish": 370},
    {"subtask": "fetch3", "member": "assistant", "start": 10, "finish": 80},
    {"subtask": "build3", "member": "subject", "start": 200, "finish": 350},
    {"subtask": "fetch4", "member": "subject", "start": 350, "finish": 410},
]


def test_assembly_idle_and_utilization():
    assert assembly_time(RECORD) == 400
    idle = idle_time(RECORD, ["subject", "robot", "assistant"])
    assert idle == {"subject": 0.0, "robot": 280.0, "assistant": 400 - 70 - 180}
    u = utilization(RECORD, ["subject", "robot", "assistant"])
    assert u["subject"] == 1.0 and u["robot"] == pytest.approx(120 / 400)
    assert assembly_time([]) == 0.0


def test_rescheduling_time_is_the_simulated_time_to_the_first_schedule():
    assert rescheduling_time(1.0, 301.0) == 300.0  # asked at 1 s, the schedule in force at 301 s
    assert rescheduling_time(1.0, 1.0) == 0.0  # the robot alone: its computing takes no simulated time
    assert rescheduling_time(5.0, 4.0) == 0.0


def test_replanning_is_reported_apart():
    got = replanning([{"moved": ["fetch2"]}, {"moved": []}, {}], [0.5, 0.25, 0.25])
    assert got == {"count": 3, "subtasks_moved": 1, "planner_seconds": 1.0}
    assert replanning([]) == {"count": 0, "subtasks_moved": 0, "planner_seconds": 0.0}


def test_fiwa_definition_1_on_a_hand_made_allocation():
    prec = [("fetch1", "build1"), ("fetch2", "build2"), ("fetch3", "build3"), ("build3", "fetch4")]
    got = fiwa(RECORD, prec, ["subject", "robot", "assistant"])
    # subject: fetch1 has no predecessor (1), pair fetch1-build1 (1), pair build3-fetch4 (1)
    # robot: fetch2 has no predecessor (1); assistant: fetch3 has no predecessor (1)
    assert got == {"subject": 3, "robot": 1, "assistant": 1}
    # a subtask whose predecessor is not in the allocation (a kit fetched before the session) is independent
    assert fiwa({"build1": "subject"}, prec) == {"subject": 1}


def test_fiwa_on_the_team_problem():
    p = read_problem(REPO / "deploy" / "problems" / "fetchbuild.json")
    everything_to_subject = {t.id: "subject" for t in p.subtasks if "subject" in t.durations}
    # 7 fetches without a predecessor (fetch4 waits for build3) + 9 precedence pairs
    assert fiwa(everything_to_subject, p.precedence) == {"subject": 16}


def test_station_and_window_checks():
    res = {"fetch1": "station1", "fetch2": "station1", "fetch3": "station1", "fetch4": "station1"}
    assert station_overlaps(RECORD, res) == ["station1: fetch1 (subject) and fetch3 (assistant)",
                                             "station1: fetch3 (assistant) and fetch2 (robot)"]
    wins = [{"from_start": "fetch2", "to_finish": "build2", "max": 250}]
    assert window_violations(RECORD, wins) == ["build2 finished 300 s after fetch2 started (> 250)"]
