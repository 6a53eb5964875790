"""The fetch/build planner as a team member (kind ``fetchbuild-planner``): subscriptions, publishing, and
the problem it is given; the decisions are ``planner.fetchbuild.loop``'s.

It reads the team's problem file (``params.problem``), drops the kits the scenario says are already fetched
(``params.prefetched``, else ``scenario_params.prefetched``), takes the PR2's fetch times where the launcher
gives them (``params.robot_seconds``, from the lab's motions), listens to every member's ``action/<member>``
and to ``world/event``, and publishes what the loop returns: commands (AllocationRequest, Dispatch,
SagatFreeze, Rejection) on ``command/<member>``, the schedule on ``schedule`` and the end on ``session``.
"""
from __future__ import annotations

from protocols.messages import Envelope, Tick
from protocols.peer import Peer

from .loop import FetchBuildLoop
from .problem import fetch_ids, load_problem
from .settings import FetchBuildPlannerSettings, Send


class FetchBuildPlanner(Peer):
    kind = "fetchbuild-planner"
    settings_type = FetchBuildPlannerSettings

    def setup(self) -> None:
        p = self.params.resolved(self.settings.scenario)
        fetched = fetch_ids(p.prefetched)
        base = load_problem(p.problem, p.robot, fetched, p.robot_seconds)
        self.loop = FetchBuildLoop(base, p, seed=self.settings.seed, log=self.log)
        for m in self.loop.members:
            self.subscribe(self.keys.action(m), self.on_action)
        self.subscribe(self.keys.world_event, self.on_world)
        self.log.info("authority %s, preference %s, %d subtasks%s", p.authority, p.preference, len(base.subtasks),
                      f", prefetched {sorted(fetched)}" if fetched else "")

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


__all__ = ["FetchBuildPlanner"]
