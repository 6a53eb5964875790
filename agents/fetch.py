"""The Fetch member: carries out the planner's commands (R1-R6) and reports start
and finish. Until the world peer serves its skills, each physical action takes
its nominal time from the scenario's ``KittingTiming``."""
from __future__ import annotations

import msgspec

from protocols import actions as A
from protocols.messages import AckFinish, AckStart, Command, Envelope, Fault, Tick
from protocols.peer import Peer

from planner.kitting_tasks import KittingTiming


class FetchSettings(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    planner: str = "planner"
    timing: KittingTiming = msgspec.field(default_factory=KittingTiming)  # until the world supplies motions


class FetchMember(Peer):
    kind = "fetch"
    settings_type = FetchSettings

    def setup(self) -> None:
        self.current: A.TeamAction | None = None
        self.done_at = 0.0
        self.fail_next = False
        self.subscribe(self.keys.command(self.name), self.on_command)
        self.subscribe(self.keys.fault(self.name), self.on_fault)

    def on_command(self, env: Envelope) -> None:
        if not isinstance(env.body, Command):
            return  # rejections and other notes addressed to us
        action = env.body.action
        if not action.physical:
            self.log.info("told the human: %s on subtask %d", action.code.value, action.subtask)
            return
        if self.current is not None:
            self.log.warning("command %s while busy with %s: ignored", action.code.value, self.current.code.value)
            return
        t = self.params.timing
        self.current = action
        self.done_at = self.now + (t.fix_s if action.code is A.ActionCode.R3 else t.robot_duration(action.color))
        self.publish(self.keys.action(self.name), AckStart(member=self.name, subtask=action.subtask))

    def on_fault(self, env: Envelope) -> None:
        if isinstance(env.body, Fault) and env.body.fault == "fail_task":
            self.fail_next = True

    def on_tick(self, tick: Tick) -> None:
        if self.current is not None and self.now >= self.done_at:
            ok, detail = (False, "injected failure") if self.fail_next else (True, "")
            self.fail_next = False
            self.publish(self.keys.action(self.name),
                         AckFinish(member=self.name, subtask=self.current.subtask, ok=ok, detail=detail))
            self.current = None
