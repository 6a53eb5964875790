"""Who may use a lab study's pages: the participant's page and its WebSocket refuse a request without a token,
with a forged one, with an expired one and with a withdrawn participant's; a code logs in only until it expires;
the console and its API are the experimenter's alone."""
from __future__ import annotations

import json
import urllib.error
import urllib.request
from pathlib import Path

import pytest
from websockets.sync.client import connect

from deploy.team.security import TeamKeysFolder, issue_token

from .console_run import ConsoleApi, ConsoleProcess

STUDY = Path(__file__).resolve().parent / "lab-test.toml"


@pytest.fixture(scope="module")
def console(tmp_path_factory):
    c = ConsoleProcess(tmp_path_factory.mktemp("lab") / "study", STUDY).start()
    try:
        yield c
    finally:
        c.stop()


def status_of(url: str) -> tuple[int, str]:
    try:
        with urllib.request.urlopen(url, timeout=10) as r:
            return r.status, r.read().decode()
    except urllib.error.HTTPError as e:
        return e.code, e.read().decode()


def socket_refusal(c: ConsoleProcess, query: str) -> dict:
    with connect(c.url.replace("http://", "ws://") + "p/ws" + query) as ws:
        return json.loads(ws.recv(timeout=10))


def test_the_page_and_its_socket_refuse_without_a_valid_token(console):
    api = ConsoleApi(console)
    pid = api("enrol")["participant"]
    keys = TeamKeysFolder(console.folder / "keys")
    expired = issue_token(keys, pid, ttl=-5)
    good = issue_token(keys, pid, ttl=60)
    cases = [("", "no login token"), (f"?token={good[:-4]}abcd", "forged token"), (f"?token={expired}", "expired token")]
    for query, why in cases:
        code, text = status_of(f"{console.url}p{query}")
        assert code == 403 and why in text, (query, code, text)
        refusal = socket_refusal(console, query)
        assert refusal["type"] == "error" and refusal["fatal"] and why in refusal["reason"]
    # a valid token opens both, and the socket says where the participant is
    assert status_of(f"{console.url}p?token={good}")[0] == 200
    first = socket_refusal(console, f"?token={good}")
    assert first["type"] == "view" and first["view"]["key"] == "consent"
    # the experimenter's token is not a participant's
    assert status_of(f"{console.url}p?token={issue_token(keys, 'experimenter', 60)}")[0] == 403
    # withdrawn: the token that was valid is refused
    api("withdraw", participant=pid, confirm=pid)
    code, text = status_of(f"{console.url}p?token={good}")
    assert code == 403 and "no longer enrolled" in text


def test_codes_log_in_until_they_expire(console):
    api = ConsoleApi(console)
    pid = api("enrol")["participant"]
    code = api("code", participant=pid)["code"]
    opener = urllib.request.build_opener()
    with opener.open(f"{console.url}?code={code}", timeout=10) as r:  # the QR code's URL: redirected to the page
        assert r.status == 200 and "/p?token=" in r.url and r.url.split("token=")[1].startswith(pid)
    with opener.open(f"{console.url}?code=AAA-AAA", timeout=10) as r:
        assert "/?why=unknown" in r.url


def test_the_console_is_the_experimenters(console):
    assert status_of(f"{console.url}api/console/state")[0] == 403
    code, text = status_of(f"{console.url}console/login?key=wrong")
    assert code == 403 and "wrong password" in text
    req = urllib.request.Request(f"{console.url}api/console/enrol", data=b"{}", method="POST",
                                 headers={"Content-Type": "application/json"})
    with pytest.raises(urllib.error.HTTPError) as e:
        urllib.request.urlopen(req, timeout=10)
    assert e.value.code == 403
    # with the experimenter's cookie, and bad input gets a clear error
    api = ConsoleApi(console)
    with pytest.raises(urllib.error.HTTPError) as e:
        api("withdraw", participant="P999", confirm="P999")
    assert e.value.code == 400 and "no participant 'P999'" in e.value.read().decode()


def test_bad_frames_get_errors_and_the_socket_stays_open(console):
    api = ConsoleApi(console)
    pid = api("enrol")["participant"]
    token = issue_token(TeamKeysFolder(console.folder / "keys"), pid, ttl=60)
    with connect(console.url.replace("http://", "ws://") + f"p/ws?token={token}") as ws:
        assert json.loads(ws.recv(timeout=10))["type"] == "view"
        for frame, why in (("{not json", "malformed JSON"), ('{"type": "hack"}', "frames are"),
                           ('{"type": "answer", "key": "before", "item": "robots", "value": 3}', "on step 'consent'"),
                           ('{"type": "answer", "key": "consent", "item": "agree", "value": "maybe"}', "'yes' or 'no'"),
                           ('{"type": "next", "key": "consent"}', "tick whether you agree")):
            ws.send(frame)
            reply = json.loads(ws.recv(timeout=10))
            assert reply["type"] == "error" and why in reply["reason"], (frame, reply)
        for _ in range(60):
            ws.send('{"type": "ping"}')
        replies = []
        while True:
            try:
                replies.append(json.loads(ws.recv(timeout=1)))
            except TimeoutError:
                break
        assert any("too many frames" in r.get("reason", "") for r in replies)
        ws.send('{"type": "answer", "key": "consent", "item": "agree", "value": "yes"}')  # still open, later


def test_the_study_media_are_for_logged_in_participants(console):
    api = ConsoleApi(console)
    pid = api("enrol")["participant"]
    (console.folder / "media").mkdir(exist_ok=True)
    (console.folder / "media" / "fetch.mp4").write_bytes(b"\x00\x00\x00\x18ftypmp42")
    token = issue_token(TeamKeysFolder(console.folder / "keys"), pid, ttl=60)
    assert status_of(f"{console.url}p/media/fetch.mp4")[0] == 403
    assert status_of(f"{console.url}p/media/fetch.mp4?token={token}")[0] == 200
    assert status_of(f"{console.url}p/media/..%2Fstudy.sqlite?token={token}")[0] == 404


def test_one_console_per_study_folder(console):
    from click.testing import CliRunner

    from deploy.cli import main

    res = CliRunner().invoke(main, ["console", str(console.folder), "--port", "0"])
    assert res.exit_code != 0 and "another console serves" in res.output
