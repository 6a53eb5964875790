"""A dead member's subtask that the world says nothing of (issue 17). With a world, the world is the authority
on what a dead member's body did: its subtask in progress stays the member's until the world reports the skill
done or failed. A subtask the world never heard of (the member died between its ack_start and its skill
request) would wait for ever; both planners give the world twice the subtask's longest duration (its ``ub``
on that member), then send it back to the pool."""
from __future__ import annotations

from collections.abc import Iterable, Mapping

SILENCE_FACTOR = 2.0  # x the subtask's longest duration on the dead member


def overdue(awaiting: Iterable[tuple[str, str, float]], subtasks: Mapping, now: float) -> list[tuple[str, float]]:
    """(subtask, how long the world was given) for each awaited (subtask, dead member, since when) whose
    time is up, in the order given; ``subtasks`` maps ids to the engine's Subtask (its durations)."""
    late = []
    for sid, member, since in awaiting:
        d = subtasks[sid].durations.get(member)
        if d is not None and now - since > SILENCE_FACTOR * d.ub:
            late.append((sid, SILENCE_FACTOR * d.ub))
    return late


__all__ = ["overdue", "SILENCE_FACTOR"]
