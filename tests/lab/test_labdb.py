"""The study's own database: pseudonymous participants, every answer committed as given, a reload's view the
same, withdrawal deleting a participant from every table and recording, and the export's tidy tables (reverse
scoring applied, SAGAT answers scored per 001 eqs. 1-2, people and simulated participants apart)."""
from __future__ import annotations

import json
import shutil
import sqlite3
from pathlib import Path

import pandas as pd
import pytest
from click.testing import CliRunner

from deploy.cli import main
from deploy.studies.lab import LabStudy
from deploy.studies.labdb import LabError
from deploy.studies.procedure import sheet_text

from ..conftest import run_team

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
STUDY = HERE / "lab-test.toml"


def walk_to(study: LabStudy, pid: str, kind: str) -> dict:
    """Answer every step before the first of ``kind`` (consent yes, every item 4)."""
    v = study.view(pid)
    while v["kind"] != kind:
        if v["kind"] == "consent":
            study.answer(pid, v["key"], "agree", "yes")
        for it in v.get("items", []):
            study.answer(pid, v["key"], it["id"], 4 if it["kind"] == "likert" else "fine")
        v = study.advance(pid, v["key"])
    return v


def every_value(db: Path) -> str:
    con = sqlite3.connect(db)
    try:
        tables = [r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type = 'table'")]
        return json.dumps({t: con.execute(f"SELECT * FROM {t}").fetchall() for t in tables}, default=str)
    finally:
        con.close()


def test_no_identifying_field_exists(tmp_path):
    study = LabStudy(tmp_path / "s", STUDY)
    con = sqlite3.connect(study.db.path)
    cols = {c[1] for t, in con.execute("SELECT name FROM sqlite_master WHERE type = 'table'")
            for c in con.execute(f"PRAGMA table_info({t})")}
    con.close()
    assert not cols & {"name", "email", "e_mail", "phone", "address", "birth", "birthday", "first_name", "surname"}
    assert [study.enrol(), study.enrol(), study.enrol(simulated=True)] == ["P001", "P002", "S003"]


def test_answers_are_committed_as_given_and_a_reload_sees_them(tmp_path):
    study = LabStudy(tmp_path / "s", STUDY)
    pid = study.enrol()
    v = study.view(pid)
    with pytest.raises(LabError, match="tick whether you agree"):
        study.advance(pid, v["key"])
    study.answer(pid, "consent", "agree", "yes")
    v = study.advance(pid, "consent")
    assert v["key"] == "before" and v["items"][0]["text"].startswith("[placeholder]")
    study.answer(pid, "before", "robots", 5)
    # another connection (a console that restarted) sees it at once
    con = sqlite3.connect(study.db.path)
    assert con.execute("SELECT value FROM answers WHERE participant = ? AND item = 'robots'", (pid,)).fetchone() == ("5",)
    con.close()
    again = LabStudy(tmp_path / "s")
    assert again.view(pid)["key"] == "before" and again.view(pid)["answers"] == {"robots": "5"}
    with pytest.raises(LabError, match="unsure not answered"):
        again.advance(pid, "before")
    with pytest.raises(LabError, match="on step 'before', not 'consent'"):
        again.answer(pid, "consent", "agree", "no")
    with pytest.raises(LabError, match="whole number 1-5"):
        again.answer(pid, "before", "unsure", 7)


def test_declining_consent_ends_the_procedure(tmp_path):
    study = LabStudy(tmp_path / "s", STUDY)
    pid = study.enrol()
    study.answer(pid, "consent", "agree", "no")
    assert study.advance(pid, "consent")["kind"] == "done" and study.db.participant(pid)["status"] == "declined"


def test_login_codes_expire_and_are_stored_hashed(tmp_path):
    study = LabStudy(tmp_path / "s", STUDY)
    pid = study.enrol()
    code = study.db.new_code(pid, minutes=5)
    assert study.db.code_owner(code) == pid and study.db.code_owner(code.lower().replace("-", "")) == pid
    assert code.replace("-", "") not in every_value(study.db.path)
    old = study.db.new_code(pid, minutes=-1)
    with pytest.raises(LabError, match="expired"):
        study.db.code_owner(old)
    with pytest.raises(LabError, match="unknown code"):
        study.db.code_owner(code)  # replaced by the newer one


@pytest.fixture(scope="module")
def sagat_run(tmp_path_factory):
    """One fetch/build session with a simulated participant answering the SAGAT probe (lockstep, nominal)."""
    out = tmp_path_factory.mktemp("fb") / "run"
    text = (REPO / "deploy" / "fetchbuild-nominal.toml").read_text().replace("# sagat_at = 200.0", "sagat_at = 150.0")
    team = out.parent / "team.toml"
    team.write_text(text)
    res = run_team(team, out)
    assert res.outcome == "completed", res.reason
    return out


def add_session(study: LabStudy, pid: str, run: Path, planner_truth: bool = True) -> str:
    key = next(s.key for s in study.plan(pid) if s.step.__class__.__name__ == "Session")
    folder = study.sessions_dir / f"{pid}-{key}-1"
    shutil.copytree(run, folder)
    summary = json.loads((folder / "summary.json").read_text())
    if not planner_truth:  # as a session concluded after the probe: the planner did not score it
        summary.pop("sagat", None)
        (folder / "summary.json").write_text(json.dumps(summary))
    sid = study.db.session_started(pid, key, study.db.participant(pid)["conditions"][0], folder)
    study.db.session_ended(sid, "ended", summary["outcome"], summary)
    return sid


def test_export_tables_and_withdrawal(tmp_path, sagat_run):
    study = LabStudy(tmp_path / "s", STUDY)
    people = [study.enrol(), study.enrol(), study.enrol(simulated=True)]
    for pid in people:
        walk_to(study, pid, "session")
    add_session(study, people[0], sagat_run, planner_truth=True)
    add_session(study, people[1], sagat_run, planner_truth=False)
    res = CliRunner().invoke(main, ["export", str(study.folder), "--format", "parquet"])
    assert res.exit_code == 0, res.output
    t = {n: pd.read_parquet(study.folder / "export" / f"{n}.parquet") for n in
         ("participants", "sessions", "items", "scales", "sagat", "sa_scores")}
    assert list(t["participants"]["simulated"]) == [False, False, True]
    items = t["items"][t["items"]["participant"] == "P001"].set_index("item")
    assert items.loc["unsure", "value"] == "4" and items.loc["unsure", "score"] == 2.0  # reversed: 6 - 4
    assert items.loc["robots", "score"] == 4.0 and bool(items.loc["robots", "placeholder"])
    fam = t["scales"][(t["scales"]["participant"] == "P001") & (t["scales"]["scale"] == "familiarity")]
    assert fam["score"].tolist() == [3.0]
    # eqs. 1-2: the planner's score where it scored the probe; from the recording the same for 1, 5, 9, 13
    summary = json.loads((sagat_run / "summary.json").read_text())["sagat"]
    sa = t["sa_scores"].set_index(["participant", "question"])["score"]
    assert sa[("P001", "total")] == summary["score"]
    for q in ("1", "5", "9", "13"):
        assert sa[("P001", q)] == sa[("P002", q)] == summary["per_question"][q]
    assert pd.isna(sa[("P002", "17")]) and pd.isna(sa[("P002", "total")])
    assert sa[("P001", "fig3")] == sa[("P002", "fig3")] == sum(summary["per_question"][q] for q in ("1", "5", "9", "13"))
    assert set(t["sagat"][t["sagat"]["participant"] == "P002"]["scored_by"]) == {"recording"}
    page = (study.folder / "export" / "summary.html").read_text()
    assert "SA score" in page and "people" in page and "simulated" in page  # apart, never pooled
    # CSV too, with the same rows
    assert CliRunner().invoke(main, ["export", str(study.folder)]).exit_code == 0
    assert len(pd.read_csv(study.folder / "export" / "items.csv")) == len(t["items"])

    # withdrawal: every row and every recording of P002 goes
    folders = [Path(s["folder"]) for s in study.db.sessions("P002")]
    assert folders and all(f.is_dir() for f in folders)
    study.db.withdraw("P002")
    assert "P002" not in every_value(study.db.path) and not any(f.exists() for f in folders)
    assert b"P002" not in study.db.path.read_bytes()  # vacuumed: not in the file's free pages either
    assert "P001" in every_value(study.db.path)
    with pytest.raises(LabError, match="no participant 'P002'"):
        study.view("P002")


def test_a_dry_run_answers_only_what_a_persona_models(tmp_path):
    """A simulated participant through the whole procedure: its session runs with the team's simulated member
    (lockstep), which answers the SAGAT probe from memory; consent and questionnaires are left empty, marked."""
    from deploy.lab.sessions import Sessions, dry_run

    study = LabStudy(tmp_path / "s", STUDY)
    sim = study.enrol(simulated=True)
    dry_run(study, Sessions(study), sim)
    assert study.db.participant(sim)["status"] == "done"
    t = {n: tables_of(study)[n] for n in ("items", "sagat", "sa_scores", "sagat_ratings", "sessions")}
    assert t["items"]["value"].isna().all() and set(t["items"]["note"]) == {"not simulated: the persona has no "
                                                                           "model for this answer"}
    assert len(t["items"]) == 3 + 21  # every item of both questionnaires, none invented
    assert set(t["sagat"]["scored_by"]) == {"planner"}  # it played on: the planner scored all five questions
    assert not t["sa_scores"]["score"].isna().any()
    assert t["sagat_ratings"]["value"].isna().all() and t["sagat_ratings"]["note"].str.startswith("not simulated").all()
    assert list(t["sessions"]["simulated"]) == [True] and t["sessions"]["figure_assembly_time"].notna().all()


def tables_of(study):
    from deploy.studies.lab_export import tables

    return tables(study)


def test_a_memorisation_holds_its_sheet_for_its_time(tmp_path):
    """000 IV.B: the sheet is shown for 45 s; the step is not left before, and the condition names the sheet."""
    study = LabStudy(tmp_path / "s", REPO / "deploy" / "lab-study-000.toml")
    pid = study.enrol()
    v = walk_to(study, pid, "memorise")
    assert v["sheet"] == "Pattern A1" and v["seconds"] == 45 and 44 <= v["left"] <= 45
    with pytest.raises(LabError, match="not over yet"):
        study.advance(pid, v["key"])
    later = next(s for s in study.plan(pid) if s.key == "task1-sheet")
    assert sheet_text(later.step, later.condition) == f"Pattern {later.condition}1" and later.condition in "BCD"
