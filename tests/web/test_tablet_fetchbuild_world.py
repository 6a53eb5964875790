"""The fetch/build team in physics (world, planner, assistant, PR2, recorder; every body the world's) with the
participant on the tablet page, under autonomous authority (003 III.A): the person starts each subtask
dispatched to them when its window opens, and their avatar in the world does it; the page offers no
"Finished" (the world says when the body is done) and a finish the page sends anyway is refused with the
reason. Every kit must be fetched and built once, by the world's word (deploy.record.audit). Slow (the default run has
the page's half in test_tablet_page.py and the request ids' in the kitting tablet test's audit)."""
from __future__ import annotations

import json
import sqlite3
import time

import pytest

from deploy.record.audit import audit

from .tablet_session import TeamRun, team_with_tablet
from .test_tablet_fetchbuild import dispatch, what_the_page_showed, work


@pytest.mark.slow  # a whole session in physics behind a browser, 2 min here: `pytest -m slow`
@pytest.mark.timeout(720)
def test_the_persons_avatar_does_the_subtasks_the_page_starts(tmp_path, page):
    text = team_with_tablet("fetchbuild.toml", speed=8.0, human="fb-human", params='body = "world"')
    assert 'name = "subject"\nkind = "tablet"' in text and 'kind = "fetchbuild-world"' in text
    out = tmp_path / "run"
    with TeamRun(text, out) as run:
        page.goto(run.url("subject"))
        started, refused = set(), None
        deadline = time.monotonic() + 600
        while page.get_attribute("#status", "data-status") != "ended" and time.monotonic() < deadline:
            t = float(page.get_attribute("#clock", "data-time") or 0)
            states = dispatch(page)
            assert page.locator("#dispatch [data-act='finish']").count() == 0, states  # the world ends them
            if refused is None and "started" in states.values():
                sid = next(s for s, st in states.items() if st == "started")
                page.evaluate(f"send({{type: 'finish', subtask: '{sid}'}})")  # as a page that offered it would
                page.wait_for_function("document.querySelector('#fb-log').textContent.includes('Not sent')")
                refused = page.inner_text("#fb-log")
            work(page, t, started)
            page.wait_for_timeout(250)
        seen = what_the_page_showed(page)
        assert page.get_attribute("#status", "data-status") == "ended", seen
        result = run.wait(120)

    assert result.outcome == "completed", f"{result.reason}; {seen}"
    assert started and refused and "ends when your body has done it" in refused, refused
    con = sqlite3.connect(out / "session.sqlite")
    ends = [json.loads(b) for (b,) in con.execute(
        "SELECT body FROM messages WHERE kind = 'ack_finish' AND sender = 'subject' ORDER BY id")]
    skills = [json.loads(b) for (b,) in con.execute(
        "SELECT body FROM messages WHERE kind IN ('skill_done', 'skill_failed') AND sender = 'world'")]
    con.close()
    assert {e["subtask"] for e in ends if e["ok"]} == started  # each start the page made, done by the avatar
    assert {s["subtask"] for s in skills if s["member"] == "subject" and s["kind"] == "skill_done"} >= started
    rep = audit(out)
    assert rep.ok and not rep.lost and not rep.duplicated, rep.as_dict()
