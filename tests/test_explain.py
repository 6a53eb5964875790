"""Where every parameter comes from (deploy/studies/explain.py, issue 18): every field of every persona and planner
constant has an entry (meaning, source, where) next to its definition, a field without one is found, and the
study command, each study's summary.json and the manual's parameter page show them with their values."""
from __future__ import annotations

import json
import subprocess
import sys

import msgspec

from deploy.studies import explain as ex
from deploy.studies import param_tables as pt

from .conftest import REPO

CLASSES = ("agents.fetchbuild.persona.FetchBuildPersona", "agents.kitting.persona.KittingPersona",
           "planner.fetchbuild.settings.FetchBuildPlannerSettings", "planner.kitting.peer.PlannerSettings",
           "planner.kitting.planner.PlannerParams", "planner.kitting.belief.BeliefParams",
           "planner.kitting.allocation.AllocationParams", "planner.kitting.scheduling.ScheduleParams",
           "protocols.kitting.KittingTiming", "deploy.studies.fetchbuild.StudyFile")


def test_every_field_of_every_persona_and_planner_constant_has_an_entry():
    assert pt.check() == []
    assert set(CLASSES) <= set(pt.tables())
    for path in CLASSES:
        assert set(pt.fields(pt.resolve(path))) == set(pt.tables()[path]), path


def test_a_field_without_an_entry_is_found(monkeypatch):
    class Persona(msgspec.Struct):
        pace: float = 0.5
        new_knob: float = 1.0

    monkeypatch.setattr(pt, "tables", lambda: {"tests.test_explain.Persona": {
        "pace": ("where in [lb, ub]", "choice", "ours"), "gone": ("a removed field", "paper", "003"),
        "new_knob": ("a knob", "guess", "nowhere")}})
    monkeypatch.setattr(pt, "resolve", lambda path: Persona)
    problems = pt.check()
    assert any("gone: an entry for a field that does not exist" in p for p in problems)
    assert any("new_knob: source 'guess'" in p for p in problems)
    monkeypatch.setattr(pt, "tables", lambda: {"tests.test_explain.Persona": {"pace": ("m", "choice", "w")}})
    assert pt.check() == ["tests.test_explain.Persona.new_knob: no entry (what it means and where it comes from)"]


def test_the_explain_flag_lists_every_parameter_with_its_value_and_source():
    for study, of in (("fetchbuild-study.toml", "agents.fetchbuild.persona.FetchBuildPersona"),
                      ("kitting-study.toml", "agents.kitting.persona.KittingPersona")):
        r = subprocess.run([sys.executable, "-m", "deploy.cli", "study", str(REPO / "deploy" / study), "--explain",
                            "json"], cwd=REPO, capture_output=True, text=True, timeout=120)
        assert r.returncode == 0, r.stderr[-2000:]
        sections = json.loads(r.stdout)
        personas = next(s for s in sections if s["of"] == of)
        assert {row["parameter"] for row in personas["rows"]} == set(pt.tables()[of])
        for s in sections:
            for row in s["rows"]:
                assert row["source"] in pt.SOURCES and row["meaning"] and row["where"], (s["of"], row)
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


def test_the_manual_parameter_page_is_the_generated_one():
    from deploy import docs_pages

    page = REPO / "docs" / "reference" / "parameters.md"
    assert page.read_text() == docs_pages.parameters_page(), (
        f"docs/reference/parameters.md is stale: run `{docs_pages.COMMAND}` (or make docs)")
