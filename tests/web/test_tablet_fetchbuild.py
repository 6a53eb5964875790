"""The fetch/build team (planner, assistant, PR2, recorder; nominal bodies) with the participant on the
tablet page in a real browser, under manual authority (001 5.1, 003 III.A): the page shows every subtask
with each member's expected time; the person first sends an allocation that leaves subtasks out (the page
says why it was not sent), then allocates every subtask, starts each subtask dispatched to them when its
window opens and says when it is finished, and answers the SAGAT probe when the session freezes: the
schedule and its own subtasks are blanked (not on the page at all) and Table 1 is asked whole, its Likert
statements rated."""
from __future__ import annotations

import json
import sqlite3
import time

import pytest
from playwright.sync_api import TimeoutError as PlaywrightTimeout

from protocols.sagat import LIKERT_STATEMENTS, TABLE_1

from .tablet_session import TeamRun, team_with_tablet


def now(page) -> float:
    return float(page.get_attribute("#clock", "data-time") or 0)


def allocate(page, takes: dict[str, float] | None = None) -> dict[str, str]:
    """Least-loaded by expected time, as a person might do it by feel; ``takes`` gets the subject's own
    expected time of each subtask (from its training round: what the page shows for it)."""
    rows = page.eval_on_selector_all("#alloc-table button[data-subtask][data-member]",
                                     "bs => bs.map(b => [b.dataset.subtask, b.dataset.member, parseFloat(b.textContent)])")
    options: dict[str, dict[str, float]] = {}
    for sid, member, secs in rows:
        options.setdefault(sid, {})[member] = secs
        if takes is not None and member == "subject":
            takes[sid] = secs
    load: dict[str, float] = {}
    choice = {}
    for sid, durs in options.items():
        m = min(durs, key=lambda m: load.get(m, 0.0) + durs[m])
        load[m] = load.get(m, 0.0) + durs[m]
        choice[sid] = m
        page.click(f"#alloc-table button[data-subtask='{sid}'][data-member='{m}']")
    return choice


def dispatch(page) -> dict[str, str]:
    """The page's own subtasks and their states."""
    return dict(page.eval_on_selector_all("#dispatch tr[data-subtask]",
                                          "rs => rs.map(r => [r.dataset.subtask, r.dataset.dispatch])"))


def window(page, sid: str) -> tuple[float, float]:
    """When the schedule on the page has the subtask start and finish."""
    sched = page.query_selector(f"#schedule tr[data-scheduled='{sid}']")
    cells = sched.query_selector_all("td") if sched else []
    return (float(cells[2].inner_text()), float(cells[3].inner_text())) if cells else (0.0, 0.0)


def press(page, sid: str, act: str, done: set[str]) -> None:
    """Tap Start or Finished and wait for the page to show it; a tap the page did not take is tried again on
    the next pass (the page's state decides, not our record of taps)."""
    page.click(f"#dispatch [data-act='{act}'][data-subtask='{sid}']")
    done.add(sid)
    gone = "dispatched" if act == "start" else "started"
    try:
        page.wait_for_selector(f"#dispatch tr[data-subtask='{sid}']:not([data-dispatch='{gone}'])", timeout=5000)
    except PlaywrightTimeout:
        pass


def work(page, t: float, started: set[str], finished: set[str] | None = None,
         takes: dict[str, float] | None = None, began: dict[str, float] | None = None) -> None:
    """One look at the page as the person: say a started subtask is finished once the work is done (it takes
    the person ``takes[sid]`` from when they started it: not the schedule's end, which a reschedule moves;
    ``finished`` None: the world says so, not the person), else start a dispatched one whose window has
    opened, one subtask at a time as the page shows it (not as we tapped)."""
    states = dispatch(page)
    busy = "started" in states.values()
    for sid, state in states.items():
        if state == "started" and finished is not None:
            if t >= began.setdefault(sid, t) + takes[sid]:
                press(page, sid, "finish", finished)
                return
            continue
        if state == "dispatched" and t >= window(page, sid)[0] and not busy:
            press(page, sid, "start", started)
            return


def what_the_page_showed(page) -> str:
    return f"the page's subtasks: {dispatch(page)}; its log: {page.inner_text('#fb-log')!r}"


@pytest.mark.timeout(600)
def test_the_page_allocates_in_manual_mode_and_does_its_subtasks(tmp_path, page):
    text = team_with_tablet("fetchbuild-nominal.toml", speed=8.0, human="fb-human", params='body = "nominal"')
    text = text.replace('authority = "autonomous"', 'authority = "manual"').replace("# sagat_at = 200.0", "sagat_at = 150.0")
    # the first fb-human of the file is the subject; the confederate assistant stays simulated
    assert 'name = "subject"\nkind = "tablet"' in text and 'kind = "fb-human"' in text
    out = tmp_path / "run"
    with TeamRun(text, out) as run:
        page.goto(run.url("subject"))
        page.wait_for_selector("#allocation:not([hidden]) #alloc-table button[data-member]", timeout=120_000)
        assert page.inner_text("#alloc-mode").startswith("(manual")
        members = set(page.eval_on_selector_all("#alloc-table button[data-member]", "bs => bs.map(b => b.dataset.member)"))
        assert {"subject", "assistant", "robot"} <= members

        # an allocation that leaves subtasks out is not sent, and the page says why
        first = page.get_attribute("#alloc-table button[data-member]", "data-subtask")
        page.click(f"#alloc-table button[data-subtask='{first}'][data-member='subject']")
        page.click("#send-allocation")
        page.wait_for_function("document.querySelector('#fb-log').textContent.includes('every subtask needs a member')")

        asked = float(page.get_attribute("#decision", "data-decision"))
        takes: dict[str, float] = {}
        choice = allocate(page, takes)
        page.wait_for_timeout(1500)  # the person takes a moment over it: decision time passes
        page.click("#send-allocation")
        page.wait_for_selector("#allocation[hidden]", state="attached", timeout=60_000)
        mine = {s for s, m in choice.items() if m == "subject"}
        assert mine, choice

        started, finished, answered, shot = set(), set(), False, None
        shown: set[str] = set()  # subtask ids the page showed in its schedule and own subtasks before the freeze
        ratings = {q: 1 + i % 5 for i, q in enumerate(LIKERT_STATEMENTS)}
        began: dict[str, float] = {}  # subtask -> when the page first showed it started
        deadline = time.monotonic() + 500
        while page.get_attribute("#status", "data-status") != "ended" and time.monotonic() < deadline:
            t = now(page)
            if page.is_visible("#sagat") and not answered:  # the freeze: what is each member doing, what did they do
                shot = out / "tablet-fetchbuild-sagat.png"
                page.screenshot(path=str(shot), full_page=True)
                # SAGAT blanks the displays: nothing of the schedule or of the person's subtasks is on the page
                assert page.locator("#schedule tr, #dispatch tr").count() == 0
                assert not page.is_visible("#schedule") and not page.is_visible("#dispatch")
                text = page.inner_text("body") + page.evaluate("document.body.textContent")
                leaked = [x for x in shown if x in text]
                assert not leaked, f"{leaked} readable during the freeze"
                # Table 1 whole: the Likert statements are asked, each on the five-point format
                statements = page.eval_on_selector_all("#sagat .statement[data-statement]",
                                                       "bs => bs.map(b => Number(b.dataset.statement))")
                assert statements == list(LIKERT_STATEMENTS), statements
                for q in statements:
                    assert TABLE_1[q] in page.inner_text(f"#sagat .statement[data-statement='{q}']")
                for box in page.query_selector_all("#sagat input[data-agent='subject']")[:3]:
                    box.check()
                for q in statements:
                    page.check(f"#sagat input[data-statement='{q}'][data-value='{ratings[q]}']")
                page.click("#send-sagat")
                page.wait_for_selector("#sagat", state="hidden", timeout=30_000)  # answered: the displays come back
                assert page.locator("#schedule tr[data-scheduled]").count() > 0
                answered = True
            elif not answered:  # what the page shows of the schedule and the person's subtasks before the freeze
                shown.update(page.eval_on_selector_all("#schedule tr[data-scheduled]", "rs => rs.map(r => r.dataset.scheduled)"))
                shown.update(page.eval_on_selector_all("#dispatch tr[data-subtask]", "rs => rs.map(r => r.dataset.subtask)"))
            work(page, t, started, finished, takes, began)
            page.wait_for_timeout(200)
        seen = what_the_page_showed(page)
        assert page.get_attribute("#status", "data-status") == "ended", seen
        result = run.wait(120)

    assert result.outcome == "completed", f"{result.reason}; {seen}"
    s = result.summary
    assert s["tablets"]["subject"].startswith("http://")
    assert answered and "sa_score" in s, sorted(s)
    assert finished and finished <= started
    con = sqlite3.connect(out / "session.sqlite")
    rows = [(sender, kind, json.loads(body)) for sender, kind, body in con.execute(
        "SELECT sender, kind, body FROM messages WHERE key LIKE '%/action/subject' ORDER BY id")]
    con.close()
    assert {sender for sender, _, _ in rows} == {"subject"}
    choices = [b for _, k, b in rows if k == "allocation_choice"]
    assert len(choices) == 1 and choices[0]["mode"] == "manual" and choices[0]["assignments"] == choice
    assert choices[0]["decision_seconds"] > asked  # counted from the request, on the session's clock
    done = {b["subtask"] for _, k, b in rows if k == "ack_finish" and b["ok"]}
    assert finished <= done
    answers = [b for _, k, b in rows if k == "sagat_answer"]
    assert len(answers) == 1 and {r["question"]: r["value"] for r in answers[0]["ratings"]} == ratings
    assert shown, "the page showed no schedule before the freeze"
    assert s["sagat"]["ratings"] == {str(q): v for q, v in ratings.items()}  # stored, next to the SA score
