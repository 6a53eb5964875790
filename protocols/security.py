"""Who may say what: the access-control list generated from ``keys.KEY_RULES`` (Zenoh's
``access_control``, enforced by the router), and ``Guard``, the same rules checked again by
every peer on what it receives (the second line: on with or without credentials).

A roster maps each sender name of the team to its role (``keys.ROLES``); the launcher gives
every peer the roster of its team. Without a roster (a peer started by hand, a benchmark) the
role checks are skipped and only the envelope checks (team, member-scoped sender, replay) run.
"""
from __future__ import annotations

import time
from typing import Mapping

import msgspec

from . import history
from .keys import KEY_RULES, PEERS, ROLES, KeyRule, TeamKeys, check_name, rule_for  # noqa: F401 - PEERS re-exported
from .messages import Envelope

# Sender names the launcher uses for itself (protocols.clock's default sender, the fault plan's).
CLOCK_SENDER = "clock"
LAUNCHER_SENDER = "launcher"


class Dropped(msgspec.Struct, frozen=True, kw_only=True):
    """A message a peer refused: published on ``audit/<by>`` for the recording (not an envelope:
    it takes no sequence number and is never announced, so it leaves a lockstep run as it is)."""

    by: str  # the peer that dropped it
    key: str  # the key it came on
    sender: str  # the sender the envelope claimed ('' if none)
    team: str = ""
    seq: int = -1
    kind: str = ""  # the body's kind
    reason: str  # what was wrong
    wall: float = 0.0
    more: int = 0  # drops before this one that went unreported (a peer reports a few a second at most)


def encode_dropped(d: Dropped) -> bytes:
    return msgspec.json.encode(d)


def decode_dropped(data: bytes) -> Dropped | None:
    try:
        return msgspec.json.decode(data, type=Dropped)
    except msgspec.DecodeError:
        return None


# A sender numbers its messages from instance << 32 (protocols.peer: ``restarted`` << 32), one counter over all
# its keys. A forged envelope with a huge number would move the sender's replay window past every real message
# to come: a number beyond these steps from the last one taken is implausible and refused.
SEQ_STEP = 1 << 24  # within one instance: more messages than any session sends
INSTANCE_STEP = 16  # restarts between two messages a peer hears from one sender
# What a peer sends beside its publications (answers, requests, pace acknowledgements) is numbered from
# instance << 32 | SIDE_SEQ, so that its publications' numbers have no gaps (the audit checks them).
SIDE_SEQ = 1 << 31


def plausible_seq(seq: int, last: int) -> bool:
    """Whether ``seq`` can follow ``last`` (-1: none yet) from one honest sender. The first number heard from a
    sender on a key is bounded by its instance only (a tool that numbers by the clock starts anywhere)."""
    inst, n = seq >> 32, seq & (SIDE_SEQ - 1)
    if last < 0:
        return inst <= INSTANCE_STEP
    last_inst, last_n = last >> 32, last & (SIDE_SEQ - 1)
    if inst > last_inst + INSTANCE_STEP:
        return False
    return n - last_n <= SEQ_STEP if inst == last_inst else n <= SEQ_STEP


class RateLimit:
    """At most ``rate`` a second per key of ``allow`` (a token bucket of ``burst``, on the wall clock): what
    comes faster is refused (the caller drops and counts it), never queued."""

    def __init__(self, rate: float, burst: float):
        self.rate, self.burst = float(rate), float(burst)
        self._buckets: dict[object, list[float]] = {}
        self.refused = 0

    def allow(self, key: object) -> bool:
        now = time.monotonic()
        b = self._buckets.get(key)
        if b is None:
            self._buckets[key] = [self.burst - 1.0, now]
            return True
        b[0] = min(self.burst, b[0] + (now - b[1]) * self.rate)
        b[1] = now
        if b[0] >= 1.0:
            b[0] -= 1.0
            return True
        self.refused += 1
        return False


class Guard:
    """The checks a peer makes on every envelope before acting on it. ``check`` returns why a
    message must be dropped, or None. Cheap: a key lookup, two comparisons and a dict update.
    ``check(..., take=False)`` judges without moving the replay window; ``take`` moves it once the
    message passed every other check too (a message is judged whole before it changes any state)."""

    def __init__(self, keys: TeamKeys, roster: Mapping[str, str] | None = None):
        self.keys = keys
        self.roster = dict(roster or {})
        unknown = {r for r in self.roster.values() if r not in ROLES}
        if unknown:
            raise ValueError(f"unknown roles in the roster: {', '.join(sorted(unknown))}; roles: {', '.join(ROLES)}")
        self._last: dict[tuple, int] = {}  # (channel, sender, key) -> highest seq taken
        self._rules: dict[str, tuple[KeyRule, str | None] | None] = {}

    def _rule(self, key: str) -> tuple[KeyRule, str | None] | None:
        if key not in self._rules:
            self._rules[key] = rule_for(self.keys, key)
        return self._rules[key]

    def check(self, key: str, env: Envelope, channel: object = 0, take: bool = True,
              late_ok: bool = False) -> str | None:
        """``channel``: one per subscription, so that two subscriptions that both match a key (each
        gets every message) do not take each other's copy for a replay. ``late_ok``: a number below the
        highest taken is no replay by itself (the recorder, which hears a publisher's cache after a restart
        and drops what it holds already); a number far above it still is implausible."""
        if env.team != self.keys.team:
            return f"wrong team: an envelope of team {env.team!r} on team {self.keys.team!r}'s key"
        found = self._rule(key)
        if found is not None:
            rule, member = found
            if rule.own and env.sender != member:
                return f"sender mismatch: {env.sender!r} wrote on {member!r}'s key"
            if self.roster:
                role = self.roster.get(env.sender)
                if role is None:
                    return f"unknown sender: {env.sender!r} is no member of team {self.keys.team!r}"
                if role not in rule.publishers:
                    return (f"not allowed: {env.sender!r} ({role}) may not publish on {rule.key} "
                            f"(only {', '.join(sorted(rule.publishers))})")
        # Per sender and key: Zenoh keeps one publisher's order on a key, whatever the topology.
        last = self._last.get((channel, env.sender, key), -1)
        if env.seq <= last:
            if not late_ok:
                return f"replay: seq {env.seq} from {env.sender!r} on this key after seq {last}"
        elif not plausible_seq(env.seq, last):
            return (f"implausible seq: {env.seq} from {env.sender!r} after seq {last} (more than {SEQ_STEP} on, "
                    f"or {INSTANCE_STEP} restarts)")
        if take and env.seq > last:
            self._last[(channel, env.sender, key)] = env.seq
        return None

    def windows(self) -> dict:
        """Each replay window (channel, sender, key) -> the last number taken: where a peer was when its link was
        cut (protocols.link)."""
        return dict(self._last)

    def take(self, key: str, env: Envelope, channel: object = 0) -> None:
        """Move the sender's replay window on ``key`` to ``env`` (after ``check(..., take=False)``)."""
        k = (channel, env.sender, key)
        if env.seq > self._last.get(k, -1):
            self._last[k] = env.seq

    def dropped(self, by: str, key: str, env: Envelope, reason: str) -> Dropped:
        return Dropped(by=by, key=key, sender=env.sender, team=env.team, seq=env.seq, kind=env.kind,
                       reason=reason, wall=time.time())


# --- the router's access-control list -------------------------------------------------------------

_DECLARATIONS = ["declare_subscriber", "declare_queryable", "liveliness_token"]


def _concrete(keys: TeamKeys, pattern: str, member: str | None) -> str:
    return f"{keys.prefix}/{pattern.replace('<member>', member if member is not None else '*')}"


def acl_rules_for(keys: TeamKeys, name: str, role: str) -> list[dict]:
    """The Zenoh rules of one subject (username ``name`` with ``role``), from ``KEY_RULES``. Flows are
    the router's: ``ingress`` is what the subject sends, ``egress`` what the router passes it."""
    allow: dict[tuple[str, str], set[str]] = {}

    def add(flow: str, message: str, key: str) -> None:
        allow.setdefault((flow, message), set()).add(key)

    # Declarations carry no data; the router tells every client where subscribers and queryables are.
    for m in _DECLARATIONS:
        add("egress", m, keys.everything)
    for rule in KEY_RULES:
        own_key = _concrete(keys, rule.key, name)
        any_key = _concrete(keys, rule.key, None)
        publishes = role in rule.publishers
        listens = role in rule.listeners or role == "recorder"
        pub_key = own_key if rule.own else any_key
        sub_key = own_key if rule.own_listen and role != "recorder" else any_key
        if rule.message == "put":
            if publishes:
                add("ingress", "put", pub_key)
                for cache in history.cache_tokens(pub_key):  # its caches, for a restarted recorder
                    add("ingress", "liveliness_token", cache)
                    add("ingress", "declare_queryable", cache)
                    add("egress", "query", cache)
                    add("ingress", "reply", cache)
                for sample in history.cached_samples(pub_key):  # a cache answers with the samples' own keys
                    add("ingress", "reply", sample)
            if listens:
                add("ingress", "declare_subscriber", sub_key)
                add("egress", "put", sub_key)
                for cache in history.cache_tokens(sub_key):  # after a cut link, what it missed (protocols.link)
                    add("ingress", "liveliness_query", cache)
                    add("egress", "liveliness_token", cache)
                    add("ingress", "query", cache)
                    add("egress", "reply", cache)
                for sample in history.cached_samples(sub_key):
                    add("egress", "reply", sample)
        elif rule.message == "query":
            if publishes:  # asks its own skill key, hears the answers
                add("ingress", "query", pub_key)
                add("egress", "reply", pub_key)
            if role in rule.listeners:  # serves them
                add("ingress", "declare_queryable", any_key)
                add("ingress", "reply", any_key)
                add("egress", "query", any_key)
        elif rule.message == "token":
            if publishes:
                add("ingress", "liveliness_token", pub_key)
            if listens:
                add("ingress", "declare_liveliness_subscriber", any_key)
                add("ingress", "liveliness_query", any_key)
                add("egress", "liveliness_token", any_key)
    # A mixteam peer declares one subscription, on the team's root (protocols.inbox): what it hears is what the
    # router passes it, the egress rules above. The recorder hears everything.
    add("ingress", "declare_subscriber", keys.everything)
    if role == "recorder":
        add("egress", "put", keys.everything)
        for cache in history.cache_tokens(keys.everything):  # it asks every member's caches after a restart
            add("ingress", "declare_liveliness_subscriber", cache)
            add("ingress", "liveliness_query", cache)
            add("egress", "liveliness_token", cache)
            add("egress", "declare_queryable", cache)
            add("ingress", "query", cache)
            add("egress", "reply", cache)
        for sample in history.cached_samples(keys.everything):
            add("egress", "reply", sample)
    return [{"id": f"{name}/{flow}/{message}", "permission": "allow", "flows": [flow], "messages": [message],
             "key_exprs": sorted(ks)} for (flow, message), ks in sorted(allow.items())]


def access_control(team: str, roster: Mapping[str, str]) -> dict:
    """Zenoh's ``access_control`` section for a team: default deny, one subject per username (the
    member's name), each allowed exactly what its role may do by ``KEY_RULES``."""
    keys = TeamKeys(team)
    rules, subjects, policies = [], [], []
    for name, role in sorted(roster.items()):
        check_name(name, "member name")
        if role not in ROLES:
            raise ValueError(f"member {name!r}: unknown role {role!r}; roles: {', '.join(ROLES)}")
        own = acl_rules_for(keys, name, role)
        rules += own
        subjects.append({"id": name, "usernames": [name]})
        policies.append({"id": f"policy/{name}", "subjects": [name], "rules": [r["id"] for r in own]})
    return {"enabled": True, "default_permission": "deny", "rules": rules, "subjects": subjects,
            "policies": policies}


def acl_markdown_rows() -> list[str]:
    """The role table of PROTOCOL.md: who may publish and listen on each key, as the router enforces it."""
    def roles(rs: frozenset[str]) -> str:
        return ", ".join(sorted(rs))
    rows = []
    for rule in KEY_RULES:
        verb = {"put": "put", "query": "query (answered by the listeners)", "token": "liveliness token"}[rule.message]
        pub = roles(rule.publishers) + (" (own name only)" if rule.own else "")
        heard = rule.listeners if rule.message == "query" else rule.listeners | {"recorder"}
        sub = roles(heard) + (" (own name only; the recorder all)" if rule.own_listen else "")
        rows.append(f"| `{rule.key}` | {verb} | {pub} | {sub} | {'its role' if rule.control else 'sender = `<member>`'} |")
    return rows


__all__ = ["Dropped", "Guard", "access_control", "acl_rules_for", "acl_markdown_rows", "encode_dropped",
           "decode_dropped", "CLOCK_SENDER", "LAUNCHER_SENDER", "PEERS"]
