"""The human members of the fetch/build team: the participant and the confederate assistant (001, 003).

Both fetch and build as dispatched (``agents.fetchbuild.member``). The participant also allocates work when
the planner asks (``AllocationRequest``: manual, semi, or only its fetch-or-build preference), answering
after the decision time it takes, and answers the SAGAT probe (``SagatFreeze``, 001 section 3.1.3) from
what it saw of the team, with its persona's recall."""
from __future__ import annotations

import math
from typing import Any

from protocols.messages import (AckFinish, AckStart, AllocationChoice, AllocationRequest, Envelope, SagatAnswer,
                                SagatFreeze, SagatResponse, Schedule, Tick)
from protocols.sagat import truth as sagat_truth

from .member import FetchBuildMember, MemberSettings
from .persona import fetchbuild_persona


class HumanMemberSettings(MemberSettings, frozen=True, forbid_unknown_fields=True):
    persona: str = "average"  # a preset of the ``personas`` file
    personas: str = ""  # the presets file (the launcher gives deploy/fetchbuild-personas.toml unless named)
    overrides: dict[str, Any] = {}


class FetchBuildHuman(FetchBuildMember):
    """A human member: the participant (allocates on request, answers SAGAT) or the confederate."""

    kind = "fb-human"
    settings_type = HumanMemberSettings

    def setup(self) -> None:
        super().setup()
        p = self.params
        if not p.personas:
            raise ValueError("no presets file: give params.personas (the launcher fills in deploy/fetchbuild-personas.toml)")
        self.persona = fetchbuild_persona(p.persona, p.overrides, p.personas)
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
