"""Skill handles: what a started skill reports while it runs and how it ends, for both labs.

A skill runs over simulated time inside a world's ``step``, as a generator advanced one physics substep at a
time; its method call returns a ``SkillHandle`` at once. The handle shows the current phase and an estimate of
progress (elapsed / expected, the expectation being the planned Ruckig segments and fixed times, or the walking
and handling times), and holds the skill's end when it has finished: the ``protocols.events`` ``SkillDone`` or
``SkillFailed`` the world reports. What only the world needs (the handle's id, its start, the skill's own facts
in ``detail``) stays on the handle.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Iterator

from protocols.events import SkillDone, SkillFailed


class SkillError(Exception):
    """Raised inside a skill to end it, failed, with this reason (the world then reports a ``SkillFailed``)."""


@dataclass
class SkillHandle:
    id: int
    skill: str
    member: str
    t_start: float
    args: dict = field(default_factory=dict)
    subtask: int | str | None = None  # what the skill serves: the spot (kitting), "fetch3" (fetch/build)
    color: str | None = None
    requested_s: float | None = None  # how long the member meant to take (fetch/build humans)
    request: int | None = None  # the member's SkillRequest.id this skill serves (named on its end)
    expected_s: float = 0.0
    expected_fixed: bool = False  # a composite planned its whole duration up front
    phase: str = "starting"
    elapsed_s: float = 0.0
    note: str = ""  # why the skill took other than asked (fetch/build), on the SkillDone
    detail: dict = field(default_factory=dict)  # skill-specific facts: block, source, planned_s, walked_m, ...
    result: SkillDone | SkillFailed | None = None

    @property
    def done(self) -> bool:
        return self.result is not None

    @property
    def ok(self) -> bool:
        return isinstance(self.result, SkillDone)

    @property
    def reason(self) -> str:
        """Why it failed ("" while running or when it succeeded)."""
        return self.result.reason if isinstance(self.result, SkillFailed) else ""

    @property
    def progress(self) -> float:
        if self.result is not None:
            return 1.0
        if self.expected_s <= 0:
            return 0.0
        return min(self.elapsed_s / self.expected_s, 0.99)

    def finish(self, t: float, ok: bool, reason: str = "") -> SkillDone | SkillFailed:
        """End the skill at sim time ``t``; the event the world reports."""
        duration = t - self.t_start
        if ok:
            self.result = SkillDone(t=t, member=self.member, skill=self.skill, subtask=self.subtask, color=self.color,
                                    duration=duration, note=self.note, request=self.request)
        else:
            self.result = SkillFailed(t=t, member=self.member, skill=self.skill, reason=reason,
                                      subtask=self.subtask, color=self.color, duration=duration, request=self.request)
        self.phase = "done" if ok else "failed"
        return self.result


@dataclass
class Running:
    """A started skill: its handle, its generator and what to undo if it fails."""

    handle: SkillHandle
    gen: Iterator
    cleanup: Callable[[], None] | None = None


class RunsUntil:
    """``run_until`` for a world with ``t`` and ``step(dt)``: step until a condition or a skill's end."""

    RUN_DT = 0.1  # simulated seconds a step

    def run_until(self, done: Callable[[], bool] | SkillHandle, timeout: float = 600.0, dt: float | None = None) -> bool:
        """Step until ``done()`` (or, given a skill handle, its skill's end) or ``timeout`` simulated seconds pass."""
        pred = (lambda: done.done) if hasattr(done, "done") else done
        end = self.t + timeout
        while not pred():
            if self.t >= end:
                return False
            self.step(dt or self.RUN_DT)
        return True
