"""The simulation clock. One owner (the world, or the launcher before a world
exists) publishes ticks; peers read time only from them.

realtime: tick k at wall time k*dt; fast: at k*dt/speed; lockstep: tick k+1 only
after every simulated member acknowledged tick k (as fast as they go)."""
from __future__ import annotations

import threading
import time
from typing import Callable

import msgspec
import zenoh

from . import codec, history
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
        self._pub = history.publisher(session, keys.clock, congestion_control=zenoh.CongestionControl.BLOCK)
        self._acks = session.declare_subscriber(keys.all_tick_acks, self._on_ack) if mode == "lockstep" else None
        self._wall0: float | None = None
        self.alive: tuple[str, ...] | None = None  # said with each tick (Tick.alive): the owner sets it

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

    def settle(self, should_abort: Callable[[], bool] = lambda: False, stall_timeout: float = 120.0) -> bool:
        """Wait until the next tick may go: every lockstep member acknowledged this one (or, paced, the next is
        due). False if ``should_abort`` said stop first. A lockstep member silent for ``stall_timeout`` wall
        seconds stalls the run (long enough for a first compile of the engine's kernels on a busy machine,
        about 45 s; a dead member is forgotten at once by its liveliness instead). Settled, it stays settled
        until ``step``: what the launcher does here (a fault) lands between two ticks in every run."""
        if self.tick < 0:
            return True
        if self.mode == "lockstep":
            deadline = time.monotonic() + stall_timeout
            with self._cond:
                while any(self._acked.get(m, -1) < self.tick for m in self.waiting_for):
                    if should_abort():
                        return False
                    if time.monotonic() > deadline:
                        raise LockstepStalled(f"no acknowledgement of tick {self.tick} from {', '.join(self.lagging())}")
                    self._cond.wait(0.05)
            return True
        if self._wall0 is None:
            self._wall0 = time.monotonic()
        rate = 1.0 if self.mode == "realtime" else self.speed
        due = self._wall0 + (self.tick + 1) * self.dt / rate
        while (pause := due - time.monotonic()) > 0:
            if should_abort():
                return False
            time.sleep(min(pause, 0.05))
        return True

    def step(self, should_abort: Callable[[], bool] = lambda: False, stall_timeout: float = 120.0) -> float:
        """Publish the next tick once settled (``settle``). Returns its sim time."""
        if not self.settle(should_abort, stall_timeout):
            return self.time
        self.tick += 1
        with self._cond:
            expect, self._sent = tuple(sorted(self._sent, key=lambda m: (m.sender, m.seq))), []
        body = Tick(tick=self.tick, time=round(self.tick * self.dt, 9), dt=self.dt, mode=self.mode,
                    expect=expect if self.mode == "lockstep" else (), alive=self.alive)
        self._pub.put(codec.encode(codec.make(self.keys.team, self.sender, self._seq, body.time, body)))
        self._seq += 1
        return body.time

    def close(self) -> None:
        if self._acks is not None:
            self._acks.undeclare()
        self._pub.undeclare()


class ClockSpec(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """The clock a world peer owns on the wall clock (the launcher gives it in PeerSettings.own_clock)."""

    mode: ClockMode
    dt: float
    speed: float = 1.0
    # fast mode: the simulated members that acknowledge ticks (PeerSettings.pace_ack_every) and how far (simulated
    # s) the clock may run ahead of the slowest of them, so that on a busy machine the team slows down together
    # instead of drifting apart. A member whose liveliness token goes is not waited for (until it acks again), nor
    # one silent for ``stall_s`` wall seconds (a member stuck for good must not stop the team).
    members: tuple[str, ...] = ()
    slack: float = 2.0
    stall_s: float = 60.0


class PacedClock:
    """The world's clock in ``fast`` and ``realtime`` mode: its owner steps physics to a tick's time first and
    publishes the tick after, so no tick is ever ahead of the physics.

    fast: tick k is due at ``wall0 + k*dt/speed`` at the earliest; when the physics is slower, ticks come as it
    goes (the session runs slower than asked, members never drift from the world), and the pace starts again
    from there. realtime: due by the wall clock; when the physics falls more than a tick behind, the next tick
    jumps to the wall clock's time (the owner steps the whole gap at once) and ``behind`` says by how much."""

    def __init__(self, spec: ClockSpec):
        if spec.dt <= 0 or spec.speed <= 0:
            raise ValueError("the clock needs dt > 0 and speed > 0")
        self.spec = spec
        self.rate = spec.speed if spec.mode == "fast" else 1.0
        self.tick = -1
        self.time = 0.0
        self.wall0: float | None = None
        self.behind_max = 0.0  # realtime: the largest gap (simulated s) a tick had to catch up
        self.catch_ups = 0
        self.acked: dict[str, float] = {}  # member -> the time of the last tick it acknowledged
        self.waiting_for = set(spec.members) if spec.mode == "fast" else set()
        self.held_s = 0.0  # wall seconds the clock waited for members

    def ack(self, member: str, time_s: float) -> None:
        self.acked[member] = max(self.acked.get(member, -1.0), time_s)
        if member in self.spec.members:
            self.waiting_for.add(member)  # back (or late): wait for it again

    def slowest(self) -> list[str]:
        """The members more than ``slack`` behind the clock (the next tick waits for them)."""
        limit = self.time - self.spec.slack
        return sorted(m for m in self.waiting_for if self.acked.get(m, -1.0) < limit - 1e-9)

    @property
    def started(self) -> bool:
        return self.wall0 is not None

    def start(self, tick: int, time_s: float) -> None:
        """Take over from ``tick`` (the launcher's tick 0, or where a restarted owner's team is)."""
        self.tick, self.time = tick, time_s
        self.wall0 = time.monotonic() - time_s / self.rate

    def due(self) -> float:
        """The monotonic time the next tick is due."""
        return self.wall0 + (self.tick + 1) * self.spec.dt / self.rate

    def next(self) -> tuple[int, float, float]:
        """The next tick's number and time, and how far (simulated s) it jumps to catch up (0 if not)."""
        now, dt = time.monotonic(), self.spec.dt
        k = self.tick + 1
        behind = (now - self.due()) * self.rate  # simulated s the physics is late
        jump = 0.0
        if behind > dt:
            if self.spec.mode == "realtime":  # keep to the wall clock: step the whole gap in one tick
                k_wall = int((now - self.wall0) * self.rate / dt)
                jump = (k_wall - k) * dt
                k = k_wall
                self.catch_ups += 1
                self.behind_max = max(self.behind_max, behind)
            else:  # fast: never ahead of the physics; pace again from here
                self.wall0 = now - k * dt / self.rate
        self.tick, self.time = k, round(k * dt, 9)
        return k, self.time, jump


class ClockWatch:
    """The launcher's view of a clock that a world owns: the time of the last tick heard. It has the parts of
    ``ClockSource`` the launcher drives (``time``, ``step``, ``forget``...), ``step`` waiting for time to move."""

    mode = "world"

    def __init__(self, session: zenoh.Session, keys: TeamKeys, owner: str, sender: str = "clock"):
        self.owner, self.tick, self.time, self.wall = owner, -1, 0.0, time.monotonic()
        self._cond = threading.Condition()
        self._session, self._keys, self._sender = session, keys, sender
        self._seq = 1  # the launcher's tick 0 was its seq 0
        self._last: Tick | None = None
        self._sub = session.declare_subscriber(keys.clock, self._on_tick)
        self.waiting_for: set[str] = set()

    def hand_over(self) -> None:
        """Give time to a restarted owner: the last tick again, from the launcher, for it to take over from."""
        with self._cond:
            last = self._last
        if last is None:
            return
        body = Tick(tick=last.tick, time=last.time, dt=last.dt, mode=last.mode)
        t = last.time
        self._session.put(self._keys.clock, codec.encode(codec.make(self._keys.team, self._sender, self._seq, t, body)))
        self._seq += 1

    def _on_tick(self, sample: zenoh.Sample) -> None:  # Zenoh's thread: record and notify only
        env = codec.decode(sample.payload.to_bytes())
        if isinstance(env, codec.DecodeError) or not isinstance(env.body, Tick) or env.sender != self.owner:
            return
        with self._cond:
            if env.body.tick > self.tick:
                self.tick, self.time, self.wall = env.body.tick, env.body.time, time.monotonic()
                self._last = env.body
            self._cond.notify_all()

    def settle(self, should_abort: Callable[[], bool] = lambda: False, stall_timeout: float = 0.0) -> bool:
        return True  # the owner paces its own ticks

    def step(self, should_abort: Callable[[], bool] = lambda: False, stall_timeout: float = 0.0) -> float:
        with self._cond:
            self._cond.wait(0.05)
            return self.time

    def silent_for(self) -> float:
        """Wall seconds since the owner's last tick."""
        with self._cond:
            return time.monotonic() - self.wall

    def note_sent(self, sender: str, key: str, seq: int) -> None:
        pass  # only lockstep announces messages

    def forget(self, member: str) -> None:
        pass

    def rejoin(self, member: str) -> None:
        pass

    def close(self) -> None:
        self._sub.undeclare()
