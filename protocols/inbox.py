"""A peer's inbox: everything its loop handles, in arrival order, with one hand-off between threads.

The team's messages come through one Zenoh subscriber on the team's keys with a FIFO channel: Zenoh's own
thread pushes a sample into the channel without taking Python's GIL, and the loop blocks in the channel's
``recv`` and sorts each sample to the subscriptions whose key expressions it matches (the first sample of a
key is matched once, then cached). What arrives by callback instead (a query, a liveliness change, a stop, an
alarm) goes on a side queue, and a session-local wake sample marks its place in the channel, so it is handled
in order with the messages around it. Before this, every message crossed threads twice (Zenoh's callback,
then the loop), which cost the protocol layer about twice raw Zenoh's round trip on a busy machine."""
from __future__ import annotations

import collections
import queue
import threading
import time
from typing import Any, Callable

import zenoh

CAPACITY = 1 << 16  # samples the channel holds before Zenoh's thread waits for the loop (back-pressure, no loss)


class Route:
    __slots__ = ("key_expr", "item")

    def __init__(self, key_expr: zenoh.KeyExpr, item: Callable[[str, bytes], tuple]):
        self.key_expr, self.item = key_expr, item


class Inbox:
    """``put`` (any thread), ``get(timeout)`` (the loop; raises ``queue.Empty`` on a timeout), ``empty``."""

    def __init__(self, side: queue.SimpleQueue):
        self._side = side  # what came by callback, before and after the session opened
        self._pending: collections.deque = collections.deque()  # items of one sample for several routes
        self._routes: list[Route] = []
        self._cache: dict[str, list[Route]] = {}
        self._fifo = None
        self._wake_pub = None
        self._wake_key = ""
        self._alarm = _Alarm(lambda token: self.put(_Ring(token)))

    def open(self, session: zenoh.Session, root: str) -> Any:
        """Start receiving the team's messages (``root``: the team's key prefix); returns the subscriber."""
        self._wake_key = f"{root}/_local/wake"
        self._wake_pub = session.declare_publisher(self._wake_key, allowed_destination=zenoh.Locality.SESSION_LOCAL)
        self._fifo = session.declare_subscriber(f"{root}/**", zenoh.handlers.FifoChannel(CAPACITY))
        if not self._side.empty():
            self._wake()  # a stop that came before the session opened
        self._alarm.start()
        return self._fifo

    def route(self, key: str, item: Callable[[str, bytes], tuple]) -> None:
        """Samples on ``key`` (an expression) become ``item(key, payload)`` for the loop."""
        self._routes.append(Route(zenoh.KeyExpr(key), item))
        self._cache.clear()

    # --- any thread -----------------------------------------------------------------------------------------
    def put(self, item) -> None:
        self._side.put(item)
        self._wake()

    def _wake(self) -> None:
        pub = self._wake_pub
        if pub is not None:
            try:
                pub.put(b"")
            except Exception:  # noqa: BLE001 - the session is closing; the loop is ending anyway
                pass

    # --- the loop ---------------------------------------------------------------------------------------------
    def empty(self) -> bool:
        return not self._pending and self._side.empty() and not self._peek()

    def _peek(self) -> bool:
        if self._fifo is None:
            return False
        sample = self._fifo.try_recv()
        if sample is None:
            return False
        self._sort(sample)
        return bool(self._pending) or not self._side.empty()

    def get(self, timeout: float | None = None):
        if self._pending:
            return self._pending.popleft()
        if self._fifo is None:  # not open yet (a peer that never ran)
            return self._side.get(timeout=timeout)
        if timeout is not None:
            token = self._alarm.set(time.monotonic() + max(0.0, timeout))
        try:
            while True:
                if not self._pending:
                    self._sort(self._fifo.recv())
                if self._pending:
                    item = self._pending.popleft()
                    if isinstance(item, _Ring):
                        if timeout is not None and item.token == token:
                            raise queue.Empty
                        continue  # an alarm of an earlier wait
                    return item
        finally:
            if timeout is not None:
                self._alarm.clear(token)

    def _sort(self, sample) -> None:
        key = str(sample.key_expr)
        if key == self._wake_key:
            try:
                self._pending.append(self._side.get_nowait())
            except queue.Empty:
                pass  # its item was taken with an earlier wake
            return
        routes = self._cache.get(key)
        if routes is None:
            ke = zenoh.KeyExpr(key)
            routes = self._cache[key] = [r for r in self._routes if r.key_expr.intersects(ke)]
        if routes:
            payload = sample.payload.to_bytes()
            for r in routes:
                self._pending.append(r.item(key, payload))

    def close(self) -> None:
        self._alarm.stop()
        self._fifo = None
        self._wake_pub = None


class _Ring:
    __slots__ = ("token",)

    def __init__(self, token: int):
        self.token = token


class _Alarm(threading.Thread):
    """Wakes the loop at a deadline (a ``get`` with a timeout): one thread for the peer's life."""

    def __init__(self, ring: Callable[[int], None]):
        super().__init__(name="inbox-alarm", daemon=True)
        self._ring = ring
        self._cond = threading.Condition()
        self._at: float | None = None
        self._token = 0
        self._stopped = False

    def set(self, at: float) -> int:
        with self._cond:
            self._token += 1
            self._at = at
            self._cond.notify()
            return self._token

    def clear(self, token: int) -> None:
        with self._cond:
            if self._token == token:
                self._at = None

    def stop(self) -> None:
        with self._cond:
            self._stopped = True
            self._cond.notify()

    def run(self) -> None:
        while True:
            with self._cond:
                while not self._stopped and (self._at is None or self._at > time.monotonic()):
                    self._cond.wait(None if self._at is None else self._at - time.monotonic())
                if self._stopped:
                    return
                token, self._at = self._token, None
            self._ring(token)
