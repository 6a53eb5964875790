"""A full kitting session in physics (world, planner, Fetch, recorder, each its own process) where the
participant is a person on the tablet page in a real browser (Debian's Chromium through Playwright).

The test acts as a person would, from what the page shows: it tries an action the page shows disabled and
reads why, assigns a spot to the robot, rejects an assignment the robot makes, places the spots it knows,
guesses the color of a spot the sheet leaves open (and takes its block back if the guess was wrong), until
the session ends. Every spot must end placed correctly, and the recording must hold the page's actions as
the participant's."""
from __future__ import annotations

import json
import shutil
import sqlite3
import time
from pathlib import Path

import pytest

from deploy.record.audit import audit

from .tablet_session import TeamRun, team_with_tablet

SHOTS = Path("/tmp/shots")

SPOTS_JS = """els => els.map(e => ({spot: e.dataset.spot, state: e.dataset.state, known: e.dataset.known,
                                    busy: e.dataset.busy === 'true'}))"""


def spots(page) -> dict[str, dict]:
    return {s["spot"]: s for s in page.eval_on_selector_all("#board .spot", SPOTS_JS)}


def control(page, spot: str, code: str) -> dict:
    """Tap the spot; the state of its action control for ``code``."""
    page.click(f"#board .spot[data-spot='{spot}']")
    sel = f"#actions [data-code='{code}'][data-spot='{spot}']"
    page.wait_for_selector(sel)
    return {"enabled": page.get_attribute(sel, "data-enabled") == "true", "why": page.get_attribute(sel, "data-why")}


def act(page, spot: str, code: str, color: str | None = None) -> bool:
    """Tap the spot, pick a color if asked, tap the action (if the page shows it enabled)."""
    if not control(page, spot, code)["enabled"]:
        return False
    if color:
        page.click(f"#colors [data-color='{color}']")
    page.click(f"#actions [data-code='{code}'][data-spot='{spot}']", force=True)
    return True


def status(page) -> str:
    return page.get_attribute("#status", "data-status")


class Person:
    """What the participant does, from the page alone."""

    def __init__(self, page):
        self.page = page
        self.did: list[tuple[str, str, str | None]] = []
        self.guesses: dict[str, list[str]] = {}
        self.rejected_one = False
        self.assigned_one = False
        self.idle_since = time.monotonic()

    def step(self) -> None:
        page = self.page
        if page.inner_text("#my-action") != "idle" or "waiting for the planner" in page.inner_text("#why"):
            return
        board = spots(page)
        free = [s for s in board.values() if not s["busy"]]
        for s in free:  # the robot told me to do a spot
            if s["state"] == "assigned_human":
                if not self.rejected_one and self._do(s["spot"], "H6"):
                    self.rejected_one = True
                    return
                if self._do(s["spot"], "H4"):
                    return
        for s in free:  # a block I guessed wrong: take it back
            if s["state"] == "misplaced" and s["spot"] in self.guesses and self._do(s["spot"], "H3"):
                return
        known = [s for s in free if s["state"] == "initial" and s["known"]]
        if not self.assigned_one and len(known) > 2:  # hand one spot I know to the robot
            target = known[-1]
            if self._do(target["spot"], "H2", target["known"]):
                self.assigned_one = True
                return
        for s in known:
            if self._do(s["spot"], "H1", s["known"]):
                return
        if time.monotonic() - self.idle_since > 6.0:  # nothing I know is open: guess an unknown spot
            for s in free:
                if s["state"] == "initial" and not s["known"]:
                    tried = self.guesses.setdefault(s["spot"], [])
                    choices = page.get_attribute(f"#board .spot[data-spot='{s['spot']}']", "title")
                    options = [c for c in choices.replace("the sheet shows ", "").split(" or ") if c not in tried]
                    if options and self._do(s["spot"], "H1", options[0]):
                        tried.append(options[0])
                        return

    def _do(self, spot: str, code: str, color: str | None = None) -> bool:
        if act(self.page, spot, code, color):
            self.did.append((code, spot, color))
            self.idle_since = time.monotonic()
            self.page.wait_for_timeout(300)
            return True
        return False


@pytest.mark.timeout(900)
def test_a_person_on_the_tablet_fills_the_pattern_in_physics(tmp_path, page):
    out = tmp_path / "run"
    with TeamRun(team_with_tablet("kitting.toml", speed=6.0), out) as run:
        page.goto(run.url("participant"))
        page.wait_for_selector("#board .spot[data-spot='W1-1']", timeout=120_000)
        page.wait_for_function("document.querySelector('#status').dataset.status === 'running'", timeout=60_000)
        assert page.get_attribute("#status", "data-connection") == "open"
        assert page.get_attribute("#light", "data-light") in ("on", "off")
        assert len(spots(page)) == 20

        # a person tries what the page shows disabled, and reads why (the transition table's reason)
        c = control(page, "W1-3", "H1")
        assert not c["enabled"] and "W1-2 must hold a block" in c["why"]
        page.click("#actions [data-code='H1'][data-spot='W1-3']", force=True)
        assert "W1-2 must hold a block" in page.inner_text("#why")
        c = control(page, "W2-1", "H5")
        assert not c["enabled"] and "H5 needs W2-1 in state" in c["why"]
        # a page that sends it anyway (a stale page, a tool) gets the planner's rejection and its reason
        page.evaluate("ws.send(JSON.stringify({type: 'action', code: 'H5', spot: 'W2-1'}))")
        page.wait_for_function("(document.querySelector('#why').dataset.rejected || '').includes('H5 needs W2-1')")
        assert "Rejected" in page.inner_text("#why")

        person, shot, saw_light = Person(page), None, set()
        deadline = time.monotonic() + 800
        while status(page) != "ended" and time.monotonic() < deadline:
            person.step()
            saw_light.add(page.get_attribute("#light", "data-light"))
            placed = sum(1 for s in spots(page).values() if s["state"] == "placed_correct")
            if shot is None and placed >= 8:
                shot = out / "tablet-mid-session.png"
                page.screenshot(path=str(shot), full_page=True)
            page.wait_for_timeout(250)
        assert status(page) == "ended", "the session did not end"
        final = spots(page)
        result = run.wait(120)

    assert result.outcome == "completed", result.reason
    s = result.summary
    assert s["all_placed_correctly"] is True and s["zone_violations"] == 0
    assert all(v["state"] == "placed_correct" for v in final.values())
    assert s["tablets"]["participant"].startswith("http://127.0.0.1:")
    assert s["persona"] == "person at the tablet"  # no simulated persona was at work
    assert person.assigned_one and person.rejected_one, person.did
    assert "on" in saw_light and "off" in saw_light  # the robot worked in the shared area, and stopped
    assert shot is not None and shot.exists()
    SHOTS.mkdir(exist_ok=True)
    shutil.copy(shot, SHOTS / "tablet-kitting-mid-session.png")

    con = sqlite3.connect(out / "session.sqlite")
    rows = con.execute("SELECT sender, kind, body FROM messages WHERE key LIKE '%/action/participant' "
                       "ORDER BY id").fetchall()
    ups = con.execute("SELECT kind FROM messages WHERE kind IN ('member_up', 'member_down') AND "
                      "key LIKE '%/alive/participant' ORDER BY id").fetchall()
    con.close()
    assert {sender for sender, _, _ in rows} == {"participant"}
    sent = [(k, json.loads(b)) for _, k, b in rows if k not in ("ack_finish", "ack_start")]
    codes = [b.get("code") for _, b in sent]
    for code, spot, _ in person.did:  # every action the person took on the page is in the record as theirs
        assert code in codes, (code, spot)
    assert "reject_assignment" in [k for k, _ in sent] and "assign_task" in [k for k, _ in sent]
    assert ups and ups[0] == ("member_up",)  # the page's member joined when the page opened
    assert s["placed_by"].get("participant", 0) >= 1
    rep = audit(out)  # one end per skill request of the avatar's, nothing acted on twice, board = world
    assert rep.ok, rep.as_dict()
