"""What a simulated member moves with: the world's body (physics, through ``skill/<member>``,
the keys a real robot's driver serves too) or a stand-in that takes the scenario's nominal time;
and the faults a team file injects into a member's work."""
from __future__ import annotations

from typing import Literal

import msgspec

from protocols.kitting import KittingTiming
from protocols.messages import Envelope, Fault


class BodySettings(msgspec.Struct, frozen=True, forbid_unknown_fields=True, kw_only=True):
    body: Literal["world", "nominal"] = "nominal"  # the world's physics, or nominal durations
    timing: KittingTiming = msgspec.field(default_factory=KittingTiming)  # for the nominal body
    skill_timeout: float = 10.0  # wall seconds to wait for the body to answer a request


class InjectedFaults:
    """The faults of a team file's plan a member acts on (``fault/<member>``): ``fail_task`` makes the next
    subtask end failed whatever the body did; ``overrun`` makes the next one run past its upper bound."""

    def __init__(self) -> None:
        self.fail_next = False
        self.overrun_next = False

    def hear(self, env: Envelope) -> None:
        if isinstance(env.body, Fault):
            if env.body.fault == "fail_task":
                self.fail_next = True
            elif env.body.fault == "overrun":
                self.overrun_next = True

    def outcome(self, ok: bool, detail: str) -> tuple[bool, str]:
        """How the subtask ends: as the body said, or failed if a failure was injected."""
        if self.fail_next:
            self.fail_next = False
            return False, "injected failure"
        return ok, detail
