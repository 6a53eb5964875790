"""The planner peer as the only writer of the board: a real tablet-like client (this
test) joins as an external member; infeasible and malformed actions are rejected with
a reason and change nothing; the planner keeps running."""
from __future__ import annotations

import io
import queue
import threading
import time

from rich.console import Console

from deploy.run.launcher import Launcher
from deploy.team.teamfile import load_team
from protocols import codec
from protocols.actions import make_action
from protocols.keys import TeamKeys
from protocols.messages import Rejection, SessionEnd
from protocols.session import ZenohSettings, free_endpoint, open_session
from protocols.subtask import SubtaskState, TaskBoard

TEAM = """
team = "tablet"
scenario = "kitting-lite"
seed = 3
[clock]
mode = "fast"
speed = 20.0
dt = 0.5
max_time = 600.0
[zenoh]
router = "{router}"
[security]
enabled = "off"  # an open team: the test speaks for the external tablet member without a credential
[[peers]]
name = "planner"
kind = "planner"
[peers.params]
human = "tablet"
robot = "fetch"
[[peers]]
name = "fetch"
kind = "fetch"
[[peers]]
name = "tablet"
kind = "human"
external = true
lockstep = false
"""


def test_rejections_leave_the_board_unchanged(tmp_path):
    endpoint = free_endpoint()
    path = tmp_path / "team.toml"
    path.write_text(TEAM.format(router=endpoint))
    launcher = Launcher(load_team(path), tmp_path / "run", console=Console(file=io.StringIO()), progress=False)
    box = {}
    thread = threading.Thread(target=lambda: box.setdefault("result", launcher.run()))
    thread.start()
    keys = TeamKeys("tablet")
    inbox: queue.Queue = queue.Queue()
    time.sleep(0.5)
    session = open_session(ZenohSettings(mode="client", connect=(endpoint,)))
    entities = [
        session.declare_subscriber(keys.board, lambda s: inbox.put(codec.decode(s.payload.to_bytes()))),
        session.declare_subscriber(keys.command("tablet"), lambda s: inbox.put(codec.decode(s.payload.to_bytes()))),
    ]
    entities.append(session.liveliness().declare_token(keys.alive("tablet")))
    seq = iter(range(1000))

    def send(body):
        session.put(keys.action("tablet"), codec.encode(codec.make("tablet", "tablet", next(seq), 0.0, body)))

    def next_message(kind, timeout=10.0):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            try:
                env = inbox.get(timeout=0.1)
            except queue.Empty:
                continue
            if not isinstance(env, codec.DecodeError) and isinstance(env.body, kind):
                return env.body
        return None

    try:
        board = next_message(TaskBoard, 30)
        assert board is not None and board.count(SubtaskState.INITIAL) == 20

        send(make_action("H1", 2, color=board.pattern[1]))  # breaks the spot order of W1
        rejection = next_message(Rejection)
        assert rejection is not None and "spot order" in rejection.reason and rejection.of_kind == "select_task"

        send(make_action("R1", 1, color=board.pattern[0]))  # the robot's action, sent by the human
        rejection = next_message(Rejection)
        assert rejection is not None and "is the human and cannot take the robot's action R1" in rejection.reason

        session.put(keys.action("tablet"), b"\x93\x01\x02")  # not an envelope at all
        rejection = next_message(Rejection)
        assert rejection is not None and rejection.of_kind == "invalid" and "malformed" in rejection.reason

        assert next_message(TaskBoard, 0.5) is None  # nothing changed, nothing was published

        send(make_action("H1", 1, color=board.pattern[0]))  # a feasible one: accepted
        after = next_message(TaskBoard)
        assert after is not None and after.version == board.version + 1
        assert after.activity_of("human").subtask == 1 and after.state(1) is SubtaskState.INITIAL
    finally:
        # the experimenter ends it (a member may not: issue #16, the launcher's second-line check)
        session.put(keys.session, codec.encode(codec.make("tablet", "experimenter", 0, 0.0,
                                                          SessionEnd(reason="test over"))))
        thread.join(60)
        for e in reversed(entities):
            e.undeclare()
        session.close()
    result = box["result"]
    assert result.outcome == "completed" and "test over" in result.reason
    planner = next(p for p in result.summary["peers"] if p["name"] == "planner")
    assert planner["exit_code"] == 0  # it kept running until told to stop
