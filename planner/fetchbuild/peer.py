"""The fetch/build planner as a team member (kind ``fetchbuild-planner``): subscriptions, publishing, and
the problem it is given; the decisions are ``planner.fetchbuild.loop``'s.

It reads the team's problem file (``params.problem``), drops the kits the scenario says are already fetched
(``params.prefetched``, else ``scenario_params.prefetched``), takes the PR2's fetch times where the launcher
gives them (``params.robot_seconds``, from the lab's motions), listens to every member's ``action/<member>``
and to ``world/event`` and the team's liveliness tokens (a member that dies or comes back:
``planner.fetchbuild.liveness``), and publishes what the loop returns: commands (AllocationRequest, Dispatch,
SagatFreeze, Rejection) on ``command/<member>``, the schedule on ``schedule`` and the end on ``session``.
"""
from __future__ import annotations

import msgspec

from planner.engine import LOCKSTEP_ITERATIONS
from protocols.messages import EmergencyStop, Envelope, Tick
from protocols.peer import Peer

from .loop import FetchBuildLoop
from .problem import fetch_ids, load_problem
from .settings import FetchBuildPlannerSettings, Send


class FetchBuildPlanner(Peer):
    kind = "fetchbuild-planner"
    settings_type = FetchBuildPlannerSettings

    def setup(self) -> None:
        p = self.params.resolved(self.settings.scenario)
        if self.settings.lockstep and p.search_iterations is None:  # lockstep: the same record on any machine
            p = msgspec.structs.replace(p, search_iterations=LOCKSTEP_ITERATIONS)
        fetched = fetch_ids(p.prefetched)
        base = load_problem(p.problem, p.robot, fetched, p.robot_seconds)
        self.loop = FetchBuildLoop(base, p, seed=self.settings.seed, log=self.log)
        for m in self.loop.members:
            self.subscribe(self.keys.action(m), self.on_action)
        self.subscribe(self.keys.world_event, self.on_world)
        self.subscribe(self.keys.estop, self.on_estop)
        self.estopped = False
        self.watch_members()  # a member whose liveliness token goes is gone for the loop (planner.fetchbuild.liveness)
        self.log.info("authority %s, preference %s, %d subtasks%s", p.authority, p.preference, len(base.subtasks),
                      f", prefetched {sorted(fetched)}" if fetched else "")

    def on_action(self, env: Envelope) -> None:
        self._send(self.loop.on_action(env, self.now))

    def on_world(self, env: Envelope) -> None:
        self._send(self.loop.on_world(env, self.now))

    def on_member(self, member: str, alive: bool) -> None:
        self.loop.on_member(member, alive)

    def on_estop(self, env: Envelope) -> None:
        """Engaged: nothing new is dispatched (the PR2's running fetch is paused in the world); released: on."""
        if isinstance(env.body, EmergencyStop) and env.body.engaged != self.estopped:
            self.estopped = env.body.engaged
            self.log.warning("emergency stop %s by %s", "engaged: dispatching nothing" if self.estopped else "released",
                             env.sender)

    def on_tick(self, tick: Tick) -> None:
        if not self.estopped:
            self._send(self.loop.on_tick(tick, self.now))

    def _send(self, out: list[Send]) -> None:
        for s in out:
            key = (self.keys.command(s.member) if s.channel == "command" else
                   self.keys.schedule if s.channel == "schedule" else self.keys.session)
            self.publish(key, s.body)


__all__ = ["FetchBuildPlanner"]
