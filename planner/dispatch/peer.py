"""A dispatch team's planner as a team member (001 sections 3-6, 003 III-IV; 004 IV.A): subscriptions, publishing
and the problem it is given; the decisions are the lab's loop's.

It listens to every member's ``action/<member>``, to ``world/event``, to the emergency stop and to the team's
liveliness tokens (a member that dies or comes back: the loop's ``on_member``), and publishes what the loop returns:
commands (AllocationRequest, Dispatch, SagatFreeze, Rejection) on ``command/<member>``, the schedule on
``schedule`` and the end on ``session``. While the emergency stop is engaged nothing new is dispatched (the robots'
running skills are held in the world).

A lab's planner gives ``make_loop(params)``: its loop (with ``members``, ``on_action``, ``on_world``,
``on_member``, ``on_tick``, each returning the ``Send`` list to publish; ``recorded_dispatch`` and ``resume`` for a
restart), from its resolved parameters. Restarted (``restart = "on-failure"``), the planner rebuilds its loop from
the team's recording (``planner.dispatch.recovery``) before it handles anything live, and skips what it replayed.
"""
from __future__ import annotations

from pathlib import Path

import msgspec

from planner.engine import LOCKSTEP_ITERATIONS, LOCKSTEP_RESCHEDULE_ITERATIONS
from protocols.messages import EmergencyStop, Envelope, Tick
from protocols.peer import Peer

from .recovery import rebuild, send_key


class DispatchPlanner(Peer):
    def setup(self) -> None:
        p = self.resolved_params()
        if self.settings.lockstep and p.search_iterations is None:  # lockstep: the same record on any machine
            p = msgspec.structs.replace(p, search_iterations=LOCKSTEP_ITERATIONS)
        if self.settings.lockstep and p.reschedule_iterations is None:
            p = msgspec.structs.replace(p, reschedule_iterations=LOCKSTEP_RESCHEDULE_ITERATIONS)
        self.loop = self.make_loop(p)
        for m in self.loop.members:
            self.subscribe(self.keys.action(m), self.on_action)
        self.subscribe(self.keys.world_event, self.on_world)
        self.subscribe(self.keys.estop, self.on_estop)
        self.estopped = False
        self.watch_members()  # a member whose liveliness token goes is gone for the loop
        self._replayed: set[tuple[str, int]] = set()
        self._replayed_until = -1.0
        if self.settings.restarted and self.settings.recording and Path(self.settings.recording).exists():
            self._recover()

    def _recover(self) -> None:
        """Subscribed first: what comes meanwhile waits in the inbox, and what the replay handled is skipped."""
        r = rebuild(self.loop, self.settings.recording, self.keys, self.name)
        self._replayed, self._replayed_until = r.seen, r.last_time
        self.now = max(self.now, r.last_time)
        self.log.warning("recovered from %s: %d ticks and %d messages replayed, schedule %s the last one published%s",
                         self.settings.recording, r.ticks, r.replayed, "matches" if r.matches else "DIFFERS from",
                         f"; sending {len(r.resend)}: the schedule in force, and what it decided that the recording lacks"
                         if r.resend else "")
        self._send(r.resend)

    def resolved_params(self):
        """The parameters with what the scenario gives filled in."""
        return self.params

    def make_loop(self, p):
        raise NotImplementedError

    def on_action(self, env: Envelope) -> None:
        if (env.sender, env.seq) not in self._replayed:  # else handled from the recording already
            self._send(self.loop.on_action(env, self.now))

    def on_world(self, env: Envelope) -> None:
        if (env.sender, env.seq) not in self._replayed:
            self._send(self.loop.on_world(env, self.now))

    def on_member(self, member: str, alive: bool) -> None:
        self.loop.on_member(member, alive)

    def on_estop(self, env: Envelope) -> None:
        """Engaged: nothing new is dispatched (the robots' running skills are paused in the world); released: on."""
        if isinstance(env.body, EmergencyStop) and env.body.engaged != self.estopped:
            self.estopped = env.body.engaged
            self.log.warning("emergency stop %s by %s", "engaged: dispatching nothing" if self.estopped else "released",
                             env.sender)

    def on_tick(self, tick: Tick) -> None:
        if not self.estopped and tick.time > self._replayed_until:
            self._send(self.loop.on_tick(tick, self.now))

    def _send(self, out) -> None:
        for s in out:
            self.publish(send_key(self.keys, s), s.body)
