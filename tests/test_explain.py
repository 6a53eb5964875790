"""Where every parameter comes from (deploy/explain.py, issue 18): every field of every persona and planner
constant has an entry (meaning, source, where) next to its definition, a field without one is found, and the
study command, each study's summary.json and the README show them with their values."""
from __future__ import annotations

import json
import subprocess
import sys

import msgspec

from deploy import explain as ex

from .conftest import REPO

CLASSES = ("agents.fetchbuild.persona.FetchBuildPersona", "agents.kitting.persona.KittingPersona",
           "planner.fetchbuild.settings.FetchBuildPlannerSettings", "planner.kitting.peer.PlannerSettings",
           "planner.kitting.planner.PlannerParams", "planner.kitting.belief.BeliefParams",
           "planner.kitting.allocation.AllocationParams", "planner.kitting.scheduling.ScheduleParams",
           "protocols.kitting.KittingTiming", "deploy.fetchbuild_study.StudyFile")


def test_every_field_of_every_persona_and_planner_constant_has_an_entry():
    assert ex.check() == []
    assert set(CLASSES) <= set(ex.tables())
    for path in CLASSES:
        assert set(ex.fields(ex.resolve(path))) == set(ex.tables()[path]), path


def test_a_field_without_an_entry_is_found(monkeypatch):
    class Persona(msgspec.Struct):
        pace: float = 0.5
        new_knob: float = 1.0

    monkeypatch.setattr(ex, "tables", lambda: {"tests.test_explain.Persona": {
        "pace": ("where in [lb, ub]", "choice", "ours"), "gone": ("a removed field", "paper", "003"),
        "new_knob": ("a knob", "guess", "nowhere")}})
    monkeypatch.setattr(ex, "resolve", lambda path: Persona)
    problems = ex.check()
    assert any("gone: an entry for a field that does not exist" in p for p in problems)
    assert any("new_knob: source 'guess'" in p for p in problems)
    monkeypatch.setattr(ex, "tables", lambda: {"tests.test_explain.Persona": {"pace": ("m", "choice", "w")}})
    assert ex.check() == ["tests.test_explain.Persona.new_knob: no entry (what it means and where it comes from)"]


def test_the_explain_flag_lists_every_parameter_with_its_value_and_source():
    for study, of in (("fetchbuild-study.toml", "agents.fetchbuild.persona.FetchBuildPersona"),
                      ("kitting-study.toml", "agents.kitting.persona.KittingPersona")):
        r = subprocess.run([sys.executable, "-m", "deploy.cli", "study", str(REPO / "deploy" / study), "--explain",
                            "json"], cwd=REPO, capture_output=True, text=True, timeout=120)
        assert r.returncode == 0, r.stderr[-2000:]
        sections = json.loads(r.stdout)
        personas = next(s for s in sections if s["of"] == of)
        assert {row["parameter"] for row in personas["rows"]} == set(ex.tables()[of])
        for s in sections:
            for row in s["rows"]:
                assert row["source"] in ex.SOURCES and row["meaning"] and row["where"], (s["of"], row)
                assert ("value" in row) != ("values" in row)
    fb = {s["of"]: s for s in ex.explain(REPO / "deploy" / "fetchbuild-study.toml")}
    rows = {r["parameter"]: r for r in fb["agents.fetchbuild.persona.FetchBuildPersona"]["rows"]}
    assert rows["prepare_s"]["values"]["average"] == 1.35 and rows["prepare_s"]["source"] == "literature"
    assert set(rows["weigh_s"]["values"]) == {"average", "fetcher", "planner-minded", "slow-builder", "confederate"}
    planner = {r["parameter"]: r for r in fb["planner.fetchbuild.settings.FetchBuildPlannerSettings"]["rows"]}
    assert planner["sagat_at"]["value"] == 200.0 and planner["sagat_at"]["source"] == "paper"
    r = subprocess.run([sys.executable, "-m", "deploy.cli", "study", str(REPO / "deploy" / "fetchbuild-study.toml"),
                        "--explain"], cwd=REPO, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and "weigh_s" in r.stdout and "Card, Moran" in r.stdout


def test_the_readme_table_is_the_generated_one():
    text = (REPO / "README.md").read_text()
    assert ex.README_BEGIN in text and ex.README_END in text
    table = text.split(ex.README_BEGIN, 1)[1].split(ex.README_END, 1)[0].strip()
    assert table == ex.readme_tables().strip(), "README's parameter table is stale: python -m deploy.explain --readme"
