"""A lab study in the browser (Playwright on Debian's Chromium): the experimenter's console enrols a participant
and shows a login code; the participant logs in with it on the procedure page, consents, answers a questionnaire,
works in a fetch/build session started from the console (manual authority) until the SAGAT freeze, where nothing
of the schedule or of their subtasks is on the page and Table 1 is asked whole, then answers the post-trial
questionnaire (001 Table 3); the export holds every answer. Its screenshots (lab-study-*.png) go to the test's
folder, or to $MIXTEAM_SCREENSHOTS (``MIXTEAM_SCREENSHOTS=docs/img`` redraws the manual's)."""
from __future__ import annotations

import os
from pathlib import Path

import pandas as pd
import pytest
from click.testing import CliRunner

from deploy.cli import main
from protocols.sagat import LIKERT_STATEMENTS, TABLE_1

from ..web.test_tablet_fetchbuild import allocate
from .console_run import ConsoleProcess

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
STUDY = HERE / "lab-test.toml"


@pytest.fixture
def shots(tmp_path) -> Path:
    d = Path(os.environ.get("MIXTEAM_SCREENSHOTS") or tmp_path / "shots")
    d.mkdir(parents=True, exist_ok=True)
    return d


@pytest.fixture
def console(tmp_path):
    c = ConsoleProcess(tmp_path / "study", STUDY).start()
    try:
        yield c
    finally:
        c.stop()


def open_console(browser, c: ConsoleProcess):
    ctx = browser.new_context(viewport={"width": 1280, "height": 720})
    page = ctx.new_page()
    page.goto(f"{c.url}console/login?key={c.password}")
    page.wait_for_selector("#next-order:not(:empty)")
    return ctx, page


def enrol_and_code(console_page) -> tuple[str, str]:
    before = console_page.locator("#participants tr[data-participant]").count()
    console_page.click("#enrol")
    console_page.wait_for_function(f"document.querySelectorAll('#participants tr[data-participant]').length > {before}")
    pid = console_page.locator("#participants tr[data-participant]").last.get_attribute("data-participant")
    console_page.click(f"tr[data-participant='{pid}'] button[data-action='code']")
    console_page.wait_for_function(f"document.querySelector('#login-pid').textContent === '{pid}'")
    return pid, console_page.inner_text("#login-code")


def log_in(page, c: ConsoleProcess, code: str) -> None:
    page.goto(c.url)
    page.fill("#code", code)
    page.click("#go")
    page.wait_for_function("document.body.dataset.kind === 'consent'")


def consent(page) -> None:
    page.check("input[data-consent='yes']")
    page.click("#next")


def answer_all(page, value_of) -> dict[str, int]:
    """Rate every Likert item ``value_of(i)`` as shown; returns item -> value."""
    given = {}
    items = page.eval_on_selector_all(".item[data-kind='likert']", "rs => rs.map(r => r.dataset.item)")
    for i, item in enumerate(items):
        given[item] = value_of(i)
        page.check(f"input[data-item='{item}'][data-value='{given[item]}']")
    return given


@pytest.mark.timeout(300)
def test_a_whole_001_style_procedure(console, browser, shots):
    cctx, cpage = open_console(browser, console)
    pctx = browser.new_context(viewport={"width": 1100, "height": 900})
    page = pctx.new_page()
    try:
        assert cpage.inner_text("#next-order") == "manual"  # the between design's first participant
        pid, code = enrol_and_code(cpage)
        assert pid == "P001" and cpage.inner_text(f"tr[data-participant='{pid}'] .order") == "manual"
        assert "<svg" in cpage.inner_html("#login-qr")
        cpage.screenshot(path=str(shots / "lab-study-console.png"))

        log_in(page, console, code)
        assert page.inner_text("#step").startswith("[placeholder]")
        page.screenshot(path=str(shots / "lab-study-consent.png"))
        consent(page)

        page.wait_for_function("document.body.dataset.key === 'before'")
        before = answer_all(page, lambda i: 2 + i)
        page.fill("textarea[data-item='comment']", "nothing to add")
        page.locator("textarea[data-item='comment']").blur()
        page.click("#next")
        page.wait_for_function("document.body.dataset.kind === 'session'")
        assert "experimenter starts the session" in page.inner_text("#step")

        # the experimenter starts the session; the team's page comes up inside the procedure page
        cpage.wait_for_selector(f"tr[data-participant='{pid}'] button[data-action='start']")
        cpage.click(f"tr[data-participant='{pid}'] button[data-action='start']")
        cpage.wait_for_selector(f"tr[data-participant='{pid}'] [data-running]", timeout=60_000)
        frame_el = page.wait_for_selector("#session-frame", timeout=90_000)
        frame = frame_el.content_frame()
        frame.wait_for_selector("#allocation:not([hidden]) #alloc-table button[data-member]", timeout=120_000)
        assert frame.inner_text("#alloc-mode").startswith("(manual")
        choice = allocate(frame)
        frame.click("#send-allocation")
        frame.wait_for_selector("#allocation[hidden]", state="attached", timeout=60_000)
        frame.wait_for_selector("#schedule tr[data-scheduled]", timeout=60_000)
        shown = set(frame.eval_on_selector_all("#schedule tr[data-scheduled], #dispatch tr[data-subtask]",
                                               "rs => rs.map(r => r.dataset.scheduled || r.dataset.subtask)"))
        assert shown

        # the SAGAT freeze: the displays are blanked, Table 1 is asked whole
        frame.wait_for_selector("#sagat", state="visible", timeout=120_000)
        assert frame.locator("#schedule tr, #dispatch tr").count() == 0
        assert not frame.is_visible("#schedule") and not frame.is_visible("#dispatch")
        text = frame.evaluate("document.body.textContent") + page.evaluate("document.body.textContent")
        assert not [s for s in shown if s in text], "subtasks readable during the freeze"
        statements = frame.eval_on_selector_all("#sagat .statement[data-statement]",
                                                "bs => bs.map(b => Number(b.dataset.statement))")
        assert statements == list(LIKERT_STATEMENTS)
        for q in statements:
            assert TABLE_1[q] in frame.inner_text(f"#sagat .statement[data-statement='{q}']")
        page.screenshot(path=str(shots / "lab-study-sagat.png"), full_page=True)
        boxes = frame.query_selector_all("#sagat input[data-question='1'][data-agent='subject']")[:1]
        for box in boxes:
            box.check()
        ratings = {q: 1 + i % 5 for i, q in enumerate(statements)}
        for q in statements:
            frame.check(f"#sagat input[data-statement='{q}'][data-value='{ratings[q]}']")
        frame.click("#send-sagat")

        # the session concludes after the probe (001 6.2.1); the post-trial questionnaire follows
        page.wait_for_function("document.body.dataset.key === 'task1-post-trial'", timeout=120_000)
        assert page.locator(".item[data-kind='likert']").count() == 21
        page.click("#next")  # unanswered: refused, the page says why
        page.wait_for_function("document.querySelector('#why').textContent.includes('not answered')")
        table3 = answer_all(page, lambda i: 1 + (i * 2) % 5)
        page.screenshot(path=str(shots / "lab-study-questionnaire.png"), full_page=True)
        page.click("#next")
        page.wait_for_function("document.body.dataset.kind === 'done'")
        cpage.wait_for_selector(f"tr[data-participant='{pid}'][data-status='done']", timeout=10_000)
    finally:
        pctx.close()
        cctx.close()

    # the export holds every answer
    res = CliRunner().invoke(main, ["export", str(console.folder), "--format", "csv"])
    assert res.exit_code == 0, res.output
    out = console.folder / "export"
    items = pd.read_csv(out / "items.csv")
    got = {(r.step, r.item): r.value for r in items.itertuples()}
    for item, v in before.items():
        assert str(got[("before", item)]) == str(v)
    assert got[("before", "comment")] == "nothing to add"
    for item, v in table3.items():
        assert str(got[("task1-post-trial", item)]) == str(v)
    q4 = items[(items.step == "task1-post-trial") & (items.item == "q4")].iloc[0]
    assert q4.score == 6 - table3["q4"]  # reverse scale (001 Table 3)
    rated = pd.read_csv(out / "sagat_ratings.csv")
    assert dict(zip(rated.statement, rated.value)) == ratings
    sa = pd.read_csv(out / "sa_scores.csv").set_index("question")["score"]
    assert sa["fig3"] >= 0 and not pd.isna(sa["17"]) and not pd.isna(sa["total"])  # the planner scored it, then ended
    sessions = pd.read_csv(out / "sessions.csv")
    assert list(sessions.condition) == ["manual"] and list(sessions.status) == ["ended"]
    assert set(choice.values()) >= {"subject"}
    export_screenshot(browser, out, shots)


def export_screenshot(browser, out: Path, shots: Path) -> None:
    """The export's tables as a page (the first rows of each), for the docs."""
    parts = []
    for name in ("participants", "sessions", "items", "scales", "sagat", "sa_scores", "sagat_ratings"):
        df = pd.read_csv(out / f"{name}.csv")
        cols = [c for c in df.columns if not c.startswith("figure_")][:11]
        parts.append(f"<h3>{name}.csv <small>({len(df)} rows)</small></h3>" + df[cols].head(5).to_html(index=False))
    html = ("<html><head><style>body{font:12px system-ui;margin:12px} table{border-collapse:collapse}"
            "td,th{border:1px solid #ccc;padding:2px 5px} h3{margin:10px 0 4px}</style></head><body>"
            + "".join(parts) + "</body></html>")
    ctx = browser.new_context(viewport={"width": 1400, "height": 900})
    try:
        p = ctx.new_page()
        p.set_content(html)
        p.screenshot(path=str(shots / "lab-study-export.png"), full_page=True)
    finally:
        ctx.close()
