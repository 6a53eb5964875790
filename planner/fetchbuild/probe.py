"""The SAGAT probe of 001 section 3.1.3: at ``sagat_at`` seconds into execution the session is frozen for
the participant (``SagatFreeze``), the truth of Table 1's objective questions is taken from what has
happened and the schedule in force (question 17 from a schedule of the rest without the robot), and the
participant's ``SagatAnswer`` is scored with eqs. 1-2 (``protocols.sagat``). The ratings of Table 1's Likert
statements that come with the answer are stored next to the score, unscored: eqs. 1-2 are over the
objective questions only."""
from __future__ import annotations

from typing import Any

from planner.engine import ProblemError, remaining_problem
from protocols import sagat as SA
from protocols.messages import Envelope, SagatAnswer, SagatFreeze

from .dispatch import Execution
from .settings import Session

RATINGS_NOTE = ("Likert ratings of 001 Table 1's statements (1 strongly disagree, 2 weakly disagree, 3 neutral, "
                "4 weakly agree, 5 strongly agree); not scored: the SA score is eqs. 1-2 over the objective questions")
# An answer without ratings (a simulated participant: it has no model for the statements) leaves them empty,
# marked so, never invented.
NOT_RATED = "not simulated: no ratings of Table 1's statements came with the answer (a simulated participant has none)"
ANSWER_GRACE = 30.0  # simulated seconds the session end waits for the participant's answers


class SagatProbe:
    def __init__(self, session: Session, execution: Execution) -> None:
        self.s = session
        self.exe = execution
        self.at = session.settings.sagat_at  # s into execution; None: no probe
        self.sent = False
        self.result: dict[str, Any] = {}  # at, truth; and once answered score, per_question, responses, ratings

    def due(self) -> bool:
        return self.at is not None and not self.sent and self.s.now - self.exe.plan_t0 >= float(self.at)

    def awaiting_answer(self) -> bool:
        """Frozen, not answered, and the answers may still be on their way."""
        return bool(self.result) and "score" not in self.result and self.s.now - self.result["at"] < ANSWER_GRACE

    def freeze(self) -> None:
        s, exe = self.s, self.exe
        p = s.settings
        self.sent = True
        at = s.now
        planned = {a.subtask: a.member for a in exe.schedule.assignments}
        without = None
        try:
            p3 = remaining_problem(exe.problem, exe.started, exe.finished, at, at + s.dt, drop_member=p.robot)
            s3 = s.solve(p3, rescheduling=True)
            if s3.makespan is not None:
                without = {a.subtask: a.member for a in s3.assignments}
        except ProblemError as e:
            s.log.info("SAGAT question 17: no schedule without the robot (%s)", e)
        self.result = {"at": at, "truth": SA.truth(exe.record(), planned, at, s.members, without)}
        s.command(p.participant, SagatFreeze(member=p.participant, at=at, questions=tuple(sorted(self.result["truth"])),
                                             members=tuple(s.members)))
        s.log.info("SAGAT freeze at %.0f s", at)

    def on_answer(self, env: Envelope, b: SagatAnswer) -> None:
        s = self.s
        if env.sender != s.settings.participant:
            return s.reject(env, "only the participant answers the SAGAT probe")
        if not self.result or "score" in self.result or abs(b.at - self.result["at"]) > 1e-6:
            return s.reject(env, "no SAGAT probe is open at that time")
        rated = [r.question for r in b.ratings]
        if len(rated) != len(set(rated)):
            return s.reject(env, "each Likert statement of Table 1 is rated once")
        responses: dict[int, dict[str, set[str]]] = {}
        for r in b.responses:
            responses.setdefault(r.question, {}).setdefault(r.agent, set()).update(r.tasks)
        truth = self.result["truth"]
        score, per = SA.sa_score(responses, truth, s.members)

        def labelled(d: dict[str, set[str]]) -> dict[str, list[str]]:
            return {a: sorted(SA.paper_label(t) for t in ts) for a, ts in d.items()}

        self.result.update(score=score, per_question={str(q): v for q, v in per.items()},
                           truth={str(q): labelled(v) for q, v in truth.items()},
                           responses={str(q): labelled(v) for q, v in responses.items()}, answered_at=env.time,
                           # statement -> 1 strongly disagree ... 5 strongly agree; not in the SA score
                           ratings={str(r.question): r.value for r in sorted(b.ratings, key=lambda r: r.question)},
                           ratings_note=RATINGS_NOTE if b.ratings else NOT_RATED)
        s.log.info("SAGAT: SA score %d %s", score, per)


__all__ = ["SagatProbe", "ANSWER_GRACE", "RATINGS_NOTE", "NOT_RATED"]
