"""The run and study reports as a reader opens them: rendered in the real browser (Chromium), every
figure loaded, the team's member names, the measures, the last placement on the board timeline, the
findings table; and the figures without overlapping text."""
from __future__ import annotations

import io
import json
import shutil
import sqlite3
from pathlib import Path

import matplotlib.pyplot as plt
import pytest
from matplotlib.text import Text
from rich.console import Console

from deploy.studies.report import make_report
from deploy.reports.data import load_run, kitting_actual, spot_label
from deploy.studies.study import run_study
from tests.conftest import REPO, run_team


@pytest.fixture(scope="module")
def demo_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("report") / "demo"
    assert run_team(REPO / "deploy" / "demo.toml", out).outcome == "completed"
    return out


@pytest.fixture(scope="module")
def fetchbuild_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("report") / "fb"
    assert run_team(REPO / "deploy" / "fetchbuild-nominal.toml", out).outcome == "completed"
    return out


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    root = tmp_path_factory.mktemp("study")
    path = root / "study.toml"
    path.write_text(f'study = "kitting"\nteam = "{REPO / "deploy" / "demo.toml"}"\nparticipants = 2\nseed = 3\n'
                    'patterns = ["B", "D"]\njobs = 2\n[groups]\nlead = 1\nfollow = 1\n')
    out, summary = run_study(path, participants=None, seed=None, out=root / "out", jobs=None,
                             console=Console(file=io.StringIO(), width=120))
    return out, summary


def _images_loaded(page) -> list[str]:
    """The src of every <img> that did not load."""
    page.wait_for_load_state("load")
    return page.eval_on_selector_all("img", "els => els.filter(e => !(e.complete && e.naturalWidth > 0)).map(e => e.src)")


def _last_placement(db: Path) -> tuple[str, float]:
    """From the recording alone: the spot that was placed last and when."""
    con = sqlite3.connect(db)
    boards = [(t, json.loads(b)) for t, b in con.execute(
        "SELECT time, body FROM messages WHERE kind = 'task_board' ORDER BY time, sender, seq")]
    con.close()
    last, prev = None, None
    for t, b in boards:
        for i, st in enumerate(b["states"]):
            if st == "placed_correct" and (prev is None or prev[i] != st):
                last = (spot_label(i + 1), t)
        prev = b["states"]
    return last


def test_the_run_report_reads_as_a_page(demo_run, page):
    make_report(demo_run)
    page.goto((demo_run / "report.html").as_uri())
    assert _images_loaded(page) == []
    assert page.locator("img").count() == 3  # Gantt, board timeline, belief traces
    text = page.inner_text("body")
    assert "{" not in text and "real_time_factor" not in text  # no JSON, one realtime factor
    members = page.inner_text("#team table")
    for name in ("participant", "fetch", "planner", "recorder"):
        assert name in members
    measures = page.inner_text("#measures table")
    assert "Blocks placed by participant" in measures and "Blocks placed by fetch" in measures
    assert "Makespan" in measures and "ms" in measures
    spot, t = _last_placement(demo_run / "session.sqlite")
    last_row = page.locator("table.placements tbody tr").last
    cells = last_row.locator("td").all_text_contents()  # in a closed <details>: there, not shown
    assert cells[0] == f"{t:.1f}" and cells[1] == spot and cells[4] in ("participant", "fetch")
    assert f"The last placement: {spot} by {cells[4]} at {t:.1f} s" in text  # the board timeline's caption
    assert len(page.pdf()) > 10_000  # the page prints (the PDF export of a browser)
    assert (demo_run / "report.pdf").read_bytes()[:4] == b"%PDF"


def test_planned_and_actual_gantt_use_the_team_names(demo_run):
    rec = load_run(demo_run)
    planned = {e["member"] for e in rec.schedules[0][2]["entries"]}
    actual = {a["member"] for a in kitting_actual(rec)}
    assert planned == actual == {"participant", "fetch"}


def test_the_board_timeline_reaches_the_last_placement(demo_run):
    from deploy.reports import figures as F

    rec = load_run(demo_run)
    fig = F.board_timeline(rec, demo_run / "board-check.png")
    spot, t = _last_placement(demo_run / "session.sqlite")
    assert f"{spot} by" in fig.caption and rec.end_time >= t


def test_the_fetchbuild_report_has_the_measures_of_003_and_001(fetchbuild_run, page):
    make_report(fetchbuild_run)
    page.goto((fetchbuild_run / "report.html").as_uri())
    assert _images_loaded(page) == []
    measures = page.inner_text("#measures table")
    for what in ("Assembly time", "Rescheduling time", "FIWA", "Decision-making authority"):
        assert what in measures
    head = page.locator("#team table thead").inner_text()
    assert "idle time" in head and "utilization" in head and "FIWA" in head
    members = page.inner_text("#team table tbody")
    for name in ("subject", "assistant", "robot"):
        assert name in members


def test_a_folder_that_is_neither_run_nor_study_is_refused(tmp_path):
    with pytest.raises(FileNotFoundError, match="neither a run folder"):
        make_report(tmp_path)


def test_the_study_report_shows_findings_figures_design_and_sessions(study, page):
    out, summary = study
    assert (out / "report.html").exists()  # written at the end of the study
    page.goto((out / "report.html").as_uri())
    assert _images_loaded(page) == []
    rows = page.locator("table.findings tbody tr")
    assert rows.count() == len(summary["findings"])
    for i, f in enumerate(summary["findings"]):
        cells = rows.nth(i).locator("td").all_inner_texts()
        assert cells[0] == f["finding"] and cells[3] == ("yes" if f["holds"] else "no")
        assert cells[4] == ("—" if "emerged" not in f else cells[4])
    captions = page.inner_text("#figures")
    for n in range(10, 16):
        assert f"000 Fig. {n}" in captions
    design = page.inner_text("#design")
    assert "P01" in design and "P02" in design and "B → D" in design or "D → B" in design
    links = page.eval_on_selector_all("#sessions a", "els => els.map(e => e.getAttribute('href'))")
    assert len(links) == summary["sessions"] == 4
    for href in links:
        assert (out / href).exists()


def test_the_study_report_says_whether_a_finding_emerged(study, tmp_path, page):
    out, _ = study
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    s = json.loads((copy / "summary.json").read_text())
    s["findings"][0] |= {"emerged": False, "set_by": "persona follow"}
    s["findings"][1] |= {"emerged": True}
    s["findings"][2] |= {"origin": "structural", "mechanism": "how the model is built"}
    s["parameters"] = [{"section": "personas", "of": "agents.kitting.persona", "note": "",
                        "rows": [{"parameter": "follow", "values": {"lead": 0.15, "follow": 0.85},
                                  "meaning": "the share of the robot's lead it follows", "source": "paper",
                                  "where": "000 V.A.3"}]},
                       {"section": "planner", "rows": [{"parameter": "lockstep_nodes", "value": 300,
                                                        "meaning": "search budget", "source": "choice", "where": ""}]}]
    (copy / "summary.json").write_text(json.dumps(s))
    make_report(copy)
    page.goto((copy / "report.html").as_uri())
    rows = page.locator("table.findings tbody tr")
    assert rows.nth(0).locator("td").nth(4).inner_text() == "set by an input: persona follow"
    assert rows.nth(1).locator("td").nth(4).inner_text() == "emerged"
    assert rows.nth(2).locator("td").nth(4).inner_text() == "structural (follows from the model)"
    params = page.locator("table.parameters")
    assert params.count() == 2
    assert params.nth(0).locator("thead").inner_text().split() == ["parameter", "lead", "follow", "meaning", "source",
                                                                   "where"]
    assert "0.85" in params.nth(0).inner_text() and "lockstep_nodes" in params.nth(1).inner_text()


def _overlaps(fig) -> list[tuple[str, str]]:
    """Pairs of drawn texts whose boxes overlap (tick labels of ticks outside the view are not drawn)."""
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    undrawn = set()
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            lo, hi = sorted(axis.get_view_interval())
            for tick in axis.get_major_ticks() + axis.get_minor_ticks():
                if not lo - 1e-9 <= tick.get_loc() <= hi + 1e-9:
                    undrawn |= {id(tick.label1), id(tick.label2)}
    boxes = [(t.get_text(), t.get_window_extent(r)) for t in fig.findobj(Text)
             if t.get_visible() and t.get_text().strip() and id(t) not in undrawn]
    bad = []
    for i, (a, ba) in enumerate(boxes):
        for b, bb in boxes[i + 1:]:
            if ba.x0 < bb.x1 - 1 and bb.x0 < ba.x1 - 1 and ba.y0 < bb.y1 - 1 and bb.y0 < ba.y1 - 1:
                bad.append((a, b))
    return bad


def test_no_figure_has_overlapping_text(demo_run, fetchbuild_run, study, monkeypatch, tmp_path):
    from deploy.studies import kitting_figures

    drawn = []
    monkeypatch.setattr(plt, "close", lambda fig=None: drawn.append(fig))
    make_report(demo_run)
    make_report(fetchbuild_run)
    summary = json.loads((study[0] / "summary.json").read_text())
    groups = summary["fig10_op_by_group"]["groups"]  # five groups side by side, as in the paper
    one = next(iter(groups.values()))
    for g in ("lead", "collaborative-lead", "collaborative-follow", "follow", "other"):
        groups[g] = dict(one, n=3)
    kitting_figures.draw_all(summary, tmp_path / "figures")
    figs = [f for f in drawn if f is not None and hasattr(f, "canvas")]
    assert len(figs) >= 10
    for fig in figs:
        assert _overlaps(fig) == [], fig.texts[:1]
