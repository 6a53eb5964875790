"""The example device member (deploy/examples/device_member.py: zenoh, MessagePack and the JSON schema,
none of mixteam's peer classes) joins a running team from another process as its robot and completes
its work: the session ends with every spot placed and the robot's placements in the record."""
from __future__ import annotations

import json
import subprocess
import sys
import threading
import time

import pytest

from .conftest import DEMO, OPEN, REPO, messages, run_team

EXAMPLE = REPO / "deploy" / "examples" / "device_member.py"


def external_fetch(text: str, speed: float = 10.0) -> str:
    text = text.replace('mode = "lockstep"   # realtime | fast | lockstep', f'mode = "fast"\nspeed = {speed}')
    assert 'name = "fetch"\nkind = "fetch"' in text
    return text.replace('name = "fetch"\nkind = "fetch"', 'name = "fetch"\nkind = "fetch"\nexternal = true\nlockstep = false')


def start_device(endpoint: str, team: str, *extra: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, str(EXAMPLE), "--connect", endpoint, "--team", team, "--name", "fetch",
                             "--max-wall", "240", *extra], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


@pytest.mark.timeout(400)
def test_example_device_member_joins_and_does_the_robots_work(tmp_path, write_team):
    team = write_team(external_fetch(DEMO) + OPEN)  # an open team: the device joins without a credential
    out = tmp_path / "run"
    box: dict = {}
    runner = threading.Thread(target=lambda: box.update(result=run_team(team, out)), daemon=True)
    runner.start()
    spec = out / "peers" / "planner.json"
    end = time.monotonic() + 60
    while not spec.exists() and time.monotonic() < end:  # the router is up once the launcher starts members
        time.sleep(0.05)
    endpoint = json.loads(spec.read_text())["zenoh"]["connect"][0]
    device = start_device(endpoint, "demo")
    try:
        runner.join(300)
        assert not runner.is_alive(), "the session did not end"
        text, _ = device.communicate(timeout=30)
    finally:
        if device.poll() is None:
            device.kill()
            device.wait()
    result = box["result"]
    assert result.outcome == "completed", result.reason
    assert device.returncode == 0, text
    assert "fetch joined team demo" in text and "session over" in text
    s = result.summary
    assert s["all_placed_correctly"] is True
    assert s["placed_by"].get("fetch", 0) >= 1, s["placed_by"]  # the device did some of the work
    acks = messages(out, "key LIKE '%/action/fetch'")
    kinds = [k for _, _, _, k, _, _ in acks]
    assert {sender for _, sender, _, _, _, _ in acks} == {"fetch"}
    assert kinds.count("ack_start") >= 1 and kinds.count("ack_finish") == kinds.count("ack_start")
    assert not messages(out, "kind = 'dropped' AND key LIKE '%/action/fetch'")  # every message passed the checks
    up = messages(out, "kind IN ('member_up', 'member_down') AND key LIKE '%/alive/fetch'")
    assert [k for _, _, _, k, _, _ in up][:1] == ["member_up"]
