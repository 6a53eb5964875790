"""The pilot planner as a team member (kind ``pilot-planner``): subscriptions, publishing and the problem it is
given; the decisions are ``planner.pilot.loop``'s.

It builds the problem of ``planner.pilot.problem`` from the durations the launcher resolved from the lab
(``robot_seconds``, ``human_fetch_seconds``), listens to every member's ``action/<member>``, to ``world/event`` and
to the team's liveliness tokens (``watch_members``: Kooka's going is its failure), and publishes what the loop
returns: commands (Dispatch, AllocationRequest, Rejection) on ``command/<member>``, the schedule on ``schedule``, the
end on ``session``."""
from __future__ import annotations

import msgspec

from planner.engine import LOCKSTEP_ITERATIONS
from protocols.messages import Envelope, Tick
from protocols.peer import Peer

from .loop import PilotLoop, PilotPlannerSettings, Send
from .problem import pilot_problem


class PilotPlanner(Peer):
    kind = "pilot-planner"
    settings_type = PilotPlannerSettings

    def setup(self) -> None:
        p = self.params
        p = msgspec.structs.replace(p, authority=p.authority or self.settings.scenario.get("authority", "autonomous"))
        if self.settings.lockstep and p.search_iterations is None:  # lockstep: the same record on any machine
            p = msgspec.structs.replace(p, search_iterations=LOCKSTEP_ITERATIONS)
        if not p.robot_seconds or not p.human_fetch_seconds:
            raise ValueError("no durations: give params.lab (the launcher reads robot_seconds and human_fetch_seconds "
                             "from the lab's motions and walks)")
        members = (p.human, p.burra, p.kooka)
        problem = pilot_problem(members, p.robot_seconds, p.human_fetch_seconds, tuple(p.human_build))
        self.loop = PilotLoop(problem, p, seed=self.settings.seed, log=self.log)
        for m in members:
            self.subscribe(self.keys.action(m), self.on_action)
        self.subscribe(self.keys.world_event, self.on_world)
        self.watch_members()
        self.log.info("authority %s, %d subtasks", p.authority, len(problem.subtasks))

    def on_member(self, member: str, alive: bool) -> None:
        self.loop.hear_member(member, alive)

    def on_action(self, env: Envelope) -> None:
        self._send(self.loop.on_action(env, self.now))

    def on_world(self, env: Envelope) -> None:
        self._send(self.loop.on_world(env, self.now))

    def on_tick(self, tick: Tick) -> None:
        self._send(self.loop.on_tick(tick, self.now))

    def _send(self, out: list[Send]) -> None:
        for s in out:
            key = (self.keys.command(s.member) if s.channel == "command" else
                   self.keys.schedule if s.channel == "schedule" else self.keys.session)
            self.publish(key, s.body)


__all__ = ["PilotPlanner"]
