"""What a restarted recorder gets back: Zenoh's advanced publication (zenoh.ext).

Every numbered message of a team goes out through an ``AdvancedPublisher`` that keeps the last ``CACHE``
samples of its key and announces itself by a liveliness token. A recorder that starts again after a crash
hears the tokens and asks each cache for what it holds (``Peer.fetch_cached``), and so gets what was
published while it was down; its own file says what it has already. Zenoh's own cache rather than an outbox
of ours: it is there, answers queries on Zenoh's threads, and costs a deque push per message. The recorder
listens with a plain subscriber, not zenoh.ext's AdvancedSubscriber (protocols.peer.Peer.fetch_cached says
why).

The advanced entities live on Zenoh's verbatim ``@adv`` chunks below each key (``<key>/@adv/pub/...``):
a wildcard ``**`` does not match them, so the team's plain subscribers never see them; the router's
access-control list allows them per key (protocols.security)."""
from __future__ import annotations

import zenoh
import zenoh.ext as zext

# Samples each publisher keeps (one publisher per sender and key). The busiest keys (the clock, a member's
# tick acknowledgements, the world's view frames) take one sample a tick or two: 20 000 cover a 1000 s
# session at dt = 0.05 s, so a recorder that comes back at any time gets the whole session again.
CACHE = 20_000


def publisher(session: zenoh.Session, key: str, **options) -> zext.AdvancedPublisher:
    """A publisher whose samples a (re)starting recorder can still fetch (numbered: Zenoh's other sequencing,
    by time stamp, would need timestamping on in every session)."""
    return zext.declare_advanced_publisher(
        session, key, cache=zext.CacheConfig(max_samples=CACHE), publisher_detection=True,
        sample_miss_detection=zext.MissDetectionConfig(), **options)


# A new publisher's first second goes out by the session's put instead (protocols.peer: zenoh#980), which no
# cache keeps: those samples go, besides, to an "early" publisher on ``<key>/@early`` that delivers to nobody
# (session-local, and no subscriber's ``**`` matches a verbatim ``@`` chunk); its cache answers as the others do.
EARLY = "@early"


def early_publisher(session: zenoh.Session, key: str) -> zext.AdvancedPublisher:
    return publisher(session, f"{key}/{EARLY}", allowed_destination=zenoh.Locality.SESSION_LOCAL)


def published_key(cached: str) -> str:
    """The key a cached sample was published on (an early cache's samples name ``<key>/@early``)."""
    return cached[: -len(EARLY) - 1] if cached.endswith("/" + EARLY) else cached


def cache_tokens(key: str) -> tuple[str, str]:
    """The liveliness tokens of the caches on ``key``: the publishers' and the early ones'."""
    return adv(key), f"{key}/{EARLY}/@adv/**"


def cached_samples(key: str) -> tuple[str, str]:
    """The keys a cache on ``key`` answers with: its samples' own, and the early cache's."""
    return key, f"{key}/{EARLY}"


def adv(key: str) -> str:
    """The key expression of the advanced entities below ``key`` (an access-control list names them)."""
    return f"{key}/@adv/**"


__all__ = ["CACHE", "EARLY", "publisher", "early_publisher", "published_key", "cache_tokens", "cached_samples", "adv"]
