"""Members of the pilot team (004 IV.A) as they follow dispatch: the youBots (kind ``youbot``: Kooka fetches, Burra
builds kit 2 and may fetch) and, through ``agents.pilot.human``, the human builder.

Each follows dispatch as every dispatch team's member does (``agents.dispatch.member``; its body the world's,
through ``SkillClient``, or nominal). A ``Dispatch`` on ``command/<me>`` gives a subtask ("fetch13": bring bin 13 to
bench1; "build13": build step 3 of kit 1); by 004's rules the member starts it at the window's start (after its
reaction time), acknowledges the start as it sets out, and ignores a Dispatch of a subtask it has. A ``fail_task``
fault (``fault/<me>``) makes its current or next subtask end failed (a nominal body's at once): 004's malfunction
of Kooka."""
from __future__ import annotations

from protocols.messages import Dispatch

from ..body import BodySettings
from ..dispatch.member import DispatchMember


class PilotMemberSettings(BodySettings, frozen=True, forbid_unknown_fields=True, kw_only=True):
    seconds: dict[str, float] = {}  # subtask -> s, for the nominal body (the launcher gives the lab's for a youBot)


class PilotMember(DispatchMember):
    kind = "pilot-member"
    settings_type = PilotMemberSettings
    keeps_windows = False
    nominal_fails_at_once = True
    acks_first = True

    def seconds_for(self, subtask: str) -> float | None:
        """How long I mean to take (None: as long as my body needs)."""
        return None

    def plan(self, d: Dispatch) -> tuple[str, float | None, float]:
        sid = str(d.subtask)
        seconds = self.seconds_for(sid)
        nominal = seconds if seconds is not None else self.params.seconds.get(sid, 0.0)
        return sid.rstrip("0123456789"), seconds, max(nominal, self.dt)


class YouBotMember(PilotMember):
    """Kooka or Burra: a youBot's mind. Its body's motions set its times."""

    kind = "youbot"


__all__ = ["PilotMember", "YouBotMember", "PilotMemberSettings"]
