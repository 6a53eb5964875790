"""A restarted dispatch planner rebuilds its loop from the team's recording (issue 29), as the kitting planner does
(``planner.kitting.recovery``): what the dead planner handled is handled again, in the order the peer layer
handled it in lockstep (``protocols.peer``): at each tick, the members' messages stamped before it (by time,
sender, number), then the joins and leaves the tick brings, then the tick itself; what members said after the last
recorded tick last (it came while the planner was down: no live copy follows). What the loop says meanwhile is not
sent again: it was sent, and is in the recording.

The planner's own recorded dispatches are what the members were told: after each tick they overwrite the
loop's (a no-op when the replay repeats the dead planner's decisions, as in lockstep, where the engine's search
is bounded by work; a correction where the clock bounded it). When the replay did not end on the schedule the
dead planner last published, or told a member something the recording lacks (the planner died between its
decision and its publication), the loop reschedules the rest from what has happened, and what is missing is
sent. Back, the planner says the schedule in force again (for the members and pages that listen, and as the
answer to its own failure that the audit looks for)."""
from __future__ import annotations

import sqlite3
from dataclasses import dataclass, field
from pathlib import Path

import msgspec

from protocols import codec
from protocols.keys import TeamKeys
from protocols.messages import Dispatch, Envelope, Schedule, SessionEnd, Tick


@dataclass
class Recovered:
    last_time: float = -1.0  # the last tick handled: live ticks up to it were handled already
    seen: set[tuple[str, int]] = field(default_factory=set)  # (sender, seq) of the members' messages replayed
    replayed: int = 0
    ticks: int = 0
    matches: bool = True  # the replay's last schedule is the one the dead planner published last
    resend: list = field(default_factory=list)  # what the dead planner decided and the recording lacks


def send_key(keys: TeamKeys, s) -> str:
    """The key a loop's ``Send`` goes out on: ``command/<member>``, the schedule or the session."""
    return keys.command(s.member) if s.channel == "command" else keys.schedule if s.channel == "schedule" \
        else keys.session


def _wire(body) -> bytes:
    """A body as the replay compares it: a schedule without its solve time (wall seconds, never the same)."""
    if isinstance(body, Schedule):
        body = msgspec.structs.replace(body, solve_ms=0.0)
    return msgspec.json.encode(body)


def _rows(recording: str | Path, keys: TeamKeys, members: tuple[str, ...], planner: str) -> list[tuple]:
    con = sqlite3.connect(f"file:{recording}?mode=ro", uri=True)
    try:
        marks = ",".join("?" * len(members))
        return con.execute(
            f"SELECT time, key, sender, seq, kind, payload FROM messages WHERE kind != 'dropped' AND ("
            f"key IN ({marks}) OR key = ? OR key = ? OR sender = ?) ORDER BY id",
            (*(keys.action(m) for m in members), keys.world_event, keys.clock, planner)).fetchall()
    finally:
        con.close()


def rebuild(loop, recording: str | Path, keys: TeamKeys, planner: str) -> Recovered:
    """Replay ``recording`` through ``loop`` (a dispatch lab's loop: ``members``, ``on_action``, ``on_world``,
    ``on_member``, ``on_tick``, ``recorded_dispatch``, ``resume``)."""
    members = tuple(loop.members)
    rec = Recovered()
    inputs: list[tuple[float, str, int, str, Envelope]] = []  # (time, sender, seq, key, envelope)
    ticks: list[Envelope] = []
    told: list[tuple[float, str, Envelope]] = []  # the planner's own messages: (time, key, envelope)
    for t, key, sender, seq, _kind, payload in _rows(recording, keys, members, planner):
        env = codec.decode(payload) if payload is not None else None
        if not isinstance(env, Envelope):
            continue
        if key == keys.clock:
            if isinstance(env.body, Tick):
                ticks.append(env)
        elif sender == planner:
            told.append((env.time, key, env))
        else:
            inputs.append((env.time, env.sender, env.seq, key, env))
    inputs.sort(key=lambda e: e[:3])
    ticks.sort(key=lambda e: e.body.tick)
    dispatches = [(t, env.body) for t, key, env in told if isinstance(env.body, Dispatch)]
    sent = {(key, _wire(env.body)) for _t, key, env in told}
    ended = any(isinstance(env.body, SessionEnd) for _t, _k, env in told)
    last_schedule = next((env.body for _t, _k, env in reversed(told) if isinstance(env.body, Schedule)), None)
    i = j = 0
    alive: set[str] | None = None
    said: list[tuple[float, object]] = []  # (time, Send) the loop returned
    schedule = None
    for tick_env in ticks:
        tick, now = tick_env.body, tick_env.body.time
        while i < len(inputs) and inputs[i][0] < now:
            _t, sender, seq, key, env = inputs[i]
            i += 1
            out = loop.on_world(env, now) if key == keys.world_event else loop.on_action(env, now)
            said += [(now, s) for s in out]
            rec.seen.add((sender, seq))
            rec.replayed += 1
        if tick.alive is not None:
            up = set(tick.alive) & set(members)
            if alive is not None:
                for m in sorted(alive - up):
                    loop.on_member(m, False)
                for m in sorted(up - alive):
                    loop.on_member(m, True)
            alive = up
        said += [(now, s) for s in loop.on_tick(tick, now)]
        rec.ticks += 1
        rec.last_time = now
        while j < len(dispatches) and dispatches[j][0] <= now:
            loop.recorded_dispatch(dispatches[j][1])
            j += 1
    # what members said at or after the last tick in the recording: published while this planner was down, so no
    # live copy comes; the next tick would have taken it first (a pilot planner restarted at 263 s never heard Burra
    # finish fetch24 at 263 s and dispatched nothing more)
    for _t, sender, seq, key, env in inputs[i:]:
        out = loop.on_world(env, rec.last_time) if key == keys.world_event else loop.on_action(env, rec.last_time)
        said += [(rec.last_time, s) for s in out]
        rec.seen.add((sender, seq))
        rec.replayed += 1
    for t, s in said:
        key = send_key(keys, s)
        if isinstance(s.body, Schedule):
            schedule = s
        lost = not ended if isinstance(s.body, SessionEnd) else t >= rec.last_time and (key, _wire(s.body)) not in sent
        if lost:
            rec.resend.append(s)  # decided in its last moment and lost with it
    rec.matches = last_schedule is None or (schedule is not None and _wire(schedule.body) == _wire(last_schedule))
    if rec.matches and schedule is not None and schedule not in rec.resend and not ended:
        rec.resend.append(schedule)  # the schedule in force, said again by the planner that is back
    if not rec.matches:
        rec.resend += loop.resume("the planner restarted: the schedule rebuilt from the recording is not the one "
                                  "it last published")
    return rec


__all__ = ["Recovered", "rebuild", "send_key"]
