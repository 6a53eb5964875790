"""The 3D view's data: the lab's model and its frames (``protocols.view``), from a running team or a recording.

``Timeline`` keeps the latest ``ViewModel`` and every ``ViewFrame`` in time order; ``hear(key, payload)`` takes a
message as it comes from Zenoh (the live view), ``from_recording(run)`` reads a run folder's ``session.sqlite``.
A frame lists only what moved since the frame before it; ``state_at(t)`` folds the frames up to ``t`` into every
body's pose there (what a viewer shows at ``t``, what the MCAP export and the tests check against).
"""
from __future__ import annotations

import bisect
import sqlite3
import threading
from pathlib import Path

import msgspec

from protocols import codec
from protocols.keys import TeamKeys
from protocols.messages import Envelope
from protocols.view import ViewFrame, ViewFrames, ViewModel

VIEW_KINDS = ("view_model", "view_frames")


class Timeline:
    """The view of one session: ``model`` (None until the world published it) and ``frames`` in time order."""

    def __init__(self, team: str = ""):
        self.team = team
        self.model: ViewModel | None = None
        self.frames: list[ViewFrame] = []
        self._times: list[float] = []
        self.ended = False
        self._lock = threading.Lock()  # the live view's Zenoh callbacks append while the page server reads

    # ---- filling it --------------------------------------------------------------------------------------------
    def add(self, body) -> None:
        with self._lock:
            if isinstance(body, ViewModel):
                self.model = body
            elif isinstance(body, ViewFrames):
                for f in body.frames:
                    if self._times and f.t < self._times[-1]:  # a restarted world goes back to its recorded time
                        i = bisect.bisect_left(self._times, f.t)
                        del self.frames[i:], self._times[i:]
                    self.frames.append(f)
                    self._times.append(f.t)

    def hear(self, key: str, payload: bytes) -> bool:
        """A message from the team (any key): True if it was part of the view. Undecodable payloads are ignored
        (the peers and the recorder report them)."""
        env = codec.decode(payload)
        if not isinstance(env, Envelope):
            return False
        if self.team and env.team != self.team:
            return False
        if env.kind == "session_end":
            self.ended = True
        if isinstance(env.body, (ViewModel, ViewFrames)):
            self.add(env.body)
            return True
        return False

    @classmethod
    def from_recording(cls, rundir: str | Path) -> "Timeline":
        db = Path(rundir) / "session.sqlite"
        if not db.exists():
            raise FileNotFoundError(f"{db} not found: give a run folder made by `mixteam run`")
        con = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
        try:
            rows = con.execute("SELECT payload FROM messages WHERE kind IN (?, ?) AND payload IS NOT NULL "
                               "ORDER BY time, id", VIEW_KINDS).fetchall()
            team = con.execute("SELECT key FROM messages WHERE key LIKE 'mixteam/%' LIMIT 1").fetchone()
        finally:
            con.close()
        tl = cls(team[0].split("/")[1] if team else "")
        for (payload,) in rows:
            tl.hear("", payload)
        tl.ended = True
        return tl

    # ---- reading it ----------------------------------------------------------------------------------------------
    def since(self, n: int) -> list[ViewFrame]:
        with self._lock:
            return self.frames[max(0, n):]

    @property
    def duration(self) -> float:
        return self._times[-1] if self._times else 0.0

    def state_at(self, t: float) -> dict[str, tuple[float, ...]]:
        """Every body's pose at ``t`` (its last frame at or before ``t``; static bodies from the model)."""
        with self._lock:
            poses = {b.name: tuple(b.pose) for b in self.model.bodies} if self.model else {}
            end = bisect.bisect_right(self._times, t + 1e-9)
            start = 0
            for i in range(end - 1, -1, -1):  # from the last keyframe before t: it holds every moving body
                if self.frames[i].key:
                    start = i
                    break
            for f in self.frames[start:end]:
                for p in f.poses:
                    poses[p.name] = tuple(p.pose)
            return poses

    def frame_at(self, t: float) -> ViewFrame | None:
        with self._lock:
            i = bisect.bisect_right(self._times, t + 1e-9) - 1
            return self.frames[i] if i >= 0 else None


def watched(keys: TeamKeys) -> list[str]:
    """The keys a live 3D view listens to."""
    return [keys.view_model, keys.view_frames, keys.session]


def to_json(obj) -> bytes:
    return msgspec.json.encode(obj)
