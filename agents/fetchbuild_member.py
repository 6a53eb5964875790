"""Members of the fetch/build team (001 sections 3-6, 003 IV): the PR2 fetcher (kind ``pr2``:
fetches only) and the human members (kind ``fb-human``: the participant and the confederate
assistant, who fetch and build).

Each follows dispatch: a ``Dispatch`` on ``command/<me>`` gives a subtask and its start window; the
member starts within it, acknowledges the start (``AckStart``) and the finish (``AckFinish``) on
``action/<me>``. Its body is the world's (a ``SkillRequest`` query on ``skill/<me>``, the end a
``skill_done`` WorldEvent) or nominal: the drawn duration passes on the simulated clock.
Durations are drawn within [lb, ub] of the problem file from a seeded RNG (the persona's pace); a
persona option, the ``overrun`` parameter or an ``overrun`` Fault makes one run past its upper bound.

The participant also allocates work when the planner asks (``AllocationRequest``: manual, semi, or
only its fetch-or-build preference), answering after the decision time it takes, and answers the
SAGAT probe (``SagatFreeze``) from what it saw of the team, with its persona's recall."""
from __future__ import annotations

import math
import random
from pathlib import Path
from typing import Any, Literal

import msgspec

from protocols.sagat import QUESTIONS, truth as sagat_truth
from protocols.messages import (AckFinish, AckStart, AllocationChoice, AllocationRequest, Dispatch, Envelope, Fault,
                                Rejection, SagatAnswer, SagatFreeze, SagatResponse, Schedule, SkillRequest, Tick,
                                WorldEvent)
from protocols.peer import Peer

from .body import BodySettings
from .personas import load_presets, preset

REPO = Path(__file__).resolve().parent.parent
PERSONAS_FILE = REPO / "deploy" / "fetchbuild-personas.toml"
PROBLEM_FILE = REPO / "deploy" / "problems" / "fetchbuild.json"
AUTONOMY_LEVEL = {"manual": 0, "semi": 1, "autonomous": 2}


class FBPersona(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    name: str = "custom"
    description: str = ""
    role: Literal["participant", "assistant"] = "participant"
    pace: float = 0.5
    pace_sd: float = 0.2
    reaction_s: float = 0.0
    prefers: Literal["fetch", "build"] = "build"
    manual_decision_s: float = 300.0
    manual_decision_sd: float = 150.0
    semi_decision_s: float = 110.0
    semi_decision_sd: float = 60.0
    preference_decision_s: float = 5.0
    allocation_noise: float = 0.5
    couple: float = 0.5
    semi_share: float = 0.4
    recall: float = 0.9
    autonomy_recall_drop: float = 0.1
    false_alarm: float = 0.1
    overrun: float = 0.0
    overrun_factor: float = 1.4

    def __post_init__(self) -> None:
        for f in ("pace", "allocation_noise", "couple", "semi_share", "recall", "false_alarm", "overrun"):
            v = getattr(self, f)
            if not 0.0 <= v <= 1.0:
                raise ValueError(f"persona {self.name}: {f} must be within [0, 1], got {v}")
        for f in ("pace_sd", "reaction_s", "manual_decision_s", "manual_decision_sd", "semi_decision_s",
                  "semi_decision_sd", "preference_decision_s", "autonomy_recall_drop"):
            if getattr(self, f) < 0:
                raise ValueError(f"persona {self.name}: {f} must be >= 0")
        if self.overrun_factor < 1.0:
            raise ValueError(f"persona {self.name}: overrun_factor must be >= 1")

    def recall_under(self, mode: str) -> float:
        return max(0.0, min(1.0, self.recall - self.autonomy_recall_drop * AUTONOMY_LEVEL.get(mode, 2)))


def load_personas(path: str | Path = PERSONAS_FILE) -> dict[str, FBPersona]:
    return load_presets(path, FBPersona, "fetch/build personas")


def fb_persona(name: str, overrides: dict[str, Any] | None = None, path: str | Path = PERSONAS_FILE) -> FBPersona:
    return preset(name, overrides, path, FBPersona, "fetch/build persona")


class MemberSettings(BodySettings, frozen=True, forbid_unknown_fields=True):
    problem: str = str(PROBLEM_FILE)  # the team's problem: this member's duration bounds
    planner: str = "planner"
    overrun: tuple[str, ...] = ()  # subtasks this member runs past their upper bound
    overrun_nth: int = 0  # the n-th subtask this member does (1 = its first) runs past its upper bound; 0 = none
    overrun_factor: float = 1.4  # x the upper bound, for those
    lab: str = ""  # the PR2: take its fetch times from the lab's motions (world.fetchbuild_durations)


class HumanSettings(MemberSettings, frozen=True, forbid_unknown_fields=True):
    persona: str = "average"  # a preset of deploy/fetchbuild-personas.toml (or of ``personas``)
    personas: str = str(PERSONAS_FILE)
    overrides: dict[str, Any] = {}


def _bounds(problem_path: str, member: str) -> dict[str, tuple[float, float, str]]:
    """subtask -> (lb, ub, kind) for ``member``, from the problem file."""
    from planner.engine import read_problem

    p = read_problem(problem_path)
    return {t.id: (t.durations[member].lb, t.durations[member].ub, t.kind or t.id.rstrip("0123456789"))
            for t in p.subtasks if member in t.durations}


class FetchBuildMember(Peer):
    """What every member of the team does: follow dispatch, take the time, acknowledge."""

    kind = "fb-member"
    settings_type = MemberSettings
    pace, pace_sd, reaction_s, overrun_p, overrun_factor = 0.5, 0.0, 0.0, 0.0, 1.4

    def setup(self) -> None:
        self.rng = random.Random(f"{self.settings.seed}:{self.name}")
        self.bounds = _bounds(self.params.problem, self.name)
        self.overrun_next = False
        self.fail_next = False
        self.done_count = 0
        self.queue: list[Dispatch] = []  # dispatched, not started yet
        self.current: Dispatch | None = None
        self.start_at: float | None = None
        self.done_at: float | None = None
        self.dt = 1.0
        self.subscribe(self.keys.command(self.name), self.on_command)
        self.subscribe(self.keys.fault(self.name), self.on_fault)
        if self.params.body == "world":
            self.subscribe(self.keys.world_event, self.on_world)

    # --- hearing --------------------------------------------------------------------------------
    def on_command(self, env: Envelope) -> None:
        body = env.body
        if isinstance(body, Dispatch) and body.member == self.name:
            if self.current is not None and self.current.subtask == body.subtask or \
                    any(d.subtask == body.subtask for d in self.queue):
                if self.queue and self.queue[0].subtask == body.subtask:
                    self.start_at = None
                self.queue = [d if d.subtask != body.subtask else body for d in self.queue]  # a new window
                return
            self.queue.append(body)
        elif isinstance(body, Rejection):
            self.log.info("my %s was rejected: %s", body.of_kind, body.reason)
        else:
            self.on_other_command(env)

    def on_other_command(self, env: Envelope) -> None:
        pass

    def on_fault(self, env: Envelope) -> None:
        if isinstance(env.body, Fault):
            if env.body.fault == "overrun":
                self.overrun_next = True
            elif env.body.fault == "fail_task":
                self.fail_next = True

    def on_world(self, env: Envelope) -> None:
        ev = env.body
        if (isinstance(ev, WorldEvent) and ev.member == self.name and self.current is not None
                and ev.event in ("skill_done", "skill_failed") and ev.subtask in (None, self.current.subtask)):
            self._finish(ev.event == "skill_done", ev.detail if ev.event == "skill_failed" else "")

    # --- doing ----------------------------------------------------------------------------------
    def duration(self, subtask: str) -> float:
        """The time this subtask takes this member: within [lb, ub] at the persona's pace, or past ub."""
        lb, ub, _ = self.bounds.get(subtask, (0.0, 0.0, ""))
        share = min(1.0, max(0.0, self.rng.gauss(self.pace, self.pace_sd))) if self.pace_sd > 0 else self.pace
        d = lb + share * (ub - lb)
        self.done_count += 1
        nth = self.params.overrun_nth > 0 and self.done_count == self.params.overrun_nth
        told = subtask in self.params.overrun or nth or self.overrun_next  # by the team file or a fault
        over = told or (self.overrun_p > 0 and self.rng.random() < self.overrun_p)
        if over:
            self.overrun_next = False
            factor = self.params.overrun_factor if told else self.overrun_factor
            d = ub * factor
        # end on a tick: never below lb, and within ub unless overrunning
        d = math.ceil(d / self.dt - 1e-9) * self.dt
        if over:
            return max(d, lb)
        if d > ub:  # the upper bound is not on a tick: the last tick within it, if any
            d = math.floor(ub / self.dt + 1e-9) * self.dt
        return max(d, lb)

    def on_tick(self, tick: Tick) -> None:
        self.dt = tick.dt
        if self.current is not None and self.done_at is not None and self.now >= self.done_at - 1e-9:
            self._finish(True, "")
        if self.current is None and self.queue:
            d = self.queue[0]
            if self.start_at is None:
                self.start_at = min(d.latest_start, max(d.earliest_start, self.now) + self.reaction_s)
            if self.now >= self.start_at - 1e-9:
                self.queue.pop(0)
                self.start_at = None
                self._start(d)
        self.on_work_tick(tick)

    def on_work_tick(self, tick: Tick) -> None:
        pass

    def _start(self, d: Dispatch) -> None:
        seconds = self.duration(str(d.subtask))
        kind = self.bounds.get(str(d.subtask), (0, 0, "fetch"))[2]
        if self.params.body == "world":
            lb = self.bounds.get(str(d.subtask), (0.0, 0.0, ""))[0]
            ask = max(lb - 2 * self.dt, seconds - 2 * self.dt, 0.0)  # the body starts a tick later, its end is heard one after
            reply = self.request(self.keys.skill(self.name), SkillRequest(
                member=self.name, skill="build" if kind == "build" else "fetch", subtask=d.subtask, seconds=ask),
                timeout=self.params.skill_timeout)
            if reply is None or not getattr(reply.body, "accepted", False):
                why = "no answer from the body" if reply is None else getattr(reply.body, "reason", reply.kind)
                self.log.warning("%s refused by the body: %s", d.subtask, why)
                self.publish(self.keys.action(self.name), AckStart(member=self.name, subtask=d.subtask))
                self.current = d
                self._finish(False, why)
                return
            self.done_at = None
        else:
            self.done_at = self.now + seconds
        self.current = d
        self.log.info("start %s at %.1f for %.1f s", d.subtask, self.now, seconds)
        self.publish(self.keys.action(self.name), AckStart(member=self.name, subtask=d.subtask))

    def _finish(self, ok: bool, detail: str) -> None:
        if self.fail_next:
            ok, detail, self.fail_next = False, "injected failure", False
        self.publish(self.keys.action(self.name),
                     AckFinish(member=self.name, subtask=self.current.subtask, ok=ok, detail=detail))
        self.current, self.done_at = None, None


class PR2Member(FetchBuildMember):
    """The PR2: fetches only, at its own fixed speed (or the lab's motions)."""

    kind = "pr2"
    settings_type = MemberSettings

    def setup(self) -> None:
        super().setup()
        self.pace, self.pace_sd = 1.0, 0.0
        if self.params.lab:
            try:
                secs = lab_robot_seconds(self.params.lab)
            except ImportError:
                self.log.warning("lab %s given but world.fetchbuild_durations is missing: problem times used",
                                 self.params.lab)
            else:
                for sid, s in secs.items():
                    if sid in self.bounds:
                        self.bounds[sid] = (s, math.ceil(s - 1e-9), "fetch")


def normalize_robot_seconds(raw: Any) -> dict[str, float]:
    """``robot_fetch_seconds(lab)`` as subtask -> seconds (accepts kit numbers, "fetchN" keys or one number)."""
    if isinstance(raw, (int, float)):
        return {f"fetch{k}": float(raw) for k in range(1, 9)}
    out = {}
    for k, v in dict(raw).items():
        key = str(k)
        out[key if key.startswith("fetch") else f"fetch{key}"] = float(v)
    return out


def lab_robot_seconds(lab_path: str) -> dict[str, float]:
    """The PR2's fetch times in a lab scenario file, from the world's motions (ImportError without them).
    The planner and the PR2 member take [s, ceil(s)] as the bounds: the clock ticks in whole seconds."""
    from world.fetchbuild_durations import robot_fetch_seconds
    from world.fetchbuild_lab import load_fetchbuild_lab

    return normalize_robot_seconds(robot_fetch_seconds(load_fetchbuild_lab(lab_path)))


class FBHumanMember(FetchBuildMember):
    """A human member: the participant (allocates on request, answers SAGAT) or the confederate."""

    kind = "fb-human"
    settings_type = HumanSettings

    def setup(self) -> None:
        super().setup()
        p = self.params
        self.persona = fb_persona(p.persona, p.overrides, p.personas)
        self.pace, self.pace_sd, self.reaction_s = self.persona.pace, self.persona.pace_sd, self.persona.reaction_s
        self.overrun_p, self.overrun_factor = self.persona.overrun, self.persona.overrun_factor
        self.mode = str(self.settings.scenario.get("authority", "autonomous"))
        self.answer: tuple[float, Any] | None = None  # (when, body) waiting for its decision time
        # what I saw of the team (for SAGAT): starts, finishes and the schedule in force
        self.seen_start: dict[str, tuple[str, float]] = {}
        self.seen_finish: dict[str, float] = {}
        self.seen_plan: dict[str, str] = {}
        if self.persona.role == "participant":
            self.subscribe(self.keys.all_actions, self.on_team_action)
            self.subscribe(self.keys.schedule, self.on_schedule)
        self.log.info("persona %s (%s)", self.persona.name, self.persona.role)

    # --- watching the team ------------------------------------------------------------------------
    def on_team_action(self, env: Envelope) -> None:
        b = env.body
        if isinstance(b, AckStart):
            self.seen_start[str(b.subtask)] = (b.member, env.time)
            self.seen_finish.pop(str(b.subtask), None)
        elif isinstance(b, AckFinish):
            if b.ok:
                self.seen_finish[str(b.subtask)] = env.time
            else:
                self.seen_start.pop(str(b.subtask), None)

    def on_schedule(self, env: Envelope) -> None:
        if isinstance(env.body, Schedule):
            self.seen_plan = {str(e.subtask): e.member for e in env.body.entries}

    # --- allocating -----------------------------------------------------------------------------
    def on_other_command(self, env: Envelope) -> None:
        body = env.body
        if isinstance(body, AllocationRequest) and body.member == self.name:
            if body.mode in ("manual", "semi"):
                self.mode = body.mode
            choice, took = self.allocate(body)
            self.answer = (self.now + took, choice)
            self.log.info("%s allocation (attempt %d%s): answering in %.0f s", body.mode, body.attempt,
                          f", after: {body.note}" if body.note else "", took)
        elif isinstance(body, SagatFreeze) and body.member == self.name:
            self.publish(self.keys.action(self.name), self.sagat(body))

    def _decision_time(self, mean: float, sd: float) -> float:
        if mean <= 0:
            return 0.0
        if sd <= 0:
            return mean
        # lognormal with that mean and sd: always positive, skewed like people's times
        s2 = math.log(1 + (sd / mean) ** 2)
        return float(math.exp(self.rng.gauss(math.log(mean) - s2 / 2, math.sqrt(s2))))

    def allocate(self, req: AllocationRequest) -> tuple[AllocationChoice, float]:
        pers, rng = self.persona, self.rng
        calm = 0.5 ** req.attempt  # after a rejection: more careful, less coupling
        if req.mode == "preference":
            return (AllocationChoice(member=self.name, mode="preference", prefers=pers.prefers, attempt=req.attempt),
                    self._decision_time(pers.preference_decision_s, pers.preference_decision_s / 3))
        items = [(str(it.subtask), it.kind, {d.member: d.expected for d in it.durations}) for it in req.items]
        if req.mode == "semi":
            total = sum(min(durs.values()) for _, _, durs in items)
            target = pers.semi_share * total * (1 + 0.2 * rng.uniform(-1, 1))
            mine = [it for it in items if self.name in it[2]]
            rng.shuffle(mine)
            mine.sort(key=lambda it: (it[1] != pers.prefers) + rng.random() * pers.allocation_noise * calm)
            picks, load = {}, 0.0
            for sid, _, durs in mine:
                if load >= target:
                    break
                picks[sid] = self.name
                load += durs[self.name]
            took = self._decision_time(pers.semi_decision_s, pers.semi_decision_sd)
            return AllocationChoice(member=self.name, mode="semi", assignments=picks, prefers=pers.prefers,
                                    decision_seconds=took, attempt=req.attempt), took
        # manual: kit by kit, to whoever seems least loaded, by feel
        load = {m: 0.0 for m in req.members}
        assign: dict[str, str] = {}
        mean = sum(sum(d.values()) / len(d) for _, _, d in items) / max(1, len(items))
        for sid, kind, durs in items:
            fetch_of = "fetch" + sid[len("build"):] if kind == "build" else None
            fetcher = assign.get(fetch_of) if fetch_of else None
            if fetcher is not None and fetcher in durs and rng.random() < pers.couple * calm:
                m = fetcher
            else:
                def score(m):
                    bias = 0.0
                    if m == self.name:
                        bias = -0.3 * mean if kind == pers.prefers else 0.3 * mean
                    return load[m] + durs[m] + bias * pers.allocation_noise + \
                        rng.uniform(0, 2 * mean) * pers.allocation_noise * calm
                m = min(durs, key=score)
            assign[sid] = m
            load[m] += durs[m]
        took = self._decision_time(pers.manual_decision_s, pers.manual_decision_sd)
        return AllocationChoice(member=self.name, mode="manual", assignments=assign, prefers=pers.prefers,
                                decision_seconds=took, attempt=req.attempt), took

    def on_work_tick(self, tick: Tick) -> None:
        if self.answer is not None and self.now >= self.answer[0] - 1e-9:
            body = self.answer[1]
            self.answer = None
            self.publish(self.keys.action(self.name), body)

    # --- SAGAT -----------------------------------------------------------------------------------
    def sagat(self, q: SagatFreeze) -> SagatAnswer:
        """What I remember of the team at the freeze: the truth as I saw it, through my recall."""
        at = q.at
        members = list(q.members) or sorted({m for m, _ in self.seen_start.values()} | set(self.seen_plan.values()))
        record = [{"subtask": s, "member": m, "start": t0,
                   "finish": self.seen_finish.get(s) if self.seen_finish.get(s, math.inf) <= at else None}
                  for s, (m, t0) in self.seen_start.items() if t0 <= at]
        # who would do the rest without the robot: my guess keeps everyone's work and shares out the robot's
        others = [m for m in members if m != "robot"] or members
        guess, k = {}, 0
        for s, m in sorted(self.seen_plan.items()):
            if m == "robot" and others:
                guess[s] = others[k % len(others)]
                k += 1
            else:
                guess[s] = m
        seen = sagat_truth(record, self.seen_plan, at, members, without_robot=guess)
        r = self.persona.recall_under(self.mode)
        every = sorted(self.seen_plan) or sorted(self.bounds)
        responses = []
        for question in q.questions:
            if question not in seen:
                continue
            for agent in members:
                tasks = {t for t in sorted(seen[question].get(agent, ())) if self.rng.random() < r}
                if every and self.rng.random() < self.persona.false_alarm:
                    tasks.add(self.rng.choice(every))
                responses.append(SagatResponse(question=question, agent=agent, tasks=tuple(sorted(tasks))))
        return SagatAnswer(member=self.name, at=at, responses=tuple(responses))


__all__ = ["FBPersona", "load_personas", "fb_persona", "PR2Member", "FBHumanMember", "FetchBuildMember",
           "QUESTIONS", "normalize_robot_seconds"]
