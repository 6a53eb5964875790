"""The lab study's procedure and questionnaires as data: the shipped study files load, designs balance the
conditions, the papers' texts are the papers', and bad files get errors that say where."""
from __future__ import annotations

import itertools
from collections import Counter
from pathlib import Path

import pytest

from deploy.studies import procedure as P
from deploy.studies import questionnaires as Q

REPO = Path(__file__).resolve().parents[2]
PAPERS = REPO.parent / "shared" / "papers"
STUDIES = ["lab-study-000.toml", "lab-study-001.toml", "lab-study-001-preferences.toml", "lab-study-004.toml"]


@pytest.mark.parametrize("name", STUDIES)
def test_the_shipped_study_files_load_and_plan(name):
    proc = P.load_procedure(REPO / "deploy" / name)
    steps = P.plan(proc, P.order_for(proc.design, proc.study.seed, 0))
    assert steps[0].step.__class__ is P.Consent
    assert len({s.key for s in steps}) == len(steps)


def test_designs_balance_their_conditions():
    perms = P.Design(kind="permutations", factor="pattern", conditions=("B", "C", "D"))
    six = [P.order_for(perms, 7, i) for i in range(6)]
    assert sorted(six) == sorted(itertools.permutations("BCD"))  # 000 IV.B: balance across the six modes
    between = P.Design(kind="between", factor="authority", conditions=("manual", "semi", "autonomous"))
    assert Counter(P.order_for(between, 1, i) for i in range(9)) == {(c,): 3 for c in between.conditions}
    for n in (3, 4):
        rows = P.latin_square(tuple("abcd"[:n]))
        for pos in range(n):  # each condition once in each position, over the square
            assert Counter(r[pos] for r in rows) == {c: len(rows) // n for c in "abcd"[:n]}
        pairs = Counter((r[i], r[i + 1]) for r in rows for i in range(n - 1))
        assert len(set(pairs.values())) == 1  # Williams: each condition follows each other equally often


def test_the_papers_texts_are_the_papers():
    qs = Q.load_questionnaires(REPO / "deploy" / "questionnaires.toml")
    text = "\n".join(p.read_text() for p in PAPERS.glob("0*.txt")) if PAPERS.exists() else ""
    t3 = qs["001-table3"]
    assert len(t3.items) == 21 and [i.id for i in t3.items if i.reverse] == ["q4", "q11", "q13"]
    assert t3.scale_labels == ("strongly disagree", "weakly disagree", "neutral", "weakly agree", "strongly agree")
    assert len(qs["004-post-trial"].items) == 7
    for q in qs.values():
        for it in q.items:
            if not (it.placeholder or q.placeholder) and text:
                # the paper prints "(reverse scale)" before the full stop of a reverse-scored item
                assert it.text.rstrip(".").replace("’", "'") in text.replace("’", "'"), (q.id, it.id)
    # the instruments 000 only names are marked placeholders, and a participant sees the mark
    assert qs["000-muir-trust"].placeholder and all(i.placeholder for i in qs["000-closing"].items if i.id == "ueqs")
    assert Q.shown_text("x", True).startswith(Q.PLACEHOLDER_MARK)


def test_answers_are_checked_and_reverse_scored():
    t3 = Q.load_questionnaires(REPO / "deploy" / "questionnaires.toml")["001-table3"]
    assert Q.check_answer(t3, "q4", 2) == "2" and Q.scored(t3, "q4", "2") == 4.0 and Q.scored(t3, "q1", "2") == 2.0
    for bad in (0, 6, "3", 2.5, True):
        with pytest.raises(Q.QuestionnaireError, match="whole number 1-5"):
            Q.check_answer(t3, "q1", bad)
    with pytest.raises(Q.QuestionnaireError, match="no item 'q99'"):
        Q.check_answer(t3, "q99", 3)
    assert Q.missing(t3, {"q1": "3"})[:2] == ["q2", "q3"]


@pytest.mark.parametrize("edit, why", [
    ('kind = "between"', "kind"),
    ('questionnaire = "001-table3"', "asks questionnaire 'nope'"),
    ('team = "deploy/fetchbuild-nominal.toml"', "no team file"),
])
def test_bad_study_files_say_where(tmp_path, edit, why):
    text = (REPO / "deploy" / "lab-study-001-preferences.toml").read_text()
    repl = {"kind": 'kind = "sometimes"', "asks": 'questionnaire = "nope"', "no team file": 'team = "nowhere.toml"'}
    key = next(k for k in repl if why.startswith(k))
    text = text.replace('kind = "latin-square"' if key == "kind" else edit, repl[key], 1)
    f = tmp_path / "s.toml"
    f.write_text(text)
    with pytest.raises(P.ProcedureError, match=why.split(" ")[0] if key == "kind" else why):
        P.load_procedure(f)


def test_bad_questionnaires_say_which_item():
    with pytest.raises(Q.QuestionnaireError, match="item 'a': only Likert items are reverse-scored"):
        Q.parse_questionnaires([{"id": "x", "title": "X", "items": [{"id": "a", "text": "A", "kind": "text",
                                                                       "reverse": True}]}], "here")
    with pytest.raises(Q.QuestionnaireError, match="questionnaire 'x'"):
        Q.parse_questionnaires([{"id": "x", "title": "X", "items": [{"id": "a", "txt": "A"}]}], "here")


@pytest.mark.parametrize("name", STUDIES)
def test_the_shipped_sessions_make_teams_the_launcher_takes(tmp_path, name):
    """Each session step of each shipped study, in each condition, as a person and as a dry run: a team the
    launcher accepts (tablet on the wall clock, the condition set), or a clear refusal (the pilot team)."""
    from deploy.lab.sessions import team_for
    from deploy.run.launcher import Launcher
    from deploy.studies.lab import LabStudy
    from deploy.studies.labdb import LabError

    study = LabStudy(tmp_path / "s", REPO / "deploy" / name)
    for order in P.orders(study.proc.design)[:2]:
        for s in P.plan(study.proc, order):
            if not isinstance(s.step, P.Session):
                continue
            for simulated in (False, True):
                try:
                    team, clock = team_for(study, s.step, s.condition, "127.0.0.1", simulated)
                except LabError as e:
                    assert name == "lab-study-004.toml" and not simulated and "no tablet page" in str(e)
                    continue
                Launcher(team, tmp_path / "run", clock=clock, progress=False)
                key = study.proc.design.factor
                assert team.scenario_params[key] == s.condition
                kinds = {p.name: p.kind for p in team.peers}
                assert (kinds[s.step.participant] == "tablet") != simulated
