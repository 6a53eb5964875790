"""What the experimenter's live view knows of a running team, built from the messages it hears.

Zenoh's callback thread only queues the raw samples (``hear``, ``hear_token``); they are decoded when a
page asks (``snapshot``), so a live view nobody looks at costs the team one append per message. A message's
lag is the clock's time when it was heard minus the time it is stamped with (as deploy/record/lag.py measures it
from a recording; a stamp ahead of the clock counts as 0)."""
from __future__ import annotations

import threading
import time
from collections import deque

import msgspec

from protocols import codec
from protocols.security import decode_dropped

INCIDENT_KINDS = frozenset({"rejection", "fault", "estop", "skill_failed", "zone_violation"})
MAX_QUEUE = 200_000  # samples waiting to be decoded (a page that never asks does not grow memory without end)
MAX_BELIEF = 5_000
MAX_INCIDENTS = 2_000


class LiveState:
    def __init__(self, team: str, members: list[tuple[str, str]], mode: str = ""):
        self.team, self.mode = team, mode
        self.members = {name: {"name": name, "kind": kind, "alive": False, "heard": None, "lag": None,
                               "lag_max": 0.0, "messages": 0} for name, kind in members}
        self._queue: deque = deque(maxlen=MAX_QUEUE)
        self._lock = threading.Lock()
        self.clock = {"time": 0.0, "tick": -1, "wall": None, "mode": mode}
        self.board: dict | None = None
        self.schedule: dict | None = None
        self.schedules = 0
        self.dispatched: dict[str, dict] = {}  # fetch/build: subtask -> member, state, times
        self.beliefs: list[tuple[float, float, float]] = []
        self.incidents: list[dict] = []
        self.ended: dict | None = None
        self.lost = 0  # samples dropped because the queue was full

    # --- Zenoh's thread: queue only -----------------------------------------------------------------
    def hear(self, key: str, payload: bytes) -> None:
        if len(self._queue) == MAX_QUEUE:
            self.lost += 1
        self._queue.append((time.time(), key, payload))

    def hear_token(self, member: str, up: bool) -> None:
        self._queue.append((time.time(), None, (member, up)))

    # --- a page's request: decode what was heard, then answer ------------------------------------------
    def snapshot(self, since: int = 0, belief_since: int = 0) -> dict:
        """Everything a page draws; incidents and belief points from ``since`` / ``belief_since`` on (a page
        keeps what it has)."""
        with self._lock:
            while self._queue:
                wall, key, payload = self._queue.popleft()
                if key is None:
                    self._token(wall, *payload)
                else:
                    self._message(wall, key, payload)
            now = time.time()
            members = [dict(m, heard_ago=None if m["heard"] is None else round(now - m["heard"], 2))
                       for m in self.members.values()]
            return {"team": self.team, "clock": dict(self.clock), "board": self.board, "schedule": self.schedule,
                    "schedules": self.schedules, "dispatched": list(self.dispatched.values()),
                    "belief": self.beliefs[belief_since:], "belief_count": len(self.beliefs), "members": members,
                    "incidents": self.incidents[since:], "incident_count": len(self.incidents),
                    "ended": self.ended, "lost": self.lost}

    def _token(self, wall: float, member: str, up: bool) -> None:
        m = self.members.setdefault(member, {"name": member, "kind": "", "alive": False, "heard": None,
                                             "lag": None, "lag_max": 0.0, "messages": 0})
        m["alive"] = up
        if not up:
            self._incident(self.clock["time"], member, "member_down", f"{member}'s liveliness token went away")

    def _message(self, wall: float, key: str, payload: bytes) -> None:
        if "/audit/" in key:  # a peer's report of a message it dropped (JSON, not an envelope)
            d = decode_dropped(payload)
            if d is not None:
                self._incident(self.clock["time"], key.rsplit("/", 1)[-1], "dropped",
                               f"{d.kind} #{d.seq} from {d.sender!r} on {d.key}: {d.reason}")
            return
        env = codec.decode(payload)
        if isinstance(env, codec.DecodeError):
            self._incident(self.clock["time"], "", "invalid", f"on {key}: {env.reason} {env.detail}".strip())
            return
        body = env.body
        kind = msgspec.inspect.type_info(type(body)).tag
        m = self.members.get(env.sender)
        if kind == "tick":
            if body.time >= self.clock["time"]:
                self.clock.update(time=body.time, tick=body.tick, wall=wall, mode=body.mode)
            if m is not None:  # the clock's owner (a world on the wall clock) is heard with each tick
                m.update(heard=wall, messages=m["messages"] + 1, lag=0.0)
            return
        if m is not None:
            m["heard"] = wall
            m["messages"] += 1
            m["lag"] = round(max(0.0, self.clock["time"] - env.time), 3)
            m["lag_max"] = max(m["lag_max"], m["lag"])
        if kind == "task_board":
            self.board = msgspec.to_builtins(body)
        elif kind == "schedule":
            self.schedule = dict(msgspec.to_builtins(body), at=env.time)
            self.schedules += 1
        elif kind == "belief" and len(self.beliefs) < MAX_BELIEF:
            self.beliefs.append((env.time, body.mean_following, body.mean_error))
        elif kind in ("dispatch", "ack_start", "ack_finish"):
            self._dispatch(kind, env.time, msgspec.to_builtins(body))
        elif kind == "session_end":
            self.ended = {"time": env.time, "by": env.sender, "reason": body.reason}
        if kind in INCIDENT_KINDS:
            self._incident(env.time, env.sender, kind, _describe(kind, msgspec.to_builtins(body)))

    def _dispatch(self, kind: str, t: float, b: dict) -> None:
        sub = str(b["subtask"])
        d = self.dispatched.setdefault(sub, {"subtask": sub, "member": b["member"], "state": "dispatched",
                                             "start": None, "finish": None})
        d["member"] = b["member"]
        if kind == "ack_start":
            d.update(state="working", start=t)
        elif kind == "ack_finish":
            d.update(state="done" if b.get("ok", True) else "failed", finish=t)

    def _incident(self, t: float, sender: str, kind: str, detail: str) -> None:
        if len(self.incidents) < MAX_INCIDENTS:
            self.incidents.append({"n": len(self.incidents), "time": round(t, 3), "sender": sender, "kind": kind,
                                   "detail": detail})


def _describe(kind: str, b: dict) -> str:
    if kind == "rejection":
        return f"{b.get('of_kind')} #{b.get('of_seq')} of {b.get('of_sender')}: {b.get('reason')}"
    if kind == "fault":
        return f"{b.get('fault')} for {b.get('member')} {b.get('detail') or ''}".strip()
    if kind == "estop":
        return ("engaged" if b.get("engaged") else "released") + (f": {b['reason']}" if b.get("reason") else "")
    return ", ".join(f"{k} {v}" for k, v in b.items() if k != "kind")
