"""The SA score of 001 section 3.1.3 (eqs. 1-2) and the truth of the SAGAT questions."""
from __future__ import annotations

from protocols.sagat import agent_score, paper_label, sa_score, team_score, truth


def test_worked_example_of_section_3_1_3_scores_6():
    correct = {"subject": {"Fetch B", "Build C1"}, "assistant": {"Fetch C1", "Build A"}, "robot": set()}
    response = {"subject": {"Fetch B", "Build A"}, "assistant": {"Fetch C1", "Build D", "Build G"},
                "robot": {"Fetch E"}}
    assert agent_score(response["subject"], correct["subject"]) == 2
    assert agent_score(response["assistant"], correct["assistant"]) == 3
    assert agent_score(response["robot"], correct["robot"]) == 1
    assert team_score(response, correct) == 6
    total, per = sa_score({1: response}, {1: correct})
    assert total == 6 and per == {1: 6}


def test_perfect_answers_score_zero_and_missing_answers_count_every_task():
    correct = {"subject": {"Fetch B"}, "robot": {"Fetch E", "Fetch F"}}
    assert team_score(correct, correct) == 0
    assert sa_score({}, {1: correct})[0] == 3


def test_truth_at_the_freeze_time():
    record = [
        {"subtask": "fetch2", "member": "subject", "start": 0, "finish": 60},
        {"subtask": "build2", "member": "subject", "start": 60, "finish": None},  # running
        {"subtask": "fetch6", "member": "assistant", "start": 0, "finish": 65},
        {"subtask": "build6", "member": "assistant", "start": 70, "finish": 190},
        {"subtask": "fetch3", "member": "robot", "start": 10, "finish": 140},
        {"subtask": "fetch7", "member": "robot", "start": 250, "finish": 370},  # after the freeze
    ]
    planned = {"fetch2": "subject", "build2": "subject", "fetch6": "assistant", "build6": "assistant",
               "fetch3": "robot", "build3": "assistant", "fetch7": "robot", "build7": "subject"}
    t = truth(record, planned, 200.0, ["subject", "assistant", "robot"],
              without_robot={"fetch7": "assistant", "build3": "assistant", "build7": "subject"})
    assert t[1] == {"subject": {"build2"}, "assistant": set(), "robot": set()}
    assert t[5] == {"subject": {"fetch2"}, "assistant": {"build6"}, "robot": {"fetch3"}}
    assert t[9] == {"subject": {"fetch2"}, "assistant": {"fetch6", "build6"}, "robot": {"fetch3"}}
    assert t[13] == {"subject": {"build7"}, "assistant": {"build3"}, "robot": {"fetch7"}}
    assert t[17] == {"subject": {"build7"}, "assistant": {"fetch7", "build3"}, "robot": set()}
    assert 17 not in truth(record, planned, 200.0, ["subject"])


def test_paper_labels():
    assert paper_label("fetch2") == "Fetch B" and paper_label("build4") == "Build C2"
    assert paper_label("other") == "other"
