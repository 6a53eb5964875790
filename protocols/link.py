"""A peer's link to its team cut and back (issue 29): what it missed comes from the publishers' caches
(``protocols.history``), in order, once.

A peer that hears every other member's liveliness token go has lost its link (a cable pulled, a Wi-Fi gone: its
lease ran out, and its router dropped it); when a token comes back, so has the link. The peer then asks the
caches of every key it subscribes to for what they hold and, once every cache has answered (or ``ASK_TIMEOUT_S``
passed), hands its loop, in stamp order, each message it had not had: numbered above the last one it took from
that sender on that key before the cut, and not taken since. What arrives live is held from the cut on, not from
the link's return: after a reconnection Zenoh delivered live samples before the tokens' PUT, and a cached message
handed after them came out of order (and, under load, a cache that answered after a fixed 1 s hold was lost). A cut shorter than the lease loses nothing that Zenoh's
own transport does not resend (its link stays up), and asks nothing.

The cut is told from the tokens, not from Zenoh's transport events (zenoh-python has none to subscribe to): a
peer whose every other member really went at once (the session's end) asks nothing, since none comes back."""
from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import Callable

import zenoh

from . import codec, history
from .messages import Envelope

ASK_TIMEOUT_S = 5.0  # s each cache has to answer (it answers in milliseconds when the machine is not loaded)
HOLD_MAX_S = 30.0  # s a peer holds live messages after a cut that no token ends (the team had really ended)


@dataclass
class Held:
    """What the loop holds while the caches answer: live messages and cached ones, judged together at the end."""

    items: list[tuple[bool, Callable, str, bytes, int]] = field(default_factory=list)  # (cached, handler, key, ...)
    asking: int = 0  # the keys whose caches have not all answered yet (0 with the link still cut)
    back: bool = False  # the link is back: the caches are asked


class LinkWatch:
    """The link's state, from liveliness tokens (Zenoh's thread) to the peer's loop (``inbox.put``)."""

    def __init__(self, me: str, member_of: Callable[[str], str | None], put: Callable[[tuple], None], tag: str):
        self.me, self.member_of, self.put, self.tag = me, member_of, put, tag
        self.others: set[str] = set()
        self.heard_any = False
        self.cut = False
        self._lock = threading.Lock()

    def on_token(self, sample: zenoh.Sample) -> None:  # Zenoh's thread: a set and a flag, then hand off
        member = self.member_of(str(sample.key_expr))
        if member is None or member == self.me:
            return
        with self._lock:
            if sample.kind == zenoh.SampleKind.PUT:
                self.others.add(member)
                self.heard_any = True
                if self.cut:
                    self.cut = False
                    self.put((self.tag, True))
            else:
                self.others.discard(member)
                if self.heard_any and not self.others and not self.cut:
                    self.cut = True
                    self.put((self.tag, False))


def ask_caches(session: zenoh.Session, pattern: str, on_sample: Callable[[str, bytes], None],
               on_done: Callable[[], None]) -> threading.Thread:
    """Ask every cache on ``pattern`` (found by its liveliness token) for what it holds; each sample goes to
    ``on_sample(published key, payload)``, then ``on_done()`` once every query has ended (all replies in, or its
    timeout). On a thread of its own: a query made from inside a Zenoh callback (the tokens' replies) hung the
    session here."""
    def ask() -> None:
        try:
            caches = {str(r.ok.key_expr).split("/@adv/", 1)[0] for tokens in history.cache_tokens(pattern)
                      for r in session.liveliness().get(tokens, timeout=ASK_TIMEOUT_S) if r.ok is not None}
            queries = [session.get(history.adv(cached), timeout=ASK_TIMEOUT_S,
                                   consolidation=zenoh.ConsolidationMode.NONE, accept_replies=zenoh.ReplyKeyExpr.ANY)
                       for cached in sorted(caches)]
            for replies in queries:  # each ends when its query does
                for reply in replies:
                    if reply.ok is not None:
                        on_sample(history.published_key(str(reply.ok.key_expr)), reply.ok.payload.to_bytes())
        except Exception:  # noqa: BLE001 - the session closed meanwhile: nothing to catch up
            pass
        finally:
            on_done()

    thread = threading.Thread(target=ask, name="link-resync", daemon=True)
    thread.start()
    return thread


def missed_in_order(held: Held, before_cut: dict, taken_since: set) -> list[tuple[bool, Callable, str, Envelope, int]]:
    """What the loop hands on after a resync: each message once (a cache and the live stream may both have it),
    a cached one only if the peer had not had it (numbered above the last one taken from its sender on its key
    before the cut, and not taken since), in stamp order (time, sender, number). Malformed cached payloads are
    dropped here: the live path answers malformed messages; a cache's copy is no message of anyone's."""
    seen: set[tuple] = set()
    out = []
    for cached, handler, key, payload, channel in held.items:
        env = codec.decode(payload)
        if not isinstance(env, Envelope):
            if not cached:
                out.append((cached, handler, key, payload, channel))  # the live path answers it
            continue
        ident = (channel, env.sender, key, env.seq)
        if ident in seen:
            continue
        seen.add(ident)
        if cached and (env.seq <= before_cut.get((channel, env.sender, key), -1) or ident in taken_since):
            continue
        out.append((cached, handler, key, env, channel))
    out.sort(key=lambda o: (0, 0.0, "", 0) if not isinstance(o[3], Envelope) else (1, o[3].time, o[3].sender, o[3].seq))
    return out


__all__ = ["ASK_TIMEOUT_S", "HOLD_MAX_S", "Held", "LinkWatch", "ask_caches", "missed_in_order"]
