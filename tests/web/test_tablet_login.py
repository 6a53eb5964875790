"""With the team secured, a page logs in with the short-lived token of the URL the launcher prints
(deploy.team.security.issue_token); without it, or with a forged one, the page and its socket are refused with
the reason, and the token stays out of summary.json."""
from __future__ import annotations

import json
import urllib.error
import urllib.request

import pytest
from websockets.sync.client import connect

from .tablet_session import TeamRun, team_with_tablet


@pytest.mark.timeout(300)
def test_pages_log_in_with_the_printed_token(tmp_path, page):
    text = team_with_tablet("demo.toml", speed=4.0, params='body = "nominal"').replace(
        "[[peers]]", '[security]\nenabled = "on"\n\n[[peers]]', 1)
    out = tmp_path / "run"
    with TeamRun(text, out) as run:
        login = run.url("participant")
        base, token = login.split("?token=")
        info = out / "tablets" / "participant.json"
        assert info.stat().st_mode & 0o077 == 0  # the login URL is the owner's only
        for url, why in ((base, "no login token"), (f"{base}?token={token[:-4]}abcd", "forged token")):
            with pytest.raises(urllib.error.HTTPError) as e:
                urllib.request.urlopen(url, timeout=10)
            assert e.value.code == 403 and why in e.value.read().decode()
        with connect(base.replace("http://", "ws://") + "ws") as ws:
            refusal = json.loads(ws.recv(timeout=10))
            assert refusal["type"] == "error" and refusal["fatal"] and "no login token" in refusal["reason"]
        page.goto(login)
        # logged in: the page is connected, its member is up, and the secured session runs with it
        page.wait_for_function("document.querySelector('#status').dataset.status === 'running'", timeout=60_000)
        page.wait_for_function("document.querySelectorAll('#board .spot').length === 20", timeout=30_000)
        assert page.inner_text("#title").startswith("participant")
        run.end("the test is over")
        result = run.wait(60)
    assert result.outcome == "completed", result.reason
    assert result.summary["tablets"] == {"participant": base}
    assert "token" not in (out / "summary.json").read_text()
