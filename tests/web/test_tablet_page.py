"""The tablet page on its own in a real browser, its gateway played by the test over the page's WebSocket:
a view comes with every tick, and the page must not replace the button under the person's finger."""
from __future__ import annotations

import json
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
