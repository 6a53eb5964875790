"""Gaps in a recording: messages a member published that its session.sqlite lacks.

A mixteam peer numbers what it publishes from ``instance << 32`` on, one counter over all its keys, with no
gaps (what goes beside its publications, answers, requests and pace acknowledgements, is numbered from
``SIDE_SEQ`` up: protocols.security). So each member instance's recorded publication numbers must run from 0
to its last one without a hole; a hole is a message lost to the record (a recorder down, a link cut), and
the messages on either side of it say when and on which keys. Only the members the launcher started are
checked: the launcher and outside tools (``mixteam estop``) number their messages otherwise, and a hole
after the last recorded number (a member's final messages lost) cannot be seen.
"""
from __future__ import annotations

import sqlite3
from dataclasses import dataclass

from protocols.security import SIDE_SEQ


@dataclass(frozen=True)
class Gap:
    sender: str
    instance: int
    first: int  # the first number missing (within the instance)
    last: int  # the last number missing
    before: tuple[float, str]  # (sim time, key) of the message before the hole
    after: tuple[float, str]  # and of the one after it

    def __str__(self) -> str:
        n = self.last - self.first + 1
        return (f"{self.sender}#{self.instance}: {n} message{'s' if n > 1 else ''} missing (numbers {self.first}-"
                f"{self.last}) between t={self.before[0]:g} s on {self.before[1]} and t={self.after[0]:g} s on "
                f"{self.after[1]}")


def record_gaps(con: sqlite3.Connection) -> list[Gap]:
    members = {name for (name,) in con.execute("SELECT DISTINCT name FROM peers")}
    rows = con.execute("SELECT sender, seq, time, key FROM messages WHERE seq >= 0 AND kind NOT IN "
                       "('dropped', 'invalid') ORDER BY sender, seq").fetchall()
    gaps: list[Gap] = []
    last: dict[tuple[str, int], tuple[int, float, str]] = {}
    for sender, seq, t, key in rows:
        if sender not in members or seq & SIDE_SEQ:
            continue
        instance, n = seq >> 32, seq & (SIDE_SEQ - 1)
        prev = last.get((sender, instance))
        expected = 0 if prev is None else prev[0] + 1
        if n > expected:
            before = (prev[1], prev[2]) if prev is not None else (float("nan"), "(the start)")
            gaps.append(Gap(sender, instance, expected, n - 1, before, (t, key)))
        if prev is None or n > prev[0]:
            last[(sender, instance)] = (n, t, key)
    return gaps


__all__ = ["Gap", "record_gaps"]
