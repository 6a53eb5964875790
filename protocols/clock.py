"""The simulation clock. One owner (the world, or the launcher before a world
exists) publishes ticks; peers read time only from them.

realtime: tick k at wall time k*dt; fast: at k*dt/speed; lockstep: tick k+1 only
after every simulated member acknowledged tick k (as fast as they go)."""
from __future__ import annotations

import threading
import time
from typing import Callable

import zenoh

from . import codec
from .keys import TeamKeys
from .messages import ClockMode, Sent, Tick, TickAck


class LockstepStalled(RuntimeError):
    pass


class ClockSource:
    def __init__(self, session: zenoh.Session, keys: TeamKeys, mode: ClockMode, dt: float,
                 speed: float = 1.0, members: set[str] | None = None, sender: str = "clock"):
        if dt <= 0 or speed <= 0:
            raise ValueError("the clock needs dt > 0 and speed > 0")
        self.keys, self.mode, self.dt, self.speed = keys, mode, dt, speed
        self.sender = sender
        self.waiting_for: set[str] = set(members or ())
        self.tick = -1
        self._seq = 0
        self._acked: dict[str, int] = {}
        self._sent: list[Sent] = []  # published during the current tick, announced with the next
        self._cond = threading.Condition(threading.RLock())
        self._pub = session.declare_publisher(keys.clock, congestion_control=zenoh.CongestionControl.BLOCK)
        self._acks = session.declare_subscriber(keys.all_tick_acks, self._on_ack) if mode == "lockstep" else None
        self._wall0: float | None = None

    @property
    def time(self) -> float:
        return max(self.tick, 0) * self.dt

    def _on_ack(self, sample: zenoh.Sample) -> None:  # Zenoh's thread: record and notify only
        env = codec.decode(sample.payload.to_bytes())
        if isinstance(env, codec.DecodeError) or not isinstance(env.body, TickAck):
            return
        with self._cond:
            self._acked[env.sender] = max(self._acked.get(env.sender, -1), env.body.tick)
            self._sent.extend(env.body.sent)
            self._cond.notify_all()

    def note_sent(self, sender: str, key: str, seq: int) -> None:
        """The clock owner published a message itself (a fault): announce it with the next tick."""
        with self._cond:
            self._sent.append(Sent(sender, key, seq))

    def forget(self, member: str) -> None:
        """A member left (died, or was killed by a fault plan): stop waiting for it."""
        with self._cond:
            self.waiting_for.discard(member)
            self._cond.notify_all()

    def rejoin(self, member: str) -> None:
        """A (restarted) member is back: wait for it again from the next tick on."""
        with self._cond:
            self._acked[member] = max(self._acked.get(member, -1), self.tick)
            self.waiting_for.add(member)

    def lagging(self) -> list[str]:
        with self._cond:
            return sorted(m for m in self.waiting_for if self._acked.get(m, -1) < self.tick)

    def step(self, should_abort: Callable[[], bool] = lambda: False, stall_timeout: float = 30.0) -> float:
        """Publish the next tick (after pacing or acknowledgements). Returns its sim time."""
        if self.tick >= 0:
            if self.mode == "lockstep":
                deadline = time.monotonic() + stall_timeout
                with self._cond:
                    while any(self._acked.get(m, -1) < self.tick for m in self.waiting_for):
                        if should_abort():
                            return self.time
                        if time.monotonic() > deadline:
                            raise LockstepStalled(f"no acknowledgement of tick {self.tick} from {', '.join(self.lagging())}")
                        self._cond.wait(0.05)
            else:
                if self._wall0 is None:
                    self._wall0 = time.monotonic()
                rate = 1.0 if self.mode == "realtime" else self.speed
                due = self._wall0 + (self.tick + 1) * self.dt / rate
                while (pause := due - time.monotonic()) > 0 and not should_abort():
                    time.sleep(min(pause, 0.05))
        self.tick += 1
        with self._cond:
            expect, self._sent = tuple(sorted(self._sent, key=lambda m: (m.sender, m.seq))), []
        body = Tick(tick=self.tick, time=round(self.tick * self.dt, 9), dt=self.dt, mode=self.mode,
                    expect=expect if self.mode == "lockstep" else ())
        self._pub.put(codec.encode(codec.make(self.keys.team, self.sender, self._seq, body.time, body)))
        self._seq += 1
        return body.time

    def close(self) -> None:
        if self._acks is not None:
            self._acks.undeclare()
        self._pub.undeclare()
