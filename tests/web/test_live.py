"""The experimenter's live view of a real team on the fast clock, in the real browser: the board fills,
the schedule ahead and the belief are drawn, every member is live with its lag, and an injected fault
appears as it happens. The live view publishes nothing, so the recording has no sender it would add."""
from __future__ import annotations

import threading

import pytest

from deploy.run.launcher import LaunchError
from tests.conftest import DEMO, messages, run_team

FAST_DEMO = DEMO.replace('mode = "lockstep"', 'mode = "fast"\nspeed = 6.0') + """
[[faults]]
at = 30.0
member = "fetch"
fault = "fail_task"
"""


def test_the_live_view_follows_a_running_team(write_team, tmp_path, page):
    team = write_team(FAST_DEMO)
    result: dict = {}
    out = tmp_path / "run"
    th = threading.Thread(target=lambda: result.update(r=run_team(team, out, live="127.0.0.1:0")), daemon=True)
    th.start()
    url_file = out / "live.url"
    page.wait_for_function("() => true")
    for _ in range(600):  # the launcher writes the URL once the router is up
        if url_file.exists():
            break
        page.wait_for_timeout(50)
    url = url_file.read_text().strip()
    page.goto(url)
    page.wait_for_selector(".spot[data-state=placed_correct]", timeout=60_000)
    page.wait_for_selector("#gantt rect.bar", timeout=30_000)
    page.wait_for_selector("#belief path.trace-1", timeout=30_000)
    for name in ("planner", "participant", "fetch"):
        page.wait_for_selector(f"#members tr[data-member={name}] .dot.up", timeout=30_000)
    page.wait_for_selector("#incidents li[data-kind=fault]", timeout=60_000)
    assert "fail_task for fetch" in page.inner_text("#incidents")
    lags = page.locator("#members tr[data-member=participant] td").all_inner_texts()
    assert lags[4].endswith(" s")  # its lag behind the clock
    lanes = page.eval_on_selector_all("#gantt text.lane", "els => els.map(e => e.textContent)")
    assert set(lanes) <= {"participant", "fetch"} and lanes
    th.join(120)
    assert result["r"].outcome == "completed"
    assert {row[1] for row in messages(out)} <= {"recorder", "planner", "participant", "fetch", "clock", "launcher", ""}


def test_the_live_view_needs_the_wall_clock(write_team, tmp_path):
    with pytest.raises(LaunchError, match="wall clock"):
        run_team(write_team(DEMO), tmp_path / "run", live="127.0.0.1:0")


def test_the_live_view_of_a_replay(tmp_path, page):
    from deploy.record.replay import replay_run
    from protocols.session import free_endpoint
    from tests.conftest import REPO

    rec = tmp_path / "rec"
    assert run_team(REPO / "deploy" / "demo.toml", rec).outcome == "completed"
    urls: list[str] = []
    done: dict = {}
    th = threading.Thread(target=lambda: done.update(n=replay_run(rec, speed=15, listen=(free_endpoint(),),
                                                                  live="127.0.0.1:0", on_live=urls.append)),
                          daemon=True)
    th.start()
    for _ in range(400):
        if urls:
            break
        page.wait_for_timeout(50)
    page.goto(urls[0])
    page.wait_for_selector(".spot[data-state=placed_correct]", timeout=30_000)
    page.wait_for_selector("#gantt rect.bar", timeout=30_000)
    assert "demo: live view" in page.inner_text("h1")
    th.join(60)
    assert done["n"] > 0
