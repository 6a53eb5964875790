"""The Fetch member: carries out the planner's commands (R1-R6) and reports start and
finish. Its body is the world's simulated Fetch, reached through the skill interface
(``skill/<member>``: the same keys a real Fetch's driver would serve), or, without a
world, a stand-in that takes the scenario's nominal time."""
from __future__ import annotations

from protocols import actions as A
from protocols.messages import AckFinish, AckStart, Command, Envelope, Tick
from protocols.peer import Peer

from ..body import BodySettings, InjectedFaults, SkillClient


class FetchSettings(BodySettings, frozen=True, forbid_unknown_fields=True):
    planner: str = "planner"


class FetchMember(Peer):
    kind = "fetch"
    settings_type = FetchSettings

    def setup(self) -> None:
        self.current: A.TeamAction | None = None
        self.done_at: float | None = None  # nominal body: when the current action ends
        self.faults = InjectedFaults()
        self.body = SkillClient(self, self._finish)
        if self.params.body == "world":
            self.watch_members()  # a world that goes takes the skill in progress with it (SkillClient.member)
        self.subscribe(self.keys.command(self.name), self.on_command)
        self.subscribe(self.keys.fault(self.name), self.faults.hear)
        if self.params.body == "world":
            self.subscribe(self.keys.world_event, self.on_world)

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
        if self.params.body == "world":
            skill = "return_block" if action.code is A.ActionCode.R3 else "pick_and_place"
            why = self.body.start(skill, subtask=action.subtask, color=getattr(action, "color", None))
            if why:
                self.publish(self.keys.action(self.name), AckFinish(member=self.name, subtask=action.subtask,
                                                                    ok=False, detail=why))
                return
        else:
            t = self.params.timing
            self.done_at = self.now + (t.fix_s if action.code is A.ActionCode.R3 else t.robot_duration(action.color))
        self.current = action  # its end (SkillClient.on_end) comes on a later world event or tick
        self.publish(self.keys.action(self.name), AckStart(member=self.name, subtask=action.subtask))

    def on_member(self, member: str, alive: bool) -> None:
        self.body.member(member, alive)

    def on_world(self, env: Envelope) -> None:
        if self.current is not None:
            self.body.hear(env.body)

    def on_tick(self, tick: Tick) -> None:
        if self.body.busy:
            if self.faults.fail_next and not self.body.cancelling:  # the robot fails mid-task: physics stops there
                self.faults.fail_next = False
                self.body.cancel("injected failure")
            self.body.tick()
        if self.current is not None and self.done_at is not None and self.now >= self.done_at:
            self._finish(*self.faults.outcome(True, ""))

    def _finish(self, ok: bool, detail: str) -> None:
        self.publish(self.keys.action(self.name),
                     AckFinish(member=self.name, subtask=self.current.subtask, ok=ok, detail=detail))
        self.current, self.done_at = None, None
