"""The runtime every peer stands on: a Zenoh session opened from explicit
settings (``protocols.session``), a liveliness token, one inbox of everything the peer's loop handles
(``protocols.inbox``: the team's messages through one Zenoh FIFO channel, queries
and liveliness by callback in their place), the simulation clock (the one it
reads, or on the wall clock the one a world owns: ``own_clock``), and a clean
close of every declared entity on exit, SIGTERM and SIGINT."""
from __future__ import annotations

import logging
import queue
import signal
import threading
import time
from typing import Any, Callable, ClassVar

import msgspec
import zenoh

from . import codec, history
from .clock import PacedClock
from .inbox import Inbox
from .keys import TeamKeys
from .link import HOLD_MAX_S, Held, LinkWatch, ask_caches, missed_in_order
from .messages import Body, Envelope, Rejection, Sent, Tick, TickAck
from .security import SIDE_SEQ, Guard, RateLimit, encode_dropped
from .session import PeerSettings, open_session

log = logging.getLogger("mixteam.peer")


# seconds (wall) during which a new publisher's puts go by the full key expression instead (see publish)
FRESH_PUBLISHER_S = 1.0
ASK_AGAIN_S = 2.0  # fetch_cached asks every cache once more after this long (measured: with the router's
# access control on, a restarted recorder lost 15 messages published while its subscription's route was made)

AUDIT_RATE = 50  # drop reports a peer publishes per second at most

_STOP = object()
_OWN_TICK = ("own_tick",)  # the clock this peer owns is due
FUTURE_TICKS = 2  # a message stamped more than this many ticks ahead of our clock waits for the clock
FAR_TICKS, FAR_S = 20, 30.0  # one stamped further ahead than both is refused, not held (a forgery)
MSG_RATE, MSG_BURST = 5000.0, 5000.0  # messages a second per sender and key that a peer takes (wall clock)
INVALID_RATE = 20.0  # malformed payloads a second per key that a peer answers (the rest: logged, counted)
PRETICK_MAX = 100_000  # lockstep: messages kept to be judged at the first tick
PAST_S = 5.0  # one stamped this far behind our clock is logged (and handled, in order)
# What the inbox holds, each a tuple tagged with one of these (Zenoh's callbacks put them there):
_MSG, _CLOCK, _QUERY, _MEMBER = "msg", "clock", "query", "member"
_LINK, _CACHED, _RESYNCED = "link", "cached", "resynced"  # the link cut or back (protocols.link)


def _direct(callback: Callable) -> zenoh.handlers.Callback:
    """Run ``callback`` on Zenoh's own thread (it only enqueues), sparing the extra
    Python thread hop of zenoh-python's default indirect callbacks."""
    return zenoh.handlers.Callback(callback, indirect=False)


class Peer:
    """Base of every peer. Subclasses declare subscriptions in ``setup`` and act in
    ``on_message`` / ``on_tick``; they publish with ``publish``. All of it runs on the
    peer's own loop thread, never on Zenoh's callback thread."""

    kind: ClassVar[str] = "peer"
    settings_type: ClassVar[type | None] = None  # a msgspec Struct for ``params``
    # On stop, keep handling what is still arriving until this long passes in quiet
    # (the recorder: the others have stopped, their last messages may be in flight).
    drain_on_stop: ClassVar[float] = 0.0
    # Declare the member's liveliness token when the peer starts. A tablet gateway declares it itself,
    # only while a page is connected (the person on the page is the member).
    alive_on_start: ClassVar[bool] = True

    def __init__(self, settings: PeerSettings):
        self.settings = settings
        self.name = settings.name
        self.keys = TeamKeys(settings.team)
        self.params = self._params(settings)
        self.now = 0.0
        self.session: zenoh.Session | None = None
        self.log = logging.getLogger(f"mixteam.{settings.kind}.{settings.name}")
        # A restarted member numbers on from far above its last life's numbers, so that the others'
        # replay check (a sender's seq must grow) takes it (the planner continues its own numbering).
        self._seq = settings.restarted << 32
        # What goes beside the publications (answers to queries, its own requests, pace acknowledgements) counts on
        # its own, from the upper half of the instance's numbers: a query arrives whenever its asker sends it, so
        # an answer that took a publishing number would shift the numbers of what this peer publishes in the tick
        # (a lockstep record would then depend on when the query came); and the publications' numbers stay
        # gapless, so that the audit can tell a message the recorder missed (deploy.record.audit).
        self._answer_seq = (settings.restarted << 32) | SIDE_SEQ
        self.guard = Guard(self.keys, settings.roster)
        self.dropped = 0  # messages refused by the guard
        self._audit_window = (0.0, 0, 0)  # (window start, reports sent in it, drops not reported)
        self._inbox = Inbox(queue.SimpleQueue())  # one FIFO of everything the loop handles (protocols.inbox)
        self._held: list[tuple[Callable, Envelope]] = []
        self._sent: list[Sent] = []  # published since the last tick acknowledgement (lockstep)
        self._acked_tick = -1
        self._watching = False  # watch_members was called
        self._alive_seen: set[str] = set()  # lockstep: the members up as the last tick said
        self._deferred: list[tuple] = []  # ticks that came while waiting for announced messages
        self._patterns: list[zenoh.KeyExpr] = []  # what this peer subscribes to
        self._subs: list[tuple[str, Callable, bool, int]] = []  # (key, handler, raw, channel)
        self._before_cut: dict | None = None  # the guard's windows when the link was cut (protocols.link)
        self._taken_since: set[tuple] = set()
        self._resync: Held | None = None  # while the caches answer after the link is back
        self._entities: list[Any] = []
        self._publishers: dict[str, zenoh.Publisher] = {}
        self._fresh: dict[str, float] = {}  # key -> until when its new publisher is bypassed (publish)
        self._early_caches: dict[str, Any] = {}  # key -> the cache of what went out while its publisher was bypassed
        self._running = False
        self.exit_code = 0
        self.clock = PacedClock(settings.own_clock) if settings.own_clock else None
        self._dt = settings.own_clock.dt if settings.own_clock else 0.1  # the last tick's dt
        self._future: list[tuple[float, str, int, Callable, Envelope]] = []  # stamped ahead of our clock
        # messages held for the clock, logged as late, and malformed ones left unanswered (beyond INVALID_RATE)
        self.stamps = {"future": 0, "past": 0, "invalid_unanswered": 0, "missed_on_cut": 0}
        self._limit = RateLimit(MSG_RATE, MSG_BURST)
        self._pretick: list[tuple] = []  # lockstep: (handler, key, envelope, channel) that came before any tick
        self._invalid_limit = RateLimit(INVALID_RATE, INVALID_RATE)
        self._ticked = False  # no clock heard yet: nothing to hold a message for

    # --- for subclasses ---------------------------------------------------------
    def _params(self, settings: PeerSettings):
        """``params`` as this kind's settings Struct; a missing or wrong one is a clear error naming the peer."""
        if self.settings_type is None:
            return settings.params
        try:
            return msgspec.convert(settings.params, self.settings_type, strict=False)
        except msgspec.ValidationError as e:
            fields = ", ".join(f.name for f in msgspec.structs.fields(self.settings_type))
            raise ValueError(f"{settings.kind} peer {settings.name!r}: its params are wrong: {e} "
                             f"(params.* of a {settings.kind} are: {fields})") from None

    def setup(self) -> None:
        """Declare subscriptions (``subscribe``) and member watches here."""

    def on_tick(self, tick: Tick) -> None:
        """Called once per clock tick, after the messages that arrived before it."""

    def on_member(self, member: str, alive: bool) -> None:
        """A member's liveliness token appeared or disappeared (see ``watch_members``)."""

    def on_invalid(self, key: str, error: codec.DecodeError, payload: bytes) -> None:
        """A payload that did not decode: logged, answered with a Rejection when the key
        names its member (``action/<member>``), and the peer keeps running."""
        self.log.warning("dropped a malformed message on %s: %s", key, error)
        member = self.keys.member_of(key)
        if member is not None and key == self.keys.action(member):
            self.publish(self.keys.command(member), Rejection(
                of_sender=member, of_seq=-1, of_kind="invalid", reason=str(error)))

    def on_idle(self) -> None:
        """Called when nothing is waiting, before the loop blocks for the next message."""

    def teardown(self) -> None:
        """Last words before the session closes (may still publish)."""

    # --- API -----------------------------------------------------------------------
    def subscribe(self, key: str, handler: Callable[[Envelope], None], *, raw: bool = False) -> None:
        """Deliver every message on ``key`` to ``handler(envelope)`` on the peer loop.
        With ``raw=True`` the handler gets ``(key, payload_bytes)`` and nothing is decoded."""
        if not zenoh.KeyExpr(self.keys.everything).includes(zenoh.KeyExpr(key)):
            raise ValueError(f"{self.name}: {key!r} is not a key of team {self.keys.team!r} ({self.keys.everything})")
        channel = len(self._patterns)  # the guard's replay check is per subscription
        self._inbox.route(key, lambda k, payload: (_MSG, handler, k, payload, raw, channel))
        self._patterns.append(zenoh.KeyExpr(key))
        self._subs.append((key, handler, raw, channel))

    def fetch_cached(self, key: str, handler: Callable[[str, bytes], None], timeout: float = 10.0) -> None:
        """Ask every publisher's cache (protocols.history) on ``key`` for what it holds, as soon as this peer hears
        of the publisher (its liveliness token: the router then routes to its cache); each sample goes to
        ``handler(key, payload)`` on the peer loop, as a raw subscription's would; the caller drops what it has
        (the recorder). Not zenoh.ext's AdvancedSubscriber: its history lost a publisher's cached samples when
        live ones came first (a restarted subscriber missed the outage of one publisher in three, or of all, in 5
        tries of 6), and with its recovery on, a team's recorder lost 3 to 14 live messages a demo session
        that the plain subscriber gets (0 in 3 runs)."""
        inbox = self._inbox
        asked: set[str] = set()

        def on_reply(reply: zenoh.Reply) -> None:  # Zenoh's thread: hand off only
            if reply.ok is not None:
                inbox.put((_MSG, handler, history.published_key(str(reply.ok.key_expr)), reply.ok.payload.to_bytes(),
                           True, None))

        def ask(cached: str) -> None:
            session = self.session
            if session is not None and not session.is_closed():
                session.get(history.adv(cached), _direct(on_reply), timeout=timeout,
                            consolidation=zenoh.ConsolidationMode.NONE, accept_replies=zenoh.ReplyKeyExpr.ANY)

        def on_publisher(sample: zenoh.Sample) -> None:  # Zenoh's thread: a query, then hand off only
            cached = str(sample.key_expr).split("/@adv/", 1)[0]
            if sample.kind == zenoh.SampleKind.PUT and cached not in asked:
                asked.add(cached)
                ask(cached)

        def again() -> None:  # what was published between a cache's answer and our subscription's route
            for cached in list(asked):
                ask(cached)

        for pattern in history.cache_tokens(key):
            self._entities.append(self.session.liveliness().declare_subscriber(
                pattern, _direct(on_publisher), history=True))
        timer = threading.Timer(ASK_AGAIN_S, again)
        timer.daemon = True
        timer.start()

    def serve(self, key: str, handler: Callable[[Envelope], Body]) -> None:
        """Answer queries on ``key`` (a member's skill interface, say): ``handler(envelope)``
        runs on the peer loop and returns the reply body. A request that does not decode is
        answered with a Rejection."""
        inbox = self._inbox

        def on_query(query: zenoh.Query) -> None:  # Zenoh's thread: hand off only
            payload = query.payload.to_bytes() if query.payload is not None else b""
            inbox.put((_QUERY, handler, str(query.key_expr), payload, query))

        self._entities.append(self.session.declare_queryable(key, _direct(on_query)))

    def request(self, key: str, body: Body, timeout: float = 5.0) -> Envelope | None:
        """Query ``key`` and return the first valid reply, or None if none came (a queryable
        that dies mid-query returns no reply and no error: treat None as a failure)."""
        env = codec.make(self.keys.team, self.name, self._answer_seq, self.now, body)
        self._answer_seq += 1
        for reply in self.session.get(key, payload=codec.encode(env), timeout=timeout):
            if reply.ok is not None:
                answer = codec.decode(reply.ok.payload.to_bytes())
                if isinstance(answer, Envelope):
                    return answer
        return None

    def _answer(self, handler: Callable, key: str, payload: bytes, query: zenoh.Query) -> None:
        env = codec.decode(payload)
        if isinstance(env, codec.DecodeError):
            self.log.warning("refused a malformed request on %s: %s", key, env)
            body = Rejection(of_sender=self.keys.member_of(key) or "", of_seq=-1, of_kind="invalid", reason=str(env))
        elif (why := self.guard.check(key, env, "query")) is not None:
            self._drop(key, env, why)
            body = Rejection(of_sender=env.sender, of_seq=env.seq, of_kind=env.kind, reason=why)
        else:
            body = handler(env)
        answer = codec.make(self.keys.team, self.name, self._answer_seq, self.now, body)
        self._answer_seq += 1
        try:
            query.reply(key, codec.encode(answer))
        finally:
            query.drop()  # tells the asker no more replies come (else it waits for its timeout)

    def watch_members(self) -> None:
        """Report members' liveliness to ``on_member`` (including those already up). In lockstep from the
        ticks (Tick.alive, the launcher's view: each join and leave at the tick it came with, the same in every
        run of a seed); otherwise from the peer's own liveliness subscription, as it happens."""
        self._watching = True
        if self.settings.lockstep:
            return
        inbox = self._inbox
        keys = self.keys

        def on_token(sample: zenoh.Sample) -> None:
            member = keys.member_of(str(sample.key_expr))
            inbox.put((_MEMBER, member, sample.kind == zenoh.SampleKind.PUT))

        self._entities.append(self.session.liveliness().declare_subscriber(keys.all_alive, _direct(on_token), history=True))

    def publish(self, key: str, body: Body) -> Envelope:
        env = codec.make(self.keys.team, self.name, self._seq, self.now, body)
        self._seq += 1
        self._put(key, codec.encode(env))
        if self.settings.lockstep:
            self._sent.append(Sent(self.name, key, env.seq))
        return env

    def _put(self, key: str, data: bytes) -> None:
        pub = self._publishers.get(key)
        if pub is None:
            # Block rather than drop when a link is congested: a team's messages are its record; and cached, for a
            # recorder that comes back after a crash (protocols.history)
            pub = self._publishers[key] = history.publisher(self.session, key,
                                                            congestion_control=zenoh.CongestionControl.BLOCK)
            self._fresh[key] = time.monotonic() + FRESH_PUBLISHER_S
            self._early_caches[key] = history.early_publisher(self.session, key)
        if key in self._fresh and time.monotonic() < self._fresh[key]:
            # a put on a publisher declared a moment before can be lost in the router ("Route data with unknown
            # scope", eclipse-zenoh/zenoh#980: a kitting planner's session end, the first message on its key,
            # never arrived): the full key expression instead, until the declaration has settled; and into the
            # key's early cache, which delivers to nobody, for a recorder that was down then (protocols.history)
            self.session.put(key, data, congestion_control=zenoh.CongestionControl.BLOCK)
            self._early_caches[key].put(data)
        else:
            self._fresh.pop(key, None)
            pub.put(data)

    def _drop(self, key: str, env: Envelope, reason: str) -> None:
        """Refuse a message that the guard turned down: log it, and report it on ``audit/<me>`` for the
        recording (a plain put: no sequence number, not announced, so a lockstep run is unchanged)."""
        self.dropped += 1
        if self.dropped <= 50 or self.dropped % 1000 == 0:  # a flood must not flood the log
            self.log.warning("dropped %s #%d from %r on %s: %s (%d dropped so far)",
                             env.kind, env.seq, env.sender, key, reason, self.dropped)
        # At most AUDIT_RATE reports a second: a flood of forgeries must not become a flood of reports;
        # the next report counts the drops left out (``more``).
        start, sent, more = self._audit_window
        now = time.monotonic()
        if now - start >= 1.0:
            start, sent = now, 0
        if sent >= AUDIT_RATE:
            self._audit_window = (start, sent, more + 1)
            return
        self._audit_window = (start, sent + 1, 0)
        if self.session is not None and not self.session.is_closed():
            report = msgspec.structs.replace(self.guard.dropped(self.name, key, env, reason), more=more)
            self.session.put(self.keys.audit(self.name), encode_dropped(report))

    def reject(self, env: Envelope, reason: str) -> None:
        """Answer a message with a Rejection on its sender's command key, and log it."""
        self.log.info("rejected %s #%d from %s: %s", env.kind, env.seq, env.sender, reason)
        self.publish(self.keys.command(env.sender), Rejection(
            of_sender=env.sender, of_seq=env.seq, of_kind=env.kind, reason=reason))

    def stop(self, code: int = 0) -> None:
        """Ask the loop to end after the current step."""
        self.exit_code = code
        self._inbox.put(_STOP)

    # --- the loop --------------------------------------------------------------------
    def _deliver(self, handler: Callable, key: str, payload: bytes, raw: bool, channel: int = 0) -> None:
        if raw:
            handler(key, payload)
            return
        env = codec.decode(payload)
        if isinstance(env, codec.DecodeError):
            if self._invalid_limit.allow(key):
                self.on_invalid(key, env, payload)
            else:
                self.stamps["invalid_unanswered"] += 1  # a flood of garbage must not become a flood of rejections
            return
        if self.settings.lockstep and not self._ticked:  # judged at the first tick, once we know the time
            if (why := self.guard.check(key, env, channel, take=False)) is not None:
                self._drop(key, env, why)
            elif len(self._pretick) >= PRETICK_MAX:
                self._drop(key, env, f"no clock yet: more than {PRETICK_MAX} messages before the first tick")
            else:
                self._pretick.append((handler, key, env, channel))
            return
        self._admit(handler, key, env, channel)

    def _admit(self, handler: Callable, key: str, env: Envelope, channel: int, late_ok: bool = False) -> None:
        """A decoded message judged whole (the guard, its stamp, its sender's rate) before anything of it is
        taken: only then does its sender's replay window move. ``late_ok``: one a cache gave after a cut."""
        if (why := self.guard.check(key, env, channel, take=False, late_ok=late_ok)
                or self._implausible(key, env)) is not None:
            self._drop(key, env, why)
            return
        self.guard.take(key, env, channel)
        if self._before_cut is not None:
            self._taken_since.add((channel, env.sender, key, env.seq))
        if self.settings.lockstep:
            self._held.append((handler, env))  # acted on at the next tick boundary
        elif self._ticked and env.time > self.now + FUTURE_TICKS * self._dt:
            # stamped ahead of our clock (a sender whose ticks came sooner): wait for the clock, in stamp order
            self.stamps["future"] += 1
            if self.stamps["future"] <= 20:
                self.log.info("%s #%d from %s is stamped t=%.2f, ahead of our clock %.2f: held until then",
                              env.kind, env.seq, env.sender, env.time, self.now)
            self._future.append((env.time, env.sender, env.seq, handler, env))
            self._future.sort(key=lambda f: f[:3])
        else:
            if env.time < self.now - PAST_S and env.kind != "tick" and not late_ok:  # (a cache's: late by nature)
                self.stamps["past"] += 1
                if self.stamps["past"] <= 20 or self.stamps["past"] % 1000 == 0:
                    self.log.warning("%s #%d from %s is stamped t=%.2f, %.1f s behind our clock (%d so far)",
                                     env.kind, env.seq, env.sender, env.time, self.now - env.time, self.stamps["past"])
            handler(env)

    def _far(self) -> float:
        """How far ahead of our clock a stamp may be (beyond: refused)."""
        return max(FAR_S, FAR_TICKS * self._dt)

    # --- the link cut and back (protocols.link) ---------------------------------------------------------
    def _watch_link(self) -> None:
        if any(not raw for _k, _h, raw, _c in self._subs):
            watch = LinkWatch(self.name, self.keys.member_of, self._inbox.put, _LINK)
            # not on Zenoh's own thread: its tokens go while it closes the lost session, and a wake put from there
            # deadlocked the session (the client never reconnected)
            self._entities.append(self.session.liveliness().declare_subscriber(
                self.keys.all_alive, watch.on_token, history=True))

    def _on_link(self, back: bool) -> None:
        """Cut: hold what comes live from now on. Back: ask the caches; the hold ends when they have answered."""
        if not back:
            if self._resync is not None:
                return
            self._before_cut, self._taken_since = self.guard.windows(), set()
            self._resync = held = Held()
            self.log.info("every other member's token went: the link is cut (or the team has ended)")
            timer = threading.Timer(HOLD_MAX_S, lambda: self._inbox.put((_RESYNCED, held, True)))
            timer.daemon = True
            timer.start()
            return
        held = self._resync
        if held is None or held.back or self.session is None:
            return
        held.back = True
        inbox = self._inbox
        keys = [(key, handler, channel) for key, handler, raw, channel in self._subs if not raw]
        held.asking = len(keys)
        for key, handler, channel in keys:
            ask_caches(self.session, key, lambda k, p, h=handler, ch=channel: inbox.put((_CACHED, h, k, p, ch)),
                       lambda: inbox.put((_RESYNCED, held, False)))

    def _resynced(self, held: Held, ran_out: bool) -> None:
        """One key's caches have answered, or a cut's hold ran out with no link back: when the caches of every key
        have answered, or the hold ran out, hand on what was missed."""
        if held is not self._resync or ran_out and held.back:
            return  # an earlier cut's; or the caches are being asked (each query has its own timeout)
        if not ran_out:
            held.asking -= 1
            if held.asking > 0:
                return
        self._resync = None
        missed: dict[str, int] = {}
        for cached, handler, key, env, channel in missed_in_order(held, self._before_cut or {}, self._taken_since):
            if not isinstance(env, Envelope):
                self._deliver(handler, key, env, False, channel)
            elif cached:
                missed[key] = missed.get(key, 0) + 1
                self._admit(handler, key, env, channel, late_ok=True)
            else:
                self._admit(handler, key, env, channel)
        self._before_cut, self._taken_since = None, set()
        self.stamps["missed_on_cut"] += sum(missed.values())
        per_key = "".join(f"; {k.split('/', 2)[-1]} {n}" for k, n in sorted(missed.items()))
        if ran_out:
            self.log.info("no member back within %g s of the cut: the held messages go on, nothing was asked",
                          HOLD_MAX_S)
        else:
            self.log.warning("the link is back: %d messages missed while it was cut, taken from the caches%s",
                             sum(missed.values()), per_key)

    def _implausible(self, key: str, env: Envelope) -> str | None:
        """Why a message that passed the guard is still refused: stamped far ahead of our clock, or more of
        them from its sender on this key than ``MSG_RATE`` a second (dropped and counted, never queued)."""
        if self._ticked and env.time > self.now + self._far():
            return f"far-future stamp: t={env.time:.2f}, more than {self._far():g} s ahead of our clock t={self.now:.2f}"
        if not self._limit.allow((env.sender, key)):
            return f"rate: more than {MSG_RATE:g} messages a second from {env.sender!r} on this key"
        return None

    def _dispatch(self, item: tuple) -> None:
        """Handle one inbox item on the loop thread."""
        kind = item[0]
        if item is _OWN_TICK:
            self._own_tick()
        elif kind == "wake":
            pass
        elif kind == _MSG:
            if self._resync is not None and not item[4]:
                self._resync.items.append((False, item[1], item[2], item[3], item[5]))
            else:
                self._deliver(*item[1:])
        elif kind == _CACHED:
            if self._resync is not None:
                self._resync.items.append((True, *item[1:]))
        elif kind == _LINK:
            self._on_link(item[1])
        elif kind == _RESYNCED:
            self._resynced(item[1], item[2])
        elif kind == _CLOCK:
            env = codec.decode(item[1])
            if isinstance(env, Envelope):
                if (why := self.guard.check(self.keys.clock, env, "clock")) is not None:
                    self._drop(self.keys.clock, env, why)
                else:
                    self._on_clock(env)
        elif kind == _QUERY:
            self._answer(*item[1:])
        elif kind == _MEMBER and item[1] is not None:
            self.on_member(item[1], item[2])

    def _drain(self, limit: float = 3.0) -> None:
        """After a stop, handle what still arrives until ``drain_on_stop`` passes in quiet
        (or ``limit`` in all, well within the launcher's grace period)."""
        if self.drain_on_stop <= 0:
            return
        end = time.monotonic() + limit
        while time.monotonic() < end:
            try:
                item = self._inbox.get(timeout=self.drain_on_stop)
            except queue.Empty:
                return
            if item is not _STOP:
                self._dispatch(item)

    def _listens_to(self, key: str) -> bool:
        ke = zenoh.KeyExpr(key)
        return any(p.intersects(ke) for p in self._patterns)

    def _await_announced(self, tick: Tick, timeout: float = 10.0) -> None:
        """Hold the tick until every message announced with it (on keys we listen to) is here.
        Only a peer that acknowledged the tick before was surely listening when they were sent."""
        if self._acked_tick != tick.tick - 1:
            return
        have = {(env.sender, env.seq) for _, env in self._held}
        missing = {(e.sender, e.seq) for e in tick.expect
                   if e.sender != self.name and (e.sender, e.seq) not in have and self._listens_to(e.key)}
        end = time.monotonic() + timeout
        while missing:
            try:
                item = self._inbox.get(timeout=max(0.0, end - time.monotonic()))
            except queue.Empty:
                self.log.warning("tick %d: %d announced messages never came: %s", tick.tick, len(missing), sorted(missing))
                return
            if item is _STOP or item is _OWN_TICK or item[0] in (_MEMBER, _CLOCK):
                self._deferred.append(item)  # handled after this tick, in order
                continue
            before = len(self._held)
            self._dispatch(item)  # a message is held for this tick; a query is answered now
            for _, env in self._held[before:]:
                missing.discard((env.sender, env.seq))

    def _on_clock(self, env: Envelope) -> None:
        tick = env.body
        if not isinstance(tick, Tick) or env.sender == self.name:
            return  # our own ticks come back to us: we acted on them already
        if self.clock is not None:
            if self.clock.started:
                return  # the launcher's tick 0 handed time to us; nothing else drives it
            self.clock.start(tick.tick, tick.time)
        self._advance(tick)
        if self.settings.lockstep:
            # Act on what the others sent during earlier ticks (not on what this tick
            # already brought), in a fixed order, so the run depends only on the seed.
            self._await_announced(tick)
            due = [he for he in self._held if he[1].time < tick.time]
            self._held = [he for he in self._held if he[1].time >= tick.time]
            due.sort(key=lambda he: (he[1].time, he[1].sender, he[1].seq))
            for handler, held_env in due:
                handler(held_env)
            if self._watching and tick.alive is not None:
                alive = set(tick.alive)
                for m in sorted(self._alive_seen - alive):
                    self.on_member(m, False)
                for m in sorted(alive - self._alive_seen):
                    self.on_member(m, True)
                self._alive_seen = alive
        self.on_tick(tick)
        if not self.settings.lockstep and self.settings.pace_ack_every and tick.tick % self.settings.pace_ack_every == 0:
            self._put(self.keys.tick_ack(self.name), codec.encode(codec.make(  # not numbered with our messages
                self.keys.team, self.name, self._answer_seq, self.now, TickAck(tick=tick.tick))))
            self._answer_seq += 1
        if self.settings.lockstep:
            sent, self._sent = tuple(self._sent), []
            self.publish(self.keys.tick_ack(self.name), TickAck(tick=tick.tick, sent=sent))
            self._acked_tick = tick.tick
            self._sent.clear()  # the acknowledgement itself is not announced

    def _advance(self, tick: Tick) -> None:
        """Our clock reads the tick's time; what was stamped ahead of it and is now due is handled, in order."""
        self.now, self._dt, self._ticked = tick.time, tick.dt, True
        pretick, self._pretick = self._pretick, []
        for item in pretick:  # what came before the first tick, judged now that we know the time
            self._admit(*item)
        while self._future and self._future[0][0] <= self.now + 1e-9:
            *_, handler, held_env = self._future.pop(0)
            handler(held_env)

    def run(self) -> int:
        """Open the session, serve until stopped, close everything. Returns the exit code."""
        previous = {s: signal.signal(s, lambda *_: self.stop(0)) for s in (signal.SIGTERM, signal.SIGINT)} \
            if threading.current_thread() is threading.main_thread() else {}
        self.session = open_session(self.settings.zenoh)
        try:
            self._entities.append(self._inbox.open(self.session, self.keys.prefix))
            self._inbox.route(self.keys.clock, lambda _k, payload: (_CLOCK, payload))
            if self.clock is not None and self.clock.spec.members:
                self.subscribe(self.keys.all_tick_acks, self._on_pace_ack)
                self._entities.append(self.session.liveliness().declare_subscriber(
                    self.keys.all_alive, _direct(self._on_pace_member)))
            self.setup()
            self._watch_link()
            if self.alive_on_start:
                self._entities.append(self.session.liveliness().declare_token(self.keys.alive(self.name)))
            self.log.info("%s %s up", self.settings.kind, self.name)
            self._running = True
            while True:
                item = self._deferred.pop(0) if self._deferred else self._next_item()
                if item is _STOP:
                    break
                self._dispatch(item)
            self._drain()
            self.teardown()
        except Exception:
            self.log.exception("%s %s failed", self.settings.kind, self.name)
            self.exit_code = self.exit_code or 1
        finally:
            self._running = False
            self.close()
            for s, h in previous.items():
                signal.signal(s, h)
        return self.exit_code

    def _next_item(self):
        if self._inbox.empty():
            self.on_idle()
        clock = self.clock
        if clock is None or not clock.started:
            return self._inbox.get()
        slowest = clock.slowest()
        if slowest:  # members behind by more than the slack: the next tick waits for them (fast mode)
            t0 = time.monotonic()
            try:
                return self._inbox.get(timeout=clock.spec.stall_s)
            except queue.Empty:
                self.log.warning("no tick acknowledgement from %s for %.0f s: not waiting for them until they ack "
                                 "(clock %.2f, acknowledged %s)", ", ".join(slowest), clock.spec.stall_s, clock.time,
                                 clock.acked)
                clock.waiting_for -= set(slowest)
                return _OWN_TICK
            finally:
                clock.held_s += time.monotonic() - t0
        wait = clock.due() - time.monotonic()
        if wait <= 0:
            return _OWN_TICK  # due: time goes on even while messages keep coming
        try:
            return self._inbox.get(timeout=wait)
        except queue.Empty:
            return _OWN_TICK

    def _on_pace_member(self, sample: zenoh.Sample) -> None:  # Zenoh's thread: a set's discard is atomic
        if sample.kind == zenoh.SampleKind.DELETE and (member := self.keys.member_of(str(sample.key_expr))):
            self.clock.waiting_for.discard(member)  # gone: the clock no longer waits for it
            self._inbox.put(("wake",))

    def _on_pace_ack(self, env: Envelope) -> None:
        if isinstance(env.body, TickAck):
            self.clock.ack(env.sender, env.time)

    def _own_tick(self) -> None:
        """The clock we own is due: step (``on_tick``: the physics reaches the tick's time, its events go out),
        then publish the tick, so no member hears of a time the physics has not reached."""
        k, t, jump = self.clock.next()
        spec = self.clock.spec
        if jump > 0 and (self.clock.catch_ups <= 10 or self.clock.catch_ups % 100 == 0):
            self.log.warning("the physics is %.2f s behind the wall clock: stepping %.2f s in tick %d to catch up "
                             "(%d catch-ups so far, at most %.2f s behind)", jump, jump + spec.dt, k,
                             self.clock.catch_ups, self.clock.behind_max)
        tick = Tick(tick=k, time=t, dt=spec.dt, mode=spec.mode)
        self._advance(tick)
        self.on_tick(tick)
        self.publish(self.keys.clock, tick)

    def close(self) -> None:
        """Undeclare every entity, then close the session (an open callback subscriber hangs exit)."""
        for entity in reversed(self._entities + list(self._publishers.values()) + list(self._early_caches.values())):
            try:
                entity.undeclare()
            except Exception:  # noqa: BLE001 - already gone with a dead session
                pass
        self._entities.clear()
        self._publishers.clear()
        self._early_caches.clear()
        self._fresh.clear()
        self._inbox.close()
        if self.session is not None and not self.session.is_closed():
            self.session.close()
        self.session = None


def wait_for(predicate: Callable[[], bool], timeout: float, interval: float = 0.01) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(interval)
    return predicate()
