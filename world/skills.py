"""Skill handles: what a started skill reports while it runs and how it ends.

A skill runs over simulated time inside ``KittingWorld.step``; its method call returns a ``SkillHandle`` at
once. The handle shows the current phase and an estimate of progress (elapsed / expected, the expectation being
the planned Ruckig segments and fixed times, or the walking and handling times), and holds the
``SkillResult`` when it has finished.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

from world.events import SkillResult


class SkillFailed(Exception):
    """Raised inside a skill to end it with ok=False and this reason."""


@dataclass
class SkillHandle:
    id: int
    skill: str
    member: str
    t_start: float
    args: dict = field(default_factory=dict)
    expected_s: float = 0.0
    expected_fixed: bool = False  # a composite planned its whole duration up front
    phase: str = "starting"
    elapsed_s: float = 0.0
    result: SkillResult | None = None
    detail: dict = field(default_factory=dict)

    @property
    def done(self) -> bool:
        return self.result is not None

    @property
    def ok(self) -> bool:
        return self.result is not None and self.result.ok

    @property
    def progress(self) -> float:
        if self.result is not None:
            return 1.0
        if self.expected_s <= 0:
            return 0.0
        return min(self.elapsed_s / self.expected_s, 0.99)

    def finish(self, t: float, ok: bool, reason: str = "") -> SkillResult:
        detail = {k: v for k, v in self.detail.items()
                  if not k.startswith("_") and isinstance(v, (str, int, float, bool))}
        detail["expected_s"] = float(self.expected_s)
        self.result = SkillResult(t=t, skill_id=self.id, skill=self.skill, member=self.member, ok=ok,
                                  reason=reason, t_start=self.t_start, duration=t - self.t_start, detail=detail)
        self.phase = "done" if ok else "failed"
        return self.result


class RunsUntil:
    """``run_until`` for a world with ``t`` and ``step(dt)``: step until a condition or a skill's end."""

    RUN_DT = 0.1  # simulated seconds a step

    def run_until(self, done: Callable[[], bool], timeout: float = 600.0, dt: float | None = None) -> bool:
        """Step until ``done()`` (or, given a skill handle, its skill's end) or ``timeout`` simulated seconds pass."""
        pred = (lambda: done.done) if hasattr(done, "done") else done
        end = self.t + timeout
        while not pred():
            if self.t >= end:
                return False
            self.step(dt or self.RUN_DT)
        return True
