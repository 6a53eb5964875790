"""The tablet gateway under what pages do besides playing along: bad frames, floods, closing and coming
back, a phone-sized screen, a dropped connection. One demo team (planner, Fetch, recorder; the participant
on the tablet with a nominal body) on the fast clock serves every test of the module."""
from __future__ import annotations

import json
import sqlite3
import time

import pytest
from websockets.sync.client import connect

from .tablet_session import TeamRun, team_with_tablet


@pytest.fixture(scope="module")
def team(tmp_path_factory):
    out = tmp_path_factory.mktemp("tablet-frames") / "run"
    with TeamRun(team_with_tablet("demo.toml", speed=4.0, params='body = "nominal"'), out) as run:
        base, _, token = run.url("participant").partition("?token=")  # (the team is secured: a page logs in)
        run.ws_url = base.replace("http://", "ws://") + "ws" + (f"?token={token}" if token else "")
        yield run
    assert run.result is not None and run.result.outcome == "completed", run.result and run.result.reason


def frames(ws, until, timeout: float = 20.0) -> list[dict]:
    """Frames from the gateway until one satisfies ``until`` (returned last)."""
    got = []
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        f = json.loads(ws.recv(timeout=max(0.01, end - time.monotonic())))
        got.append(f)
        if until(f):
            return got
    raise AssertionError(f"no such frame in {timeout:.0f} s; got kinds {[g['type'] for g in got][-10:]}")


def error_for(ws, frame, text: str | None = None) -> str:
    ws.send(frame if isinstance(frame, str) else json.dumps(frame))
    reason = frames(ws, lambda f: f["type"] == "error")[-1]["reason"]
    assert text is None or text in reason, reason
    return reason


def alive_kinds(out) -> list[str]:
    con = sqlite3.connect(f"file:{out / 'session.sqlite'}?mode=ro", uri=True, timeout=5)
    try:
        return [k for (k,) in con.execute("SELECT kind FROM messages WHERE kind IN ('member_up', 'member_down') "
                                          "AND key LIKE '%/alive/participant' ORDER BY id")]
    finally:
        con.close()


def test_bad_frames_get_reasons_and_the_connection_keeps_working(team):
    with connect(team.ws_url) as ws:
        hello = frames(ws, lambda f: f["type"] == "hello")[-1]
        assert hello["member"] == "participant" and hello["scenario"] == "kitting"
        frames(ws, lambda f: f["type"] == "view" and f.get("workspaces"), 60)
        error_for(ws, "{not json", "malformed JSON")
        error_for(ws, "[1, 2]", "unknown frame type")
        error_for(ws, {"type": "dance"}, "unknown frame type 'dance'")
        error_for(ws, {"type": "allocate", "assignments": {}}, "a kitting page sends actions")
        error_for(ws, {"type": "action", "member": "fetch", "code": "H1", "spot": "W1-1"}, "cannot act for 'fetch'")
        error_for(ws, {"type": "action", "code": "R1", "spot": "W1-1"}, "R1 is the robot's action")
        error_for(ws, {"type": "action", "code": "H9", "spot": "W1-1"}, "unknown action code")
        error_for(ws, {"type": "action", "code": "H1", "spot": "W9-9"}, "does not exist")
        error_for(ws, {"type": "action", "code": "H1", "spot": "W1-1", "color": "purple"}, "unknown color")
        # an action the transition table refuses now goes to the planner, whose reason comes back
        ws.send(json.dumps({"type": "action", "code": "H5", "spot": "W1-3"}))
        rejected = frames(ws, lambda f: f["type"] in ("rejected", "error"))[-1]
        assert rejected["type"] == "rejected" and "H5 needs W1-3 in state" in rejected["reason"], rejected
        error_for(ws, "x" * 70_000, "frame too large")
        ws.send(b"\x00\x01")
        assert "binary" in frames(ws, lambda f: f["type"] == "error")[-1]["reason"]

        for _ in range(200):  # a flood: the frames over the rate are dropped, with an error frame
            ws.send(json.dumps({"type": "ping"}))
        got = frames(ws, lambda f: f["type"] == "error" and "too many frames" in f["reason"])
        assert sum(1 for f in got if f["type"] == "pong") <= 60
        time.sleep(2.5)  # the bucket fills again

        ws.send(json.dumps({"type": "ping"}))
        frames(ws, lambda f: f["type"] == "pong")
        # and a good action still goes through, as the participant's
        view = frames(ws, lambda f: f["type"] == "view" and f.get("controls"))[-1]
        open_spots = [s for w in view["workspaces"] for s in w if view["controls"][s["spot"]]["H1"]["enabled"]
                      and s["known"]]
        assert open_spots, "no spot open for H1"
        target = open_spots[0]
        ws.send(json.dumps({"type": "action", "code": "H1", "spot": target["spot"]}))
        done = frames(ws, lambda f: f["type"] == "view" and any(
            h.get("spot") == target["spot"] and h["outcome"] != "sent" for h in f.get("history", ())), 60)[-1]
        outcome = next(h for h in done["history"] if h.get("spot") == target["spot"])["outcome"]
        assert outcome == "accepted" or outcome.startswith("rejected:"), outcome  # the planner decided either way
    assert team.thread.is_alive()  # the team kept running


def test_the_member_leaves_with_its_last_page_and_comes_back(team):
    with connect(team.ws_url) as a, connect(team.ws_url) as b:
        frames(a, lambda f: f["type"] == "hello")
        frames(b, lambda f: f["type"] == "hello")
        a.close()
        time.sleep(1.0)
        assert alive_kinds(team.out)[-1:] == ["member_up"]  # one page still open: still a member
    end = time.monotonic() + 20
    while alive_kinds(team.out)[-1:] != ["member_down"] and time.monotonic() < end:
        time.sleep(0.1)
    assert alive_kinds(team.out)[-1:] == ["member_down"]  # the last page closed: the member left
    with connect(team.ws_url) as c:
        frames(c, lambda f: f["type"] == "view")
        end = time.monotonic() + 20
        while alive_kinds(team.out)[-1:] != ["member_up"] and time.monotonic() < end:
            time.sleep(0.1)
        assert alive_kinds(team.out)[-1:] == ["member_up"]
        assert team.thread.is_alive()


def test_the_page_on_a_phone_and_a_lost_connection(team, page):
    page.set_viewport_size({"width": 390, "height": 844})
    page.goto(team.url("participant"))
    page.wait_for_selector("#board .spot[data-spot='W4-5']", timeout=60_000)
    page.wait_for_function("document.querySelector('#status').dataset.connection === 'open'")
    width = page.evaluate("document.documentElement.scrollWidth")
    assert width <= 390, f"the page is {width} px wide on a 390 px screen"
    assert page.locator("#board .spot").count() == 20
    page.click("#board .spot[data-spot='W1-1']")
    box = page.locator("#actions [data-code='H1'][data-spot='W1-1']").bounding_box()
    assert box and box["height"] >= 40 and box["x"] + box["width"] <= 390  # a finger's target, on screen
    assert page.locator("[data-light]").count() == 1
    page.screenshot(path=str(team.out / "tablet-phone.png"), full_page=True)

    page.evaluate("ws.close()")  # the connection drops
    page.wait_for_function("document.querySelector('#status').dataset.connection === 'lost'", timeout=5_000)
    assert "Connection lost" in page.inner_text("#notice")
    page.wait_for_function("document.querySelector('#status').dataset.connection === 'open'", timeout=20_000)
    assert "Connected again" in page.inner_text("#notice")
