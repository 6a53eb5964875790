"""Rebuild a planner's state from the team's recording after a restart: the board
and the belief come from replaying the recorded actions through the same loop, in
the order the planner handled them (a tick's own commands before the messages
stamped with that tick, which it handled at the next one)."""
from __future__ import annotations

import sqlite3
from dataclasses import dataclass
from pathlib import Path

from protocols import codec
from protocols.actions import ACTION_TYPES
from protocols.keys import TeamKeys
from protocols.messages import AckFinish, Command
from protocols.subtask import TaskBoard

from .loop import KittingLoop


@dataclass
class Recovered:
    next_seq: int  # the planner's next sequence number (it continues its own numbering)
    last_board: TaskBoard | None  # the last board the planner published before it stopped
    replayed: int  # events applied
    last_time: float
    seen: set[tuple[str, int]]  # (sender, seq) of every message replayed: not to be handled twice
    matches: bool  # replaying up to the last board's time gave that board


def rebuild(loop: KittingLoop, recording: str | Path, keys: TeamKeys, planner: str, human: str, robot: str) -> Recovered:
    con = sqlite3.connect(f"file:{recording}?mode=ro", uri=True)
    try:
        rows = con.execute(
            "SELECT time, key, sender, seq, kind, payload FROM messages WHERE key IN (?, ?, ?, ?) OR sender = ?",
            (keys.action(human), keys.action(robot), keys.command(robot), keys.alive(robot), planner)).fetchall()
    finally:
        con.close()
    events = []
    next_seq, last_board, last_time, last_board_time = 0, None, 0.0, -1.0
    for time, key, sender, seq, kind, payload in rows:
        if sender == planner and seq >= 0:
            next_seq = max(next_seq, seq + 1)
            if kind == "task_board":
                env = codec.decode(payload)
                if not isinstance(env, codec.DecodeError) and (last_board is None or env.body.version >= last_board.version):
                    last_board, last_board_time = env.body, env.time
        last_time = max(last_time, time)
        if kind == "member_down" and key == keys.alive(robot):
            events.append(((time, 1, sender, 0), ("robot_gone", None)))
            continue
        if payload is None or key == keys.alive(robot):
            continue
        env = codec.decode(payload)
        if isinstance(env, codec.DecodeError):
            continue
        phase = 0 if key == keys.command(robot) else 1
        events.append(((env.time, phase, env.sender, env.seq), (key, env)))
    events.sort(key=lambda e: e[0])
    seen = {(env.sender, env.seq) for _, (key, env) in events if key != "robot_gone"}
    # The planner handled messages stamped before its last board's time, and its own commands up to it:
    # the state after those must be that board; what came later (while it was down) is applied after.
    horizon = last_board_time if last_board is not None else -1.0
    handled = [e for e in events if e[0][0] < horizon or (e[0][1] == 0 and e[0][0] <= horizon)]
    later = events[len(handled):] if handled == events[:len(handled)] else [e for e in events if e not in handled]
    replayed = _apply(loop, handled, keys, human, robot)
    matches = last_board is None or (last_board.states == loop.board.states and last_board.busy == loop.board.busy)
    replayed += _apply(loop, later, keys, human, robot)
    return Recovered(next_seq, last_board, replayed, last_time, seen, matches)


def _apply(loop: KittingLoop, events: list, keys: TeamKeys, human: str, robot: str) -> int:
    replayed = 0
    for (time, *_), (key, env) in events:
        if key == "robot_gone":
            loop.robot_gone()
        elif isinstance(env.body, Command) and key == keys.command(robot):
            if not loop.robot_available:  # the planner had taken a restarted robot back: it commanded it again
                loop.robot_back()
            loop.apply_robot(env.body.action, time)
        elif isinstance(env.body, AckFinish):
            role = "human" if env.sender == human else "robot"
            loop.finished(role, env.body.subtask, env.body.ok)
        elif isinstance(env.body, ACTION_TYPES) and env.sender == human:
            loop.human_action(env.body, time)
        else:
            continue
        replayed += 1
    return replayed
