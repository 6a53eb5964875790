"""The human members of the fetch/build team: the participant and the confederate assistant (001, 003).

Both fetch and build as dispatched (``agents.fetchbuild.member``). The participant also allocates work when
the planner asks (``AllocationRequest``: manual, semi, or only its fetch-or-build preference): it makes the
decisions that mode asks of it and answers after the time they take (``agents.fetchbuild.deciding``). It
answers the SAGAT probe (``SagatFreeze``, 001 section 3.1.3) from what it remembers
(``agents.fetchbuild.memory``): the allocations it made and the work it did itself it knows; of the rest it
knows what it noticed (another member starting or finishing a subtask, the schedule on the display, its own
dispatches), fading with time."""
from __future__ import annotations

import random
from typing import Any

from protocols.messages import (AckFinish, AckStart, AllocationChoice, AllocationRequest, Dispatch, Envelope,
                                Rejection, SagatAnswer, SagatFreeze, SagatResponse, Schedule, Tick)

from . import deciding
from .member import FetchBuildMember, MemberSettings
from .memory import Memory, answers
from .persona import fetchbuild_persona


class HumanMemberSettings(MemberSettings, frozen=True, forbid_unknown_fields=True):
    persona: str = "average"  # a preset of the ``personas`` file
    personas: str = ""  # the presets file (the launcher gives deploy/fetchbuild-personas.toml unless named)
    overrides: dict[str, Any] = {}
    robot: str = "robot"  # the team's robot (SAGAT question 17: who would do the rest without it)


class FetchBuildHuman(FetchBuildMember):
    """A human member: the participant (allocates on request, answers SAGAT) or the confederate."""

    kind, settings_type = "fb-human", HumanMemberSettings
    persona_presets = (fetchbuild_persona, "deploy/fetchbuild-personas.toml")

    def setup(self) -> None:
        super().setup()
        pers = self.persona
        self.pace, self.pace_sd = pers.pace, pers.pace_sd  # its reaction_s: agents.dispatch.member
        self.overrun_p, self.overrun_factor = pers.overrun, pers.overrun_factor
        # the choices, the decision times and the memory each draw from their own stream: timing or
        # remembering differently changes nobody's work
        self.time_rng = random.Random(f"{self.settings.seed}:{self.name}:deciding")
        self.memory_rng = random.Random(f"{self.settings.seed}:{self.name}:memory")
        self.memory = Memory(pers.memory_decay, pers.recall_threshold, pers.recall_noise)
        self.not_mine: set[str] = set()  # semi: the subtasks it left to the robot to allocate
        self.answer: tuple[float, Any] | None = None  # (when, body) waiting for its decision time
        if pers.role == "participant":
            self.subscribe(self.keys.all_actions, self.on_team_action)
            self.subscribe(self.keys.schedule, self.on_schedule)
        self.log.info("persona %s (%s)", pers.name, pers.role)

    # --- watching the team ------------------------------------------------------------------------
    def _notices(self) -> bool:
        p = self.persona
        return self.memory_rng.random() < (p.notice_busy if self.current is not None else p.notice_idle)

    def on_team_action(self, env: Envelope) -> None:
        b = env.body
        if not isinstance(b, (AckStart, AckFinish)) or b.member == self.name:
            return  # my own work I know (``_start``, ``_finish``)
        if isinstance(b, AckFinish) and not b.ok:
            return
        fact = ("start" if isinstance(b, AckStart) else "finish", str(b.subtask), b.member)
        if self._notices():
            self.memory.present(fact, self.now, env.time)

    def on_schedule(self, env: Envelope) -> None:
        if isinstance(env.body, Schedule):
            for e in env.body.entries:
                self.memory.window[str(e.subtask)] = (e.start, e.finish)
                if self._notices():
                    self.memory.present(("plan", str(e.subtask), e.member), self.now)

    def on_command(self, env: Envelope) -> None:
        b = env.body
        if isinstance(b, Dispatch) and b.member == self.name:  # my own display: my next subtask
            self.memory.present(("plan", str(b.subtask), self.name), self.now)
        elif isinstance(b, Rejection) and b.of_kind == "allocation_choice":
            self._forget_my_plan()  # refused: what I decided is not the plan
        super().on_command(env)

    def _forget_my_plan(self) -> None:
        self.memory.known = {f for f in self.memory.known if f[0] != "plan"}
        self.not_mine = set()

    def _start(self, d: Dispatch) -> None:
        super()._start(d)
        if self.current is not None:
            self.memory.know(("start", str(d.subtask), self.name), self.now)

    def _finish(self, ok: bool, detail: str) -> None:
        sid = str(self.current.subtask) if self.current is not None else None
        super()._finish(ok, detail)
        if sid is not None and ok:  # ``ok``: the outcome as reported (an injected failure applied)
            self.memory.know(("finish", sid, self.name), self.now)

    # --- allocating -----------------------------------------------------------------------------
    def on_other_command(self, env: Envelope) -> None:
        body = env.body
        if isinstance(body, AllocationRequest) and body.member == self.name:
            choice, took, ops = self.allocate(body)
            self.answer = (self.now + took, choice)
            self.log.info("%s allocation (attempt %d%s): %s; answering in %.0f s", body.mode, body.attempt,
                          f", after: {body.note}" if body.note else "", ops.counts(), took)
        elif isinstance(body, SagatFreeze) and body.member == self.name:
            self.publish(self.keys.action(self.name), self.sagat(body))

    def allocate(self, req: AllocationRequest) -> tuple[AllocationChoice, float, deciding.Deciding]:
        pers, rng = self.persona, self.rng
        calm = 0.5 ** req.attempt  # after a rejection: more careful, less coupling
        if req.mode == "preference":
            ops = deciding.preference(pers)
            took = deciding.decision_seconds(ops, pers, self.time_rng)
            return (AllocationChoice(member=self.name, mode="preference", prefers=pers.prefers, decision_seconds=took,
                                     attempt=req.attempt), took, ops)
        items = [(str(it.subtask), it.kind, {d.member: d.expected for d in it.durations}) for it in req.items]
        self._forget_my_plan()  # asked again: this answer replaces the last
        if req.mode == "semi":
            picks, ops = deciding.semi(items, self.name, pers, rng, calm)
            self.not_mine = {sid for sid, _, _ in items if sid not in picks}
        else:
            picks, ops = deciding.manual(items, list(req.members), self.name, pers, rng, calm)
            self.not_mine = set()
        took = deciding.decision_seconds(ops, pers, self.time_rng)
        for sid, m in picks.items():  # what I decided I know
            self.memory.know(("plan", sid, m))
        return AllocationChoice(member=self.name, mode=req.mode, assignments=picks, prefers=pers.prefers,
                                decision_seconds=took, attempt=req.attempt), took, ops

    def on_work_tick(self, tick: Tick) -> None:
        if self.answer is not None and self.now >= self.answer[0] - 1e-9:
            body = self.answer[1]
            self.answer = None
            self.publish(self.keys.action(self.name), body)

    # --- SAGAT -----------------------------------------------------------------------------------
    def sagat(self, q: SagatFreeze) -> SagatAnswer:
        """What I remember of the team at the freeze (``agents.fetchbuild.memory.answers``), with my false alarms."""
        members = list(q.members) or sorted({f[2] for f in [*self.memory.seen, *self.memory.known]})
        got = answers(self.memory, q.at, members, self.name, self.params.robot, self.memory_rng, self.not_mine)
        every = sorted({f[1] for f in [*self.memory.seen, *self.memory.known]} | set(self.bounds))
        responses = []
        for question in q.questions:
            if question not in got:
                continue
            for agent in members:
                tasks = set(got[question].get(agent, ()))
                if every and self.memory_rng.random() < self.persona.false_alarm:
                    tasks.add(self.memory_rng.choice(every))
                responses.append(SagatResponse(question=question, agent=agent, tasks=tuple(sorted(tasks))))
        return SagatAnswer(member=self.name, at=q.at, responses=tuple(responses))
