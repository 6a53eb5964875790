"""The simulated participant's decisions and their time (agents/fetchbuild/deciding.py), and its memory for the
SAGAT probe (agents/fetchbuild/memory.py): counts of operations, the models' formulas, and that a persona's
timing changes no allocation."""
from __future__ import annotations

import math
import random

import msgspec
import pytest

from agents.fetchbuild import deciding as D
from agents.fetchbuild.memory import Memory, answers
from agents.fetchbuild.persona import PARAMETERS, FetchBuildPersona, fetchbuild_persona
from deploy.team.paths import FETCHBUILD_PERSONAS
from planner.engine import read_problem

from .conftest import REPO

PROBLEM = read_problem(REPO / "deploy" / "problems" / "fetchbuild.json")
ITEMS = [(t.id, t.kind, {m: d.expected for m, d in t.durations.items()}) for t in PROBLEM.subtasks]
MEMBERS = ["subject", "robot", "assistant"]


def exact(**kw) -> FetchBuildPersona:
    """The average persona with every operation taking exactly its mean."""
    return fetchbuild_persona("average", {"decision_cv": 0.0, **kw}, FETCHBUILD_PERSONAS)


def test_manual_decides_every_subtask_semi_only_its_own():
    p = exact()
    assign, ops = D.manual(ITEMS, MEMBERS, "subject", p, random.Random(1))
    assert set(assign) == {t.id for t in PROBLEM.subtasks}
    assert all(m in dict((i, d) for i, _, d in ITEMS)[s] for s, m in assign.items())  # capable members only
    c = ops.counts()
    assert c["decisions"] == 16 and c["written"] == 16 and c["cells_read"] == sum(len(d) for _, _, d in ITEMS)
    picks, sops = D.semi(ITEMS, "subject", p, random.Random(1))
    assert picks and set(picks.values()) == {"subject"}
    s = sops.counts()
    assert s["written"] == len(picks) and s["decisions"] == len(picks) + 1 and s["cells_read"] == 16
    assert D.preference(p).counts() == {"cells_read": 0, "decisions": 1, "options_weighed": 0, "written": 0}


def test_a_decisions_time_is_preparation_hick_hyman_weighing_and_writing():
    p = exact()
    one = D.Deciding(0, [D.Decision(True, 3, 3, True)])
    want = p.prepare_s + p.choice_bit_s * math.log2(4) + 3 * p.weigh_s + p.write_s
    assert D.decision_seconds(one, p, random.Random(0)) == pytest.approx(want)
    assert D.decision_seconds(D.Deciding(10, []), p, random.Random(0)) == pytest.approx(10 * p.read_s)
    assert p.prepare_s == 1.35 and p.choice_bit_s == 0.15  # the keystroke-level model's M; the MHP's Hick constant
    # manual takes longer than semi because it asks more decisions, with more options, of the same operations
    _, m_ops = D.manual(ITEMS, MEMBERS, "subject", p, random.Random(1))
    _, s_ops = D.semi(ITEMS, "subject", p, random.Random(1))
    assert D.decision_seconds(m_ops, p, random.Random(0)) > 2 * D.decision_seconds(s_ops, p, random.Random(0))


def test_timing_a_persona_differently_changes_no_allocation():
    slow, quick = exact(weigh_s=6.0, write_s=5.0), exact(weigh_s=0.1, write_s=0.1)
    a, ops_a = D.manual(ITEMS, MEMBERS, "subject", slow, random.Random(7))
    b, ops_b = D.manual(ITEMS, MEMBERS, "subject", quick, random.Random(7))
    assert a == b and ops_a == ops_b
    assert D.decision_seconds(ops_a, slow, random.Random(0)) > D.decision_seconds(ops_b, quick, random.Random(0))


def test_rotating_weighs_nothing_and_gives_out_work_in_turn():
    p = exact(manual_strategy="rotate")
    assign, ops = D.manual(ITEMS, MEMBERS, "subject", p, random.Random(1))
    assert set(assign) == {t.id for t in PROBLEM.subtasks}
    assert ops.counts() == {"cells_read": 0, "decisions": 1, "options_weighed": 0, "written": 16}
    assert {m for s, m in assign.items() if s.startswith("build")} == {"subject", "assistant"}  # the robot only fetches


def test_the_persona_has_no_outcome_and_every_field_an_entry():
    names = {f.name for f in msgspec.structs.fields(FetchBuildPersona)}
    assert names == set(PARAMETERS)
    assert not names & {"manual_decision_s", "semi_decision_s", "autonomy_recall_drop", "recall"}  # issue 18


# --- memory ---------------------------------------------------------------------------------------------------
def test_act_r_base_level_activation_and_retrieval():
    m = Memory(decay=0.5, threshold=-2.5, noise=0.4)
    f = ("start", "fetch2", "robot")
    m.present(f, 0.0, 0.0)
    assert m.activation(f, 100.0) == pytest.approx(math.log(100.0 ** -0.5))
    assert m.p_recall(f, 100.0) == pytest.approx(1 / (1 + math.exp(-(math.log(0.1) + 2.5) / 0.4)))
    assert m.p_recall(f, 10.0) > m.p_recall(f, 100.0) > m.p_recall(f, 1000.0)  # it fades
    m.present(f, 90.0)
    assert m.activation(f, 100.0) == pytest.approx(math.log(100.0 ** -0.5 + 10.0 ** -0.5))  # seen again: stronger
    assert m.p_recall(("finish", "fetch2", "robot"), 100.0) == 0.0  # never seen
    known = ("plan", "build2", "subject")
    m.know(known)
    assert m.p_recall(known, 1e6) == 1.0  # what it decided itself it knows


def test_the_sagat_answers_follow_from_what_is_recalled():
    m = Memory(decay=0.0, threshold=-2.5, noise=0.1)  # no decay: everything seen is recalled
    m.know(("start", "fetch1", "subject"), 10.0)
    m.know(("finish", "fetch1", "subject"), 60.0)
    m.know(("start", "build1", "subject"), 61.0)
    m.present(("start", "fetch5", "robot"), 10.0, 10.0)  # seen starting; its finish not seen
    m.present(("start", "fetch6", "robot"), 130.0, 130.0)  # a later start: fetch5 is done by then
    m.present(("plan", "fetch7", "robot"), 5.0)
    m.present(("plan", "build5", "assistant"), 5.0)
    m.know(("plan", "build6", "subject"))
    got = answers(m, 200.0, MEMBERS, "subject", "robot", random.Random(0))
    assert got[1] == {"subject": {"build1"}, "robot": {"fetch6"}, "assistant": set()}
    assert got[9]["subject"] == {"fetch1"} and got[9]["robot"] == {"fetch5"}
    assert got[5]["subject"] == {"fetch1"} and got[5]["robot"] == {"fetch5"}
    assert got[13] == {"subject": {"build6"}, "robot": {"fetch7"}, "assistant": {"build5"}}
    assert "fetch7" not in got[17]["robot"] and got[17]["robot"] == set()  # without the robot: shared out
    forgetful = Memory(decay=0.5, threshold=5.0, noise=0.1)  # recalls nothing it only saw
    forgetful.present(("start", "fetch5", "robot"), 10.0, 10.0)
    forgetful.know(("plan", "build6", "subject"))
    got = answers(forgetful, 200.0, MEMBERS, "subject", "robot", random.Random(0))
    assert got[1]["robot"] == set() and got[13]["subject"] == {"build6"}
