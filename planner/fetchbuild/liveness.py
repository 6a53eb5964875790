"""Members that die and come back (issue 17): the fetch/build planner's handling of a member whose liveliness
token disappears (kill -9, a crash, a cut link) and of one that is back (``restart = "on-failure"``).

A member gone is gone for the planner at the next tick after its token's DELETE (ticks are what the planner acts
on; the peer hears the DELETE on its own loop): what was dispatched to it and not started goes back to the pool,
it can do none of the remaining work, and the rest is rescheduled among the members still up
(``planner.engine.remaining_problem``) and the new schedule published. Its subtask in progress:

- with a world (the planner has heard world events): the world is the authority on what the body did; the
  subtask stays the dead member's until the world reports the body's skill ended, as done (``SkillDone``: the
  subtask is finished, by the world's word) or failed (``SkillFailed``: back to the pool and rescheduled), or
  until twice its upper bound passes without a word (back to the pool);
- without a world (nominal bodies), nothing goes on without the member: back to the pool at once.

A member that is back may be given work again: its durations come back for the remaining subtasks and the rest
is rescheduled. Under manual or semi-autonomous authority, assignments to the dead member are dropped and the
rest of the work is allocated by the planner (the participant's allocation cannot hold without that member).
"""
from __future__ import annotations

import time

import msgspec

from planner.engine import Authority, Problem
from planner.silence import overdue
from protocols.events import SkillDone, SkillFailed

from .dispatch import Execution
from .settings import Session


class Liveness:
    def __init__(self, session: Session, execution: Execution) -> None:
        self.s = session
        self.exe = execution
        self.down: set[str] = set()
        self.heard: list[tuple[str, bool, float]] = []  # (member, alive, wall time heard), applied at the tick
        self.awaiting: dict[str, tuple[str, float]] = {}  # subtask -> (dead member, when it went down)
        self.events: list[dict] = []  # for the summary: each death and return, and the reschedule it caused
        # the world's last word on each subtask's skill: (member, done, when); a member may die at the very tick its
        # body finished, with the world's SkillDone heard before its DELETE was acted on
        self.world_ended: dict[str, tuple[str, bool, float]] = {}
        # every member's durations before anyone went down, to give them back (the base's, the executed problem's)
        self._full: dict[str, dict] = {"base": {t.id: dict(t.durations) for t in session.base.subtasks}}

    # --- hearing (the peer's loop, any time) ------------------------------------------------------------
    def hear(self, member: str, alive: bool) -> None:
        if member in self.s.members:
            self.heard.append((member, alive, time.time()))

    # --- acting (each tick) ------------------------------------------------------------------------------
    def apply(self, has_world: bool) -> None:
        heard, self.heard = self.heard, []
        for member, alive, wall in heard:
            if not alive and member not in self.down:
                self._gone(member, wall, has_world)
            elif alive and member in self.down:
                self._back(member, wall)
        for sid in [sid for sid in self.awaiting if sid in self.exe.finished]:
            del self.awaiting[sid]
        for sid, limit in overdue([(sid, m, t0) for sid, (m, t0) in self.awaiting.items()], self.s.subs, self.s.now):
            member, _ = self.awaiting.pop(sid)
            self._to_pool(sid, f"no word from the world on {member}'s {sid} within {limit:g} s")

    def _gone(self, member: str, wall: float, has_world: bool) -> None:
        s, exe = self.s, self.exe
        self.down.add(member)
        s.log.warning("%s went down at %.1f", member, s.now)
        running = [sid for sid, (m, _) in exe.started.items() if m == member and sid not in exe.finished]
        for sid in [sid for sid, d in exe.dispatched.items() if d.member == member and sid not in exe.started]:
            del exe.dispatched[sid]
        for sid in running:
            if has_world:
                self.awaiting[sid] = (member, s.now)
                ended = self.world_ended.get(sid)
                if ended is not None and ended[0] == member and ended[2] >= exe.started[sid][1]:
                    self._settle(sid, member, ended[1], ended[2], "")  # the world said so before the DELETE came
            else:
                self._release(sid)
        self._restrict()
        ev = {"member": member, "event": "down", "at": s.now, "heard_wall": wall, "running": running,
              "waiting_for_world": has_world and bool(running)}
        if exe.problem is not None:
            exe.reschedule(f"{member} went down", running[0] if running else "")
            ev["schedule_wall"] = time.time()
        self.events.append(ev)

    def _back(self, member: str, wall: float) -> None:
        s, exe = self.s, self.exe
        self.down.discard(member)
        s.log.info("%s is back at %.1f", member, s.now)
        self._restrict()
        ev = {"member": member, "event": "up", "at": s.now, "heard_wall": wall}
        if exe.problem is not None:
            exe.reschedule(f"{member} is back", "")
            ev["schedule_wall"] = time.time()
        self.events.append(ev)

    # --- the world's word on a dead member's body ---------------------------------------------------------
    def on_world(self, ev, t: float) -> None:
        if not isinstance(ev, (SkillDone, SkillFailed)) or ev.subtask is None:
            return
        sid = str(ev.subtask)
        self.world_ended[sid] = (ev.member, isinstance(ev, SkillDone), t)
        if self.awaiting.get(sid, ("",))[0] == ev.member:
            self._settle(sid, ev.member, isinstance(ev, SkillDone), t, getattr(ev, "reason", ""))

    def _settle(self, sid: str, member: str, done: bool, t: float, reason: str) -> None:
        del self.awaiting[sid]
        exe = self.exe
        if done:
            self.s.log.info("the world finished %s's %s at %.1f: done", member, sid, t)
            exe.finished[sid] = t
            if not exe.rebuild():
                exe.reschedule(f"{sid} finished by {member}'s body after {member} went down", sid)
        else:
            self._to_pool(sid, f"{member}'s body failed {sid}: {reason}")

    # --- helpers ------------------------------------------------------------------------------------------
    def _release(self, sid: str) -> None:
        exe = self.exe
        exe.started.pop(sid, None)
        exe.dispatched.pop(sid, None)
        exe.overran.pop(sid, None)

    def _to_pool(self, sid: str, why: str) -> None:
        self._release(sid)
        self._restrict()  # no longer started: a member that is down can no longer be given it
        self.exe.failures.append({"subtask": sid, "member": "", "at": self.s.now, "detail": why})
        self.exe.reschedule(why, sid)

    def _restrict(self) -> None:
        """The problems without the members that are down (for the work not started), with them when back."""
        exe = self.exe
        self.s.base = self._without(self.s.base, set(), self._full["base"])
        if exe.problem is not None:
            full = self._full.setdefault("problem", {t.id: dict(t.durations) for t in exe.problem.subtasks})
            exe.problem = self._without(exe.problem, set(exe.started), full)

    def _without(self, p: Problem, keep: set[str], full: dict[str, dict]) -> Problem:
        subs = []
        for t in p.subtasks:
            if t.id in keep:
                subs.append(t)
                continue
            durs = {m: d for m, d in full.get(t.id, t.durations).items() if m not in self.down}
            if not durs:  # nobody left who can do it: keep who could, the engine says why it cannot
                self.s.log.error("nobody up can do %s", t.id)
                durs = dict(t.durations)
            subs.append(msgspec.structs.replace(t, durations=durs))
        a = p.authority
        if a.mode in ("manual", "semi") and any(m in self.down for m in a.assignments.values()):
            a = Authority("autonomous", a.participant)
        return msgspec.structs.replace(p, subtasks=subs, authority=a)


__all__ = ["Liveness"]
