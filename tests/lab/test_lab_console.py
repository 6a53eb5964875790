"""The console and the participant's page in the browser: a reload in the middle of a questionnaire resumes at
the same step with the answers given; the console killed mid-study (its session with it) and started again has
everyone where they were, the session marked interrupted and startable again; notes and withdrawal from the
console, withdrawal deleting the participant's rows and recordings."""
from __future__ import annotations

import sqlite3
import time
import urllib.request
from pathlib import Path

import pytest

from .console_run import ConsoleApi, ConsoleProcess
from .test_lab_browser import consent, enrol_and_code, log_in, open_console

STUDY = Path(__file__).resolve().parent / "lab-test.toml"


@pytest.fixture
def console(tmp_path):
    c = ConsoleProcess(tmp_path / "study", STUDY).start()
    try:
        yield c
    finally:
        c.stop()


@pytest.mark.timeout(240)
def test_reload_mid_questionnaire_and_a_console_crash_lose_nothing(console, browser):
    cctx, cpage = open_console(browser, console)
    page = browser.new_context().new_page()
    try:
        pid, code = enrol_and_code(cpage)
        log_in(page, console, code)
        consent(page)
        page.wait_for_function("document.body.dataset.key === 'before'")
        page.check("input[data-item='robots'][data-value='4']")
        page.wait_for_selector(".item[data-item='robots'][data-saved]")
        page.reload()
        page.wait_for_function("document.body.dataset.key === 'before'")
        assert page.is_checked("input[data-item='robots'][data-value='4']")
        page.check("input[data-item='unsure'][data-value='2']")
        page.wait_for_selector(".item[data-item='unsure'][data-saved]")
        page.click("#next")
        page.wait_for_function("document.body.dataset.kind === 'session'")

        # a session starts; the console dies with it (SIGKILL to its process group) and is started again
        cpage.click(f"tr[data-participant='{pid}'] button[data-action='start']")
        cpage.wait_for_selector(f"tr[data-participant='{pid}'] [data-running]", timeout=60_000)
        page.wait_for_selector("#session-frame", timeout=90_000)
        # the live view is linked, and the e-stop goes out (the console says nothing is wrong)
        live = cpage.wait_for_selector(f"tr[data-participant='{pid}'] a[data-live]", timeout=30_000).get_attribute("href")
        with urllib.request.urlopen(live, timeout=10) as r:
            assert r.status == 200
        cpage.click(f"tr[data-participant='{pid}'] button[data-action='estop']")
        cpage.wait_for_timeout(500)
        assert cpage.inner_text("#why") == ""
        console.kill()
        page.wait_for_selector("#conn[data-connection='lost']", timeout=10_000)
        console.start()
        cctx.close()
        cctx, cpage = open_console(browser, console)
        row = f"tr[data-participant='{pid}']"
        cpage.wait_for_selector(f"{row}[data-step='task1-session'] [data-last='interrupted']")
        page.goto(page.url.replace(page.url.split("/p?")[0] + "/", console.url))  # the console's new port
        page.wait_for_function("document.body.dataset.key === 'task1-session'")
        assert "experimenter starts the session" in page.inner_text("#step")
        con = sqlite3.connect(console.folder / "study.sqlite")
        got = dict(con.execute("SELECT item, value FROM answers WHERE step = 'before'").fetchall())
        con.close()
        assert got == {"robots": "4", "unsure": "2"}
        assert cpage.is_visible(f"{row} button[data-action='start']")  # the experimenter can start it again
    finally:
        page.context.close()
        cctx.close()


def test_notes_and_withdrawal_from_the_console(console, browser):
    api = ConsoleApi(console)
    keep = api("enrol")["participant"]
    cctx, cpage = open_console(browser, console)
    try:
        pid, _ = enrol_and_code(cpage)
        # a session folder of theirs, as a run leaves it
        folder = console.folder / "sessions" / f"{pid}-task1-session-1"
        folder.mkdir(parents=True)
        (folder / "session.sqlite").write_bytes(b"")
        con = sqlite3.connect(console.folder / "study.sqlite")
        with con:
            con.execute("INSERT INTO sessions (id, participant, step, condition, folder, status, started) "
                        "VALUES (?, ?, 'task1-session', 'semi', ?, 'ended', ?)", (f"{pid}-x", pid, str(folder), time.time()))
        con.close()
        note = cpage.locator(f"tr[data-participant='{pid}'] input[data-note]")
        note.fill("arrived late; session 1 restarted")
        note.press("Enter")
        cpage.wait_for_selector(f"tr[data-participant='{pid}'] .note")
        assert "arrived late" in cpage.inner_text(f"tr[data-participant='{pid}'] .notes")
        cpage.once("dialog", lambda d: d.accept(pid))
        cpage.click(f"tr[data-participant='{pid}'] button[data-action='withdraw']")
        cpage.wait_for_selector(f"tr[data-participant='{pid}']", state="detached")
        assert not folder.exists()
        data = (console.folder / "study.sqlite").read_bytes()
        assert pid.encode() not in data and b"arrived late" not in data
        assert [p["id"] for p in api.state()["participants"]] == [keep]
    finally:
        cctx.close()


@pytest.mark.timeout(180)
def test_a_dry_run_from_the_console(console, browser):
    cctx, cpage = open_console(browser, console)
    try:
        cpage.check("#simulated")
        cpage.click("#enrol")
        row = "tr[data-participant='S001']"
        cpage.wait_for_selector(f"{row} button[data-action='dry-run']")
        assert "simulated" in cpage.inner_text(row)
        cpage.click(f"{row} button[data-action='dry-run']")
        cpage.wait_for_selector(f"{row}[data-status='done']", timeout=150_000)
        assert "ended" in cpage.inner_text(f"{row} .session")
    finally:
        cctx.close()
