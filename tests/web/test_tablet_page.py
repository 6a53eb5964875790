"""The tablet page on its own in a real browser, its gateway played by the test over the page's WebSocket:
a view comes with every tick, and the page must not replace the button under the person's finger."""
from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

WEB = Path(__file__).resolve().parents[2] / "deploy" / "web" / "tablet"
ORIGIN = "http://tablet.test"


def view(t: float, state: str = "dispatched", world_body: bool = False) -> dict:
    return {"type": "view", "status": "running", "end_reason": "", "member": "subject", "rejections": [],
            "history": [], "scenario": "fetchbuild", "time": t, "allocation": None, "sagat": None,
            "world_body": world_body,
            "dispatch": [{"subtask": "fetch1", "state": state, "earliest": 0.0, "latest": 90.0,
                          "started": None if state == "dispatched" else 5.0, "finished": None}],
            "schedule": [{"subtask": "fetch1", "member": "subject", "start": 0.0, "finish": 40.0}]}


@pytest.fixture
def tablet(page):
    """The page served from its own files, and the socket it opens: (page, send, frames it sent)."""
    files = {"/": ("index.html", "text/html"), "/static/tablet.js": ("tablet.js", "text/javascript"),
             "/static/tablet.css": ("tablet.css", "text/css")}

    def serve(route):
        path = route.request.url.removeprefix(ORIGIN).split("?")[0]
        name, ctype = files.get(path, (None, None))
        if name is None:
            route.fulfill(status=404, body="")
        else:
            route.fulfill(status=200, content_type=ctype, body=(WEB / name).read_text())

    sockets, sent = [], []

    def gateway(ws):
        ws.on_message(lambda m: sent.append(json.loads(m)))
        sockets.append(ws)

    page.route(f"{ORIGIN}/**", serve)
    page.route_web_socket(lambda url: url.endswith("/ws") or "/ws?" in url, gateway)
    page.goto(f"{ORIGIN}/")
    page.wait_for_function("document.querySelector('#status').dataset.connection === 'open'")
    sockets[0].send(json.dumps({"type": "hello", "member": "subject", "team": "fetchbuild", "scenario": "fetchbuild"}))

    def send(frame: dict) -> None:
        sockets[0].send(json.dumps(frame))
        page.wait_for_function(f"Number(document.querySelector('#clock').dataset.time) === {frame['time']}")

    return page, send, sent


def test_a_tap_across_a_new_view_still_starts_the_subtask(tablet):
    page, send, sent = tablet
    send(view(1.0))
    box = page.locator("#dispatch [data-act='start'][data-subtask='fetch1']").bounding_box()
    page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    page.mouse.down()
    send(view(2.0))  # the next tick's view, nothing changed in it, while the finger is down
    page.mouse.up()
    page.wait_for_timeout(300)
    assert {"type": "start", "subtask": "fetch1"} in sent, sent  # on a page that redrew the row: no click at all


def test_a_row_whose_state_changed_is_redrawn_with_its_new_button(tablet):
    page, send, sent = tablet
    send(view(1.0))
    send(view(2.0, "started"))
    assert page.get_attribute("#dispatch tr[data-subtask='fetch1']", "data-dispatch") == "started"
    assert page.locator("#dispatch [data-act='start']").count() == 0
    page.click("#dispatch [data-act='finish'][data-subtask='fetch1']")
    page.wait_for_timeout(300)
    assert sent == [{"type": "finish", "subtask": "fetch1"}]


def test_with_the_avatar_in_the_world_the_page_offers_no_finish(tablet):
    page, send, sent = tablet
    send(view(1.0, "started", world_body=True))  # the world says when the avatar is done, not the person
    assert page.locator("#dispatch [data-act='finish']").count() == 0
    assert page.locator("#dispatch [data-act='working'][data-subtask='fetch1']").count() == 1


# --- the SAGAT freeze (001 section 3.1.3): the displays blanked, Table 1 asked whole -------------------------
from deploy.web.tablet.fetchbuild import FetchBuildState  # noqa: E402
from protocols.messages import (AllocationItem, AllocationRequest, MemberDurations, SagatAnswer,  # noqa: E402
                                SagatFreeze)
from protocols.sagat import LIKERT_LABELS, LIKERT_STATEMENTS, TABLE_1  # noqa: E402

MEMBERS = ("subject", "assistant", "robot")
SCHEDULE = [("fetch2", "subject", 12.5, 71.5), ("build3", "robot", 33.5, 148.5), ("fetch6", "assistant", 44.5, 96.5),
            ("build7", "subject", 171.5, 263.5)]
MINE = [{"subtask": "fetch2", "state": "finished", "earliest": 11.5, "latest": 93.5, "started": 12.5, "finished": 71.5},
        {"subtask": "build7", "state": "dispatched", "earliest": 171.5, "latest": 203.5, "started": None, "finished": None}]
# what the page shows of the team's state before the freeze: none of it may be on the page during it
SHOWN = ["fetch2", "build3", "fetch6", "build7", "12.5", "71.5", "33.5", "148.5", "44.5", "96.5", "171.5", "263.5",
         "11.5", "93.5", "203.5"]


def the_gateway_frozen() -> FetchBuildState:
    """The gateway's side of the page, with the planner's freeze: the questionnaire it sends and checks."""
    fb = FetchBuildState("subject")
    fb.on_request(AllocationRequest(member="subject", mode="manual", members=MEMBERS, items=tuple(
        AllocationItem(subtask=sid, kind=sid[:5], durations=(MemberDurations("subject", 60.0),)) for sid, *_ in SCHEDULE)), 0.0)
    fb.answered = 0
    fb.on_freeze(SagatFreeze(member="subject", at=150.0, members=MEMBERS))
    return fb


def fb_view(t: float, sagat: dict | None = None, schedule=SCHEDULE) -> dict:
    return {"type": "view", "status": "frozen" if sagat else "running", "end_reason": "", "member": "subject",
            "rejections": [], "history": [], "scenario": "fetchbuild", "time": t, "allocation": None, "sagat": sagat,
            "world_body": False, "dispatch": MINE,
            "schedule": [{"subtask": s, "member": m, "start": a, "finish": b} for s, m, a, b in schedule]}


def on_the_page(page) -> str:
    """The page's text, both what is rendered and what is in its DOM (hidden or not)."""
    return page.inner_text("body") + "\n" + page.evaluate("document.body.textContent")


def test_the_sagat_freeze_blanks_the_team_state_and_asks_table_1_whole(tablet):
    page, send, sent = tablet
    fb = the_gateway_frozen()
    send(fb_view(140.0))
    before = page.inner_text("body")
    assert all(x in before for x in SHOWN), before  # the schedule and the person's subtasks are on the page
    assert page.locator("#schedule tr[data-scheduled]").count() == 4

    # the freeze; the view still carries the schedule and the subtasks (as an older gateway would): not drawn
    sagat = fb.view(150.0)["sagat"]
    send(fb_view(150.0, sagat))
    for t in (150.0, 151.0):
        text = on_the_page(page)
        leaked = [x for x in SHOWN if x in text]
        assert not leaked, f"{leaked} readable during the freeze: {page.inner_text('body')!r}"
        assert page.locator("#schedule tr, #dispatch tr, #alloc-table tr, #board *").count() == 0
        for sel in ("#fetchbuild", "#dispatch-panel", "#schedule", "#dispatch", "#fb-log"):
            assert not page.is_visible(sel), sel
        assert page.is_visible("#sagat")
        # a view arriving during the freeze (the next tick, a reschedule) does not bring anything back
        send(fb_view(151.0, sagat, schedule=SCHEDULE + [("build8", "robot", 301.5, 377.5)]))
    assert "build8" not in on_the_page(page) and "301.5" not in on_the_page(page)

    # Table 1 whole: the objective questions on Table 2's task names, and every Likert statement with its five labels
    body = page.inner_text("#sagat")
    for q in (1, 5, 9, 13, 17):
        assert page.is_visible(f"#sagat .question[data-question='{q}']") and TABLE_1[q] in body
    assert "Fetch B" in body and "Build F" in body  # fetch2, build7 as Table 2 names them
    for q in LIKERT_STATEMENTS:
        box = page.locator(f"#sagat .statement[data-statement='{q}']")
        assert box.is_visible() and TABLE_1[q] in box.inner_text(), q
        labels = box.locator("label").all_inner_texts()
        assert [s.strip() for s in labels] == list(LIKERT_LABELS), labels
    assert page.locator("#sagat .statement").count() == 15
    if os.environ.get("MIXTEAM_SAGAT_SHOT"):  # what the person sees during the freeze
        page.screenshot(path=os.environ["MIXTEAM_SAGAT_SHOT"], full_page=True)

    # sending needs every statement rated
    page.check("#sagat input[data-question='1'][data-agent='robot'][data-task='build3']")
    page.click("#send-sagat")
    page.wait_for_timeout(200)
    assert sent == [] and "not rated" in page.inner_text("#sagat-why")
    values = {q: 1 + i % 5 for i, q in enumerate(LIKERT_STATEMENTS)}
    for q, v in list(values.items())[:-1]:
        page.check(f"#sagat input[data-statement='{q}'][data-value='{v}']")
    page.click("#send-sagat")
    page.wait_for_timeout(200)
    assert sent == [] and page.inner_text("#sagat-why").endswith("20 not rated.")
    page.check(f"#sagat input[data-statement='20'][data-value='{values[20]}']")
    page.click("#send-sagat")
    page.wait_for_timeout(200)
    assert len(sent) == 1 and sent[0]["type"] == "sagat", sent
    assert {r["question"]: r["value"] for r in sent[0]["ratings"]} == values
    assert {"question": 1, "agent": "robot", "tasks": ["build3"]} in sent[0]["responses"]
    answer = fb.sagat(sent[0])  # the gateway takes it: the message carries the ratings
    assert isinstance(answer, SagatAnswer) and {r.question: r.value for r in answer.ratings} == values
    assert "fetch2" not in on_the_page(page)  # still blank until the gateway's next view

    # the probe answered: the displays come back as they were
    after = fb.view(152.0)
    assert after["sagat"] is None
    send(fb_view(152.0))
    assert not page.is_visible("#sagat")
    back = page.inner_text("body")
    assert all(x in back for x in SHOWN), back
    assert page.locator("#schedule tr[data-scheduled]").count() == 4
    assert page.locator("#dispatch [data-act='start'][data-subtask='build7']").count() == 1


def test_the_gateway_sends_nothing_of_the_team_state_while_frozen():
    from protocols.messages import Schedule, ScheduledSubtask
    fb = the_gateway_frozen()
    fb.schedule = Schedule(entries=tuple(ScheduledSubtask(subtask=s, member=m, start=a, finish=b) for s, m, a, b in SCHEDULE),
                           makespan=263.5)
    fb.dispatch = {d["subtask"]: dict(d) for d in MINE}
    v = fb.view(150.0)
    assert v["sagat"] and v["schedule"] == [] and v["dispatch"] == [] and v["allocation"] is None
    assert [s["question"] for s in v["sagat"]["statements"]] == list(LIKERT_STATEMENTS)
    frame = {"type": "sagat", "responses": [], "ratings": [{"question": q, "value": 3} for q in LIKERT_STATEMENTS[:-1]]}
    with pytest.raises(Exception, match="20 not rated"):
        fb.sagat(frame)
    with pytest.raises(Exception, match="value: 1-5"):
        fb.sagat({**frame, "ratings": frame["ratings"] + [{"question": 20, "value": 6}]})
    assert fb.sagat({**frame, "ratings": frame["ratings"] + [{"question": 20, "value": 5}]}).ratings[-1].value == 5
    assert fb.view(151.0)["schedule"]  # answered: the team's state is sent again
