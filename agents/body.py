"""What a simulated member moves with: the world's body (physics, through ``skill/<member>``,
the keys a real robot's driver serves too) or a stand-in that takes the scenario's nominal time."""
from __future__ import annotations

from typing import Literal

import msgspec

from protocols.kitting import KittingTiming


class BodySettings(msgspec.Struct, frozen=True, forbid_unknown_fields=True, kw_only=True):
    body: Literal["world", "nominal"] = "nominal"  # the world's physics, or nominal durations
    timing: KittingTiming = msgspec.field(default_factory=KittingTiming)  # for the nominal body
    skill_timeout: float = 10.0  # wall seconds to wait for the body to answer a request
