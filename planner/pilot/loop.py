"""The pilot planner's decision loop (004 sections III-IV): pure, it takes decoded messages and the clock time and
returns what to publish (``Send``); the peer (``planner.pilot.peer``) feeds it.

    start      the roles of 004 (the human builds kit 1, Burra kit 2, Kooka fetches every bin), sequenced by
               the engine (Tercio-class: planner.engine) with the fetches sharing the shelf (eqs. 6-7)
    executing  dispatch: a member gets its next subtask once its predecessors (eq. 3), its own previous
               subtask (eqs. 8-9) and, for a fetch, every fetch before it in the schedule's shelf order (eqs.
               6-7) are done
    failure    Kooka's liveliness goes (or its task fails: 004's fetcher does no more work after its
               malfunction): its unstarted work goes back to the pool, a subtask its body was doing stays until
               the world says how it ended (done: finished by the world's word; failed: back to the pool; no
               word within twice its longest duration, as when the member died before its request reached
               the world: back to the pool), and
               autonomous  the engine reallocates the rest among the members still up, at once;
               manual      the participant is asked to allocate the rest (``AllocationRequest``; 004's two options
                           are named in its note) and no new work is dispatched until it answers; its decision
                           time counts in the completion time, as in 004 IV.B
    done       both kits built: ``SessionEnd`` with the completion time, the decision time, the failure's time and
               the wall time from the failure to the new schedule on the wire
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import msgspec

from planner.engine import (EXACT_NODES_PER_ITERATION, GUARD_SECONDS, RESCHEDULE_NODES_PER_ITERATION,
                            RESCHEDULE_TERCIO_ITERATIONS, EngineResult, Problem, ProblemError, remaining_problem,
                            solve, with_authority)
from planner.silence import overdue
from protocols.events import KitFetched, SkillDone, SkillFailed, ZoneViolation
from protocols.messages import (AckFinish, AckStart, AllocationChoice, AllocationItem, AllocationRequest, Body,
                                Dispatch, Envelope, MemberDurations, Rejection, Schedule, ScheduledSubtask, SessionEnd,
                                Tick)

from .problem import classify, initial_roles, option_assignments

OPTIONS_NOTE = ("Kooka has failed. Choose how you and Burra finish: 1) work independently (each fetches its own "
                "bins and builds its own kit: options 'independent'), 2) Burra fetches every remaining bin and you "
                "build both kits ('burra_fetches'). Give every listed subtask a member.")


class PilotPlannerSettings(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    human: str = "human"
    burra: str = "burra"
    kooka: str = "kooka"
    authority: str | None = None  # autonomous | manual (004's conditions 1 and 2); default scenario_params.authority
    robot_seconds: dict[str, dict[str, float]] = {}  # youBot -> subtask -> s, from its motions (the launcher)
    human_fetch_seconds: dict[str, float] = {}  # subtask -> s, from the lab's walks (the launcher)
    human_build: tuple[float, float, float] = (15.0, 60.0, 25.0)  # the planner's lb, ub, expected for a person's step
    fails_for_good: tuple[str, ...] = ("kooka",)  # a member whose failed task means it does no more work (004)
    solve_seconds: float = 1.0
    reschedule_seconds: float = 0.5
    # A budget of work instead of seconds (the planner peer sets planner.engine.LOCKSTEP_ITERATIONS in lockstep,
    # so that a lockstep record does not depend on the machine; the time limits then only guard against a hang)
    search_iterations: int | None = None
    reschedule_iterations: int | None = None  # and of a reschedule (LOCKSTEP_RESCHEDULE_ITERATIONS in lockstep)
    answer_timeout: float = 900.0  # simulated s to wait for the participant's allocation, then the engine decides


@dataclass(frozen=True)
class Send:
    channel: str  # command | schedule | session
    body: Body
    member: str = ""


class PilotLoop:
    def __init__(self, problem: Problem, settings: PilotPlannerSettings, seed: int = 0,
                 log: logging.Logger | None = None) -> None:
        if settings.authority not in ("autonomous", "manual"):
            raise ValueError(f"authority must be autonomous or manual (004's conditions), got {settings.authority!r}")
        self.p = settings
        self.base = problem
        self.seed = seed
        self.log = log or logging.getLogger("mixteam.pilot-planner")
        self.members = (settings.human, settings.burra, settings.kooka)
        self.subs = {t.id: t for t in problem.subtasks}
        self.current: Problem | None = None
        self.schedule: EngineResult | None = None
        self.started: dict[str, tuple[str, float]] = {}
        self.finished: dict[str, float] = {}
        self.dispatched: dict[str, str] = {}
        self.down: set[str] = set()
        # subtasks a dead member's body was doing (the world will say) -> (that member, when it went down)
        self.awaiting: dict[str, tuple[str, float]] = {}
        self.world_fetched: dict[str, str] = {}  # fetchKS -> who the world says brought the bin
        self.heard: list[tuple[str, bool, float]] = []
        self.phase = "start"
        self.now, self.dt = 0.0, 1.0
        self.out: list[Send] = []
        self.failure: dict | None = None  # the first failure: at, wall, how, and what followed
        self.asked_at = 0.0
        self.decision_seconds = 0.0
        self.option = ""
        self.schedules: list[dict] = []
        self.disagreements: list[str] = []
        self.zone_violations = 0
        self.planner_seconds: list[float] = []
        self.ended = False
        self._world_built: set[str] = set()  # buildKS the world reports done
        self._world_running: set[str] = set()  # a dead member's subtasks its body was still doing

    # ---- the outbox ------------------------------------------------------------------------------------------
    def take(self) -> list[Send]:
        out, self.out = self.out, []
        return out

    def _reject(self, env: Envelope, reason: str) -> None:
        self.log.info("rejected %s from %s: %s", env.kind, env.sender, reason)
        self.out.append(Send("command", Rejection(of_sender=env.sender, of_seq=env.seq, of_kind=env.kind,
                                                  reason=reason), env.sender))

    # ---- planning ---------------------------------------------------------------------------------------------
    def _solve(self, p: Problem, rescheduling: bool = True) -> EngineResult:
        """The engine's first schedule or a reschedule (its seconds or budget of iterations); on a busy machine the
        time limit may pass before any schedule is found: then once more with 4x, then 20x the limit (an infeasible
        problem is an error at once)."""
        limit = self.p.reschedule_seconds if rescheduling else self.p.solve_seconds
        budget = self.p.reschedule_iterations if rescheduling else self.p.search_iterations
        per = RESCHEDULE_NODES_PER_ITERATION if rescheduling else EXACT_NODES_PER_ITERATION
        # Tercio's iterations (each an allocation MILP and its sequencings): 25 for the first schedule, a few for a
        # reschedule, which waits on a failure
        its = RESCHEDULE_TERCIO_ITERATIONS if rescheduling else 25
        t0 = time.perf_counter()
        for k in (1, 4, 20):
            r = solve(p, time_limit=limit * k, seed=self.seed, iterations=its) if budget is None else \
                solve(p, time_limit=GUARD_SECONDS, seed=self.seed, search_iterations=budget,
                      nodes_per_iteration=per, iterations=its)
            if r.makespan is not None or "infeasible" in str(r.status).lower():
                break
            self.log.warning("no schedule within %.1f s: trying again with more time", limit * k)
        self.planner_seconds.append(time.perf_counter() - t0)
        if r.makespan is None:
            raise ProblemError(r.message or str(r.status))
        return r

    def _adopt(self, p: Problem, r: EngineResult, why: str) -> None:
        self.current, self.schedule = p, r
        self.schedules.append({"at": self.now, "why": why, "makespan": r.makespan, "status": str(r.status),
                               "assignments": {a.subtask: a.member for a in r.assignments}})
        self.out.append(Send("schedule", Schedule(
            entries=tuple(ScheduledSubtask(subtask=a.subtask, member=a.member, start=max(0.0, a.start),
                                           finish=max(0.0, a.finish)) for a in r.assignments),
            makespan=max(0.0, r.makespan), proven_optimal=str(r.status) == "optimal", solve_ms=r.solve_seconds * 1e3)))
        self.log.info("schedule (%s): makespan %.0f s", why, r.makespan)

    def _start(self) -> None:
        p = with_authority(self._released(self.base), "manual", self.p.human, initial_roles(self.base, self.members))
        self._adopt(p, self._solve(p, rescheduling=False), "004's roles")
        self.phase = "executing"

    def _released(self, p: Problem) -> Problem:
        """Nothing starts before the next tick (dispatch reaches a member then)."""
        r = self.now + self.dt
        return msgspec.structs.replace(p, subtasks=[msgspec.structs.replace(t, release=max(t.release, r))
                                                    for t in p.subtasks])

    def _who(self) -> dict[str, str]:
        return {s: m for s, (m, _) in self.started.items()}

    def _remaining(self, drop: str | None = None) -> Problem:
        """The problem from now (planner.engine.remaining_problem) of the base problem: work that went back to the
        pool gets every member's durations again (``current`` keeps only its member's for work that had started)."""
        return remaining_problem(msgspec.structs.replace(self.base, authority=self.current.authority), self.started,
                                 self.finished, self.now, self.now + self.dt, drop_member=drop)

    def _without_down(self, p: Problem) -> Problem:
        """No member that is down can do work not started."""
        subs = [t if t.id in self.started or t.id in self.finished else
                msgspec.structs.replace(t, durations={m: d for m, d in t.durations.items() if m not in self.down})
                for t in p.subtasks]
        return msgspec.structs.replace(p, subtasks=subs)

    def _replan_autonomous(self, why: str) -> None:
        p = with_authority(self._without_down(self._remaining(next(iter(sorted(self.down)), None))), "autonomous",
                           self.p.human)
        self._adopt(p, self._solve(p), why)

    def _ask(self) -> None:
        up = [m for m in self.members if m not in self.down]
        items = tuple(AllocationItem(subtask=t.id, kind=t.kind or "", durations=tuple(
            MemberDurations(m, d.expected) for m, d in t.durations.items() if m in up))
            for t in self.base.subtasks if t.id not in self.started and t.id not in self.finished)
        self.out.append(Send("command", AllocationRequest(member=self.p.human, mode="manual", items=items,
                                                          members=tuple(up), note=OPTIONS_NOTE), self.p.human))
        self.phase, self.asked_at = "deciding", self.now

    def on_choice(self, env: Envelope, b: AllocationChoice) -> None:
        if self.phase != "deciding":
            return self._reject(env, "no allocation was asked for")
        if env.sender != self.p.human:
            return self._reject(env, f"only {self.p.human} allocates")
        open_ = {t.id for t in self.base.subtasks if t.id not in self.started and t.id not in self.finished}
        chosen = dict(b.assignments)
        option = classify({t: m for t, m in chosen.items() if t in open_}, self.members)
        if option in ("independent", "burra_fetches"):  # work that came back while deciding: the option's rule
            chosen.update(option_assignments(sorted(open_ - set(chosen)), option, self.members))
        missing, extra = sorted(open_ - set(chosen)), sorted(set(chosen) - open_)
        bad = [f"{m} cannot do {t}" for t, m in chosen.items()
               if t in self.subs and (m in self.down or m not in self.subs[t].durations)]
        if missing or extra or bad:
            return self._reject(env, "; ".join(filter(None, [f"missing {missing}" if missing else "",
                                                              f"not open {extra}" if extra else "", *bad])))
        self.decision_seconds += max(0.0, env.time - self.asked_at)
        self.option = option
        assign = {**self._who(), **chosen}
        try:
            p = with_authority(self._without_down(self._remaining()), "manual", self.p.human, assign)
            r = self._solve(p)
        except ProblemError as e:
            return self._reject(env, f"no schedule with this allocation: {e}")
        self._adopt(p, r, f"the participant's choice ({self.option})")
        self._after_failure_schedule()
        self.phase = "executing"

    def _after_failure_schedule(self) -> None:
        if self.failure is not None and "schedule_at" not in self.failure:
            self.failure["schedule_at"] = self.now
            self.failure["schedule_wall"] = time.time()

    # ---- failures ---------------------------------------------------------------------------------------------
    def on_member(self, member: str, alive: bool) -> None:
        if member in self.members:
            self.heard.append((member, alive, time.time()))

    def _fail(self, member: str, how: str, wall: float) -> None:
        if member in self.down:
            return
        self.down.add(member)
        self.log.warning("%s failed at %.1f (%s)", member, self.now, how)
        for sid in [s for s, m in self.dispatched.items() if m == member and s not in self.started]:
            del self.dispatched[sid]
        for sid, (m, _) in list(self.started.items()):
            if m == member and sid not in self.finished:
                self.awaiting.setdefault(sid, (member, self.now))  # its body may still finish it: the world says
        if self.failure is None:
            self.failure = {"member": member, "how": how, "at": self.now, "heard_wall": wall,
                            "kooka_bins": sorted(s for s, who in self.world_fetched.items() if who == member)}
        if self.phase in ("executing", "deciding"):
            self._resolve_awaiting()
            if self.p.authority == "autonomous":
                self._replan_autonomous(f"{member} failed")
                self._after_failure_schedule()
            elif self.phase != "deciding":
                self._ask()

    def _resolve_awaiting(self) -> None:
        """A dead member's subtask: done if the world says its bin arrived (or its step was built), else back."""
        for sid in sorted(self.awaiting):
            if sid in self.finished:
                self.awaiting.pop(sid, None)
            elif sid in self.world_fetched or sid in self._world_built:
                self.finished[sid] = self.now
                self.awaiting.pop(sid, None)
            elif not self._body_running(sid):
                self.started.pop(sid, None)
                self.dispatched.pop(sid, None)
                self.awaiting.pop(sid, None)

    def _body_running(self, sid: str) -> bool:
        return sid in self._world_running

    # ---- incoming ------------------------------------------------------------------------------------------------
    def on_action(self, env: Envelope, now: float) -> list[Send]:
        self.now = now
        b = env.body
        if env.sender not in self.members:
            self._reject(env, f"{env.sender!r} is not a member of this team")
        elif isinstance(b, AllocationChoice):
            self.on_choice(env, b)
        elif isinstance(b, AckStart):
            sid = str(b.subtask)
            if self.dispatched.get(sid) != env.sender or sid in self.started:
                self._reject(env, f"{sid} was not dispatched to {env.sender}")
            else:
                self.started[sid] = (env.sender, env.time)
        elif isinstance(b, AckFinish):
            sid = str(b.subtask)
            if self.started.get(sid, ("",))[0] != env.sender or sid in self.finished:
                self._reject(env, f"{sid} is not being done by {env.sender}")
            elif b.ok:
                self.finished[sid] = env.time
            else:
                self._task_failed(env.sender, sid, b.detail, env.time)
        else:
            self._reject(env, f"a {env.kind} is not expected here")
        return self.take()

    def _task_failed(self, member: str, sid: str, detail: str, t: float) -> None:
        if sid.startswith("fetch") and sid in self.world_fetched:  # the world has the bin at its bench
            self.disagreements.append(f"{member} reported {sid} failed ({detail}) but the world has bin {sid[5:]} "
                                      f"at its bench: done by the world's word")
            self.finished[sid] = t
        else:
            self.started.pop(sid, None)
            self.dispatched.pop(sid, None)
        if member in self.p.fails_for_good:
            self._fail(member, f"task {sid} failed: {detail}", time.time())
        elif self.phase == "executing":
            if self.p.authority == "autonomous":
                self._replan_autonomous(f"{sid} failed")
            else:
                self._reschedule_kept()

    def _reschedule_kept(self) -> None:
        """Manual authority, a member's own task failed: the same allocation, sequenced again."""
        assign = {**{a.subtask: a.member for a in self.schedule.assignments}, **self._who()}
        p = with_authority(self._without_down(self._remaining()), "manual", self.p.human, assign)
        self._adopt(p, self._solve(p), "a failed task, same allocation")

    def on_world(self, env: Envelope, now: float) -> list[Send]:
        self.now = now
        ev = env.body
        if isinstance(ev, KitFetched):
            self.world_fetched[f"fetch{ev.kit}"] = ev.member
        elif isinstance(ev, SkillDone) and str(ev.subtask).startswith("build"):
            self._world_built = self._world_built | {str(ev.subtask)}
        elif isinstance(ev, ZoneViolation):
            self.zone_violations += 1
            self.log.error("zone violation: %s in %s (%s) by %.3f m", ev.member, ev.zone, ev.other, ev.depth)
        if isinstance(ev, (SkillDone, SkillFailed)) and str(ev.subtask) in self.awaiting:
            self._world_running = self._world_running - {str(ev.subtask)}
            self._resolve_awaiting()
            if str(ev.subtask) not in self.finished and self.phase == "executing":
                if self.p.authority == "autonomous":
                    self._replan_autonomous(f"{ev.subtask} went back to the pool")
                else:
                    self._reschedule_open()
        return self.take()

    def _no_word_from_the_world(self) -> None:
        """A dead member's subtask the world says nothing of within twice its longest duration (its request never
        reached the world: the member died between its ack_start and its skill request) goes back to the pool."""
        late = [sid for sid, _limit in overdue([(sid, m, t0) for sid, (m, t0) in sorted(self.awaiting.items())],
                                                self.subs, self.now)]
        if not late:
            return
        self.log.warning("no word from the world on %s: back to the pool", ", ".join(late))
        self._world_running = self._world_running - set(late)
        self._resolve_awaiting()
        if self.phase == "executing":
            if self.p.authority == "autonomous":
                self._replan_autonomous(f"{', '.join(late)} went back to the pool (no word from the world)")
            else:
                self._reschedule_open()

    def _reschedule_open(self) -> None:
        """Manual: a dead member's subtask came back after the participant chose: the participant's option gives it
        a member (its rule for that kind of work), the rest keeps its allocation, and the engine sequences again."""
        assign = {a.subtask: a.member for a in self.schedule.assignments}
        back = sorted(t for t in self.subs if t not in self.finished and t not in self.started
                      and assign.get(t, self.p.kooka) in self.down)
        if self.option in ("independent", "burra_fetches"):
            assign.update(option_assignments(back, self.option, self.members))
        else:
            assign.update({t: self.p.human for t in back})
        assign.update(self._who())
        p = with_authority(self._without_down(self._remaining()), "manual", self.p.human, assign)
        self._adopt(p, self._solve(p), f"{back} back to the pool")

    # ---- a restart (planner.dispatch.recovery) ---------------------------------------------------------------------
    def recorded_dispatch(self, d: Dispatch) -> None:
        """What the dead planner told a member, from the recording: it stands unless since overtaken."""
        sid = str(d.subtask)
        if sid not in self.started and sid not in self.finished and d.member not in self.down:
            self.dispatched[sid] = d.member

    def resume(self, why: str) -> list[Send]:
        """After a replay that did not end where the dead planner was: the rest planned again from what happened."""
        if self.phase == "executing" and not self.ended:
            if self.p.authority == "autonomous":
                self._replan_autonomous(why)
            else:
                self._reschedule_kept()
        return self.take()

    # ---- the clock -------------------------------------------------------------------------------------------------
    def on_tick(self, tick: Tick, now: float) -> list[Send]:
        self.now, self.dt = now, tick.dt
        if self.ended:
            return self.take()
        if self.phase == "start":
            self._start()
        heard, self.heard = self.heard, []
        for member, alive, wall in heard:
            if not alive:
                self._running_at_death(member)
                self._fail(member, "liveliness gone", wall)
        self._no_word_from_the_world()
        if self.phase == "deciding" and self.now - self.asked_at > self.p.answer_timeout:
            self.log.warning("no allocation within %.0f s: the engine allocates", self.p.answer_timeout)
            self.decision_seconds += self.now - self.asked_at
            self.option = "timeout"
            self._replan_autonomous("no answer from the participant")
            self._after_failure_schedule()
            self.phase = "executing"
        if self.phase == "executing":
            if len(self.finished) == len(self.subs):
                return self._end()
            self._dispatch()
        return self.take()

    def _running_at_death(self, member: str) -> None:
        self._world_running = self._world_running | {s for s, (m, _) in self.started.items()
                                                     if m == member and s not in self.finished}

    def _enabled(self, sid: str, member: str) -> bool:
        if any(e.before not in self.finished for e in self.current.precedence if e.after == sid):
            return False
        order = self.schedule.orders.get(member, [])
        k = order.index(sid)
        if k > 0 and order[k - 1] not in self.finished:
            return False
        shelf = self.schedule.orders.get("shelf", [])
        if sid in shelf:  # 004 eqs. 6-7: the fetches keep the schedule's order at the shelf
            if any(s not in self.finished for s in shelf[:shelf.index(sid)]):
                return False
        return True

    def _dispatch(self) -> None:
        busy = {m for s, m in self.dispatched.items() if s not in self.finished}
        for m in self.members:
            if m in busy or m in self.down:
                continue
            nxt = next((s for s in self.schedule.orders.get(m, []) if s not in self.started and s not in self.finished), None)
            if nxt is None or nxt in self.dispatched or not self._enabled(nxt, m):
                continue
            d = self.current.subtasks[[t.id for t in self.current.subtasks].index(nxt)].durations[m]
            t0 = self.now + self.dt
            self.dispatched[nxt] = m
            self.out.append(Send("command", Dispatch(member=m, subtask=nxt, earliest_start=round(t0, 6),
                                                     latest_start=round(t0 + 3600.0, 6),
                                                     expected_finish=round(t0 + d.expected, 6)), m))

    def _end(self) -> list[Send]:
        self.ended, self.phase = True, "done"
        done = max(self.finished.values()) if self.finished else self.now
        f = self.failure or {}
        wall = f.get("schedule_wall", 0.0) - f.get("heard_wall", 0.0) if "schedule_wall" in f else None
        figures = {"completion_time": round(done, 3), "decision_time": round(self.decision_seconds, 3),
                   "failure_at": f.get("at", -1.0), "reschedules": float(len(self.schedules) - 1),
                   "zone_violations": float(self.zone_violations),
                   "bins_before_failure": float(len(f.get("kooka_bins", []))),
                   "failure_to_schedule_sim": round(f["schedule_at"] - f["at"], 3) if "schedule_at" in f else -1.0}
        if wall is not None:
            figures["failure_to_schedule_wall"] = round(wall, 4)
        details = {"authority": self.p.authority, "option": self.option or ("engine" if self.failure else ""),
                   "failure": {k: v for k, v in f.items() if not k.endswith("_wall")},
                   "schedules": self.schedules, "disagreements": self.disagreements,
                   "executed": [{"subtask": s, "member": m, "start": t0, "finish": self.finished.get(s)}
                                for s, (m, t0) in sorted(self.started.items(), key=lambda kv: kv[1][1])],
                   "planner_seconds": self.planner_seconds}
        self.out.append(Send("session", SessionEnd(reason="both kits built", figures=figures, details=details)))
        self.log.info("done: both kits at %.0f s, decision %.0f s", done, self.decision_seconds)
        return self.take()


__all__ = ["PilotLoop", "PilotPlannerSettings", "Send"]
